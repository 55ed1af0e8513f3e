// Runs the real rovdepth-render-calibration binary: the files it writes, their ground truth
// against the corners OpenCV detects in them, and the inputs it must refuse with exit status 2.

#include <gmock/gmock.h>
#include <gtest/gtest.h>
#include <unistd.h>

#include <cmath>
#include <filesystem>
#include <fstream>
#include <string>
#include <vector>

#include <nlohmann/json.hpp>
#include <opencv2/calib3d.hpp>
#include <opencv2/imgcodecs.hpp>

#include "app/rig_file.h"
#include "config/rovdepth_config.h"
#include "support/run_program.h"

namespace rovdepth {
namespace {

namespace fs = std::filesystem;
using nlohmann::json;
using ::testing::HasSubstr;

class RenderCalibrationTool : public ::testing::Test {
 protected:
  void SetUp() override {
    const auto* info = ::testing::UnitTest::GetInstance()->current_test_info();
    folder_ = fs::temp_directory_path() /
              ("rovdepth-render-calibration-" + std::to_string(getpid()) + "-" + info->name());
    fs::remove_all(folder_);
    fs::create_directories(folder_);
  }
  void TearDown() override { fs::remove_all(folder_); }

  test_support::ProgramRun Run(const std::vector<std::string>& args) {
    return test_support::RunProgram(ROVDEPTH_RENDER_CALIBRATION_TOOL, args, folder_);
  }
  fs::path Write(const std::string& name, const std::string& text) {
    std::ofstream(folder_ / name) << text;
    return folder_ / name;
  }
  static config::RovdepthConfig Dive() {
    auto loaded = config::LoadConfig(fs::path(ROVDEPTH_SOURCE_DIR) / "config/synthetic-dive.json");
    EXPECT_TRUE(loaded.ok()) << loaded.error;
    return *loaded.config;
  }

  fs::path folder_;
};

TEST_F(RenderCalibrationTool, WritesThePairsAndATruthThatTheirCornersMatch) {
  const auto run = Run({"--out", "set", "--views", "2", "--board", "8x5", "--square", "30",
                        "--seed", "7", "--k1", "-0.2"});
  ASSERT_EQ(run.exit_status, 0) << run.err;
  EXPECT_THAT(run.err, HasSubstr("view 2/2"));
  const fs::path set = folder_ / "set";
  for (const char* name : {"left_01.png", "right_01.png", "left_02.png", "right_02.png"})
    EXPECT_TRUE(fs::exists(set / name)) << name;
  EXPECT_FALSE(fs::exists(set / "left_03.png"));

  const json truth = json::parse(test_support::ReadWholeFile(set / "ground_truth.json"));
  EXPECT_EQ(truth["board"], (json{{"cols", 8}, {"rows", 5}, {"square_mm", 30.0}}));
  ASSERT_EQ(truth["views"].size(), 2u);
  EXPECT_EQ(truth["views"][1]["left"], "left_02.png");
  EXPECT_EQ(truth["views"][1]["right"], "right_02.png");
  // The rig is in the config's shape: the config loader takes it, with the --k1 applied.
  std::string error;
  const auto config = app::ConfigWithRigFromFile(set / "ground_truth.json", Dive(), error);
  ASSERT_TRUE(config) << error;
  EXPECT_DOUBLE_EQ(config->rig.left.k1, -0.2);
  EXPECT_NEAR(config->rig.left.k2, 0.09 * 0.2 / 0.28, 1e-12);
  EXPECT_EQ(config->rig.image_size, cv::Size(1280, 960));

  // The corners found in the images are where the truth puts them.
  const json& pose_json = truth["views"][0]["camera_from_world"];
  Eigen::Matrix3d rotation;
  for (int i = 0; i < 3; ++i)
    for (int j = 0; j < 3; ++j) rotation(i, j) = pose_json["rotation"][i][j];
  const Eigen::Vector3d translation(pose_json["translation_mm"][0], pose_json["translation_mm"][1],
                                    pose_json["translation_mm"][2]);
  const geometry::RigidTransform camera_from_world(rotation, translation);
  for (const bool right : {false, true}) {
    const cv::Mat image =
        cv::imread((set / (right ? "right_01.png" : "left_01.png")).string(), cv::IMREAD_GRAYSCALE);
    ASSERT_FALSE(image.empty());
    std::vector<cv::Point2f> corners;
    ASSERT_TRUE(cv::findChessboardCornersSB(image, cv::Size(8, 5), corners,
                                            cv::CALIB_CB_EXHAUSTIVE | cv::CALIB_CB_ACCURACY));
    const geometry::RigidTransform transform =
        right ? config->rig.right_from_left * camera_from_world : camera_from_world;
    const camera::CameraIntrinsics& camera = right ? config->rig.right : config->rig.left;
    double forward = 0, backward = 0;
    for (int k = 0; k < 40; ++k) {
      const auto truth_at = [&](int index) {
        return camera.Project(transform *
                              Eigen::Vector3d((index % 8) * 30.0, (index / 8) * 30.0, 0));
      };
      const cv::Point2d found(corners[k].x, corners[k].y);
      forward = std::max(forward, cv::norm(found - truth_at(k)));
      backward = std::max(backward, cv::norm(found - truth_at(39 - k)));
    }
    EXPECT_LT(std::min(forward, backward), 0.35) << (right ? "right" : "left");
  }
}

TEST_F(RenderCalibrationTool, TakesTheRigOfAnotherFile) {
  json document = json::parse(
      test_support::ReadWholeFile(fs::path(ROVDEPTH_SOURCE_DIR) / "config/synthetic-dive.json"));
  json rig_only = {{"method", "zhang"}, {"rig", document["rig"]}};
  rig_only["rig"]["left"]["fx_px"] = 650.0;
  Write("calibration.json", rig_only.dump());
  const auto run = Run({"--out", "set", "--views", "1", "--rig", "calibration.json"});
  ASSERT_EQ(run.exit_status, 0) << run.err;
  const json truth = json::parse(test_support::ReadWholeFile(folder_ / "set/ground_truth.json"));
  EXPECT_EQ(truth["rig"]["left"]["fx_px"], 650.0);
}

TEST_F(RenderCalibrationTool, RefusesWhatItCannotUse) {
  const auto refused = [&](const std::vector<std::string>& args, const std::string& why) {
    const auto run = Run(args);
    EXPECT_EQ(run.exit_status, 2) << run.err;
    EXPECT_THAT(run.err, HasSubstr(why));
    EXPECT_FALSE(fs::exists(folder_ / "set/ground_truth.json"));
  };
  refused({"--views", "2"}, "--out");
  refused({"--out", "set", "--board", "1x6"}, "expected COLSxROWS inner corners, 2 .. 40 each");
  refused({"--out", "set", "--board", "nine"}, "got 'nine'");
  refused({"--out", "set", "--views", "0"}, "expected an integer in 1 .. 200, got '0'");
  refused({"--out", "set", "--rig", "absent.json"}, "absent.json: cannot be read");
  Write("no-rig.json", R"({"method": "zhang"})");
  refused({"--out", "set", "--rig", "no-rig.json"}, "expected a JSON object with a \"rig\"");
  json document = json::parse(
      test_support::ReadWholeFile(fs::path(ROVDEPTH_SOURCE_DIR) / "config/synthetic-dive.json"));
  json bad = {{"rig", document["rig"]}};
  bad["rig"]["left"]["fx_px"] = -3;
  Write("bad-rig.json", bad.dump());
  refused({"--out", "set", "--rig", "bad-rig.json"}, "/rig/left/fx_px");
  json undistorted = {{"rig", document["rig"]}};
  undistorted["rig"]["left"]["k1"] = 0.0;
  Write("undistorted.json", undistorted.dump());
  refused({"--out", "set", "--rig", "undistorted.json", "--k1", "-0.1"},
          "the left camera has k1 = 0: nothing to scale k2, k3 from");
  // 24 px inside a 64x48 image leaves no room for a 9x6 board.
  json tiny = {{"rig", document["rig"]}};
  tiny["rig"]["image_width_px"] = 64;
  tiny["rig"]["image_height_px"] = 48;
  for (const char* side : {"left", "right"}) {
    tiny["rig"][side]["cx_px"] = 32.0;
    tiny["rig"][side]["cy_px"] = 24.0;
  }
  Write("tiny.json", tiny.dump());
  refused({"--out", "set", "--rig", "tiny.json"}, "no pose of the 9x6 board");
}

}  // namespace
}  // namespace rovdepth
