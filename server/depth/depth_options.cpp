#include "depth/depth_options.h"

#include <sstream>

namespace rovdepth::depth {

std::string_view Name(ColormapKind kind) {
  switch (kind) {
    case ColormapKind::kColourBlindSafe:
      return "colour-blind-safe";
    case ColormapKind::kRainbow:
      break;
  }
  return "rainbow";
}

std::optional<ColormapKind> ColormapKindFromName(std::string_view name) {
  for (ColormapKind kind : {ColormapKind::kRainbow, ColormapKind::kColourBlindSafe})
    if (Name(kind) == name) return kind;
  return std::nullopt;
}

std::optional<std::string> OverlayOptions::Check() const {
  std::ostringstream why;
  if (!(min_distance_mm >= 0 && min_distance_mm < 100000))
    why << "overlay.min_distance_mm = " << min_distance_mm << " is outside 0 .. 100000 (below)";
  else if (!(max_distance_mm > min_distance_mm && max_distance_mm <= 100000))
    why << "overlay.max_distance_mm = " << max_distance_mm
        << " must be above min_distance_mm = " << min_distance_mm << " and at most 100000";
  else if (!(alpha >= 0 && alpha <= 1))
    why << "overlay.alpha = " << alpha << " is outside 0 .. 1";
  else
    return std::nullopt;
  return why.str();
}

std::optional<std::string> NearestSurfaceOptions::Check() const {
  std::ostringstream why;
  if (closest_pixels < 1 || closest_pixels > 1000000)
    why << "nearest_surface.closest_pixels = " << closest_pixels << " is outside 1 .. 1000000";
  else if (min_points < 1 || min_points > 10000000)
    why << "nearest_surface.min_points = " << min_points << " is outside 1 .. 10000000";
  else if (!(alarm_distance_mm >= 0 && alarm_distance_mm <= 5000))
    why << "nearest_surface.alarm_distance_mm = " << alarm_distance_mm
        << " is outside 0 .. 5000 (0 = no alarm)";
  else
    return std::nullopt;
  return why.str();
}

}  // namespace rovdepth::depth
