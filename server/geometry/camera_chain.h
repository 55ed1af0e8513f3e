#pragma once
// The camera-to-arm chain of the paper's section 5, eq. (5)-(9).
//
// Frames:
//   base     {0}   the arm base, where forward kinematics (eq. 1-4) starts
//   housing  {C'}  the camera housing, carrying the optical tracker's markers
//   camera   {C}   the left camera's perspective centre (OpenCV axes)
//   world    {W}   the calibration target
//   tracker  {op}  the optical tracker (measuring system)
//
// Measured:
//   base_from_housing     ⁰T_C′   the housing on the arm (mechanical survey / tracker)
//   camera_from_world     ᶜT_W    the exterior orientation of the target, from calibration
//   tracker_from_housing  ᵒᵖT_C′  the tracker sees the housing markers
//   tracker_from_world    ᵒᵖT_W   the tracker sees the target markers
//
// The target is one physical frame seen two ways, so both routes from {C} to {op} agree:
//   tracker_from_housing * housing_from_camera = tracker_from_world * world_from_camera
// Solving for the unknown mount of the camera in its housing (eq. 6-9):
//   housing_from_camera = inverse(tracker_from_housing) * tracker_from_world
//                         * inverse(camera_from_world)
// and the camera in the arm base (eq. 5):
//   base_from_camera = base_from_housing * housing_from_camera

#include <Eigen/Core>
#include <optional>
#include <string>
#include <string_view>
#include <vector>

#include "geometry/rigid_transform.h"

namespace rovdepth::geometry {

// Eq. (6)-(9). Inputs are rigid transforms (already checked).
RigidTransform HousingFromCamera(const RigidTransform& camera_from_world,
                                 const RigidTransform& tracker_from_housing,
                                 const RigidTransform& tracker_from_world);

// Eq. (5).
RigidTransform BaseFromCamera(const RigidTransform& base_from_housing,
                              const RigidTransform& housing_from_camera);

// Matrices printed with 4 decimals are orthonormal to about 2e-4; the paper's base_from_housing
// has det 1.00006. 1e-3 accepts those and still refuses anything visibly wrong (det 1.03).
inline constexpr double kPrintedMatrixTolerance = 1e-3;
// Below this a matrix is used exactly as given (no re-orthonormalisation, nothing reported).
inline constexpr double kExactlyRigidTolerance = 1e-9;

struct MeasuredTransformOptions {
  double rigid_tolerance = kPrintedMatrixTolerance;  // see WhyNotRigid; in (0, 0.1]
  std::optional<std::string> Check() const;
};

// A measured 4x4 matrix accepted as a rigid transform, or why it was refused.
struct MeasuredTransform {
  std::optional<RigidTransform> transform;  // set when accepted
  // Why refused, naming the matrix ("tracker_from_world is not rigid: its rotation has ...").
  std::string error;
  // True when the matrix was rigid only within the tolerance and its rotation was replaced by
  // the nearest orthonormal one (SVD); the caller should say so.
  bool reorthonormalized = false;
  double max_rotation_change = 0;  // largest |entry| change that re-orthonormalisation made
};

// Checks `matrix` with WhyNotRigid(options.rigid_tolerance) and re-orthonormalises it when it is
// rigid only within that tolerance (not within kExactlyRigidTolerance).
// Precondition: options.Check() passed.
MeasuredTransform AcceptMeasuredTransform(std::string_view name, const Eigen::Matrix4d& matrix,
                                          const MeasuredTransformOptions& options = {});

// The four measurements of section 5, as matrices exactly as measured or printed.
struct CameraChainMeasurements {
  Eigen::Matrix4d base_from_housing = Eigen::Matrix4d::Identity();
  Eigen::Matrix4d camera_from_world = Eigen::Matrix4d::Identity();
  Eigen::Matrix4d tracker_from_housing = Eigen::Matrix4d::Identity();
  Eigen::Matrix4d tracker_from_world = Eigen::Matrix4d::Identity();
};

struct CameraChainSolution {
  // Both set when every measurement was accepted, neither otherwise.
  std::optional<RigidTransform> housing_from_camera;
  std::optional<RigidTransform> base_from_camera;
  // One message per refused matrix, each naming it; empty on success.
  std::vector<std::string> errors;
  // One message per re-orthonormalised matrix, naming it and the largest change made.
  std::vector<std::string> notes;
};

// Checks all four measurements (reporting every bad one, not just the first) and evaluates
// eq. (5)-(9). Precondition: options.Check() passed.
CameraChainSolution SolveCameraChain(const CameraChainMeasurements& measurements,
                                     const MeasuredTransformOptions& options = {});

}  // namespace rovdepth::geometry
