// End-to-end accuracy on the synthetic dive (the paper's §6.1 with exact ground truth instead of
// a laser scan), through the same library code as rovdepth-evaluate: the shipped config, its
// dive rendered once and shared by SGBM and ELAS, 2 frames each with fresh sensor noise.
//
// Marine snow is switched off here: its specks drift with the wall clock since the dive was
// built, so every run would see other frames. The matchers place a speck at its own depth while
// the ground truth has only the scene behind it, and specks close to the camera moved SGBM's
// 1.25-1.5 m RMSE from 19 mm to 77 mm in one 5-frame run of rovdepth-evaluate (which keeps the
// shipped setting). The sensor noise is seeded, so without the snow the test sees the same
// frames every run and cannot flake.
//
// Per range bin of true camera-frame depth in 0.5 .. 1.5 m (the arm's working range):
//   - depth RMSE      < dZ(Z_hi) = Z_hi^2 * dd / (f * B)   at the bin's upper edge Z_hi
//   - density         > 50 %
//   - gross errors (depth off by more than 3 px of disparity, KITTI's outlier threshold) < 2 %
//   - tool-distance RMSE per pose < k * dZ(Z_hi), and <= k * that bin's depth RMSE
// with k the longest viewing ray per unit depth (see RayFactor below), and the nearest-surface
// readout per pose within k * dZ of the truth.
//
// dd = 1 px, the disparity error budget: on most pixels the sub-pixel matchers are within a few
// tenths of a pixel on this texture (2 DN sensor noise, haze, anti-aliased rendering; see the
// median |error| column), but an RMSE also carries the mismatches at occluding edges (amphora and
// rocks against the seabed) and on the hazy far seabed, the bilinear interpolation of the
// rectification (fixed-point maps, 1/32 px) and the sub-pixel fit's pull towards whole pixels.
// Half a pixel would be a claim the measurements do not support in every bin (see the printed
// tables: SGBM's 1.25-1.5 m bin sits at 0.6 px). 1 px still fails a chain that misplaces the
// points by a few per cent (a wrong baseline, focal length or transform) and a matcher whose
// mismatches reach about 1 % of the near pixels.
//
// Too slow for the sanitizer build (rendering and ray casting 1.2 Mpx each at -O0), so this runs
// as the CTest test app/evaluation_accuracy with the label "accuracy", not "unit".

#include <algorithm>
#include <cctype>
#include <cmath>
#include <cstdio>
#include <filesystem>
#include <iostream>
#include <memory>
#include <sstream>
#include <string>
#include <vector>

#include <gtest/gtest.h>

#include "app/evaluation.h"
#include "config/rovdepth_config.h"

namespace rovdepth::app {
namespace {

constexpr double kDisparityErrorPx = 1.0;  // dd, see the top of this file
constexpr double kMinDensity = 0.5;
constexpr double kMaxGrossErrorShare = 0.02;
constexpr double kTestedMinDepthMm = 500, kTestedMaxDepthMm = 1500;
// A bin with fewer true pixels than this (per frame) is too sparse to judge and is skipped; at
// least kMinTestedBins bins of the tested range must remain, so the test cannot pass vacuously.
constexpr int64_t kMinTruePixelsPerFrame = 5000;
constexpr int kMinTestedBins = 3;
constexpr int kFrames = 2;

std::string Cell(const char* format, double value) {
  char text[32];
  std::snprintf(text, sizeof text, format, value);
  return text;
}

// SGBM and ELAS side by side, one row per bin, with the bounds the test applies.
std::string SideBySide(const EvaluationReport& sgbm, const EvaluationReport& elas,
                       double ray_factor) {
  std::ostringstream out;
  out << "depth/tool RMSE and bias [mm] by true camera-frame depth, " << kFrames
      << " frames each; bounds for dd = " << kDisparityErrorPx << " px at the bin's upper edge\n";
  out << "range [m]  |";
  for (const EvaluationReport* report : {&sgbm, &elas}) {
    std::string name = report->matcher_name;
    std::transform(name.begin(), name.end(), name.begin(),
                   [](unsigned char c) { return static_cast<char>(std::toupper(c)); });
    char head[64];
    std::snprintf(head, sizeof head, " %4s dens  depth   bias", name.c_str());
    out << head;
    for (const PoseResult& pose : report->poses) {
      std::snprintf(head, sizeof head, " %6s", pose.name.substr(0, 6).c_str());
      out << head;
    }
    out << " |";
  }
  out << " bound: depth  tool\n";
  for (size_t b = 0; b < sgbm.bins.size(); ++b) {
    char label[32];
    std::snprintf(label, sizeof label, "%.2f-%.2f", sgbm.bins[b].min_depth_mm / 1000,
                  sgbm.bins[b].max_depth_mm / 1000);
    out << label << "  |";
    for (const EvaluationReport* report : {&sgbm, &elas}) {
      const RangeBinStats& bin = report->bins[b];
      out << Cell(" %9.0f%%", 100 * bin.density());
      if (bin.estimated_pixels == 0) {
        out << "      -      -";
        for (size_t p = 0; p < report->poses.size(); ++p) out << "      -";
      } else {
        out << Cell(" %6.1f", bin.depth_rmse_mm) << Cell(" %+6.1f", bin.depth_bias_mm);
        for (size_t p = 0; p < report->poses.size(); ++p)
          out << Cell(" %6.1f", bin.tool_distance_rmse_mm[p]);
      }
      out << " |";
    }
    const double bound = sgbm.TheoreticalDepthErrorMm(sgbm.bins[b].max_depth_mm, kDisparityErrorPx);
    out << Cell(" %12.1f", bound) << Cell(" %5.1f", ray_factor * bound) << "\n";
  }
  return out.str();
}

class EvaluationAccuracy : public ::testing::Test {
 protected:
  static void SetUpTestSuite() {
    config::LoadResult loaded = config::LoadConfig(std::filesystem::path(ROVDEPTH_SOURCE_DIR) /
                                                   "config/synthetic-dive.json");
    ASSERT_TRUE(loaded.ok()) << loaded.error;
    loaded.config->synthetic_dive.marine_snow = false;  // see the top of this file
    options_ = new EvaluationOptions();
    options_->frames = kFrames;
    std::string error;
    evaluator_ = DiveEvaluator::Create(*loaded.config, *options_, error).release();
    ASSERT_NE(evaluator_, nullptr) << error;
    sgbm_ = new EvaluationReport(evaluator_->Evaluate(config::MatcherType::kSgbm, *options_));
    elas_ = new EvaluationReport(evaluator_->Evaluate(config::MatcherType::kElas, *options_));
  }
  static void TearDownTestSuite() {
    delete sgbm_;
    delete elas_;
    delete evaluator_;
    delete options_;
  }

  // The longest viewing ray per unit depth over the image, |(x, y, 1)| at the corner farthest from
  // the principal point: a depth error dZ moves the point along its ray by at most k * dZ, and the
  // distance from the tool tip changes by at most as much (triangle inequality).
  static double RayFactor() {
    const camera::RectifiedGeometry& r = evaluator_->rectified();
    const double x = std::max(r.cx_px, r.image_size.width - 1 - r.cx_px) / r.focal_px;
    const double y = std::max(r.cy_px, r.image_size.height - 1 - r.cy_px) / r.focal_px;
    return std::sqrt(1 + x * x + y * y);
  }

  static void ExpectWithinStereoGeometry(const EvaluationReport& report) {
    SCOPED_TRACE(report.matcher_name);
    ASSERT_EQ(report.frames, kFrames);
    const double k = RayFactor();
    int tested = 0;
    for (const RangeBinStats& bin : report.bins) {
      if (bin.min_depth_mm < kTestedMinDepthMm || bin.max_depth_mm > kTestedMaxDepthMm) continue;
      if (bin.ground_truth_pixels < kMinTruePixelsPerFrame * report.frames) continue;
      ++tested;
      const double bound_mm = report.TheoreticalDepthErrorMm(bin.max_depth_mm, kDisparityErrorPx);
      SCOPED_TRACE(testing::Message() << "bin " << bin.min_depth_mm << " .. " << bin.max_depth_mm
                                      << " mm, depth bound " << bound_mm << " mm");
      EXPECT_GT(bin.density(), kMinDensity);
      EXPECT_LT(bin.gross_error_share(), kMaxGrossErrorShare);
      EXPECT_LT(bin.depth_rmse_mm, bound_mm);
      for (size_t p = 0; p < report.poses.size(); ++p) {
        SCOPED_TRACE(report.poses[p].name);
        EXPECT_LT(bin.tool_distance_rmse_mm[p], k * bound_mm);
        // Pixel by pixel |tool error| <= k |depth error| (same ray), so also for the RMSE; the
        // 1.001 + 0.01 mm cover float rounding of the maps.
        EXPECT_LE(bin.tool_distance_rmse_mm[p], 1.001 * k * bin.depth_rmse_mm + 0.01);
      }
    }
    EXPECT_GE(tested, kMinTestedBins);
    // The nearest-surface readout is an order statistic of the distances (the k-th smallest): it
    // moves no more than the errors of the points around that rank. Those lie about the true
    // nearest distance from the tool tip, so no deeper than tip z + that distance; dd as above.
    for (const PoseResult& pose : report.poses) {
      SCOPED_TRACE(pose.name);
      ASSERT_TRUE(pose.ground_truth_nearest_mm.has_value());
      const auto measured = pose.MeanNearestMm();
      ASSERT_TRUE(measured.has_value());
      const double deepest_mm = pose.tool_tip_in_camera_mm.z() + *pose.ground_truth_nearest_mm;
      EXPECT_NEAR(*measured, *pose.ground_truth_nearest_mm,
                  k * report.TheoreticalDepthErrorMm(deepest_mm, kDisparityErrorPx));
    }
  }

  static EvaluationOptions* options_;
  static DiveEvaluator* evaluator_;
  static EvaluationReport* sgbm_;
  static EvaluationReport* elas_;
};

EvaluationOptions* EvaluationAccuracy::options_ = nullptr;
DiveEvaluator* EvaluationAccuracy::evaluator_ = nullptr;
EvaluationReport* EvaluationAccuracy::sgbm_ = nullptr;
EvaluationReport* EvaluationAccuracy::elas_ = nullptr;

TEST_F(EvaluationAccuracy, GroundTruthCoversTheView) {
  const RectifiedGroundTruth& truth = evaluator_->ground_truth();
  const cv::Size size = evaluator_->rectified().image_size;
  // The dive has the seabed everywhere below the horizon; the camera looks down at it.
  EXPECT_GT(truth.pixels, static_cast<int64_t>(0.9 * size.area()));
  // Ground truth agrees with the renderer's own depth at the principal point (the rectified and
  // the raw image share it to within R1's fraction of a degree).
  const camera::RectifiedGeometry& r = evaluator_->rectified();
  const float z = truth.depth_in_camera_mm.at<float>(cvRound(r.cy_px), cvRound(r.cx_px));
  const cv::Mat& raw_depth = evaluator_->dive().GroundTruthDepthLeft();
  const camera::CameraIntrinsics& left = evaluator_->dive().rig().left;
  const float raw_z = raw_depth.at<float>(cvRound(left.cy_px), cvRound(left.cx_px));
  EXPECT_NEAR(z, raw_z, 0.05 * raw_z);
  std::cout << "ground truth: " << truth.pixels << " of " << size.area() << " px in "
            << truth.seconds << " s; render " << evaluator_->dive().render_seconds() << " s\n";
}

TEST_F(EvaluationAccuracy, SgbmAndElasWithinStereoGeometry) {
  std::cout << SideBySide(*sgbm_, *elas_, RayFactor()) << "\n"
            << FormatEvaluationTable(*sgbm_) << "\n"
            << FormatEvaluationTable(*elas_);
  ExpectWithinStereoGeometry(*sgbm_);
  ExpectWithinStereoGeometry(*elas_);
}

}  // namespace
}  // namespace rovdepth::app
