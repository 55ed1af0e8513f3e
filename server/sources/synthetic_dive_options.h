#pragma once
// Settings of the built-in synthetic dive (renderer and simulated arm). The camera rig itself
// comes from the config's rig section: the renderer images exactly that calibration.

#include <array>
#include <cstdint>
#include <numbers>
#include <optional>
#include <string>

#include "geometry/arm_model.h"

namespace rovdepth::sources {

inline constexpr double kRadiansPerDegree = std::numbers::pi / 180;

struct SyntheticDiveOptions {
  double fps = 10;              // frame pacing of Grab()
  uint32_t seed = 1;            // scene layout, texture and noise
  double noise_sigma_dn = 2.0;  // Gaussian sensor noise per frame [8-bit digital numbers]
  double haze = 0.6;            // 0 = clear water, 1 = very turbid
  bool marine_snow = true;      // bright specks drifting in the water column

  // Gap between the tool tip and the amphora's surface at the arm's approach pose [mm].
  double approach_clearance_mm = 30;
  // Rays end here: nothing farther is rendered (water colour) or has ground truth [mm].
  double max_range_mm = 4000;
  // Texture samples per pixel along each axis (anti-aliasing of the fine texture; 1 = none).
  int texture_samples_per_axis = 2;
  int render_threads = 2;        // threads for the one-off render at construction
  int marine_snow_specks = 600;  // specks in the water volume around the view (if marine_snow)
  double vignetting = 0.3;       // relative brightness loss at the image corners, 0 .. 0.9

  // Why these settings are unusable (naming the field, its value and the allowed range), or
  // nullopt. The ranges are shared/config.schema.json's (/$defs/source_synthetic), held equal to
  // this Check() by config/parameter_registry_test.
  std::optional<std::string> Check() const;
  bool operator==(const SyntheticDiveOptions&) const = default;
};

// The simulated arm's scripted dive: a raised-cosine blend from the retracted pose to the
// approach pose and back, once per period, plus a small sway that vanishes at the approach pose.
struct SimulatedArmOptions {
  double rate_hz = 50;    // joint sample rate
  int encoder_bits = 14;  // absolute encoders: q quantised to 2*pi / 2^bits
  double period_s = 40;   // one approach to the amphora and back

  // Joint values q1..q5 [rad] at the approach (tool near the amphora) and retracted poses.
  geometry::JointVector approach_q_rad = {-5 * kRadiansPerDegree, 50 * kRadiansPerDegree,
                                          40 * kRadiansPerDegree, 170 * kRadiansPerDegree,
                                          80 * kRadiansPerDegree};
  geometry::JointVector retracted_q_rad = {-5 * kRadiansPerDegree, -5 * kRadiansPerDegree,
                                           2 * kRadiansPerDegree, 170 * kRadiansPerDegree,
                                           40 * kRadiansPerDegree};
  // Peak sway per joint [rad], scaled by the distance (in blend) from the approach pose.
  geometry::JointVector sway_amplitude_rad = {4 * kRadiansPerDegree, 0, 0, 5 * kRadiansPerDegree,
                                              3 * kRadiansPerDegree};
  int sway_cycles_per_period = 3;  // whole sway cycles per period (keeps q periodic)

  // Why these settings are unusable, or nullopt: rate_hz 0 < r <= 1000; encoder_bits 1..32;
  // period_s 0 < p <= 86400; pose and sway values finite, |q| <= 2 pi; sway amplitudes >= 0;
  // sway_cycles_per_period 0..100.
  std::optional<std::string> Check() const;
  // Why the trajectory would leave the arm's joint limits, or nullopt. Every pose of the
  // trajectory lies between the approach pose and the retracted pose +- the sway, so those
  // must lie inside the limits with a margin of one encoder step (quantisation rounds to the
  // nearest step). Precondition: Check() passed.
  std::optional<std::string> CheckAgainst(const geometry::ArmParameters& arm) const;
};

}  // namespace rovdepth::sources
