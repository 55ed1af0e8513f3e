// The JSON Schema validator on its own. The first byte picks the mode:
//   even: the rest is an instance, validated against the shipped config schema (the config file
//         and the arm file schema);
//   odd:  the rest is a schema; if Compile accepts it, it validates the shipped config and
//         itself (Compile promises that Validate then never meets an unknown keyword or a
//         dangling $ref).
// Invariants: Validate is deterministic, every violation names a keyword and has a message.

#include <cstddef>
#include <cstdint>
#include <fstream>
#include <sstream>
#include <string>
#include <variant>

#include "config/json_schema.h"
#include "config/rovdepth_config.h"
#include "fuzz_check.h"

namespace {

using nlohmann::json;
using rovdepth::config::JsonSchema;
using rovdepth::config::SchemaViolation;

void CheckViolations(const JsonSchema& schema, const json& instance, const std::string& pointer) {
  const std::vector<SchemaViolation> first = schema.Validate(instance, pointer);
  for (const SchemaViolation& violation : first) {
    FUZZ_CHECK(!violation.keyword.empty(), "violation without a keyword at '%s'",
               violation.instance_path.c_str());
    FUZZ_CHECK(!violation.ToString().empty(), "violation without a message");
  }
  const std::vector<SchemaViolation> second = schema.Validate(instance, pointer);
  FUZZ_CHECK(first.size() == second.size(), "Validate is not deterministic");
}

const json& ShippedConfig() {
  static const json document = [] {
    std::ifstream in(std::string(ROVDEPTH_SOURCE_DIR) + "/config/synthetic-dive.json");
    return json::parse(in);
  }();
  return document;
}

}  // namespace

extern "C" int LLVMFuzzerTestOneInput(const uint8_t* data, size_t size) {
  if (size == 0) return 0;
  const bool schema_mode = data[0] & 1;
  // allow_exceptions = false: malformed text gives a discarded value, not an exception.
  json document = json::parse(data + 1, data + size, nullptr, false);
  if (document.is_discarded()) return 0;
  if (!schema_mode) {
    const JsonSchema& schema = rovdepth::config::ConfigSchema();
    CheckViolations(schema, document, rovdepth::config::kConfigFileSchema);
    CheckViolations(schema, document, rovdepth::config::kArmFileSchema);
    return 0;
  }
  const json instance = document;
  auto compiled = JsonSchema::Compile(std::move(document));
  if (const auto* why = std::get_if<std::string>(&compiled)) {
    FUZZ_CHECK(!why->empty(), "Compile refused without a reason");
    return 0;
  }
  const JsonSchema& schema = std::get<JsonSchema>(compiled);
  CheckViolations(schema, ShippedConfig(), "");
  CheckViolations(schema, instance, "");
  return 0;
}
