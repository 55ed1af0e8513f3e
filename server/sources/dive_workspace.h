#pragma once
// Where the arm works, seen from the left camera: the synthetic dive builds its scene around this,
// so that the tool tip of the simulated arm really reaches the amphora whatever the configured
// arm, camera mount and approach pose are.

#include <Eigen/Core>
#include <optional>
#include <string>

#include "geometry/arm_model.h"
#include "geometry/rigid_transform.h"

namespace rovdepth::sources {

// All in the left camera frame {C} (x right, y down, z forward, mm).
struct DiveWorkspace {
  // The tool tip (origin of the tool frame, eq. 3) at the approach pose.
  Eigen::Vector3d tool_tip_at_approach_in_camera_mm{0, 100, 800};
  // Unit vector along which the tool points at the approach pose (link 5's z axis, the
  // direction of the d_E offset of eq. 3): the amphora lies ahead of the tip along it.
  Eigen::Vector3d tool_axis_at_approach_in_camera{0, 0.5, 0.8660254037844386};
  // Unit vector away from the seabed (against gravity).
  Eigen::Vector3d up_in_camera{0, -0.8660254037844386, -0.5};

  // Why this cannot place a scene (non-finite values, axes not of unit length within 1e-6, tip
  // not 100..5000 mm in front of the camera, tool axis within 10 deg of the up direction), or
  // nullopt.
  std::optional<std::string> Check() const;
};

// The arm hangs below the vehicle: joint 1's axis, the base frame's z, points down. This is a
// choice made for the synthetic dive (the paper does not state it); it only decides where the
// seabed is.
inline const Eigen::Vector3d kSyntheticDiveUpInBase{0, 0, -1};

// The tool axis of eq. (3) at pose q: link 5's z axis (base_from_link4 * link4_from_link5), the
// direction of the tool's d_E offset, in the base frame.
Eigen::Vector3d ToolAxisInBase(const geometry::ArmModel& arm, const geometry::JointVector& q);

// The workspace of the arm at `approach_q` seen from the camera: tool tip and axis by forward
// kinematics (eq. 4) mapped through camera_from_base, and `up_in_base` rotated into {C}.
DiveWorkspace DiveWorkspaceAtPose(const geometry::ArmModel& arm,
                                  const geometry::RigidTransform& base_from_camera,
                                  const geometry::JointVector& approach_q,
                                  const Eigen::Vector3d& up_in_base = kSyntheticDiveUpInBase);

}  // namespace rovdepth::sources
