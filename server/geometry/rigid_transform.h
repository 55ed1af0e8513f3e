#pragma once
// Rigid transforms in 3D.
//
// Convention (stated once, used everywhere): a transform is named `target_from_source` and maps
// points, p_in_target = target_from_source * p_in_source. Composition reads right to left:
// tool_from_camera = tool_from_base * base_from_camera. Translations are millimetres, angles
// radians; degrees appear only where people type them (config files, UI).

#include <Eigen/Core>
#include <Eigen/Geometry>
#include <optional>
#include <string>

namespace rovdepth::geometry {

class RigidTransform {
 public:
  // Identity.
  RigidTransform();
  // Precondition: `rotation` is orthonormal with det +1 (asserted to 1e-6).
  RigidTransform(const Eigen::Matrix3d& rotation, const Eigen::Vector3d& translation_mm);

  static RigidTransform Identity() { return RigidTransform(); }
  static RigidTransform Translation(const Eigen::Vector3d& translation_mm);
  static RigidTransform RotationX(double angle_rad);
  static RigidTransform RotationY(double angle_rad);
  static RigidTransform RotationZ(double angle_rad);
  // Rotation by `angle_rad` about `axis` (any non-zero length; normalised here), right-handed.
  static RigidTransform Rotation(const Eigen::Vector3d& axis, double angle_rad);
  // Precondition: `matrix` passes WhyNotRigid(matrix, 1e-6).
  static RigidTransform FromMatrix(const Eigen::Matrix4d& matrix);

  // Why a matrix is not rigid, or nullopt when its upper-left 3x3 block is orthonormal with
  // det +1 within `tolerance` (max abs entry of R^T R - I, and |det - 1|) and its last row is
  // 0 0 0 1 (to 1e-12: printed matrices have it exactly). The message starts with "it"/"its" so
  // that callers can prefix the matrix's name: "tracker_from_world is not rigid: its ...".
  // Precondition: tolerance >= 0.
  static std::optional<std::string> WhyNotRigid(const Eigen::Matrix4d& matrix, double tolerance);
  // Nearest rigid transform (rotation re-orthonormalised by SVD, det forced to +1 only if it
  // already was positive). Precondition: WhyNotRigid(matrix, loose tolerance) passed.
  static RigidTransform FromMatrixOrthonormalized(const Eigen::Matrix4d& matrix);

  const Eigen::Matrix3d& rotation() const { return rotation_; }
  const Eigen::Vector3d& translation_mm() const { return translation_mm_; }
  Eigen::Matrix4d matrix() const;

  RigidTransform inverse() const;
  RigidTransform operator*(const RigidTransform& source_from_x) const;
  Eigen::Vector3d operator*(const Eigen::Vector3d& point_in_source) const {
    return rotation_ * point_in_source + translation_mm_;
  }

  // Entry-wise comparison: max |R - R_other| <= rotation_tol and max |t - t_other| <=
  // translation_tol_mm. False when anything is NaN.
  bool IsApprox(const RigidTransform& other, double rotation_tol, double translation_tol_mm) const;
  // Angle of the rotation that takes this rotation onto `other`'s, in [0, pi] (accurate also for
  // tiny angles, unlike acos of the trace).
  double RotationAngleToRad(const RigidTransform& other) const;

 private:
  Eigen::Matrix3d rotation_;
  Eigen::Vector3d translation_mm_;
};

}  // namespace rovdepth::geometry
