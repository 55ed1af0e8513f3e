#pragma once
// Settings of the distance overlay and of the nearest-surface readout. Their ranges, units and
// defaults are declared once in config/parameter_registry.cpp (and shared/config.schema.json);
// config/parameter_registry_test holds every Check() here equal to them.

#include <optional>
#include <string>
#include <string_view>

namespace rovdepth::depth {

// The colour maps of the overlay (shared/colormap.json holds their stops): the original red ->
// yellow -> green -> cyan -> blue, and one that people with any colour-vision deficiency read in
// order (its lightness rises monotonically from near to far).
enum class ColormapKind { kRainbow, kColourBlindSafe };
// The names in config files, the REST documents and shared/colormap.json's "maps":
// "rainbow", "colour-blind-safe".
std::string_view Name(ColormapKind kind);
std::optional<ColormapKind> ColormapKindFromName(std::string_view name);

struct OverlayOptions {
  double min_distance_mm = 100;   // red at and below
  double max_distance_mm = 1500;  // blue at and above
  double alpha = 0.55;            // weight of the colour over the image, 0 .. 1
  ColormapKind colormap = ColormapKind::kRainbow;
  std::optional<std::string> Check() const;
  bool operator==(const OverlayOptions&) const = default;
};

// The nearest-surface distance shown to the pilot (see depth/nearest_surface.h): the distance
// that at least `closest_pixels` pixels reach, shown only when at least `min_points` pixels have
// a distance at all. Below `alarm_distance_mm` the dashboard sounds the proximity alarm (the
// server only carries the threshold the pilot set; 0 turns the alarm off).
struct NearestSurfaceOptions {
  int closest_pixels = 200;  // pixels a surface must cover to count (a 14x14 px patch)
  int min_points = 500;
  double alarm_distance_mm = 50;  // 0 .. 5000, 0 = no alarm
  std::optional<std::string> Check() const;
  bool operator==(const NearestSurfaceOptions&) const = default;
};

}  // namespace rovdepth::depth
