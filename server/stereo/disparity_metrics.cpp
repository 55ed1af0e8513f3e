#include "stereo/disparity_metrics.h"

#include <cmath>

#include "stereo/disparity.h"

namespace rovdepth::stereo {
namespace {

std::string Describe(const cv::Mat& m) {
  if (m.empty()) return "empty";
  return cv::typeToString(m.type()) + " " + std::to_string(m.cols) + "x" + std::to_string(m.rows);
}

}  // namespace

std::optional<std::string> EvaluateDisparity(const cv::Mat& estimate, const cv::Mat& ground_truth,
                                             const cv::Mat& mask, DisparityMetrics& metrics) {
  if (estimate.type() != CV_32FC1 || estimate.empty()) {
    return "estimated disparity is " + Describe(estimate) + ", expected CV_32FC1";
  }
  if (ground_truth.type() != CV_32FC1 || ground_truth.empty()) {
    return "ground-truth disparity is " + Describe(ground_truth) + ", expected CV_32FC1";
  }
  if (estimate.size() != ground_truth.size()) {
    return "estimated disparity is " + Describe(estimate) + " but the ground truth is " +
           Describe(ground_truth) + ": sizes differ";
  }
  if (!mask.empty() && (mask.type() != CV_8UC1 || mask.size() != ground_truth.size())) {
    return "mask is " + Describe(mask) + ", expected CV_8UC1 " + std::to_string(ground_truth.cols) +
           "x" + std::to_string(ground_truth.rows);
  }
  int64_t ground_truth_pixels = 0, estimated_pixels = 0, bad1 = 0, bad2 = 0;
  double abs_error_sum = 0;
  for (int v = 0; v < ground_truth.rows; ++v) {
    const float* gt = ground_truth.ptr<float>(v);
    const float* est = estimate.ptr<float>(v);
    const uint8_t* evaluate = mask.empty() ? nullptr : mask.ptr<uint8_t>(v);
    for (int u = 0; u < ground_truth.cols; ++u) {
      if (evaluate != nullptr && evaluate[u] == 0) continue;
      if (!IsValidDisparity(gt[u]) || !std::isfinite(gt[u])) continue;
      ++ground_truth_pixels;
      if (!IsValidDisparity(est[u]) || !std::isfinite(est[u])) continue;
      ++estimated_pixels;
      const double error = std::abs(static_cast<double>(est[u]) - gt[u]);
      abs_error_sum += error;
      bad1 += error > 1.0;
      bad2 += error > 2.0;
    }
  }
  DisparityMetrics result;
  result.ground_truth_pixels = ground_truth_pixels;
  result.estimated_pixels = estimated_pixels;
  if (estimated_pixels > 0) {
    const double n = static_cast<double>(estimated_pixels);
    result.bad1_percent = 100.0 * static_cast<double>(bad1) / n;
    result.bad2_percent = 100.0 * static_cast<double>(bad2) / n;
    result.mae_px = abs_error_sum / n;
  }
  if (ground_truth_pixels > 0) {
    result.density_percent =
        100.0 * static_cast<double>(estimated_pixels) / static_cast<double>(ground_truth_pixels);
  }
  metrics = result;
  return std::nullopt;
}

}  // namespace rovdepth::stereo
