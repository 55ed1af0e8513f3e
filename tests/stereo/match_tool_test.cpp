// Runs the rovdepth-match binary as a user would, on a generated pair with known disparities.

#include <sys/wait.h>
#include <unistd.h>

#include <algorithm>
#include <cstdlib>
#include <filesystem>
#include <fstream>
#include <sstream>
#include <string>
#include <vector>

#include <gtest/gtest.h>

#include <opencv2/imgcodecs.hpp>
#include <opencv2/imgproc.hpp>

#include "stereo/disparity.h"
#include "stereo/stereo_io.h"

namespace rovdepth::stereo {
namespace {

namespace fs = std::filesystem;

constexpr int kWidth = 320, kHeight = 240;
constexpr int kBackgroundDisparity = 8, kSquareDisparity = 20;
const cv::Rect kSquare(110, 70, 110, 100);  // in the left image

struct ToolRun {
  int exit_code = -1;
  std::string out, err;
};

std::string Slurp(const fs::path& path) {
  std::ifstream in(path);
  std::ostringstream text;
  text << in.rdbuf();
  return text.str();
}

// A textured plane at disparity 8 with a textured square at disparity 20 in front of it:
// right(u) = left-scene(u + d), so each left pixel u is seen in the right image at u - d.
void MakePair(cv::Mat& left, cv::Mat& right) {
  cv::RNG rng(7);
  const int margin = 64;
  cv::Mat background(kHeight, kWidth + margin, CV_8UC1), square(kHeight, kWidth + margin, CV_8UC1);
  rng.fill(background, cv::RNG::UNIFORM, 0, 256);
  rng.fill(square, cv::RNG::UNIFORM, 0, 256);
  cv::GaussianBlur(background, background, cv::Size(3, 3), 0.8);
  cv::GaussianBlur(square, square, cv::Size(3, 3), 0.8);
  left.create(kHeight, kWidth, CV_8UC1);
  right.create(kHeight, kWidth, CV_8UC1);
  for (int v = 0; v < kHeight; ++v) {
    for (int u = 0; u < kWidth; ++u) {
      left.at<uint8_t>(v, u) =
          kSquare.contains({u, v}) ? square.at<uint8_t>(v, u) : background.at<uint8_t>(v, u);
      const int u_square = u + kSquareDisparity;  // left column seen here on the square
      const bool on_square = kSquare.contains({u_square, v});
      right.at<uint8_t>(v, u) = on_square ? square.at<uint8_t>(v, u_square)
                                          : background.at<uint8_t>(v, u + kBackgroundDisparity);
    }
  }
}

class MatchToolTest : public ::testing::Test {
 protected:
  void SetUp() override {
    const auto* info = ::testing::UnitTest::GetInstance()->current_test_info();
    std::string name = std::string(info->test_suite_name()) + "_" + info->name();
    std::replace(name.begin(), name.end(), '/', '_');
    dir_ = fs::temp_directory_path() / ("rovdepth_match_" + std::to_string(getpid()) + "_" + name);
    fs::remove_all(dir_);
    fs::create_directories(dir_);
    cv::Mat left, right;
    MakePair(left, right);
    // Colour on purpose: the tool converts to grey.
    cv::Mat left_bgr;
    cv::cvtColor(left, left_bgr, cv::COLOR_GRAY2BGR);
    ASSERT_TRUE(cv::imwrite(Path("left.png"), left_bgr));
    ASSERT_TRUE(cv::imwrite(Path("right.png"), right));
  }
  void TearDown() override { fs::remove_all(dir_); }
  std::string Path(const std::string& name) const { return (dir_ / name).string(); }

  ToolRun Run(const std::string& arguments) const {
    const std::string command = std::string("'") + ROVDEPTH_MATCH_TOOL + "' " + arguments + " >'" +
                                Path("stdout.txt") + "' 2>'" + Path("stderr.txt") + "'";
    ToolRun run;
    const int status = std::system(command.c_str());
    run.exit_code = WIFEXITED(status) ? WEXITSTATUS(status) : -1;
    run.out = Slurp(dir_ / "stdout.txt");
    run.err = Slurp(dir_ / "stderr.txt");
    return run;
  }

  fs::path dir_;
};

double MedianValid(const cv::Mat& disparity, const cv::Rect& region) {
  std::vector<float> values;
  for (int v = region.y; v < region.y + region.height; ++v) {
    for (int u = region.x; u < region.x + region.width; ++u) {
      const float d = disparity.at<float>(v, u);
      if (IsValidDisparity(d) && std::isfinite(d)) values.push_back(d);
    }
  }
  if (values.empty()) return -1;
  std::nth_element(values.begin(), values.begin() + values.size() / 2, values.end());
  return values[values.size() / 2];
}

void ExpectPlausible(const std::string& pfm_path) {
  cv::Mat raw;
  ASSERT_EQ(ReadPfm(pfm_path, raw), std::nullopt);
  ASSERT_EQ(raw.size(), cv::Size(kWidth, kHeight));
  cv::Mat disparity;
  ASSERT_EQ(ReadGroundTruth(
                pfm_path,
                {GroundTruthEncoding::Format::kPfm, 1.0, GroundTruthEncoding::Invalid::kInfinity},
                disparity),
            std::nullopt);
  // Inside the square (away from its edges) and on the background right of it.
  const cv::Rect inner(kSquare.x + 15, kSquare.y + 15, kSquare.width - 30, kSquare.height - 30);
  const cv::Rect plane(250, 20, 60, 200);
  EXPECT_NEAR(MedianValid(disparity, inner), kSquareDisparity, 0.5);
  EXPECT_NEAR(MedianValid(disparity, plane), kBackgroundDisparity, 0.5);
  EXPECT_GT(cv::countNonZero(disparity(inner) >= 0), inner.area() * 9 / 10);
}

class MatchToolMatcherTest : public MatchToolTest,
                             public ::testing::WithParamInterface<std::string> {};

TEST_P(MatchToolMatcherTest, WritesPlausiblePfmAndPng16) {
  const ToolRun run = Run(Path("left.png") + " " + Path("right.png") + " " + Path("out.pfm") +
                          " --matcher " + GetParam() + " --disp-max 63 --png16 " + Path("out.png"));
  ASSERT_EQ(run.exit_code, 0) << run.out << run.err;
  EXPECT_NE(run.out.find("stage "), std::string::npos) << run.out;
  ASSERT_TRUE(fs::exists(Path("out.pfm")));
  ExpectPlausible(Path("out.pfm"));
  const cv::Mat png16 = cv::imread(Path("out.png"), cv::IMREAD_UNCHANGED);
  ASSERT_EQ(png16.type(), CV_16UC1);
  EXPECT_NEAR(png16.at<uint16_t>(120, 280), kBackgroundDisparity * 256, 128);
}

TEST_P(MatchToolMatcherTest, RepeatPrintsMatchTimes) {
  const ToolRun run = Run(Path("left.png") + " " + Path("right.png") + " " + Path("out.pfm") +
                          " --matcher " + GetParam() + " --disp-max 63 --repeat 3 --threads 1");
  ASSERT_EQ(run.exit_code, 0) << run.out << run.err;
  const auto line = run.out.find("match_ms median=");
  ASSERT_NE(line, std::string::npos) << run.out;
  double median = -1, min = -1, max = -1;
  ASSERT_EQ(std::sscanf(run.out.c_str() + line, "match_ms median=%lf min=%lf max=%lf", &median,
                        &min, &max),
            3)
      << run.out;
  EXPECT_GT(min, 0);
  EXPECT_LE(min, median);
  EXPECT_LE(median, max);
  EXPECT_NE(run.out.find("runs=3"), std::string::npos) << run.out;
}

INSTANTIATE_TEST_SUITE_P(Matchers, MatchToolMatcherTest, ::testing::Values("sgbm", "elas"),
                         [](const auto& info) { return info.param; });

TEST_F(MatchToolTest, DefaultMatcherWorks) {
  const ToolRun run =
      Run(Path("left.png") + " " + Path("right.png") + " " + Path("out.pfm") + " --disp-max 63");
  ASSERT_EQ(run.exit_code, 0) << run.out << run.err;
  EXPECT_NE(run.out.find("matcher elas"), std::string::npos) << run.out;
  ExpectPlausible(Path("out.pfm"));
}

TEST_F(MatchToolTest, SizeMismatchExitsWithTwoNamingBothSizes) {
  ASSERT_TRUE(cv::imwrite(Path("small.png"), cv::Mat(60, 80, CV_8UC1, cv::Scalar(5))));
  const ToolRun run =
      Run(Path("left.png") + " " + Path("small.png") + " " + Path("out.pfm") + " --matcher sgbm");
  EXPECT_EQ(run.exit_code, 2);
  EXPECT_NE(run.err.find("320x240"), std::string::npos) << run.err;
  EXPECT_NE(run.err.find("80x60"), std::string::npos) << run.err;
  EXPECT_FALSE(fs::exists(Path("out.pfm")));
}

TEST_F(MatchToolTest, BadArgumentsExitWithTwo) {
  const std::string files = Path("left.png") + " " + Path("right.png") + " " + Path("out.pfm");
  for (const std::string& arguments :
       {files + " --frobnicate", files + " --disp-max abc", files + " --disp-max 0",
        files + " --threads", files + " --preset fast", files + " --matcher bm",
        files + " --matcher sgbm --subsample", Path("left.png") + " " + Path("right.png"),
        Path("missing.png") + " " + Path("right.png") + " " + Path("out.pfm")}) {
    const ToolRun run = Run(arguments);
    EXPECT_EQ(run.exit_code, 2) << arguments << "\n" << run.out << run.err;
    EXPECT_NE(run.err.find("rovdepth-match: "), std::string::npos) << arguments;
  }
}

TEST_F(MatchToolTest, HelpSucceedsAndNamesTheDefaultMatcher) {
  const ToolRun run = Run("--help");
  EXPECT_EQ(run.exit_code, 0);
  EXPECT_NE(run.out.find("usage: rovdepth-match"), std::string::npos) << run.out;
  EXPECT_NE(run.out.find("(default: elas)"), std::string::npos) << run.out;
}

TEST_F(MatchToolTest, UnwritableOutputExitsWithOne) {
  const ToolRun run = Run(Path("left.png") + " " + Path("right.png") + " " +
                          Path("no/such/dir/out.pfm") + " --matcher sgbm --disp-max 31");
  EXPECT_EQ(run.exit_code, 1);
  EXPECT_NE(run.err.find("cannot write"), std::string::npos) << run.err;
}

}  // namespace
}  // namespace rovdepth::stereo
