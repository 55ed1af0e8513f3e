#pragma once
// The nearest-surface distance shown to the pilot in large type.
//
// Definition: the `percentile`-th percentile (default 1 %) of the distances from the tool tip
// of every pixel that has a distance, reported only when at least `min_points` pixels have one.
// A low percentile instead of the minimum so that a handful of stray matches (speckle, marine
// snow) cannot make a surface look closer than it is, while a real surface covering more than
// 1 % of the valid pixels is seen. Distances are to all surfaces in view, whatever their direction
// from the tool (the brush can touch in any direction).

#include <optional>
#include <vector>

#include <opencv2/core.hpp>

#include "depth/depth_options.h"

namespace rovdepth::depth {

struct NearestSurfaceReading {
  std::optional<double> distance_mm;  // nullopt: too few valid points
  int valid_points = 0;
  double valid_fraction = 0;  // of all pixels
};

class NearestSurfaceEstimator {
 public:
  NearestSurfaceReading Compute(const cv::Mat& distance_mm, const NearestSurfaceOptions& options);

 private:
  std::vector<float> valid_;  // reused across frames
};

}  // namespace rovdepth::depth
