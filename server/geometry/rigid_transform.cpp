#include "geometry/rigid_transform.h"

#include <Eigen/SVD>
#include <cassert>
#include <cmath>
#include <sstream>

namespace rovdepth::geometry {

RigidTransform::RigidTransform()
    : rotation_(Eigen::Matrix3d::Identity()), translation_mm_(Eigen::Vector3d::Zero()) {}

RigidTransform::RigidTransform(const Eigen::Matrix3d& rotation,
                               const Eigen::Vector3d& translation_mm)
    : rotation_(rotation), translation_mm_(translation_mm) {
  // allFinite first: Eigen's maxCoeff over a NaN may return a finite entry, which would let a NaN
  // rotation through the orthonormality assertion.
  assert(rotation_.allFinite() && translation_mm_.allFinite());
  assert((rotation_.transpose() * rotation_ - Eigen::Matrix3d::Identity()).cwiseAbs().maxCoeff() <
         1e-6);
  assert(std::abs(rotation_.determinant() - 1.0) < 1e-6);
}

RigidTransform RigidTransform::Translation(const Eigen::Vector3d& translation_mm) {
  return RigidTransform(Eigen::Matrix3d::Identity(), translation_mm);
}

RigidTransform RigidTransform::RotationX(double angle_rad) {
  return RigidTransform(Eigen::AngleAxisd(angle_rad, Eigen::Vector3d::UnitX()).toRotationMatrix(),
                        Eigen::Vector3d::Zero());
}
RigidTransform RigidTransform::RotationY(double angle_rad) {
  return RigidTransform(Eigen::AngleAxisd(angle_rad, Eigen::Vector3d::UnitY()).toRotationMatrix(),
                        Eigen::Vector3d::Zero());
}
RigidTransform RigidTransform::RotationZ(double angle_rad) {
  return RigidTransform(Eigen::AngleAxisd(angle_rad, Eigen::Vector3d::UnitZ()).toRotationMatrix(),
                        Eigen::Vector3d::Zero());
}

RigidTransform RigidTransform::Rotation(const Eigen::Vector3d& axis, double angle_rad) {
  assert(axis.allFinite() && axis.norm() > 0);
  return RigidTransform(Eigen::AngleAxisd(angle_rad, axis.normalized()).toRotationMatrix(),
                        Eigen::Vector3d::Zero());
}

RigidTransform RigidTransform::FromMatrix(const Eigen::Matrix4d& matrix) {
  assert(!WhyNotRigid(matrix, 1e-6));
  return RigidTransform(matrix.topLeftCorner<3, 3>(), matrix.topRightCorner<3, 1>());
}

std::optional<std::string> RigidTransform::WhyNotRigid(const Eigen::Matrix4d& matrix,
                                                       double tolerance) {
  assert(tolerance >= 0);
  if (!matrix.allFinite()) return "it has entries that are not finite numbers";
  std::ostringstream why;
  const Eigen::RowVector4d last_row = matrix.row(3);
  if ((last_row - Eigen::RowVector4d(0, 0, 0, 1)).cwiseAbs().maxCoeff() > 1e-12) {
    why << "its last row is [" << last_row << "], expected [0 0 0 1]";
    return why.str();
  }
  const Eigen::Matrix3d rotation = matrix.topLeftCorner<3, 3>();
  const double det = rotation.determinant();
  if (std::abs(det - 1.0) > tolerance) {
    why << "its rotation has determinant " << det << ", expected 1 (within " << tolerance << ")";
    return why.str();
  }
  const double orthogonality =
      (rotation.transpose() * rotation - Eigen::Matrix3d::Identity()).cwiseAbs().maxCoeff();
  if (orthogonality > tolerance) {
    why << "its rotation is not orthonormal: max |R^T R - I| = " << orthogonality
        << ", expected at most " << tolerance;
    return why.str();
  }
  return std::nullopt;
}

RigidTransform RigidTransform::FromMatrixOrthonormalized(const Eigen::Matrix4d& matrix) {
  const Eigen::Matrix3d rotation = matrix.topLeftCorner<3, 3>();
  // With det > 0, U V^T has det +1; with det <= 0 the nearest orthogonal matrix is a reflection,
  // which no re-orthonormalisation may silently turn into a rotation.
  assert(matrix.allFinite() && rotation.determinant() > 0);
  // The orthonormal matrix nearest in the Frobenius norm is U V^T of the SVD U S V^T.
  Eigen::JacobiSVD<Eigen::Matrix3d> svd(rotation, Eigen::ComputeFullU | Eigen::ComputeFullV);
  const Eigen::Matrix3d nearest = svd.matrixU() * svd.matrixV().transpose();
  return RigidTransform(nearest, matrix.topRightCorner<3, 1>());
}

Eigen::Matrix4d RigidTransform::matrix() const {
  Eigen::Matrix4d m = Eigen::Matrix4d::Identity();
  m.topLeftCorner<3, 3>() = rotation_;
  m.topRightCorner<3, 1>() = translation_mm_;
  return m;
}

RigidTransform RigidTransform::inverse() const {
  const Eigen::Matrix3d rotation_t = rotation_.transpose();
  return RigidTransform(rotation_t, -rotation_t * translation_mm_);
}

RigidTransform RigidTransform::operator*(const RigidTransform& source_from_x) const {
  return RigidTransform(rotation_ * source_from_x.rotation_,
                        rotation_ * source_from_x.translation_mm_ + translation_mm_);
}

bool RigidTransform::IsApprox(const RigidTransform& other, double rotation_tol,
                              double translation_tol_mm) const {
  return (rotation_ - other.rotation_).cwiseAbs().maxCoeff() <= rotation_tol &&
         (translation_mm_ - other.translation_mm_).cwiseAbs().maxCoeff() <= translation_tol_mm;
}

double RigidTransform::RotationAngleToRad(const RigidTransform& other) const {
  // Through the quaternion: 2 atan2(|v|, |w|) keeps full precision near 0, where acos of the trace
  // loses about half the digits.
  const Eigen::Quaterniond relative(Eigen::Matrix3d(rotation_.transpose() * other.rotation_));
  return 2.0 * std::atan2(relative.vec().norm(), std::abs(relative.w()));
}

}  // namespace rovdepth::geometry
