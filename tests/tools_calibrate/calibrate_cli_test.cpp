// Runs the real rovdepth-calibrate binary: on images rendered here through a known pinhole (mono,
// both methods), on opencv-doc's 13 stereo pairs (skipped where absent) with the exterior
// orientation handed to rovdepth-camera-chain, and on the bad inputs it must refuse.

#include <gmock/gmock.h>
#include <gtest/gtest.h>

#include <cmath>
#include <cstdlib>
#include <filesystem>
#include <fstream>
#include <nlohmann/json.hpp>
#include <numbers>
#include <opencv2/imgcodecs.hpp>
#include <opencv2/imgproc.hpp>
#include <string>
#include <vector>

#include "config/rovdepth_config.h"
#include "support/run_program.h"

namespace {

namespace fs = std::filesystem;
using nlohmann::json;
using ::rovdepth::test_support::ProgramRun;
using ::rovdepth::test_support::TestFolder;
using ::testing::HasSubstr;

const fs::path kOpenCvDocData = "/usr/share/doc/opencv-doc/examples/data";

ProgramRun Calibrate(const fs::path& folder, const std::vector<std::string>& args) {
  return ::rovdepth::test_support::RunProgram(ROVDEPTH_CALIBRATE_TOOL, args, folder,
                                              std::chrono::seconds(300));
}

json ReadJson(const fs::path& file) {
  std::ifstream in(file);
  EXPECT_TRUE(in.good()) << file;
  return in.good() ? json::parse(in) : json();
}

// The pinhole the rendered views are seen through.
constexpr double kFocalPx = 520, kCx = 319.5, kCy = 239.5;
const cv::Size kImageSize(640, 480);

// A 7x5-inner-corner chessboard of 30 mm squares, seen through the pinhole above at `count`
// poses, written as DIR/left_NN.png: a board image drawn flat and warped by its homography.
void RenderViews(const fs::path& folder, int count, int cols = 7, int rows = 5) {
  const double square_mm = 30;
  const int square_px = 48, margin_px = 48;
  cv::Mat flat((rows + 1) * square_px + 2 * margin_px, (cols + 1) * square_px + 2 * margin_px,
               CV_8UC1, cv::Scalar(235));
  for (int r = 0; r <= rows; ++r) {
    for (int c = 0; c <= cols; ++c) {
      if ((r + c) % 2 == 0) {
        cv::rectangle(
            flat,
            cv::Rect(margin_px + c * square_px, margin_px + r * square_px, square_px, square_px),
            cv::Scalar(20), cv::FILLED);
      }
    }
  }
  // Board mm (origin at the first inner corner) from the flat image's pixels.
  const double s = square_mm / square_px;
  const cv::Matx33d board_from_flat(s, 0, -(margin_px + square_px - 0.5) * s, 0, s,
                                    -(margin_px + square_px - 0.5) * s, 0, 0, 1);
  const cv::Matx33d k(kFocalPx, 0, kCx, 0, kFocalPx, kCy, 0, 0, 1);
  const double deg = std::numbers::pi / 180;
  const double tilts[][3] = {{25, 0, 5},     {-25, 10, -5}, {0, 30, 10},  {10, -30, 0},
                             {-20, -20, 15}, {20, 20, -10}, {30, -10, 0}, {-10, 25, 5}};
  for (int i = 0; i < count; ++i) {
    cv::Matx33d rotation;
    cv::Rodrigues(cv::Vec3d(tilts[i % 8][0] * deg, tilts[i % 8][1] * deg, tilts[i % 8][2] * deg),
                  rotation);
    // The board's centre on the optical axis, 420–520 mm away, shifted a little per view.
    const cv::Vec3d centre(0.5 * (cols - 1) * square_mm, 0.5 * (rows - 1) * square_mm, 0);
    const cv::Vec3d t = cv::Vec3d(-25.0 + 10 * (i % 6), -15.0 + 8 * (i % 4), 420.0 + 20 * (i % 5)) -
                        rotation * centre;
    const cv::Matx33d image_from_board =
        k * cv::Matx33d(rotation(0, 0), rotation(0, 1), t[0], rotation(1, 0), rotation(1, 1), t[1],
                        rotation(2, 0), rotation(2, 1), t[2]);
    cv::Mat image;
    cv::warpPerspective(flat, image, cv::Mat(image_from_board * board_from_flat), kImageSize,
                        cv::INTER_AREA, cv::BORDER_CONSTANT, cv::Scalar(128));
    char name[32];
    std::snprintf(name, sizeof name, "left_%02d.png", i + 1);
    ASSERT_TRUE(cv::imwrite((folder / name).string(), image));
  }
}

class CalibrateTool : public ::testing::Test {
 protected:
  TestFolder folder_{"rovdepth-calibrate"};
  const fs::path& dir() const { return folder_.path(); }
  std::string Pattern() const { return (dir() / "left_*.png").string(); }
};

TEST_F(CalibrateTool, MonoOnRenderedViewsBothMethods) {
  RenderViews(dir(), 8);
  for (const char* method : {"zhang", "rahman-krouglicof"}) {
    const fs::path out = dir() / (std::string(method) + ".json");
    const ProgramRun run =
        Calibrate(dir(), {"mono", "--left", Pattern(), "--board", "7x5", "--square", "30",
                          "--method", method, "--out", out.string()});
    ASSERT_EQ(run.exit_status, 0) << method << "\n" << run.err;
    EXPECT_THAT(run.err, HasSubstr("detecting 5/8 left_05.png"));
    EXPECT_THAT(run.err, HasSubstr("[100%] done"));
    EXPECT_THAT(run.out, HasSubstr("rms"));
    const json result = ReadJson(out);
    EXPECT_EQ(result["method"], method);
    EXPECT_FALSE(result.contains("rig"));
    ASSERT_TRUE(result.contains("camera"));
    // The camera in the config's form: OpenCV's for Zhang, the photogrammetric model for
    // Rahman–Krouglicof (its principal distance is fy, its x0 the principal point).
    const bool photogrammetric = std::string(method) == "rahman-krouglicof";
    EXPECT_EQ(result["camera"].value("model", "opencv"),
              photogrammetric ? "photogrammetric" : "opencv")
        << method;
    EXPECT_NEAR(result["camera"][photogrammetric ? "principal_distance_px" : "fx_px"].get<double>(),
                kFocalPx, 0.01 * kFocalPx)
        << method;
    EXPECT_NEAR(result["camera"][photogrammetric ? "x0_px" : "cx_px"].get<double>(), kCx, 5)
        << method;
    EXPECT_LT(result["rms_px"].get<double>(), 0.3) << method;
    EXPECT_EQ(result["views"].size(), 8u);
    EXPECT_EQ(result["views"][4]["file"], "left_05.png");
    EXPECT_EQ(result["board"]["cols"], 7);
    for (const char* suffix : {".residuals.png", ".coverage.png"}) {
      const fs::path picture = dir() / (std::string(method) + suffix);
      const cv::Mat image = cv::imread(picture.string());
      EXPECT_FALSE(image.empty()) << picture;
    }
  }
}

TEST_F(CalibrateTool, StereoOnOpenCvDocWithTheExteriorForTheCameraChain) {
  if (!fs::exists(kOpenCvDocData / "left14.jpg")) {
    GTEST_SKIP() << kOpenCvDocData << " is missing (Debian package opencv-doc)";
  }
  const fs::path out = dir() / "pair.json", exterior = dir() / "exterior.json";
  const ProgramRun run = Calibrate(
      dir(), {"stereo", "--left", (kOpenCvDocData / "left[0-9]*.jpg").string(), "--right",
              (kOpenCvDocData / "right[0-9]*.jpg").string(), "--board", "9x6", "--square", "25",
              "--exterior-view", "3", "--exterior-out", exterior.string(), "--out", out.string()});
  ASSERT_EQ(run.exit_status, 0) << run.err;
  EXPECT_THAT(run.err, HasSubstr("detecting 5/13 left05.jpg + right05.jpg"));
  const json result = ReadJson(out);
  EXPECT_EQ(result["method"], "zhang");
  EXPECT_LT(result["rms_px"].get<double>(), 0.3);
  EXPECT_LT(result["rms_left_px"].get<double>(), 0.3);
  EXPECT_LT(result["rms_right_px"].get<double>(), 0.3);
  ASSERT_EQ(result["views"].size(), 13u);
  EXPECT_EQ(result["views"][9]["file"], "left11.jpg");
  EXPECT_TRUE(result["standard_deviations"]["right"].contains("cy_px"));
  EXPECT_TRUE(fs::exists(dir() / "pair.residuals.png"));
  EXPECT_TRUE(fs::exists(dir() / "pair.coverage.png"));

  // The rig pasted into the shipped config loads.
  const fs::path config_file =
      fs::path(std::getenv("ROVDEPTH_SOURCE_DIR")) / "config" / "synthetic-dive.json";
  json config = ReadJson(config_file);
  config["rig"] = result["rig"];
  const auto loaded = rovdepth::config::ConfigFromJson(config, config_file);
  ASSERT_TRUE(loaded.ok()) << loaded.error;
  EXPECT_EQ(loaded.config->rig.image_size, cv::Size(640, 480));
  EXPECT_NEAR(loaded.config->rig.baseline_mm(), 3.3 * 25, 10);

  // The exterior orientation is view 3's, and rovdepth-camera-chain reads it.
  const json entry = ReadJson(exterior);
  EXPECT_EQ(entry["camera_from_world"], result["views"][2]["camera_from_world"]);
  const json identity = {{"rotation", {{1, 0, 0}, {0, 1, 0}, {0, 0, 1}}},
                         {"translation_mm", {0, 0, 0}}};
  json measurements = {{"base_from_housing", identity},
                       {"camera_from_world", entry["camera_from_world"]},
                       {"tracker_from_housing", identity},
                       {"tracker_from_world", identity},
                       {"comment", entry["comment"]}};
  const fs::path measurements_file = dir() / "measurements.json";
  std::ofstream(measurements_file) << measurements.dump(2);
  const ProgramRun chain = ::rovdepth::test_support::RunProgram(
      ROVDEPTH_CAMERA_CHAIN_TOOL, {measurements_file.string()}, dir());
  ASSERT_EQ(chain.exit_status, 0) << chain.err;
  // With the other three the identity, housing_from_camera is the inverse of camera_from_world:
  // its translation is the camera's position seen from the board.
  const json chained = json::parse(chain.out);
  const json& t = entry["camera_from_world"]["translation_mm"];
  double distance = 0;
  for (int i = 0; i < 3; ++i) distance += t[i].get<double>() * t[i].get<double>();
  double chained_distance = 0;
  for (int i = 0; i < 3; ++i) {
    const double v = chained["housing_from_camera"]["translation_mm"][i].get<double>();
    chained_distance += v * v;
  }
  EXPECT_NEAR(std::sqrt(chained_distance), std::sqrt(distance), 1e-6);
}

TEST_F(CalibrateTool, RefusesBadCommandLines) {
  RenderViews(dir(), 3);
  const std::string out = (dir() / "out.json").string();
  const struct {
    std::vector<std::string> args;
    const char* why;
  } cases[] = {
      {{"stereo", "--left", Pattern(), "--square", "30", "--out", out}, "stereo needs --right"},
      {{"mono", "--left", Pattern(), "--right", Pattern(), "--square", "30", "--out", out},
       "mono takes --left only"},
      {{"mono", "--left", Pattern(), "--board", "7-5", "--square", "30", "--out", out},
       "expected COLSxROWS inner corners (e.g. 9x6), got '7-5'"},
      {{"mono", "--left", Pattern(), "--board", "1x5", "--square", "30", "--out", out},
       "board 1x5"},
      {{"mono", "--left", Pattern(), "--square", "0", "--out", out}, "expected a number > 0"},
      {{"mono", "--left", Pattern(), "--square", "30", "--method", "tsai", "--out", out},
       "expected zhang or rahman-krouglicof, got 'tsai'"},
      {{"mono", "--left", Pattern(), "--square", "30", "--exterior-view", "1", "--out", out},
       "--exterior-view N and --exterior-out FILE go together"},
      {{"triple", "--left", Pattern(), "--square", "30", "--out", out}, "expected mono or stereo"},
      {{"mono", "--left", Pattern(), "--square", "30"}, "--out"},
  };
  for (const auto& c : cases) {
    const ProgramRun run = Calibrate(dir(), c.args);
    EXPECT_EQ(run.exit_status, 2) << c.why;
    EXPECT_THAT(run.err, HasSubstr(c.why));
    EXPECT_THAT(run.err, HasSubstr("usage: rovdepth-calibrate"));
  }
  EXPECT_FALSE(fs::exists(out));
}

TEST_F(CalibrateTool, AViewWithoutTheBoardIsSkippedAndListed) {
  RenderViews(dir(), 5);
  // The third photo missed the board: a grey frame of the same size.
  const cv::Mat third = cv::imread((dir() / "left_03.png").string());
  cv::imwrite((dir() / "left_03.png").string(),
              cv::Mat(third.size(), third.type(), cv::Scalar(90)));
  const fs::path out = dir() / "skip.json";
  const ProgramRun run = Calibrate(dir(), {"mono", "--left", Pattern(), "--board", "7x5",
                                           "--square", "30", "--out", out.string()});
  ASSERT_EQ(run.exit_status, 0) << run.err;
  EXPECT_THAT(run.err, HasSubstr("skipped: no corners found in view 3 (left_03.png)"));
  const json result = ReadJson(out);
  EXPECT_EQ(result["views"].size(), 4u);
  ASSERT_EQ(result["skipped_views"].size(), 1u);
  EXPECT_EQ(result["skipped_views"][0]["file"], "left_03.png");
  EXPECT_LT(result["rms_px"].get<double>(), 0.3);
}

TEST_F(CalibrateTool, RefusesBadInput) {
  RenderViews(dir(), 3);
  const std::string out = (dir() / "out.json").string();
  const auto run = [&](std::vector<std::string> args) {
    args.insert(args.end(), {"--square", "30", "--out", out});
    return Calibrate(dir(), args);
  };
  ProgramRun result = run({"mono", "--left", (dir() / "nothing_*.png").string()});
  EXPECT_EQ(result.exit_status, 2);
  EXPECT_THAT(result.err, HasSubstr("matches no file"));

  result = run({"stereo", "--left", Pattern(), "--right", (dir() / "left_0[12].png").string(),
                "--board", "7x5"});
  EXPECT_EQ(result.exit_status, 2);
  EXPECT_THAT(result.err, HasSubstr("--left matches 3 files but --right 2"));

  result = run({"mono", "--left", Pattern(), "--board", "7x5", "--exterior-view", "4",
                "--exterior-out", (dir() / "e.json").string()});
  EXPECT_EQ(result.exit_status, 2);
  EXPECT_THAT(result.err, HasSubstr("--exterior-view 4: there are 3 views"));

  result = run({"mono", "--left", Pattern(), "--board", "6x5"});
  EXPECT_EQ(result.exit_status, 2);
  EXPECT_THAT(result.err, HasSubstr("board size mismatch"));
  EXPECT_THAT(result.err, HasSubstr("view 1 (left_01.png)"));
  EXPECT_THAT(result.err, HasSubstr("expected --board 7x5?"));

  // Two views: too few.
  fs::remove(dir() / "left_03.png");
  result = run({"mono", "--left", Pattern(), "--board", "7x5"});
  EXPECT_EQ(result.exit_status, 2);
  EXPECT_THAT(result.err, HasSubstr("too few views: 2 given, expected at least 3"));

  std::ofstream(dir() / "left_03.png") << "not a picture";
  result = run({"mono", "--left", Pattern(), "--board", "7x5"});
  EXPECT_EQ(result.exit_status, 2);
  EXPECT_THAT(result.err, HasSubstr("left_03.png: cannot read it as an image"));
  EXPECT_FALSE(fs::exists(out));
}

TEST_F(CalibrateTool, AnOutputThatCannotBeWrittenIsExitOne) {
  RenderViews(dir(), 4);
  const ProgramRun run =
      Calibrate(dir(), {"mono", "--left", Pattern(), "--board", "7x5", "--square", "30", "--out",
                        (dir() / "no-such-folder" / "out.json").string()});
  EXPECT_EQ(run.exit_status, 1) << run.err;
  EXPECT_THAT(run.err, HasSubstr("no-such-folder"));
}

}  // namespace
