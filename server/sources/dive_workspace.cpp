#include "sources/dive_workspace.h"

#include <cmath>
#include <numbers>
#include <sstream>

namespace rovdepth::sources {
namespace {

std::string Format(const Eigen::Vector3d& v) {
  std::ostringstream out;
  out << "(" << v.x() << ", " << v.y() << ", " << v.z() << ")";
  return out.str();
}

std::optional<std::string> WhyNotUnit(const char* field, const Eigen::Vector3d& v) {
  if (!v.allFinite() || std::abs(v.norm() - 1) > 1e-6) {
    return std::string(field) + " = " + Format(v) + " is not a unit vector (length " +
           std::to_string(v.norm()) + ", expected 1 within 1e-6)";
  }
  return std::nullopt;
}

}  // namespace

std::optional<std::string> DiveWorkspace::Check() const {
  const Eigen::Vector3d& tip = tool_tip_at_approach_in_camera_mm;
  if (!tip.allFinite() || tip.z() < 100 || tip.z() > 5000) {
    return "tool_tip_at_approach_in_camera_mm = " + Format(tip) +
           " mm is not 100..5000 mm in front of the camera (z)";
  }
  if (auto why = WhyNotUnit("tool_axis_at_approach_in_camera", tool_axis_at_approach_in_camera)) {
    return why;
  }
  if (auto why = WhyNotUnit("up_in_camera", up_in_camera)) return why;
  const double cos_angle = std::abs(tool_axis_at_approach_in_camera.dot(up_in_camera));
  if (cos_angle > std::cos(10 * std::numbers::pi / 180)) {
    return "tool_axis_at_approach_in_camera " + Format(tool_axis_at_approach_in_camera) +
           " is within 10 deg of up_in_camera " + Format(up_in_camera) +
           ": the amphora's orientation (across the tool) is undefined";
  }
  return std::nullopt;
}

Eigen::Vector3d ToolAxisInBase(const geometry::ArmModel& arm, const geometry::JointVector& q) {
  return (arm.BaseFromLink4(q) * arm.Link4FromLink5(q[4])).rotation().col(2);
}

DiveWorkspace DiveWorkspaceAtPose(const geometry::ArmModel& arm,
                                  const geometry::RigidTransform& base_from_camera,
                                  const geometry::JointVector& approach_q,
                                  const Eigen::Vector3d& up_in_base) {
  const geometry::RigidTransform camera_from_base = base_from_camera.inverse();
  DiveWorkspace workspace;
  workspace.tool_tip_at_approach_in_camera_mm =
      camera_from_base * arm.BaseFromTool(approach_q).translation_mm();
  workspace.tool_axis_at_approach_in_camera =
      (camera_from_base.rotation() * ToolAxisInBase(arm, approach_q)).normalized();
  workspace.up_in_camera = (camera_from_base.rotation() * up_in_base).normalized();
  return workspace;
}

}  // namespace rovdepth::sources
