#pragma once
// Inside the calibration library: the least-squares problem both methods share, on Ceres.
//
// Unknowns: per camera its model's parameters (OpenCV's fx fy cx cy k1 k2 p1 p2 k3, or the
// photogrammetric model's ten, camera/photogrammetric_model.h order), per view the left camera's
// pose camera_from_world as a unit quaternion (ceres::QuaternionManifold) and a translation
// [mm], and for a pair right_from_left likewise. The right camera's pose in a view is
// right_from_left × left pose, so the pair is one rigid body throughout.
//
// Residual of one corner (2 numbers):
//   OpenCV model:     detected pixel − projected pixel (distortion applied forward);
//   photogrammetric:  c × (ideal(detected pixel) − (X/Z, Y/Z)), in the distortion-free plane.

#include <array>
#include <functional>
#include <string>
#include <vector>

#include <opencv2/core.hpp>

#include "camera/stereo_rig.h"
#include "geometry/rigid_transform.h"

namespace rovdepth::calibration::internal {

enum class CameraModel { kOpenCv, kPhotogrammetric };
inline constexpr int kOpenCvParameterCount = 9;  // fx fy cx cy k1 k2 p1 p2 k3
int ParameterCount(CameraModel model);

// A pose in Ceres' quaternion order (w, x, y, z), translation in mm: p_target = R(q) p + t.
struct Pose {
  std::array<double, 4> q{1, 0, 0, 0};
  std::array<double, 3> t{0, 0, 0};
};
Pose PoseFromTransform(const geometry::RigidTransform& transform);
geometry::RigidTransform TransformFromPose(const Pose& pose);
Pose PoseFromRodrigues(const cv::Vec3d& rvec, const cv::Vec3d& tvec_mm);

// The corners of the views taking part, Board::ObjectPoints order (right empty for mono).
struct Observations {
  std::vector<cv::Point3f> object;
  std::vector<std::vector<cv::Point2f>> left, right;
};

struct Bundle {
  CameraModel model = CameraModel::kOpenCv;
  bool stereo = false;
  std::vector<double> left, right;  // ParameterCount(model) each (right unused for mono)
  std::vector<Pose> poses;          // left camera_from_world, one per observed view
  Pose right_from_left;
};

struct BundleSettings {
  bool hold_cameras = false;          // camera parameters constant
  bool hold_distortion = false;       // only the linear part free: c x0 y0 / fx fy cx cy
  bool hold_right_from_left = false;  // stereo: the pair's pose constant
  double huber_px = 0;                // 0: plain least squares
  int max_iterations = 200;           // 0: evaluate only (e.g. for the covariance)
  bool covariance = false;            // standard deviations of the free camera and pair blocks
  std::function<void(int iteration, double cost)> on_iteration;
};

struct BundleReport {
  bool usable = false;  // Ceres finished with a usable solution
  std::string message;  // Ceres' own words when not
  int iterations = 0;
  double sum_squares = 0;  // of the plain (unrobustified) residuals at the solution
  int residual_count = 0;
  // Standard deviations (empty unless asked for and computable): per camera in parameter order;
  // the pair as a rotation vector [deg] then translation [mm].
  std::vector<double> left_sigma, right_sigma, right_from_left_sigma;
};

BundleReport SolveBundle(Bundle& bundle, const Observations& observations,
                         const BundleSettings& settings);

// The cameras as the rig holds them: OpenCV's fields, or the photogrammetric model with its
// OpenCV fields set to the exact linear part (LinearOpenCvEquivalent).
camera::CameraIntrinsics IntrinsicsFromParameters(CameraModel model,
                                                  const std::vector<double>& parameters);
// fx = c/(1+b1), fy = c, skew = −b2, cx = x0, cy = y0, no distortion: exact for the model's
// linear part (derivation in rahman_krouglicof.cpp). To be replaced by
// camera::OpenCvFromPhotogrammetric (camera/model_conversion.h) when it lands.
camera::CameraIntrinsics LinearOpenCvEquivalent(const camera::PhotogrammetricModel& model);

// The residuals of one camera's corners in the IMAGE (detected − reprojected, px) and, for the
// photogrammetric model, in the ideal plane (× c). `camera_from_world` is that camera's pose.
struct CornerResiduals {
  std::vector<cv::Point2f> image;
  double image_sum_squares = 0;  // of |residual|², over the corners
  double ideal_sum_squares = 0;  // photogrammetric only
};
CornerResiduals ResidualsOf(CameraModel model, const std::vector<double>& parameters,
                            const geometry::RigidTransform& camera_from_world,
                            const std::vector<cv::Point3f>& object,
                            const std::vector<cv::Point2f>& corners);

// A pose of the board in one camera from its corners and fixed camera parameters (solvePnP on
// the model's ideal points; a start for SolveBundle).
Pose InitialPose(CameraModel model, const std::vector<double>& parameters,
                 const std::vector<cv::Point3f>& object, const std::vector<cv::Point2f>& corners);

}  // namespace rovdepth::calibration::internal
