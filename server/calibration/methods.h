#pragma once
// Inside the calibration library: the two methods, each from the corners of the views taking
// part to the cameras, the per-view poses and the standard deviations. Calibrate() (checks,
// outlier views, residuals, Result) is in calibration.cpp.

#include <nlohmann/json.hpp>
#include <variant>

#include "calibration/bundle.h"
#include "calibration/calibration.h"

namespace rovdepth::calibration::internal {

struct Solution {
  Bundle bundle;  // cameras, left poses (one per observed view), right_from_left
  nlohmann::json standard_deviations = nlohmann::json::object();
};

// Progress of one solve, fraction within [from, to] of the whole calibration.
struct ProgressSpan {
  const Options* options = nullptr;
  double from = 0, to = 1;
  void Report(double fraction, const std::string& what) const {
    if (options != nullptr && options->progress)
      options->progress(from + (to - from) * fraction, what);
  }
};

std::variant<Solution, Refusal> SolveZhang(const Observations& observations, cv::Size image_size,
                                           bool stereo, const ProgressSpan& progress);
std::variant<Solution, Refusal> SolveRahmanKrouglicof(const Observations& observations,
                                                      cv::Size image_size, bool stereo,
                                                      const ProgressSpan& progress);

// The standard deviations of one camera keyed as its model's fields.
nlohmann::json CameraSigmas(CameraModel model, const std::vector<double>& sigmas);
nlohmann::json PairSigmas(const std::vector<double>& sigmas);  // rotation_deg, translation_mm

// right_from_left as the mean of the per-view right_pose × inverse(left_pose) (quaternions
// aligned and averaged, translations averaged): the start of a joint stereo solve.
Pose MeanRightFromLeft(const std::vector<Pose>& left, const std::vector<Pose>& right);

}  // namespace rovdepth::calibration::internal
