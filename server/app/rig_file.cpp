#include "app/rig_file.h"

#include <fstream>
#include <sstream>

#include <nlohmann/json.hpp>

namespace rovdepth::app {

std::optional<config::RovdepthConfig> ConfigWithRigFromFile(const std::filesystem::path& file,
                                                            const config::RovdepthConfig& base,
                                                            std::string& error) {
  std::ifstream in(file);
  if (!in) {
    error = file.string() + ": cannot be read";
    return std::nullopt;
  }
  std::stringstream text;
  text << in.rdbuf();
  const nlohmann::json document = nlohmann::json::parse(text.str(), nullptr, false);
  if (document.is_discarded()) {
    error = file.string() + ": not valid JSON";
    return std::nullopt;
  }
  if (!document.is_object() || !document.contains("rig")) {
    error = file.string() + ": expected a JSON object with a \"rig\" (the config's rig shape)";
    return std::nullopt;
  }
  nlohmann::json combined = config::ToJson(base, config::ArmInJson::kInline);
  combined["rig"] = document["rig"];
  config::LoadResult loaded = config::ConfigFromJson(combined, file);
  if (!loaded.ok()) {
    error = loaded.error;
    return std::nullopt;
  }
  return std::move(*loaded.config);
}

}  // namespace rovdepth::app
