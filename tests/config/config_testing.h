#pragma once
// For the config tests: the shipped dive's document (arm by absolute path, so it loads from any
// folder), and the check that a config's effective document validates and loads back to itself.

#include <filesystem>
#include <fstream>

#include <gtest/gtest.h>
#include <nlohmann/json.hpp>

#include "config/rovdepth_config.h"

namespace rovdepth::config::testing {

inline nlohmann::json ShippedDive() {
  const std::filesystem::path source_dir = ROVDEPTH_SOURCE_DIR;
  std::ifstream in(source_dir / "config" / "synthetic-dive.json");
  nlohmann::json config = nlohmann::json::parse(in);
  config["arm"] = (source_dir / "config" / "comas-arm.json").string();
  return config;
}

inline void ExpectRoundTrip(const RovdepthConfig& config) {
  const nlohmann::json effective = ToJson(config);
  for (const SchemaViolation& v : ConfigSchema().Validate(effective)) ADD_FAILURE() << v.ToString();
  const LoadResult again = ConfigFromJson(effective, config.file);
  ASSERT_TRUE(again.ok()) << again.error;
  EXPECT_EQ(ToJson(*again.config), effective);
}

}  // namespace rovdepth::config::testing
