#include "app/evaluation.h"

#include <algorithm>
#include <atomic>
#include <cassert>
#include <cctype>
#include <chrono>
#include <cmath>
#include <cstdio>
#include <fstream>
#include <limits>
#include <set>
#include <sstream>
#include <system_error>
#include <thread>

#include <opencv2/imgcodecs.hpp>
#include <opencv2/imgproc.hpp>

#include "app/composition.h"
#include "depth/distance_map.h"
#include "depth/nearest_surface.h"
#include "pipeline/frame_processor.h"
#include "sources/simulated_arm.h"

namespace rovdepth::app {
namespace {

using Clock = std::chrono::steady_clock;

double SecondsSince(Clock::time_point start) {
  return std::chrono::duration<double>(Clock::now() - start).count();
}

// Calls `progress` at most every 50 ms, and always for the last step.
class ProgressThrottle {
 public:
  ProgressThrottle(const EvaluationProgress& progress, std::string stage)
      : progress_(progress), stage_(std::move(stage)) {}
  void Report(double fraction) {
    if (!progress_) return;
    const Clock::time_point now = Clock::now();
    if (fraction < 1 && now - last_ < std::chrono::milliseconds(50)) return;
    last_ = now;
    progress_(stage_, fraction);
  }

 private:
  const EvaluationProgress& progress_;
  std::string stage_;
  Clock::time_point last_{};
};

std::string Format(const char* format, auto... values) {
  char buffer[256];
  std::snprintf(buffer, sizeof buffer, format, values...);
  return buffer;
}

// Error sums of one bin (or of all bins) over the frames.
struct ErrorSums {
  int64_t ground_truth_pixels = 0;
  int64_t estimated_pixels = 0;
  int64_t gross_error_pixels = 0;
  double sum_true_depth_mm = 0;
  double sum_depth_error_mm = 0, sum_depth_error_sq = 0;
  std::vector<int64_t> tool_pixels;
  std::vector<double> sum_tool_error_mm, sum_tool_error_sq;
  // |depth error| in steps of kHistogramStepMm, the last slot for everything beyond: for the
  // median without keeping every error.
  std::vector<int64_t> abs_depth_error_histogram;

  static constexpr double kHistogramStepMm = 0.05;
  static constexpr int kHistogramSlots = 40000;  // up to 2 m

  explicit ErrorSums(size_t poses)
      : tool_pixels(poses, 0),
        sum_tool_error_mm(poses, 0),
        sum_tool_error_sq(poses, 0),
        abs_depth_error_histogram(kHistogramSlots + 1, 0) {}

  void AddDepthError(double error_mm) {
    const double slot = std::abs(error_mm) / kHistogramStepMm;
    ++abs_depth_error_histogram[slot < kHistogramSlots ? static_cast<int>(slot) : kHistogramSlots];
  }

  // The median |depth error|: the centre of the slot holding the middle count.
  double MedianAbsDepthErrorMm() const {
    int64_t seen = 0;
    for (int slot = 0; slot <= kHistogramSlots; ++slot) {
      seen += abs_depth_error_histogram[slot];
      if (2 * seen >= estimated_pixels) return (slot + 0.5) * kHistogramStepMm;
    }
    return kHistogramSlots * kHistogramStepMm;
  }

  RangeBinStats Stats(double min_depth_mm, double max_depth_mm) const {
    RangeBinStats stats;
    stats.min_depth_mm = min_depth_mm;
    stats.max_depth_mm = max_depth_mm;
    stats.ground_truth_pixels = ground_truth_pixels;
    stats.estimated_pixels = estimated_pixels;
    stats.gross_error_pixels = gross_error_pixels;
    if (estimated_pixels > 0) {
      const double n = static_cast<double>(estimated_pixels);
      stats.mean_ground_truth_depth_mm = sum_true_depth_mm / n;
      stats.depth_rmse_mm = std::sqrt(sum_depth_error_sq / n);
      stats.depth_bias_mm = sum_depth_error_mm / n;
      stats.depth_median_abs_error_mm = MedianAbsDepthErrorMm();
    }
    for (size_t p = 0; p < tool_pixels.size(); ++p) {
      const double n = static_cast<double>(std::max<int64_t>(tool_pixels[p], 1));
      stats.tool_distance_rmse_mm.push_back(std::sqrt(sum_tool_error_sq[p] / n));
      stats.tool_distance_bias_mm.push_back(sum_tool_error_mm[p] / n);
    }
    return stats;
  }
};

std::string MatcherLabel(const std::string& name) {
  std::string label = name;
  std::transform(label.begin(), label.end(), label.begin(),
                 [](unsigned char c) { return static_cast<char>(std::toupper(c)); });
  return label;
}

}  // namespace

std::optional<std::string> EvaluationOptions::Check() const {
  std::ostringstream why;
  if (frames < 1 || frames > 1000) {
    why << "frames = " << frames << " is outside 1 .. 1000";
    return why.str();
  }
  if (bin_edges_mm.size() < 2 || bin_edges_mm.size() > 1001) {
    why << "bin_edges_mm has " << bin_edges_mm.size() << " edges, expected 2 .. 1001";
    return why.str();
  }
  for (size_t i = 0; i < bin_edges_mm.size(); ++i) {
    const double edge = bin_edges_mm[i];
    if (!std::isfinite(edge) || edge <= 0 || (i > 0 && !(edge > bin_edges_mm[i - 1]))) {
      why << "bin_edges_mm[" << i << "] = " << edge
          << ": the edges must be finite, > 0 and strictly increasing";
      return why.str();
    }
  }
  if (poses.empty() || poses.size() > 8) {
    why << "poses has " << poses.size() << " entries, expected 1 .. 8";
    return why.str();
  }
  std::set<std::string> names;
  for (size_t i = 0; i < poses.size(); ++i) {
    const EvaluationPose& pose = poses[i];
    if (pose.name.empty() || !names.insert(pose.name).second) {
      why << "poses[" << i << "].name = \"" << pose.name << "\" is empty or repeated";
      return why.str();
    }
    if (!(pose.trajectory_fraction >= 0 && pose.trajectory_fraction <= 1)) {
      why << "poses[" << i << "].trajectory_fraction = " << pose.trajectory_fraction
          << " is outside 0 .. 1";
      return why.str();
    }
  }
  if (theory_disparity_errors_px.empty() || theory_disparity_errors_px.size() > 8) {
    why << "theory_disparity_errors_px has " << theory_disparity_errors_px.size()
        << " values, expected 1 .. 8";
    return why.str();
  }
  for (size_t i = 0; i < theory_disparity_errors_px.size(); ++i) {
    const double dd = theory_disparity_errors_px[i];
    if (!(dd > 0 && dd <= 16)) {
      why << "theory_disparity_errors_px[" << i << "] = " << dd << " is outside (0, 16]";
      return why.str();
    }
  }
  if (ground_truth_threads < 1 || ground_truth_threads > 64) {
    why << "ground_truth_threads = " << ground_truth_threads << " is outside 1 .. 64";
    return why.str();
  }
  return std::nullopt;
}

std::optional<double> PoseResult::MeanNearestMm() const {
  double sum = 0;
  int count = 0;
  for (const auto& reading : nearest_mm) {
    if (reading) {
      sum += *reading;
      ++count;
    }
  }
  if (count == 0) return std::nullopt;
  return sum / count;
}

RectifiedGroundTruth ComputeRectifiedGroundTruth(const sources::SyntheticDive& dive,
                                                 const camera::RectifiedGeometry& rectified,
                                                 int threads, const EvaluationProgress& progress,
                                                 const camera::CameraIntrinsics* pipeline_left) {
  assert(threads >= 1 && threads <= 64);
  assert(rectified.focal_px > 0);
  const Clock::time_point start = Clock::now();
  const cv::Size size = rectified.image_size;
  RectifiedGroundTruth truth;
  truth.point_in_camera_mm.create(size, CV_32FC3);
  truth.depth_in_camera_mm.create(size, CV_32FC1);
  // camera_from_rectified = R1^T.
  Eigen::Matrix3d camera_from_rectified;
  for (int i = 0; i < 3; ++i)
    for (int j = 0; j < 3; ++j) camera_from_rectified(i, j) = rectified.rectified_from_camera(j, i);
  const float nan = std::numeric_limits<float>::quiet_NaN();

  std::atomic<int> next_row{0};
  std::atomic<int> rows_done{0};
  std::atomic<int64_t> pixels{0};
  const auto work = [&](bool report) {
    ProgressThrottle throttle(progress, "ground truth");
    int64_t local_pixels = 0;
    for (int v = next_row++; v < size.height; v = next_row++) {
      auto* point_row = truth.point_in_camera_mm.ptr<cv::Vec3f>(v);
      auto* depth_row = truth.depth_in_camera_mm.ptr<float>(v);
      for (int u = 0; u < size.width; ++u) {
        const Eigen::Vector3d ray_in_rectified((u - rectified.cx_px) / rectified.focal_px,
                                               (v - rectified.cy_px) / rectified.focal_px, 1);
        Eigen::Vector3d ray = (camera_from_rectified * ray_in_rectified).normalized();
        if (pipeline_left != nullptr) {
          // The raw pixel the pipeline's model samples for this rectified pixel, and what the
          // true lens sees there.
          const cv::Point2d raw = pipeline_left->Project(ray);
          const auto ideal = dive.rig().left.IdealFromPixel(raw.x, raw.y);
          if (!ideal) {
            point_row[u] = cv::Vec3f(nan, nan, nan);
            depth_row[u] = depth::kNoDistance;
            continue;
          }
          ray = Eigen::Vector3d(ideal->x(), ideal->y(), 1).normalized();
        }
        const double distance_mm = dive.RayDistance(Eigen::Vector3d::Zero(), ray);
        if (!std::isfinite(distance_mm) || distance_mm <= 0) {
          point_row[u] = cv::Vec3f(nan, nan, nan);
          depth_row[u] = depth::kNoDistance;
          continue;
        }
        const Eigen::Vector3d point = distance_mm * ray;
        point_row[u] = cv::Vec3f(static_cast<float>(point.x()), static_cast<float>(point.y()),
                                 static_cast<float>(point.z()));
        depth_row[u] = static_cast<float>(point.z());
        ++local_pixels;
      }
      const int done = ++rows_done;
      if (report) throttle.Report(static_cast<double>(done) / size.height);
    }
    pixels += local_pixels;
  };
  std::vector<std::thread> helpers;
  for (int i = 1; i < threads; ++i) helpers.emplace_back(work, false);
  work(true);  // this thread works too, and reports progress (callbacks stay on the caller)
  for (std::thread& helper : helpers) helper.join();
  if (progress) progress("ground truth", 1.0);
  truth.pixels = pixels;
  truth.seconds = SecondsSince(start);
  return truth;
}

std::unique_ptr<DiveEvaluator> DiveEvaluator::Create(const config::RovdepthConfig& config,
                                                     const EvaluationOptions& options,
                                                     std::string& error,
                                                     const EvaluationProgress& progress) {
  if (auto why = options.Check()) {
    error = "evaluation options: " + *why;
    return nullptr;
  }
  if (options.pipeline_rig && options.pipeline_rig->image_size != config.rig.image_size) {
    error = "evaluation options: pipeline_rig is " +
            std::to_string(options.pipeline_rig->image_size.width) + "x" +
            std::to_string(options.pipeline_rig->image_size.height) + ": expected the dive's " +
            std::to_string(config.rig.image_size.width) + "x" +
            std::to_string(config.rig.image_size.height);
    return nullptr;
  }
  std::unique_ptr<DiveEvaluator> evaluator(new DiveEvaluator());
  evaluator->config_ = config;
  // Frames as fast as they are matched: the fastest pacing the dive allows (its Check()).
  evaluator->config_.synthetic_dive.fps = 120;
  ProgressThrottle render_progress(progress, "rendering");
  evaluator->dive_ = MakeSyntheticDive(evaluator->config_, error,
                                       [&](double fraction) { render_progress.Report(fraction); });
  if (!evaluator->dive_) return nullptr;
  // From here on config_ is what the pipeline runs with; the dive keeps the rig it rendered.
  if (options.pipeline_rig) evaluator->config_.rig = *options.pipeline_rig;
  evaluator->pipeline_rig_differs_ = options.pipeline_rig.has_value();
  evaluator->rectified_ = camera::Rectifier(evaluator->config_.rig).geometry();
  evaluator->ground_truth_ = ComputeRectifiedGroundTruth(
      *evaluator->dive_, evaluator->rectified_, options.ground_truth_threads, progress,
      options.pipeline_rig ? &evaluator->config_.rig.left : nullptr);
  return evaluator;
}

EvaluationReport DiveEvaluator::Evaluate(config::MatcherType matcher,
                                         const EvaluationOptions& options,
                                         const EvaluationProgress& progress) {
  assert(!options.Check());
  config::RovdepthConfig config = config_;
  config.matcher_type = matcher;
  const std::unique_ptr<pipeline::FrameProcessor> processor = MakeFrameProcessor(config);
  const cv::Size size = rectified_.image_size;

  EvaluationReport report;
  report.matcher_name = processor->matcher().name();
  report.image_size = size;
  report.focal_px = rectified_.focal_px;
  report.baseline_mm = rectified_.baseline_mm;
  report.marine_snow = config.synthetic_dive.marine_snow;
  report.noise_sigma_dn = config.synthetic_dive.noise_sigma_dn;
  report.pipeline_rig_differs = pipeline_rig_differs_;
  report.theory_disparity_errors_px = options.theory_disparity_errors_px;
  report.render_seconds = dive_->render_seconds();
  report.ground_truth_seconds = ground_truth_.seconds;
  report.ground_truth_pixels = ground_truth_.pixels;

  // The bin of every ground-truth pixel (-1: none or outside the bins), and the per-frame
  // ground-truth counts.
  const std::vector<double>& edges = options.bin_edges_mm;
  const int bin_count = static_cast<int>(edges.size()) - 1;
  const size_t pose_count = options.poses.size();
  std::vector<ErrorSums> bins(bin_count, ErrorSums(pose_count));
  ErrorSums all(pose_count);
  cv::Mat bin_of(size, CV_16SC1);
  for (int v = 0; v < size.height; ++v) {
    const float* z = ground_truth_.depth_in_camera_mm.ptr<float>(v);
    int16_t* bin = bin_of.ptr<int16_t>(v);
    for (int u = 0; u < size.width; ++u) {
      bin[u] = -1;
      if (z[u] < edges.front() || z[u] >= edges.back()) continue;
      bin[u] = static_cast<int16_t>(std::upper_bound(edges.begin(), edges.end(), z[u]) -
                                    edges.begin() - 1);
      bins[bin[u]].ground_truth_pixels += options.frames;
      all.ground_truth_pixels += options.frames;
    }
  }

  // Per pose: the joints, tool_from_camera (eq. 4, 5), the ground-truth distance map and the
  // ground-truth nearest surface.
  std::vector<sources::JointSample> joints(pose_count);
  std::vector<cv::Mat> true_distance_mm(pose_count);
  depth::NearestSurfaceEstimator nearest_estimator;
  for (size_t p = 0; p < pose_count; ++p) {
    PoseResult pose;
    pose.name = options.poses[p].name;
    pose.trajectory_fraction = options.poses[p].trajectory_fraction;
    pose.time_s = pose.trajectory_fraction * config.simulated_arm.period_s;
    pose.q_rad = sources::SimulatedArmPose(config.simulated_arm, pose.time_s);
    joints[p].q_rad = pose.q_rad;
    joints[p].sequence = p;
    const geometry::RigidTransform tool_from_camera =
        processor->arm().BaseFromTool(pose.q_rad).inverse() * processor->base_from_camera();
    pose.tool_tip_in_camera_mm = tool_from_camera.inverse().translation_mm();
    cv::Mat& distance = true_distance_mm[p];
    distance.create(size, CV_32FC1);
    for (int v = 0; v < size.height; ++v) {
      const auto* point = ground_truth_.point_in_camera_mm.ptr<cv::Vec3f>(v);
      const float* z = ground_truth_.depth_in_camera_mm.ptr<float>(v);
      float* out = distance.ptr<float>(v);
      for (int u = 0; u < size.width; ++u) {
        if (z[u] < 0) {
          out[u] = depth::kNoDistance;
          continue;
        }
        const Eigen::Vector3d point_in_camera(point[u][0], point[u][1], point[u][2]);
        out[u] = static_cast<float>((tool_from_camera * point_in_camera).norm());
      }
    }
    pose.ground_truth_nearest_mm =
        nearest_estimator.Compute(distance, config.nearest_surface).distance_mm;
    report.poses.push_back(std::move(pose));
  }

  // |dZ| > Z^2 * kGrossDisparityErrorPx / (f B) is a gross error.
  const double gross_error_per_mm2 =
      kGrossDisparityErrorPx / (rectified_.focal_px * rectified_.baseline_mm);
  const std::string stage = report.matcher_name + " frames";
  ProgressThrottle throttle(progress, stage);
  throttle.Report(0);
  const Clock::time_point start = Clock::now();
  sources::StereoFrame frame;
  pipeline::MatchedFrame matched;
  pipeline::DepthFrame depth_frame;
  double match_ms = 0;
  for (int f = 0; f < options.frames; ++f) {
    // Grab only fails past its deadline; at the lifted pacing a frame is due within 10 ms.
    const bool grabbed = dive_->Grab(frame, Clock::now() + std::chrono::seconds(10));
    assert(grabbed);
    (void)grabbed;
    const Clock::time_point match_start = Clock::now();
    processor->RectifyAndMatch(frame, matched);
    match_ms += std::chrono::duration<double, std::milli>(Clock::now() - match_start).count();
    for (size_t p = 0; p < pose_count; ++p) {
      matched.joints = joints[p];
      processor->ComputeDepth(matched, config.overlay, config.nearest_surface, depth_frame);
      report.poses[p].nearest_mm.push_back(depth_frame.nearest.distance_mm);
      const bool first_pose = p == 0;  // the camera-frame depth is the same for every pose
      for (int v = 0; v < size.height; ++v) {
        const int16_t* bin = bin_of.ptr<int16_t>(v);
        const float* true_z = ground_truth_.depth_in_camera_mm.ptr<float>(v);
        const float* true_distance = true_distance_mm[p].ptr<float>(v);
        const float* z = depth_frame.distances.depth_in_camera_mm.ptr<float>(v);
        const float* distance = depth_frame.distances.distance_mm.ptr<float>(v);
        for (int u = 0; u < size.width; ++u) {
          if (z[u] < 0) continue;
          if (bin[u] < 0) {
            if (first_pose) {
              if (true_z[u] < 0)
                ++report.estimates_without_ground_truth;
              else
                ++report.estimates_outside_bins;
            }
            continue;
          }
          const double tool_error = static_cast<double>(distance[u]) - true_distance[u];
          for (ErrorSums* sums : {&bins[bin[u]], &all}) {
            ++sums->tool_pixels[p];
            sums->sum_tool_error_mm[p] += tool_error;
            sums->sum_tool_error_sq[p] += tool_error * tool_error;
            if (first_pose) {
              const double depth_error = static_cast<double>(z[u]) - true_z[u];
              ++sums->estimated_pixels;
              sums->sum_true_depth_mm += true_z[u];
              sums->sum_depth_error_mm += depth_error;
              sums->sum_depth_error_sq += depth_error * depth_error;
              sums->AddDepthError(depth_error);
              if (std::abs(depth_error) > gross_error_per_mm2 * true_z[u] * true_z[u])
                ++sums->gross_error_pixels;
            }
          }
        }
      }
    }
    ++report.frames;
    throttle.Report(static_cast<double>(f + 1) / options.frames);
  }
  report.evaluation_seconds = SecondsSince(start);
  report.mean_match_ms = match_ms / options.frames;
  for (int b = 0; b < bin_count; ++b) report.bins.push_back(bins[b].Stats(edges[b], edges[b + 1]));
  report.all_bins = all.Stats(edges.front(), edges.back());
  return report;
}

std::optional<EvaluationReport> EvaluateSyntheticDive(const config::RovdepthConfig& config,
                                                      const EvaluationOptions& options,
                                                      std::string& error,
                                                      const EvaluationProgress& progress) {
  std::unique_ptr<DiveEvaluator> evaluator =
      DiveEvaluator::Create(config, options, error, progress);
  if (!evaluator) return std::nullopt;
  return evaluator->Evaluate(config.matcher_type, options, progress);
}

// ---------------------------------------------------------------------------------------------
// Text and CSV.

std::string FormatEvaluationTable(const EvaluationReport& report) {
  std::ostringstream out;
  out << MatcherLabel(report.matcher_name) << ", " << report.frames << " frame"
      << (report.frames == 1 ? "" : "s") << " of the synthetic dive (" << report.image_size.width
      << "x" << report.image_size.height << ", noise " << report.noise_sigma_dn
      << " DN, marine snow " << (report.marine_snow ? "on" : "off")
      << "); rectified f = " << Format("%.1f", report.focal_px)
      << " px, B = " << Format("%.1f", report.baseline_mm) << " mm\n";
  if (report.pipeline_rig_differs)
    out << "the pipeline rectifies and reprojects with a given calibration; the dive renders with "
           "the config's true rig\n";
  out << "pixels summed over the frames; depth = camera-frame z, tool = distance from the tool "
         "tip: RMSE, bias (estimated - true) and median |error| in mm; gross = share of the "
         "depths off by more than a 3 px disparity error; theory dZ = Z^2 dd / (f B) at the bin "
         "centre\n";
  std::string header = Format("%-11s %9s %9s %7s %8s %7s %7s %6s", "range [m]", "true px",
                              "estimated", "density", "depth", "bias", "med|e|", "gross");
  for (double dd : report.theory_disparity_errors_px)
    header += Format(" %9s", Format("th %.2gpx", dd).c_str());
  for (const PoseResult& pose : report.poses)
    header += Format(" %10s", ("tool " + pose.name.substr(0, 5)).c_str());
  out << header << "\n";
  const auto row = [&](const RangeBinStats& bin, const std::string& label, bool theory) {
    std::string line = Format("%-11s %9lld %9lld %6.1f%% ", label.c_str(),
                              static_cast<long long>(bin.ground_truth_pixels),
                              static_cast<long long>(bin.estimated_pixels), 100 * bin.density());
    if (bin.estimated_pixels == 0) {
      line += Format("%8s %7s %7s %6s", "-", "-", "-", "-");
    } else {
      line += Format("%8.1f %+7.1f %7.1f %5.2f%%", bin.depth_rmse_mm, bin.depth_bias_mm,
                     bin.depth_median_abs_error_mm, 100 * bin.gross_error_share());
    }
    const double centre_mm = 0.5 * (bin.min_depth_mm + bin.max_depth_mm);
    for (double dd : report.theory_disparity_errors_px) {
      if (theory)
        line += Format(" %9.1f", report.TheoreticalDepthErrorMm(centre_mm, dd));
      else
        line += Format(" %9s", "");
    }
    for (size_t p = 0; p < report.poses.size(); ++p) {
      if (bin.estimated_pixels == 0)
        line += Format(" %10s", "-");
      else
        line += Format(" %10.1f", bin.tool_distance_rmse_mm[p]);
    }
    out << line << "\n";
  };
  for (const RangeBinStats& bin : report.bins)
    row(bin, Format("%.2f-%.2f", bin.min_depth_mm / 1000, bin.max_depth_mm / 1000), true);
  row(report.all_bins, "all", false);
  out << "estimates where the scene has no surface: " << report.estimates_without_ground_truth
      << "; outside the bins: " << report.estimates_outside_bins << "\n";
  out << "nearest-surface readout per pose (the config's definition, also applied to the true "
         "distances):\n";
  for (const PoseResult& pose : report.poses) {
    const auto mean = pose.MeanNearestMm();
    out << Format("  %-10s t = %5.1f s  tip in {C} (%6.0f, %6.0f, %6.0f) mm  true %s  measured %s",
                  pose.name.c_str(), pose.time_s, pose.tool_tip_in_camera_mm.x(),
                  pose.tool_tip_in_camera_mm.y(), pose.tool_tip_in_camera_mm.z(),
                  pose.ground_truth_nearest_mm
                      ? Format("%7.1f mm", *pose.ground_truth_nearest_mm).c_str()
                      : "   none",
                  mean ? Format("%7.1f mm", *mean).c_str() : "   none");
    if (mean && pose.ground_truth_nearest_mm)
      out << Format("  error %+6.1f mm", *mean - *pose.ground_truth_nearest_mm);
    out << "\n";
  }
  out << Format(
      "timing: render %.1f s, ground truth %.1f s, rectify+match %.0f ms/frame, %.1f s "
      "for %d frames\n",
      report.render_seconds, report.ground_truth_seconds, report.mean_match_ms,
      report.evaluation_seconds, report.frames);
  return out.str();
}

std::string EvaluationCsv(const EvaluationReport& report) {
  std::ostringstream out;
  out << "matcher,frames,min_depth_mm,max_depth_mm,mean_true_depth_mm,ground_truth_pixels,"
         "estimated_pixels,density,depth_rmse_mm,depth_bias_mm,depth_median_abs_error_mm,"
         "gross_error_share";
  for (double dd : report.theory_disparity_errors_px) out << Format(",theory_%gpx_mm", dd);
  for (const PoseResult& pose : report.poses)
    out << ",tool_rmse_" << pose.name << "_mm,tool_bias_" << pose.name << "_mm";
  out << "\n";
  const auto row = [&](const RangeBinStats& bin, bool theory) {
    out << report.matcher_name << "," << report.frames
        << Format(",%.1f,%.1f,%.1f,%lld,%lld,%.4f,%.3f,%.3f,%.3f,%.5f", bin.min_depth_mm,
                  bin.max_depth_mm, bin.mean_ground_truth_depth_mm,
                  static_cast<long long>(bin.ground_truth_pixels),
                  static_cast<long long>(bin.estimated_pixels), bin.density(), bin.depth_rmse_mm,
                  bin.depth_bias_mm, bin.depth_median_abs_error_mm, bin.gross_error_share());
    const double centre_mm = 0.5 * (bin.min_depth_mm + bin.max_depth_mm);
    for (double dd : report.theory_disparity_errors_px) {
      out << ",";
      if (theory) out << Format("%.3f", report.TheoreticalDepthErrorMm(centre_mm, dd));
    }
    for (size_t p = 0; p < report.poses.size(); ++p)
      out << Format(",%.3f,%.3f", bin.tool_distance_rmse_mm[p], bin.tool_distance_bias_mm[p]);
    out << "\n";
  };
  for (const RangeBinStats& bin : report.bins) row(bin, true);
  row(report.all_bins, false);
  return out.str();
}

// ---------------------------------------------------------------------------------------------
// The plot.

namespace {

const cv::Scalar kBlack(0, 0, 0), kGridGrey(225, 225, 225), kAxisGrey(90, 90, 90);
// Per pose (BGR): blue, orange, green, then more.
const cv::Scalar kPoseColours[] = {{180, 119, 31},  {14, 127, 255},  {44, 160, 44},
                                   {40, 39, 214},   {189, 103, 148}, {75, 86, 140},
                                   {194, 119, 227}, {34, 189, 188}};
constexpr int kFont = cv::FONT_HERSHEY_SIMPLEX;

void Text(cv::Mat& image, const std::string& text, cv::Point origin, double scale,
          const cv::Scalar& colour, int thickness = 1) {
  cv::putText(image, text, origin, kFont, scale, colour, thickness, cv::LINE_AA);
}

cv::Size TextSize(const std::string& text, double scale, int thickness = 1) {
  int baseline = 0;
  return cv::getTextSize(text, kFont, scale, thickness, &baseline);
}

// `text` turned 90 degrees anticlockwise, its left edge at x, centred on y.
void VerticalLabel(cv::Mat& image, const std::string& text, int x, int centre_y, double scale) {
  const cv::Size size = TextSize(text, scale);
  const int pad = std::max(2, cvRound(6 * scale / 0.6));
  cv::Mat label(size.height + 2 * pad, size.width + 4, CV_8UC3, cv::Scalar(255, 255, 255));
  Text(label, text, {2, size.height + pad / 2}, scale, kBlack);
  cv::Mat rotated;
  cv::rotate(label, rotated, cv::ROTATE_90_COUNTERCLOCKWISE);
  const int y = centre_y - rotated.rows / 2;
  if (x >= 0 && y >= 0 && x + rotated.cols <= image.cols && y + rotated.rows <= image.rows)
    rotated.copyTo(image(cv::Rect(x, y, rotated.cols, rotated.rows)));
}

// A dashed polyline: `dash_px` drawn, `gap_px` left out, continued across vertices.
void DashedPolyline(cv::Mat& image, const std::vector<cv::Point2d>& points,
                    const cv::Scalar& colour, int thickness, double dash_px, double gap_px) {
  double phase = 0;  // position within the current dash+gap period
  const double period = dash_px + gap_px;
  for (size_t i = 1; i < points.size(); ++i) {
    const cv::Point2d a = points[i - 1], b = points[i];
    const double length = std::hypot(b.x - a.x, b.y - a.y);
    double s = 0;
    while (s < length) {
      const bool drawing = phase < dash_px;
      const double step = std::min(length - s, drawing ? dash_px - phase : period - phase);
      if (drawing) {
        const cv::Point2d p = a + (b - a) * (s / length);
        const cv::Point2d q = a + (b - a) * ((s + step) / length);
        cv::line(image, cv::Point(cvRound(p.x), cvRound(p.y)),
                 cv::Point(cvRound(q.x), cvRound(q.y)), colour, thickness, cv::LINE_AA);
      }
      s += step;
      phase = std::fmod(phase + step, period);
    }
  }
}

enum class Marker { kCircle, kRing, kSquare, kTriangle, kDiamond };

void DrawMarker(cv::Mat& image, cv::Point2d centre, Marker marker, const cv::Scalar& colour,
                int radius) {
  const cv::Point c(cvRound(centre.x), cvRound(centre.y));
  switch (marker) {
    case Marker::kCircle:
      cv::circle(image, c, radius, colour, cv::FILLED, cv::LINE_AA);
      return;
    case Marker::kRing:
      cv::circle(image, c, radius, cv::Scalar(255, 255, 255), cv::FILLED, cv::LINE_AA);
      cv::circle(image, c, radius, colour, std::max(1, radius / 3), cv::LINE_AA);
      return;
    case Marker::kSquare:
      cv::rectangle(image, c - cv::Point(radius - 1, radius - 1),
                    c + cv::Point(radius - 1, radius - 1), colour, cv::FILLED, cv::LINE_AA);
      return;
    case Marker::kTriangle: {
      const std::vector<cv::Point> corners = {c + cv::Point(0, -radius - 1),
                                              c + cv::Point(radius + 1, radius),
                                              c + cv::Point(-radius - 1, radius)};
      cv::fillConvexPoly(image, corners, colour, cv::LINE_AA);
      return;
    }
    case Marker::kDiamond: {
      const std::vector<cv::Point> corners = {
          c + cv::Point(0, -radius - 1), c + cv::Point(radius + 1, 0), c + cv::Point(0, radius + 1),
          c + cv::Point(-radius - 1, 0)};
      cv::fillConvexPoly(image, corners, colour, cv::LINE_AA);
      return;
    }
  }
}

struct LegendEntry {
  std::string label;
  cv::Scalar colour;
  std::optional<Marker> marker;  // nullopt: a dashed line
  double dash_px = 0, gap_px = 0;
};

}  // namespace

cv::Mat RenderRmsePlot(const EvaluationReport& report, cv::Size size) {
  size.width = std::max(size.width, 480);
  size.height = std::max(size.height, 320);
  cv::Mat image(size, CV_8UC3, cv::Scalar(255, 255, 255));
  const double scale = size.width / 1200.0;  // text and marks grow with the image
  const int thin = std::max(1, cvRound(scale));
  const int thick = std::max(2, cvRound(2 * scale));
  // The RMSE plot above, a density strip below it on the same x axis.
  const int left = cvRound(95 * scale), right = cvRound(30 * scale);
  const int density_height = cvRound(100 * scale);
  const cv::Rect plot(left, cvRound(80 * scale), size.width - left - right,
                      size.height - cvRound(80 * scale) - density_height - cvRound(95 * scale));
  const cv::Rect strip(left, plot.y + plot.height + cvRound(16 * scale), plot.width,
                       density_height);

  // Axes: x from the first to the last bin edge [m]; y logarithmic [mm], spanning every value.
  const double x_min = report.all_bins.min_depth_mm, x_max = report.all_bins.max_depth_mm;
  double y_low = std::numeric_limits<double>::infinity(), y_high = 0;
  const auto include = [&](double value) {
    if (value > 0 && std::isfinite(value)) {
      y_low = std::min(y_low, value);
      y_high = std::max(y_high, value);
    }
  };
  for (const RangeBinStats& bin : report.bins) {
    if (bin.estimated_pixels == 0) continue;
    include(bin.depth_rmse_mm);
    include(bin.depth_median_abs_error_mm);
    for (double rmse : bin.tool_distance_rmse_mm) include(rmse);
  }
  for (double dd : report.theory_disparity_errors_px) {
    include(report.TheoreticalDepthErrorMm(x_min, dd));
    include(report.TheoreticalDepthErrorMm(x_max, dd));
  }
  if (!(y_high > 0)) y_low = 1, y_high = 10;
  // Half-decade steps, at least a tenth of a decade beyond the values.
  const double log_min = std::floor((std::log10(y_low) - 0.1) * 2) / 2;
  const double log_max = std::ceil((std::log10(y_high) + 0.1) * 2) / 2 + 1e-9;
  const auto to_pixel = [&](double depth_mm, double value_mm) {
    const double x = plot.x + (depth_mm - x_min) / (x_max - x_min) * plot.width;
    const double y =
        plot.y + plot.height - (std::log10(value_mm) - log_min) / (log_max - log_min) * plot.height;
    return cv::Point2d(x, y);
  };

  // Grid and ticks. y: 1-2-5 steps per decade, labelled; x: every bin edge.
  for (double decade = std::floor(log_min); decade <= log_max; ++decade) {
    for (double mantissa : {1.0, 2.0, 5.0}) {
      const double value = mantissa * std::pow(10.0, decade);
      const double log_value = std::log10(value);
      if (log_value < log_min - 1e-9 || log_value > log_max) continue;
      const int y = cvRound(to_pixel(x_min, value).y);
      cv::line(image, {plot.x, y}, {plot.x + plot.width, y}, kGridGrey, thin);
      cv::line(image, {plot.x - cvRound(6 * scale), y}, {plot.x, y}, kAxisGrey, thin);
      const std::string label = value >= 1 ? Format("%.0f", value) : Format("%g", value);
      const cv::Size text = TextSize(label, 0.5 * scale);
      Text(image, label, {plot.x - cvRound(10 * scale) - text.width, y + text.height / 2},
           0.5 * scale, kBlack);
    }
  }
  for (size_t i = 0; i <= report.bins.size(); ++i) {
    const double edge = i < report.bins.size() ? report.bins[i].min_depth_mm : x_max;
    const int x = cvRound(to_pixel(edge, std::pow(10.0, log_min)).x);
    cv::line(image, {x, plot.y}, {x, plot.y + plot.height}, kGridGrey, thin);
    cv::line(image, {x, strip.y}, {x, strip.y + strip.height}, kGridGrey, thin);
    cv::line(image, {x, strip.y + strip.height}, {x, strip.y + strip.height + cvRound(6 * scale)},
             kAxisGrey, thin);
    const std::string label = Format("%.2f", edge / 1000);
    const cv::Size text = TextSize(label, 0.5 * scale);
    Text(image, label, {x - text.width / 2, strip.y + strip.height + cvRound(24 * scale)},
         0.5 * scale, kBlack);
  }

  // Density strip: the share of each bin's true pixels that got a depth, as bars.
  for (int percent : {0, 50, 100}) {
    const int y = strip.y + strip.height - cvRound(percent / 100.0 * strip.height);
    if (percent == 50) cv::line(image, {strip.x, y}, {strip.x + strip.width, y}, kGridGrey, thin);
    cv::line(image, {strip.x - cvRound(6 * scale), y}, {strip.x, y}, kAxisGrey, thin);
    const std::string label = Format("%d%%", percent);
    const cv::Size text = TextSize(label, 0.5 * scale);
    Text(image, label, {strip.x - cvRound(10 * scale) - text.width, y + text.height / 2},
         0.5 * scale, kBlack);
  }
  for (const RangeBinStats& bin : report.bins) {
    if (bin.ground_truth_pixels == 0) continue;
    const int x0 = cvRound(to_pixel(bin.min_depth_mm, 1).x) + cvRound(6 * scale);
    const int x1 = cvRound(to_pixel(bin.max_depth_mm, 1).x) - cvRound(6 * scale);
    const int top = strip.y + strip.height - cvRound(bin.density() * strip.height);
    cv::rectangle(image, cv::Point(x0, top), cv::Point(x1, strip.y + strip.height),
                  cv::Scalar(214, 190, 150), cv::FILLED);
    const std::string label = Format("%.0f%%", 100 * bin.density());
    const cv::Size text = TextSize(label, 0.45 * scale);
    const bool inside = top + text.height + cvRound(8 * scale) < strip.y + strip.height;
    Text(image, label,
         {(x0 + x1 - text.width) / 2,
          inside ? top + text.height + cvRound(5 * scale) : top - cvRound(4 * scale)},
         0.45 * scale, kBlack);
  }
  cv::rectangle(image, plot, kAxisGrey, thin);
  cv::rectangle(image, strip, kAxisGrey, thin);

  // Axis labels and title.
  const std::string x_label =
      "true depth in the camera frame [m] (bin edges; points at the bins' mean depth)";
  const cv::Size x_text = TextSize(x_label, 0.6 * scale);
  Text(image, x_label,
       {plot.x + (plot.width - x_text.width) / 2, size.height - cvRound(22 * scale)}, 0.6 * scale,
       kBlack);
  VerticalLabel(image, "error [mm], log scale", cvRound(8 * scale), plot.y + plot.height / 2,
                0.6 * scale);
  VerticalLabel(image, "density", cvRound(8 * scale), strip.y + strip.height / 2, 0.6 * scale);
  const std::string title =
      Format("RMSE vs range: %s, %d frame%s of the synthetic dive (f = %.0f px, B = %.0f mm)",
             MatcherLabel(report.matcher_name).c_str(), report.frames,
             report.frames == 1 ? "" : "s", report.focal_px, report.baseline_mm);
  const cv::Size title_text = TextSize(title, 0.75 * scale, thick);
  Text(image, title, {(size.width - title_text.width) / 2, cvRound(36 * scale)}, 0.75 * scale,
       kBlack, thick);
  const std::string subtitle =
      Format("sensor noise %.1f DN, marine snow %s; theory dZ = Z^2 dd / (f B); %zu arm pose%s",
             report.noise_sigma_dn, report.marine_snow ? "on" : "off", report.poses.size(),
             report.poses.size() == 1 ? "" : "s");
  const cv::Size subtitle_text = TextSize(subtitle, 0.55 * scale);
  Text(image, subtitle, {(size.width - subtitle_text.width) / 2, cvRound(62 * scale)}, 0.55 * scale,
       kAxisGrey);

  // Theoretical curves, dashed, darker for larger disparity errors, labelled at the right end.
  std::vector<LegendEntry> theory_legend;
  std::vector<std::vector<cv::Point2d>> drawn;  // every line drawn in the plot, for the legend
  for (size_t i = 0; i < report.theory_disparity_errors_px.size(); ++i) {
    const double dd = report.theory_disparity_errors_px[i];
    const double shade =
        170 - 120.0 * i / std::max<size_t>(1, report.theory_disparity_errors_px.size() - 1);
    const cv::Scalar colour(shade, shade, shade);
    const double dash = (6 + 4 * i) * scale, gap = 5 * scale;
    std::vector<cv::Point2d> curve;
    for (int k = 0; k <= 100; ++k) {
      const double z = x_min + (x_max - x_min) * k / 100.0;
      curve.push_back(to_pixel(z, report.TheoreticalDepthErrorMm(z, dd)));
    }
    drawn.push_back(curve);
    DashedPolyline(image, curve, colour, thick, dash, gap);
    const std::string end_label = Format("%g px", dd);
    const cv::Size text = TextSize(end_label, 0.5 * scale);
    const cv::Point2d end = curve.back();
    if (end.y - text.height - 6 * scale > plot.y)
      Text(image, end_label,
           {plot.x + plot.width - text.width - cvRound(6 * scale), cvRound(end.y - 8 * scale)},
           0.5 * scale, colour);
    theory_legend.push_back({Format("theory, dd = %g px", dd), colour, std::nullopt, dash, gap});
  }

  // Measured series: the depth, then the tool distance per pose.
  struct Series {
    std::string label;
    cv::Scalar colour;
    Marker marker;
    std::vector<cv::Point2d> points;
  };
  std::vector<Series> series;
  series.push_back({"depth in {C}, RMSE", kBlack, Marker::kCircle, {}});
  series.push_back({"depth in {C}, median |error|", kBlack, Marker::kRing, {}});
  constexpr size_t kFirstPoseSeries = 2;
  const Marker pose_markers[] = {Marker::kSquare, Marker::kTriangle, Marker::kDiamond};
  for (size_t p = 0; p < report.poses.size(); ++p) {
    series.push_back({"distance from tool tip, " + report.poses[p].name,
                      kPoseColours[p % std::size(kPoseColours)],
                      pose_markers[p % 3],
                      {}});
  }
  for (const RangeBinStats& bin : report.bins) {
    if (bin.estimated_pixels == 0) continue;
    const double x = bin.mean_ground_truth_depth_mm;
    if (bin.depth_rmse_mm > 0) series[0].points.push_back(to_pixel(x, bin.depth_rmse_mm));
    if (bin.depth_median_abs_error_mm > 0)
      series[1].points.push_back(to_pixel(x, bin.depth_median_abs_error_mm));
    for (size_t p = 0; p < report.poses.size(); ++p) {
      if (bin.tool_distance_rmse_mm[p] > 0)
        series[kFirstPoseSeries + p].points.push_back(to_pixel(x, bin.tool_distance_rmse_mm[p]));
    }
  }
  const int marker_radius = std::max(3, cvRound(5 * scale));
  // Poses first so that the depth series, usually close to them, stays visible on top.
  for (size_t s = series.size(); s-- > 0;) {
    drawn.push_back(series[s].points);
    std::vector<cv::Point> polyline;
    for (const cv::Point2d& point : series[s].points)
      polyline.emplace_back(cvRound(point.x), cvRound(point.y));
    cv::polylines(image, polyline, false, series[s].colour, thin + (s == 0 ? 1 : 0), cv::LINE_AA);
    for (const cv::Point2d& point : series[s].points)
      DrawMarker(image, point, series[s].marker, series[s].colour, marker_radius);
  }
  std::vector<LegendEntry> legend;
  for (const Series& s : series) legend.push_back({s.label, s.colour, s.marker, 0, 0});
  legend.insert(legend.end(), theory_legend.begin(), theory_legend.end());

  // The legend goes into the corner of the plot that hides the least of what is drawn (upper
  // left on a tie: the curves rise to the right).
  const double legend_scale = 0.5 * scale;
  const int row_height = cvRound(24 * scale);
  const int swatch = cvRound(44 * scale);
  int legend_width = 0;
  for (const LegendEntry& entry : legend)
    legend_width = std::max(legend_width, TextSize(entry.label, legend_scale).width);
  const cv::Size box_size(legend_width + swatch + cvRound(30 * scale),
                          row_height * static_cast<int>(legend.size()) + cvRound(12 * scale));
  const int margin = cvRound(12 * scale);
  const int box_left = plot.x + margin, box_top = plot.y + margin;
  const int box_right = plot.x + plot.width - margin - box_size.width;
  const int box_bottom = plot.y + plot.height - margin - box_size.height;
  cv::Rect box;
  int64_t least_hidden = std::numeric_limits<int64_t>::max();
  for (const cv::Point corner : {cv::Point(box_left, box_top), cv::Point(box_right, box_bottom),
                                 cv::Point(box_left, box_bottom), cv::Point(box_right, box_top)}) {
    const cv::Rect candidate(corner, box_size);
    const cv::Rect guard(candidate.x - marker_radius, candidate.y - marker_radius,
                         candidate.width + 2 * marker_radius, candidate.height + 2 * marker_radius);
    int64_t hidden = 0;
    for (const std::vector<cv::Point2d>& line : drawn) {
      for (size_t i = 0; i < line.size(); ++i) {
        // The vertices (markers) count most; the segments between them are sampled every 4 px.
        if (guard.contains(cv::Point(cvRound(line[i].x), cvRound(line[i].y)))) hidden += 20;
        if (i == 0) continue;
        const cv::Point2d step = line[i] - line[i - 1];
        const int samples = std::max(1, cvRound(std::hypot(step.x, step.y) / 4));
        for (int k = 1; k < samples; ++k) {
          const cv::Point2d p = line[i - 1] + step * (static_cast<double>(k) / samples);
          if (candidate.contains(cv::Point(cvRound(p.x), cvRound(p.y)))) ++hidden;
        }
      }
    }
    if (hidden < least_hidden) {
      least_hidden = hidden;
      box = candidate;
    }
  }
  cv::rectangle(image, box, cv::Scalar(255, 255, 255), cv::FILLED);
  cv::rectangle(image, box, kAxisGrey, thin);
  for (size_t i = 0; i < legend.size(); ++i) {
    const LegendEntry& entry = legend[i];
    const int y = box.y + cvRound(6 * scale) + row_height * static_cast<int>(i) + row_height / 2;
    const cv::Point2d a(box.x + 10 * scale, y), b(box.x + 10 * scale + swatch, y);
    if (entry.marker) {
      cv::line(image, a, b, entry.colour, thin, cv::LINE_AA);
      DrawMarker(image, (a + b) * 0.5, *entry.marker, entry.colour, marker_radius);
    } else {
      DashedPolyline(image, {a, b}, entry.colour, thick, entry.dash_px, entry.gap_px);
    }
    Text(image, entry.label, {box.x + swatch + cvRound(20 * scale), y + cvRound(5 * scale)},
         legend_scale, kBlack);
  }
  return image;
}

std::optional<std::string> WriteEvaluationFiles(const EvaluationReport& report,
                                                const std::filesystem::path& folder) {
  std::error_code error;
  std::filesystem::create_directories(folder, error);
  if (error) return "cannot create " + folder.string() + ": " + error.message();
  const std::filesystem::path csv_file = folder / "evaluation.csv";
  {
    std::ofstream csv(csv_file, std::ios::trunc);
    csv << EvaluationCsv(report);
    csv.close();
    if (!csv) return "cannot write " + csv_file.string();
  }
  const std::filesystem::path png_file = folder / "rmse_vs_range.png";
  bool written = false;
  try {
    written = cv::imwrite(png_file.string(), RenderRmsePlot(report));
  } catch (const cv::Exception& e) {
    return "cannot write " + png_file.string() + ": " + e.what();
  }
  if (!written) return "cannot write " + png_file.string();
  return std::nullopt;
}

}  // namespace rovdepth::app
