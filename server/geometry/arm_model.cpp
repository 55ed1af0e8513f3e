#include "geometry/arm_model.h"

#include <cassert>
#include <cmath>
#include <numbers>
#include <sstream>

namespace rovdepth::geometry {
namespace {

// Angles beyond one full turn are almost certainly degrees typed into a radian field.
constexpr double kMaxAngleMagnitudeRad = 2 * std::numbers::pi;

RigidTransform TranslationX(double mm) { return RigidTransform::Translation({mm, 0, 0}); }
RigidTransform TranslationZ(double mm) { return RigidTransform::Translation({0, 0, mm}); }

std::optional<std::string> WhyBadLength(const std::string& field, double value_mm) {
  if (std::isfinite(value_mm)) return std::nullopt;
  std::ostringstream why;
  why << field << " = " << value_mm << " mm is not a finite number";
  return why.str();
}

std::optional<std::string> WhyBadAngle(const std::string& field, double value_rad) {
  if (std::isfinite(value_rad) && std::abs(value_rad) <= kMaxAngleMagnitudeRad) {
    return std::nullopt;
  }
  std::ostringstream why;
  why << field << " = " << value_rad << " rad is outside [-2 pi, 2 pi] rad (a value in degrees?)";
  return why.str();
}

}  // namespace

// Standard DH (paper Table 1): link{i-1}_from_link{i} = Rz(theta) Dz(d) Dx(a) Rx(alpha).
RigidTransform DhLink::Transform(double q_rad) const {
  return RigidTransform::RotationZ(q_rad + theta_offset_rad) * TranslationZ(d_mm) *
         TranslationX(a_mm) * RigidTransform::RotationX(alpha_rad);
}

std::optional<std::string> ArmParameters::Check() const {
  for (size_t i = 0; i < dh.size(); ++i) {
    const std::string row = "dh[" + std::to_string(i) + "]";
    if (auto why = WhyBadAngle(row + ".theta_offset_rad", dh[i].theta_offset_rad)) return why;
    if (auto why = WhyBadLength(row + ".d_mm", dh[i].d_mm)) return why;
    if (auto why = WhyBadLength(row + ".a_mm", dh[i].a_mm)) return why;
    if (auto why = WhyBadAngle(row + ".alpha_rad", dh[i].alpha_rad)) return why;
  }
  if (auto why = WhyBadLength("four_bar.b_mm", four_bar.b_mm)) return why;
  if (auto why = WhyBadAngle("four_bar.delta_rad", four_bar.delta_rad)) return why;
  if (auto why = WhyBadLength("four_bar.c_mm", four_bar.c_mm)) return why;
  if (auto why = WhyBadAngle("four_bar.phi_rad", four_bar.phi_rad)) return why;
  if (auto why = WhyBadLength("tool.d_e_mm", tool.d_e_mm)) return why;
  if (auto why = WhyBadLength("tool.a_e_mm", tool.a_e_mm)) return why;
  for (size_t i = 0; i < limits.size(); ++i) {
    const std::string joint = "limits[" + std::to_string(i) + "]";
    if (auto why = WhyBadAngle(joint + ".min_rad", limits[i].min_rad)) return why;
    if (auto why = WhyBadAngle(joint + ".max_rad", limits[i].max_rad)) return why;
    if (limits[i].min_rad > limits[i].max_rad) {
      std::ostringstream why;
      why << joint << ".min_rad = " << limits[i].min_rad << " rad is greater than " << joint
          << ".max_rad = " << limits[i].max_rad << " rad";
      return why.str();
    }
  }
  return std::nullopt;
}

ArmModel::ArmModel(const ArmParameters& parameters) : parameters_(parameters) {
  assert(!parameters_.Check());
}

// Eq. (1): the product of the four DH links of Table 1.
RigidTransform ArmModel::BaseFromLink4(const JointVector& q) const {
  RigidTransform base_from_link;
  for (size_t i = 0; i < parameters_.dh.size(); ++i) {
    base_from_link = base_from_link * parameters_.dh[i].Transform(q[i]);
  }
  return base_from_link;
}

// Eq. (2): the four-bar tilt. The coupler of length c is crossed at half length, tilted by delta;
// the fixed offset phi and the joint value q5 then rotate about the same y axis.
RigidTransform ArmModel::Link4FromLink5(double q5_rad) const {
  const FourBarParameters& bar = parameters_.four_bar;
  return TranslationZ(bar.b_mm) * RigidTransform::RotationY(bar.delta_rad) *
         TranslationZ(bar.c_mm / 2) * RigidTransform::RotationY(-bar.delta_rad) *
         RigidTransform::RotationY(-bar.phi_rad) * RigidTransform::RotationY(q5_rad);
}

// Eq. (3): the tool (brush) frame.
RigidTransform ArmModel::Link5FromTool() const {
  const ToolParameters& tool = parameters_.tool;
  return TranslationZ(tool.d_e_mm) * TranslationX(tool.a_e_mm) *
         RigidTransform::RotationY(std::numbers::pi / 2);
}

// Eq. (4).
RigidTransform ArmModel::BaseFromTool(const JointVector& q) const {
  return BaseFromLink4(q) * Link4FromLink5(q[4]) * Link5FromTool();
}

// The partial products of eq. (1), (2) and (3), factor by factor as written there.
ArmChain ArmModel::BaseFromChainFrames(const JointVector& q) const {
  const FourBarParameters& bar = parameters_.four_bar;
  std::array<RigidTransform, kArmChainFrameCount> t;
  for (size_t i = 0; i < parameters_.dh.size(); ++i)
    t[i + 1] = t[i] * parameters_.dh[i].Transform(q[i]);
  t[5] = t[4] * TranslationZ(bar.b_mm) * RigidTransform::RotationY(bar.delta_rad);
  t[6] = t[5] * TranslationZ(bar.c_mm / 2) * RigidTransform::RotationY(-bar.delta_rad);
  t[7] = t[6] * RigidTransform::RotationY(-bar.phi_rad) * RigidTransform::RotationY(q[4]);
  t[8] = t[7] * Link5FromTool();
  ArmChain chain;
  for (int i = 0; i < kArmChainFrameCount; ++i) chain[i] = {kArmChainFrameNames[i], t[i]};
  return chain;
}

std::vector<int> ArmModel::JointsOutsideLimits(const JointVector& q) const {
  std::vector<int> outside;
  for (int i = 0; i < kArmJointCount; ++i) {
    // Contains() is false for NaN, so an unknown joint value is reported too.
    if (!parameters_.limits[i].Contains(q[i])) outside.push_back(i);
  }
  return outside;
}

}  // namespace rovdepth::geometry
