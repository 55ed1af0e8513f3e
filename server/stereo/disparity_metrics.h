#pragma once
// Accuracy of an estimated disparity map against ground truth, the way the ELAS paper (Geiger,
// Roser, Urtasun, ACCV 2010) and libelas' own evaluation report it: errors are measured only
// where the matcher gave a disparity, and density says how much of the ground truth it covered.

#include <cstdint>
#include <optional>
#include <string>

#include <opencv2/core.hpp>

namespace rovdepth::stereo {

struct DisparityMetrics {
  int64_t ground_truth_pixels = 0;  // valid GT inside the mask
  int64_t estimated_pixels = 0;     // of those, the ones the matcher gave a disparity
  double bad1_percent = 0;          // share of estimated pixels with |d - d_gt| > 1 px [%]
  double bad2_percent = 0;          // share of estimated pixels with |d - d_gt| > 2 px [%]
  double mae_px = 0;                // mean |d - d_gt| over estimated pixels [px]
  double density_percent = 0;       // estimated_pixels / ground_truth_pixels [%]
};

// estimate, ground_truth: CV_32FC1 disparity maps of one size (stereo/disparity.h: invalid < 0).
// mask: empty (evaluate everywhere) or CV_8UC1 of that size, non-zero = evaluate. Returns why
// the inputs cannot be compared, or nullopt and fills `metrics`. Without ground-truth pixels in
// the mask all figures are 0.
std::optional<std::string> EvaluateDisparity(const cv::Mat& estimate, const cv::Mat& ground_truth,
                                             const cv::Mat& mask, DisparityMetrics& metrics);

}  // namespace rovdepth::stereo
