#pragma once
// The accuracy evaluation of the paper's §6.1 on the built-in synthetic dive: instead of a laser
// scan, the dive's exact geometry is the ground truth.
//
// Ground truth is computed once per rectified left pixel (u, v): its viewing ray in {C} is
//   ray = normalise(R1^T * K_rect^-1 * [u v 1]^T)        (R1 = rectified_from_camera)
// and the surface point is RayDistance(0, ray) * ray (none where the ray hits nothing within the
// dive's max_range_mm). Each evaluated frame is a fresh Grab() (new sensor noise) through the same
// FrameProcessor the server runs (rectify, match, ComputeDepth), and per pixel with both ground
// truth and an estimate:
//   depth error          = depth_in_camera_mm (estimated) - z of the ground-truth point
//   tool-distance error  = distance_mm (estimated) - |tool_from_camera * ground-truth point|
// with tool_from_camera = inverse(base_from_tool(q)) * base_from_camera (eq. 4, 5) for a few
// poses of the simulated arm's trajectory. Errors are binned by the ground-truth camera depth.
// The same joint values feed the estimate and the ground truth, so only stereo error is measured
// (the arm's kinematic calibration error, which the paper's laser scan includes, is not).
//
// Stereo geometry predicts the depth error of a disparity error dd [px] at depth Z:
//   dZ = Z^2 * dd / (f * B)        f, B: focal length [px] and baseline [mm] after rectification.

#include <cstdint>
#include <filesystem>
#include <functional>
#include <memory>
#include <optional>
#include <string>
#include <string_view>
#include <vector>

#include <Eigen/Core>
#include <opencv2/core.hpp>

#include "camera/rectifier.h"
#include "config/rovdepth_config.h"
#include "geometry/arm_model.h"
#include "sources/synthetic_dive.h"

namespace rovdepth::app {

// A pose of the simulated arm's scripted trajectory (sources::SimulatedArmPose), named.
struct EvaluationPose {
  std::string name;
  // Time on the trajectory as a fraction of its period: 0 = retracted (blend 0, with its sway),
  // 0.5 = the approach pose, where the tool tip is approach_clearance_mm from the amphora.
  double trajectory_fraction = 0;
};

struct EvaluationOptions {
  int frames = 5;  // frames matched (each with fresh sensor noise), 1 .. 1000
  // Range bins by ground-truth camera-frame depth [mm]: 0.5 .. 3.0 m, 0.25 m wide. At least two
  // edges, finite, strictly increasing, the first > 0.
  std::vector<double> bin_edges_mm = {500,  750,  1000, 1250, 1500, 1750,
                                      2000, 2250, 2500, 2750, 3000};
  std::vector<EvaluationPose> poses = {
      {"retracted", 0.0}, {"mid-way", 0.25}, {"approach", 0.5}};  // 1 .. 8, distinct names
  // Disparity errors [px] of the theoretical curves dZ = Z^2 dd / (f B); 1 .. 8 values in
  // (0, 16].
  std::vector<double> theory_disparity_errors_px = {0.25, 0.5, 1.0};
  int ground_truth_threads = 2;  // threads for the one-off ground truth, 1 .. 64
  // The calibration the pipeline rectifies and reprojects with, when it is not the rig the dive
  // renders with (e.g. one estimated from rendered views: issue 11 §5). The ground truth then
  // follows each rectified pixel through this rig's left camera to its raw pixel, and takes that
  // raw pixel's TRUE ray: the surface the pixel really sees. Same image size as the config's rig
  // (DiveEvaluator::Create refuses another).
  std::optional<camera::StereoRig> pipeline_rig;

  // Why these options are unusable (naming the field, its value and the allowed range), or
  // nullopt.
  std::optional<std::string> Check() const;
};

// Called on the calling thread: `stage` ("rendering", "ground truth", "sgbm frame 2/5", ...) and
// the fraction of that stage done (0 .. 1), at most about every 50 ms and once with 1.
using EvaluationProgress = std::function<void(std::string_view stage, double fraction)>;

// The ground-truth surface seen through every rectified left pixel centre.
struct RectifiedGroundTruth {
  cv::Mat point_in_camera_mm;  // CV_32FC3, the surface point in {C}; NaN where there is none
  cv::Mat depth_in_camera_mm;  // CV_32FC1, its z; depth::kNoDistance (-1) where there is none
  int64_t pixels = 0;          // pixels with ground truth
  double seconds = 0;          // wall time it took
};

// Ray casts the dive once per rectified left pixel (see the top of this file) on `threads`
// threads. Preconditions: `rectified` belongs to the dive's rig, or to a rig whose left camera is
// `pipeline_left` (then a rectified pixel's ray is the true ray of the raw pixel that
// pipeline_left puts it at: none where that pixel is beyond the true lens's image circle);
// 1 <= threads <= 64.
RectifiedGroundTruth ComputeRectifiedGroundTruth(
    const sources::SyntheticDive& dive, const camera::RectifiedGeometry& rectified, int threads,
    const EvaluationProgress& progress = {},
    const camera::CameraIntrinsics* pipeline_left = nullptr);

inline constexpr double kGrossDisparityErrorPx = 3.0;

// Errors of the pixels whose ground-truth camera depth lies in [min_depth_mm, max_depth_mm),
// summed over all evaluated frames.
struct RangeBinStats {
  double min_depth_mm = 0, max_depth_mm = 0;
  int64_t ground_truth_pixels = 0;  // pixels with ground truth in the bin, times frames
  int64_t estimated_pixels = 0;     // of those, the ones with an estimate
  // Of those, the ones whose depth is off by more than a disparity error of
  // kGrossDisparityErrorPx would explain (KITTI's outlier threshold): mismatches, not noise.
  int64_t gross_error_pixels = 0;
  double mean_ground_truth_depth_mm = 0;  // over the estimated pixels (where the bin's points sit)
  double depth_rmse_mm = 0;               // 0 when nothing was estimated
  double depth_bias_mm = 0;               // mean error (estimated - true)
  // Median |depth error| (to 0.05 mm): the typical error, which a few gross mismatches, unlike
  // the RMSE, cannot move.
  double depth_median_abs_error_mm = 0;
  std::vector<double> tool_distance_rmse_mm;  // per pose (EvaluationReport::poses order)
  std::vector<double> tool_distance_bias_mm;  // per pose

  // Share of the bin's ground-truth pixels that got an estimate (0 when the bin is empty).
  double density() const {
    return ground_truth_pixels ? static_cast<double>(estimated_pixels) / ground_truth_pixels : 0.0;
  }
  // Share of the estimates that are gross errors (0 when nothing was estimated).
  double gross_error_share() const {
    return estimated_pixels ? static_cast<double>(gross_error_pixels) / estimated_pixels : 0.0;
  }
};

struct PoseResult {
  std::string name;
  double trajectory_fraction = 0;
  double time_s = 0;  // on the simulated arm's trajectory
  geometry::JointVector q_rad{};
  Eigen::Vector3d tool_tip_in_camera_mm = Eigen::Vector3d::Zero();
  // Nearest-surface readout (depth::NearestSurfaceEstimator with the config's options): the same
  // definition applied to the ground-truth distances of all ground-truth pixels, and the reading
  // of each frame (nullopt: too few valid points).
  std::optional<double> ground_truth_nearest_mm;
  std::vector<std::optional<double>> nearest_mm;
  // Mean over the frames with a reading; nullopt when none had one.
  std::optional<double> MeanNearestMm() const;
};

struct EvaluationReport {
  std::string matcher_name;
  int frames = 0;
  cv::Size image_size;
  double focal_px = 0;     // rectified
  double baseline_mm = 0;  // rectified
  bool marine_snow = false;
  double noise_sigma_dn = 0;
  bool pipeline_rig_differs = false;  // EvaluationOptions::pipeline_rig was given
  std::vector<RangeBinStats> bins;
  RangeBinStats all_bins;  // the union of the bins (first edge .. last edge)
  std::vector<PoseResult> poses;
  int64_t ground_truth_pixels = 0;             // per frame
  int64_t estimates_without_ground_truth = 0;  // estimates where the ray hits nothing, all frames
  int64_t estimates_outside_bins = 0;          // estimates whose true depth is outside the bins
  std::vector<double> theory_disparity_errors_px;
  double render_seconds = 0;
  double ground_truth_seconds = 0;
  double mean_match_ms = 0;       // rectify + match per frame
  double evaluation_seconds = 0;  // the frames, wall time

  // dZ = Z^2 * dd / (f * B) [mm].
  double TheoreticalDepthErrorMm(double depth_mm, double disparity_error_px) const {
    return depth_mm * depth_mm * disparity_error_px / (focal_px * baseline_mm);
  }
};

// A rendered synthetic dive with its ground truth, evaluated with one matcher or several (the
// render and the ground truth, the slow parts, are done once).
class DiveEvaluator {
 public:
  // Renders the dive of `config` (its rig, arm, camera mount and dive settings; frame pacing is
  // lifted so that frames come as fast as they are matched) and computes the ground truth. With
  // options.pipeline_rig, the pipeline (rectification, matching, reprojection) uses that rig.
  // nullptr and `error` when the options or the config cannot be evaluated.
  static std::unique_ptr<DiveEvaluator> Create(const config::RovdepthConfig& config,
                                               const EvaluationOptions& options, std::string& error,
                                               const EvaluationProgress& progress = {});

  // Evaluates options.frames fresh frames with the matcher `matcher` as configured in the config
  // (its sgbm/elas section). Precondition: options.Check() passed.
  EvaluationReport Evaluate(config::MatcherType matcher, const EvaluationOptions& options,
                            const EvaluationProgress& progress = {});

  const sources::SyntheticDive& dive() const { return *dive_; }
  const RectifiedGroundTruth& ground_truth() const { return ground_truth_; }
  const camera::RectifiedGeometry& rectified() const { return rectified_; }

 private:
  DiveEvaluator() = default;

  config::RovdepthConfig config_;  // as the pipeline runs it (options.pipeline_rig applied)
  bool pipeline_rig_differs_ = false;
  std::unique_ptr<sources::SyntheticDive> dive_;
  camera::RectifiedGeometry rectified_;
  RectifiedGroundTruth ground_truth_;
};

// DiveEvaluator::Create + Evaluate with the config's matcher; nullopt and `error` when the
// options or the config cannot be evaluated.
std::optional<EvaluationReport> EvaluateSyntheticDive(const config::RovdepthConfig& config,
                                                      const EvaluationOptions& options,
                                                      std::string& error,
                                                      const EvaluationProgress& progress = {});

// The report as a plain-text table (one row per bin and one for all bins: pixels, density, depth
// RMSE, bias, theory per disparity error, tool-distance RMSE per pose), then the nearest-surface
// readings per pose.
std::string FormatEvaluationTable(const EvaluationReport& report);

// The bins as CSV (header line, one line per bin, then the "all" line).
std::string EvaluationCsv(const EvaluationReport& report);

// RMSE against range: the depth and the tool distance per pose measured, the theoretical curves
// dashed, axes with ticks, a legend and a title. CV_8UC3, `size` (at least 480x320).
cv::Mat RenderRmsePlot(const EvaluationReport& report, cv::Size size = {1200, 800});

// Writes evaluation.csv and rmse_vs_range.png into `folder` (created if missing). Returns why
// it could not, or nullopt.
std::optional<std::string> WriteEvaluationFiles(const EvaluationReport& report,
                                                const std::filesystem::path& folder);

}  // namespace rovdepth::app
