#include "depth/colormap.h"

#include <algorithm>
#include <cassert>
#include <cmath>

namespace rovdepth::depth {

DistanceColormap::DistanceColormap(double min_distance_mm, double max_distance_mm)
    : min_mm_(min_distance_mm),
      max_mm_(max_distance_mm),
      scale_((kLevels - 1) / (max_distance_mm - min_distance_mm)) {
  assert(max_distance_mm > min_distance_mm);
  for (int level = 0; level < kLevels; ++level) {
    const double t = static_cast<double>(level) / (kLevels - 1);
    size_t upper = 1;
    while (upper + 1 < kDistanceColourStops.size() && kDistanceColourStops[upper].position < t)
      ++upper;
    const ColourStop& a = kDistanceColourStops[upper - 1];
    const ColourStop& b = kDistanceColourStops[upper];
    const double w = std::clamp((t - a.position) / (b.position - a.position), 0.0, 1.0);
    cv::Vec3b bgr;
    for (int c = 0; c < 3; ++c) {
      const double value = a.rgb[c] + w * (b.rgb[c] - a.rgb[c]);
      bgr[2 - c] = static_cast<uint8_t>(std::lround(value));
    }
    lut_[level] = bgr;
  }
}

}  // namespace rovdepth::depth
