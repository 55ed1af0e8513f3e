#pragma once
// Forward kinematics of the CoMAS arm (re-engineered Hydro-Lek HLK-43000), after the paper's
// eq. (1)-(4):
//   base_from_link4 = prod_{i=1..4} DH_i(q_i)          standard DH: Rz(theta) Dz(d) Dx(a) Rx(alpha)
//   link4_from_link5 = Dz(b) Ry(delta) Dz(c/2) Ry(-delta) Ry(-phi) Ry(q5)   four-bar tilt, eq. (2)
//   link5_from_tool  = Dz(d_E) Dx(a_E) Ry(90 deg)                            tool, eq. (3)
//   base_from_tool   = base_from_link4 * link4_from_link5 * link5_from_tool  eq. (4)
// Millimetres and radians. Joint values outside their limits are reported, never clamped.

#include <array>
#include <optional>
#include <string>
#include <vector>

#include "geometry/rigid_transform.h"

namespace rovdepth::geometry {

inline constexpr int kArmJointCount = 5;
using JointVector = std::array<double, kArmJointCount>;  // q1..q5, radians

// One standard Denavit–Hartenberg row: theta = q + theta_offset_rad.
struct DhLink {
  double theta_offset_rad = 0;
  double d_mm = 0;
  double a_mm = 0;
  double alpha_rad = 0;
  RigidTransform Transform(double q_rad) const;  // link{i-1}_from_link{i}
};

struct JointLimit {
  double min_rad = 0;
  double max_rad = 0;
  bool Contains(double q_rad) const { return q_rad >= min_rad && q_rad <= max_rad; }
};

// Parameters of the four-bar tilt mechanism of joint 5 (eq. 2).
struct FourBarParameters {
  double b_mm = 0;
  double delta_rad = 0;
  double c_mm = 0;
  double phi_rad = 0;
};

// Tool (brush) offsets of eq. (3).
struct ToolParameters {
  double d_e_mm = 0;
  double a_e_mm = 0;
};

struct ArmParameters {
  std::array<DhLink, 4> dh;
  FourBarParameters four_bar;
  ToolParameters tool;
  std::array<JointLimit, kArmJointCount> limits;
  // Why these parameters cannot describe an arm (non-finite values, min > max), or nullopt.
  std::optional<std::string> Check() const;
};

// The frames of the kinematic chain, base to tool, as the telemetry names them:
//   base    {B} itself (identity)
//   link1 .. link4   base_from_link{i} = prod_{k<=i} DH_k(q_k)                   eq. (1)
//   tilt_b  base_from_link4 * Dz(b) Ry(delta): the four-bar's lower pivot            eq. (2)
//   tilt_c  tilt_b * Dz(c/2) Ry(-delta): half way along the coupler, untilted       eq. (2)
//   link5   tilt_c * Ry(-phi) Ry(q5) (= base_from_link4 * Link4FromLink5(q5))       eq. (2)
//   tool    link5 * Link5FromTool() (= BaseFromTool(q))                            eq. (3), (4)
// Consecutive origins are the segments a drawing of the arm joins.
inline constexpr int kArmChainFrameCount = 9;
inline constexpr std::array<const char*, kArmChainFrameCount> kArmChainFrameNames = {
    "base", "link1", "link2", "link3", "link4", "tilt_b", "tilt_c", "link5", "tool"};
struct ArmChainFrame {
  const char* name;  // one of kArmChainFrameNames
  RigidTransform base_from_frame;
};
using ArmChain = std::array<ArmChainFrame, kArmChainFrameCount>;  // base to tool

class ArmModel {
 public:
  explicit ArmModel(const ArmParameters& parameters);  // precondition: parameters.Check() passed

  const ArmParameters& parameters() const { return parameters_; }

  RigidTransform BaseFromLink4(const JointVector& q) const;  // eq. (1)
  RigidTransform Link4FromLink5(double q5_rad) const;        // eq. (2)
  RigidTransform Link5FromTool() const;                      // eq. (3)
  RigidTransform BaseFromTool(const JointVector& q) const;   // eq. (4)
  // base_from_frame of every frame of the chain at `q`, in kArmChainFrameNames order.
  ArmChain BaseFromChainFrames(const JointVector& q) const;

  // Indices (0-based) of joints outside their limits; empty when all are inside.
  std::vector<int> JointsOutsideLimits(const JointVector& q) const;

 private:
  ArmParameters parameters_;
};

}  // namespace rovdepth::geometry
