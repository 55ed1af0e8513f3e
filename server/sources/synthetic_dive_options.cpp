#include "sources/synthetic_dive_options.h"

#include <cmath>
#include <sstream>

#include "sources/option_checks.h"

namespace rovdepth::sources {
namespace {

std::optional<std::string> WhyBadPose(const char* field, const geometry::JointVector& q) {
  for (int i = 0; i < geometry::kArmJointCount; ++i) {
    if (!std::isfinite(q[i]) || std::abs(q[i]) > 2 * std::numbers::pi) {
      std::ostringstream why;
      why << field << "[" << i << "] = " << q[i]
          << " rad is outside [-2 pi, 2 pi] rad (a value in degrees?)";
      return why.str();
    }
  }
  return std::nullopt;
}

}  // namespace

std::optional<std::string> SyntheticDiveOptions::Check() const {
  if (auto why = WhyOutside("fps", fps, 0.0, 120.0, " Hz", true)) return why;
  if (auto why = WhyOutside("noise_sigma_dn", noise_sigma_dn, 0.0, 64.0, " DN")) return why;
  if (auto why = WhyOutside("haze", haze, 0.0, 1.0, "")) return why;
  if (auto why = WhyOutside("approach_clearance_mm", approach_clearance_mm, 1.0, 500.0, " mm")) {
    return why;
  }
  if (auto why = WhyOutside("max_range_mm", max_range_mm, 500.0, 50000.0, " mm")) return why;
  if (auto why = WhyOutside("texture_samples_per_axis", texture_samples_per_axis, 1, 4, "")) {
    return why;
  }
  if (auto why = WhyOutside("render_threads", render_threads, 1, 64, "")) return why;
  if (auto why = WhyOutside("marine_snow_specks", marine_snow_specks, 0, 20000, "")) return why;
  if (auto why = WhyOutside("vignetting", vignetting, 0.0, 0.9, "")) return why;
  return std::nullopt;
}

std::optional<std::string> SimulatedArmOptions::Check() const {
  if (auto why = WhyOutside("rate_hz", rate_hz, 0.0, 1000.0, " Hz", true)) return why;
  if (auto why = WhyOutside("encoder_bits", encoder_bits, 1, 32, " bits")) return why;
  if (auto why = WhyOutside("period_s", period_s, 0.0, 86400.0, " s", true)) return why;
  if (auto why = WhyBadPose("approach_q_rad", approach_q_rad)) return why;
  if (auto why = WhyBadPose("retracted_q_rad", retracted_q_rad)) return why;
  if (auto why = WhyBadPose("sway_amplitude_rad", sway_amplitude_rad)) return why;
  for (int i = 0; i < geometry::kArmJointCount; ++i) {
    if (sway_amplitude_rad[i] < 0) {
      std::ostringstream why;
      why << "sway_amplitude_rad[" << i << "] = " << sway_amplitude_rad[i]
          << " rad is negative, expected >= 0 rad";
      return why.str();
    }
  }
  if (auto why = WhyOutside("sway_cycles_per_period", sway_cycles_per_period, 0, 100, "")) {
    return why;
  }
  return std::nullopt;
}

std::optional<std::string> SimulatedArmOptions::CheckAgainst(
    const geometry::ArmParameters& arm) const {
  const double step = 2 * std::numbers::pi / std::ldexp(1.0, encoder_bits);
  auto why_outside = [&](const char* what, int joint, double q) -> std::optional<std::string> {
    const geometry::JointLimit& limit = arm.limits[joint];
    if (q >= limit.min_rad + step && q <= limit.max_rad - step) return std::nullopt;
    std::ostringstream why;
    why << what << " of joint q" << joint + 1 << " = " << q / kRadiansPerDegree
        << " deg is not inside its limits [" << limit.min_rad / kRadiansPerDegree << ", "
        << limit.max_rad / kRadiansPerDegree << "] deg by one encoder step ("
        << step / kRadiansPerDegree << " deg)";
    return why.str();
  };
  for (int i = 0; i < geometry::kArmJointCount; ++i) {
    if (auto why = why_outside("approach_q_rad", i, approach_q_rad[i])) return why;
    if (auto why = why_outside("retracted_q_rad - sway_amplitude_rad", i,
                               retracted_q_rad[i] - sway_amplitude_rad[i])) {
      return why;
    }
    if (auto why = why_outside("retracted_q_rad + sway_amplitude_rad", i,
                               retracted_q_rad[i] + sway_amplitude_rad[i])) {
      return why;
    }
  }
  return std::nullopt;
}

}  // namespace rovdepth::sources
