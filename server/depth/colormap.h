#pragma once
// The distance colour map: red (near) -> yellow -> green -> cyan -> blue (far), linear between
// a min and a max distance. The stops are the ones in shared/colormap.json (the page's legend
// reads that file; a test checks that both agree).

#include <array>
#include <cstdint>

#include <opencv2/core.hpp>

namespace rovdepth::depth {

struct ColourStop {
  double position;  // 0 = near (min distance), 1 = far (max distance)
  std::array<uint8_t, 3> rgb;
};
inline constexpr std::array<ColourStop, 5> kDistanceColourStops{{{0.0, {255, 0, 0}},
                                                                 {0.25, {255, 255, 0}},
                                                                 {0.5, {0, 255, 0}},
                                                                 {0.75, {0, 255, 255}},
                                                                 {1.0, {0, 0, 255}}}};

class DistanceColormap {
 public:
  static constexpr int kLevels = 1024;
  DistanceColormap(double min_distance_mm, double max_distance_mm);

  double min_distance_mm() const { return min_mm_; }
  double max_distance_mm() const { return max_mm_; }
  // Colour of a distance, BGR (OpenCV order); clamps outside [min, max].
  cv::Vec3b BgrOf(double distance_mm) const { return lut_[Level(distance_mm)]; }
  // Precondition: 0 <= level < kLevels.
  cv::Vec3b BgrOfLevel(int level) const { return lut_[level]; }
  int Level(double distance_mm) const {
    const double t = (distance_mm - min_mm_) * scale_;
    return t <= 0 ? 0 : (t >= kLevels - 1 ? kLevels - 1 : static_cast<int>(t + 0.5));
  }

 private:
  double min_mm_, max_mm_, scale_;
  std::array<cv::Vec3b, kLevels> lut_;
};

}  // namespace rovdepth::depth
