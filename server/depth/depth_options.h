#pragma once
// Settings of the distance overlay and of the nearest-surface readout.

#include <optional>
#include <string>

namespace rovdepth::depth {

struct OverlayOptions {
  double min_distance_mm = 100;   // red at and below
  double max_distance_mm = 1500;  // blue at and above
  double alpha = 0.55;            // weight of the colour over the image, 0 .. 1
  int jpeg_quality = 80;          // 1 .. 100
  std::optional<std::string> Check() const;
};

// The nearest-surface distance shown to the pilot: the `percentile`-th percentile of the
// distances from the tool tip of all valid points, computed only when at least `min_points`
// are valid (else no reading). A low percentile rather than the minimum, so that a few stray
// pixels cannot make the scene look closer than it is.
struct NearestSurfaceOptions {
  double percentile = 1.0;  // 0 .. 50 [%]
  int min_points = 500;
  std::optional<std::string> Check() const;
};

}  // namespace rovdepth::depth
