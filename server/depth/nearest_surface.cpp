#include "depth/nearest_surface.h"

#include <algorithm>
#include <cmath>

namespace rovdepth::depth {

NearestSurfaceReading NearestSurfaceEstimator::Compute(const cv::Mat& distance_mm,
                                                       const NearestSurfaceOptions& options) {
  CV_Assert(distance_mm.type() == CV_32FC1);
  valid_.clear();
  valid_.reserve(distance_mm.total());
  for (int v = 0; v < distance_mm.rows; ++v) {
    const float* row = distance_mm.ptr<float>(v);
    for (int u = 0; u < distance_mm.cols; ++u)
      if (row[u] >= 0) valid_.push_back(row[u]);
  }
  NearestSurfaceReading reading;
  reading.valid_points = static_cast<int>(valid_.size());
  reading.valid_fraction =
      distance_mm.total() ? static_cast<double>(valid_.size()) / distance_mm.total() : 0.0;
  if (reading.valid_points < options.min_points || reading.valid_points < options.closest_pixels)
    return reading;
  const size_t rank = static_cast<size_t>(options.closest_pixels - 1);
  std::nth_element(valid_.begin(), valid_.begin() + rank, valid_.end());
  reading.distance_mm = valid_[rank];
  return reading;
}

}  // namespace rovdepth::depth
