// source.type files, v4l2 and recording, and joints.type recording (issue 9 §4): bound with the
// schema's defaults and paths made absolute beside the config, written back by ToJson so that
// the effective document loads to the same config, and refused naming the field.

#include <filesystem>
#include <fstream>

#include <gtest/gtest.h>
#include <nlohmann/json.hpp>

#include "config/config_testing.h"
#include "config/rovdepth_config.h"

namespace rovdepth::config {
namespace {

using nlohmann::json;
namespace fs = std::filesystem;

const fs::path kConfigFile = fs::temp_directory_path() / "rovdepth-sources" / "dive.json";

json Shipped() { return testing::ShippedDive(); }

LoadResult Load(const json& document) { return ConfigFromJson(document, kConfigFile); }

using testing::ExpectRoundTrip;

TEST(SourceConfig, FilesResolveBesideTheConfigAndTakeTheDefaults) {
  json document = Shipped();
  document["source"] = {{"type", "files"}, {"left", "left/*.png"}, {"right", "/data/right.mkv"}};
  const LoadResult loaded = Load(document);
  ASSERT_TRUE(loaded.ok()) << loaded.error;
  const RovdepthConfig& config = *loaded.config;
  EXPECT_EQ(config.source_type, SourceType::kFiles);
  EXPECT_EQ(config.files.options.left, kConfigFile.parent_path() / "left/*.png");
  EXPECT_EQ(config.files.options.right, fs::path("/data/right.mkv"));
  EXPECT_EQ(config.files.options.fps, 10);
  EXPECT_TRUE(config.files.options.loop);
  ExpectRoundTrip(config);
  EXPECT_EQ(ToJson(config)["source"]["left"], "left/*.png") << "written as given";

  document["source"] = {{"type", "files"}, {"side_by_side", "pair.avi"}, {"fps", 25}};
  const LoadResult side = Load(document);
  ASSERT_TRUE(side.ok()) << side.error;
  EXPECT_EQ(side.config->files.options.fps, 25);
  ExpectRoundTrip(*side.config);
}

TEST(SourceConfig, FilesThatCannotWorkAreRefusedNamingWhy) {
  json document = Shipped();
  document["source"] = {{"type", "files"}, {"left", "l/*.png"}};
  LoadResult loaded = Load(document);
  ASSERT_FALSE(loaded.ok());
  EXPECT_NE(loaded.error.find("/source"), std::string::npos) << loaded.error;
  EXPECT_NE(loaded.error.find("right is missing"), std::string::npos) << loaded.error;
  document["source"] = {{"type", "files"}, {"left", "l"}, {"right", "r"}, {"side_by_side", "s"}};
  loaded = Load(document);
  ASSERT_FALSE(loaded.ok());
  EXPECT_NE(loaded.error.find("not both"), std::string::npos) << loaded.error;
  document["source"] = {{"type", "files"}, {"left", "l"}, {"right", "r"}, {"fps", 0}};
  loaded = Load(document);
  ASSERT_FALSE(loaded.ok());
  EXPECT_NE(loaded.error.find("/source/fps"), std::string::npos) << loaded.error;
  document["source"] = {{"type", "files"}, {"left", "l"}, {"right", "r"}, {"noise_sigma_dn", 2}};
  loaded = Load(document);
  ASSERT_FALSE(loaded.ok()) << "a synthetic field is not a files field";
  EXPECT_NE(loaded.error.find("noise_sigma_dn"), std::string::npos) << loaded.error;
}

TEST(SourceConfig, V4l2AndRecordingLoadAndRoundTrip) {
  json document = Shipped();
  document["source"] = {{"type", "v4l2"}};
  LoadResult loaded = Load(document);
  ASSERT_TRUE(loaded.ok()) << loaded.error;
  EXPECT_EQ(loaded.config->v4l2.device, "/dev/video0");
  EXPECT_EQ(loaded.config->v4l2.fps, 30);
  ExpectRoundTrip(*loaded.config);

  document["source"] = {{"type", "recording"}, {"folder", "dives/dive-1"}, {"speed", 0.5}};
  document["joints"] = {{"type", "recording"}};
  loaded = Load(document);
  ASSERT_TRUE(loaded.ok()) << loaded.error;
  EXPECT_EQ(loaded.config->source_type, SourceType::kRecording);
  EXPECT_EQ(loaded.config->joints_type, JointsType::kRecording);
  EXPECT_EQ(loaded.config->recording.folder, kConfigFile.parent_path() / "dives/dive-1");
  EXPECT_EQ(loaded.config->recording.replay.speed, 0.5);
  EXPECT_FALSE(loaded.config->recording.replay.loop);
  ExpectRoundTrip(*loaded.config);
}

TEST(SourceConfig, RecordedJointsNeedARecordingAndARecordingNeedsAFolder) {
  json document = Shipped();
  document["joints"] = {{"type", "recording"}};
  LoadResult loaded = Load(document);
  ASSERT_FALSE(loaded.ok());
  EXPECT_NE(loaded.error.find("/joints/type = \"recording\": expected source.type \"recording\""),
            std::string::npos)
      << loaded.error;
  document["source"] = {{"type", "recording"}};
  loaded = Load(document);
  ASSERT_FALSE(loaded.ok());
  EXPECT_NE(loaded.error.find("folder"), std::string::npos) << loaded.error;
  document["source"] = {{"type", "recording"}, {"folder", "x"}, {"speed", 1000}};
  loaded = Load(document);
  ASSERT_FALSE(loaded.ok());
  EXPECT_NE(loaded.error.find("/source/speed"), std::string::npos) << loaded.error;
  document["source"] = {{"type", "tape"}};
  loaded = Load(document);
  ASSERT_FALSE(loaded.ok());
  EXPECT_NE(loaded.error.find("synthetic"), std::string::npos) << loaded.error;
  EXPECT_NE(loaded.error.find("recording"), std::string::npos) << loaded.error;
}

}  // namespace
}  // namespace rovdepth::config
