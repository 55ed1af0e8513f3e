#pragma once
// Settings of the built-in synthetic dive (renderer and simulated arm). The camera rig itself
// comes from the config's rig section: the renderer images exactly that calibration.

#include <cstdint>
#include <optional>
#include <string>

namespace rovdepth::sources {

struct SyntheticDiveOptions {
  double fps = 10;               // frame pacing of Grab()
  uint32_t seed = 1;             // scene layout, texture and noise
  double noise_sigma_dn = 2.0;   // Gaussian sensor noise per frame [8-bit digital numbers]
  double haze = 0.6;             // 0 = clear water, 1 = very turbid
  bool marine_snow = true;       // bright specks drifting in the water column
  std::optional<std::string> Check() const;
};

struct SimulatedArmOptions {
  double rate_hz = 50;     // joint sample rate
  int encoder_bits = 14;   // absolute encoders: q quantised to 2*pi / 2^bits
  double period_s = 40;    // one approach to the amphora and back
  std::optional<std::string> Check() const;
};

}  // namespace rovdepth::sources
