#include "geometry/camera_chain.h"

#include <cassert>
#include <cmath>
#include <sstream>

namespace rovdepth::geometry {

RigidTransform HousingFromCamera(const RigidTransform& camera_from_world,
                                 const RigidTransform& tracker_from_housing,
                                 const RigidTransform& tracker_from_world) {
  // housing <- tracker <- world <- camera: the tracker relates the housing to the target (eq. 6-8),
  // the calibration relates the target to the camera (eq. 9).
  return tracker_from_housing.inverse() * tracker_from_world * camera_from_world.inverse();
}

RigidTransform BaseFromCamera(const RigidTransform& base_from_housing,
                              const RigidTransform& housing_from_camera) {
  return base_from_housing * housing_from_camera;
}

std::optional<std::string> MeasuredTransformOptions::Check() const {
  // Written so that NaN fails too.
  if (rigid_tolerance > 0 && rigid_tolerance <= 0.1) return std::nullopt;
  std::ostringstream why;
  why << "rigid_tolerance = " << rigid_tolerance << " is outside (0, 0.1]";
  return why.str();
}

MeasuredTransform AcceptMeasuredTransform(std::string_view name, const Eigen::Matrix4d& matrix,
                                          const MeasuredTransformOptions& options) {
  assert(!options.Check());
  MeasuredTransform result;
  if (auto why = RigidTransform::WhyNotRigid(matrix, options.rigid_tolerance)) {
    result.error = std::string(name) + " is not rigid: " + *why;
    return result;
  }
  if (!RigidTransform::WhyNotRigid(matrix, kExactlyRigidTolerance)) {
    result.transform = RigidTransform::FromMatrix(matrix);
    return result;
  }
  result.transform = RigidTransform::FromMatrixOrthonormalized(matrix);
  result.reorthonormalized = true;
  result.max_rotation_change =
      (result.transform->rotation() - matrix.topLeftCorner<3, 3>()).cwiseAbs().maxCoeff();
  return result;
}

CameraChainSolution SolveCameraChain(const CameraChainMeasurements& measurements,
                                     const MeasuredTransformOptions& options) {
  assert(!options.Check());
  CameraChainSolution solution;
  auto accept = [&](std::string_view name, const Eigen::Matrix4d& matrix) {
    MeasuredTransform measured = AcceptMeasuredTransform(name, matrix, options);
    if (!measured.error.empty()) {
      solution.errors.push_back(measured.error);
    } else if (measured.reorthonormalized) {
      std::ostringstream note;
      note << name << " was re-orthonormalised (largest rotation entry change "
           << measured.max_rotation_change << ")";
      solution.notes.push_back(note.str());
    }
    return measured.transform;
  };
  const auto base_from_housing = accept("base_from_housing", measurements.base_from_housing);
  const auto camera_from_world = accept("camera_from_world", measurements.camera_from_world);
  const auto tracker_from_housing =
      accept("tracker_from_housing", measurements.tracker_from_housing);
  const auto tracker_from_world = accept("tracker_from_world", measurements.tracker_from_world);
  if (!solution.errors.empty()) return solution;

  solution.housing_from_camera =
      HousingFromCamera(*camera_from_world, *tracker_from_housing, *tracker_from_world);
  solution.base_from_camera = BaseFromCamera(*base_from_housing, *solution.housing_from_camera);
  return solution;
}

}  // namespace rovdepth::geometry
