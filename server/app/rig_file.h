#pragma once
// A rig calibration from a file, for the tools that render with one rig and run the pipeline
// with another (rovdepth-render-calibration --rig, rovdepth-evaluate --calibration).

#include <filesystem>
#include <optional>
#include <string>

#include "config/rovdepth_config.h"

namespace rovdepth::app {

// `base` with its rig replaced by the "rig" of `file`: any JSON object with a "rig" key in the
// config's rig shape (a rovdepth config, a rovdepth-calibrate output, a ground_truth.json). The
// rig goes into base's document (config::ToJson, arm inline) and the whole is bound again with
// config::ConfigFromJson, so every check of a config's rig applies and a refusal names `file`,
// the JSON pointer and what was expected. nullopt and `error` when it cannot be read or used.
std::optional<config::RovdepthConfig> ConfigWithRigFromFile(const std::filesystem::path& file,
                                                            const config::RovdepthConfig& base,
                                                            std::string& error);

}  // namespace rovdepth::app
