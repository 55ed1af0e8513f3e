// Zhang (1999) through OpenCV: cv::calibrateCamera per camera, cv::stereoCalibrate for a pair.

#include <opencv2/calib3d.hpp>

#include "calibration/methods.h"

namespace rovdepth::calibration::internal {
namespace {

struct CameraFit {
  std::vector<double> parameters;  // fx fy cx cy k1 k2 p1 p2 k3
  std::vector<double> sigmas;      // likewise
  std::vector<Pose> poses;
};

// OpenCV's default stop (30 iterations) leaves a strong lens short of the minimum: the dive's
// lens (k1 = -0.28) still moved by tenths of a pixel after it.
const cv::TermCriteria kConverged(cv::TermCriteria::COUNT | cv::TermCriteria::EPS, 200, 1e-12);

std::vector<double> ParametersFromOpenCv(const cv::Mat& camera_matrix, const cv::Mat& distortion) {
  const cv::Matx33d k = camera_matrix;
  std::vector<double> parameters = {k(0, 0), k(1, 1), k(0, 2), k(1, 2)};
  // OpenCV's order is k1 k2 p1 p2 k3 k4 ...: the first five are ours.
  for (int i = 0; i < 5; ++i) parameters.push_back(distortion.at<double>(i));
  return parameters;
}

// cv::calibrateCamera with its default flags (k1 k2 p1 p2 k3, free aspect ratio, no skew).
CameraFit CalibrateOne(const std::vector<std::vector<cv::Point3f>>& objects,
                       const std::vector<std::vector<cv::Point2f>>& corners, cv::Size size) {
  cv::Mat camera_matrix, distortion, intrinsic_sigmas, extrinsic_sigmas, per_view;
  std::vector<cv::Mat> rvecs, tvecs;
  cv::calibrateCamera(objects, corners, size, camera_matrix, distortion, rvecs, tvecs,
                      intrinsic_sigmas, extrinsic_sigmas, per_view, 0, kConverged);
  CameraFit fit;
  fit.parameters = ParametersFromOpenCv(camera_matrix, distortion);
  // The sigmas come in OpenCV's order, fx fy cx cy k1 k2 p1 p2 k3 k4 ...: the first nine are ours.
  for (int i = 0; i < kOpenCvParameterCount; ++i)
    fit.sigmas.push_back(intrinsic_sigmas.at<double>(i));
  for (size_t view = 0; view < rvecs.size(); ++view) {
    fit.poses.push_back(PoseFromRodrigues(cv::Vec3d(rvecs[view]), cv::Vec3d(tvecs[view])));
  }
  return fit;
}

}  // namespace

std::variant<Solution, Refusal> SolveZhang(const Observations& observations, cv::Size image_size,
                                           bool stereo, const ProgressSpan& progress) {
  const std::vector<std::vector<cv::Point3f>> objects(observations.left.size(),
                                                      observations.object);
  Solution solution;
  Bundle& bundle = solution.bundle;
  bundle.model = CameraModel::kOpenCv;
  bundle.stereo = stereo;
  try {
    progress.Report(0, "zhang: calibrating the left camera (cv::calibrateCamera)");
    CameraFit left = CalibrateOne(objects, observations.left, image_size);
    bundle.left = left.parameters;
    bundle.poses = left.poses;
    solution.standard_deviations["left"] = CameraSigmas(bundle.model, left.sigmas);
    if (!stereo) return solution;

    progress.Report(0.4, "zhang: calibrating the right camera (cv::calibrateCamera)");
    CameraFit right = CalibrateOne(objects, observations.right, image_size);
    bundle.right = right.parameters;
    solution.standard_deviations["right"] = CameraSigmas(bundle.model, right.sigmas);

    progress.Report(0.6, "zhang: the pair's pose (cv::stereoCalibrate, intrinsics fixed)");
    cv::Mat k1(IntrinsicsFromParameters(bundle.model, bundle.left, image_size).CameraMatrix());
    cv::Mat d1 =
        IntrinsicsFromParameters(bundle.model, bundle.left, image_size).DistortionCoefficients();
    cv::Mat k2(IntrinsicsFromParameters(bundle.model, bundle.right, image_size).CameraMatrix());
    cv::Mat d2 =
        IntrinsicsFromParameters(bundle.model, bundle.right, image_size).DistortionCoefficients();
    cv::Mat rotation, translation, essential, fundamental, per_view;
    cv::stereoCalibrate(objects, observations.left, observations.right, k1, d1, k2, d2, image_size,
                        rotation, translation, essential, fundamental, per_view,
                        cv::CALIB_FIX_INTRINSIC);
    // Then everything jointly from there: each camera alone leaves errors that depth does not
    // forgive (a vergence or principal-point difference of a few tenths of a pixel is a disparity
    // bias), while the board's one pose per view, seen by both, ties the cameras together.
    progress.Report(0.7, "zhang: both cameras and the pair jointly (cv::stereoCalibrate)");
    cv::stereoCalibrate(objects, observations.left, observations.right, k1, d1, k2, d2, image_size,
                        rotation, translation, essential, fundamental, per_view,
                        cv::CALIB_USE_INTRINSIC_GUESS | cv::CALIB_USE_EXTRINSIC_GUESS, kConverged);
    bundle.left = ParametersFromOpenCv(k1, d1);
    bundle.right = ParametersFromOpenCv(k2, d2);
    cv::Vec3d rvec;
    cv::Rodrigues(rotation, rvec);
    bundle.right_from_left = PoseFromRodrigues(rvec, cv::Vec3d(translation));
  } catch (const cv::Exception& error) {
    return Refusal{std::string("zhang: OpenCV could not calibrate these views: ") + error.what()};
  }

  // OpenCV 4.6 does not return the stereo solve's per-view poses: fit them with the cameras and
  // the pair held at OpenCV's answer, so that the residuals are the stereo solution's.
  progress.Report(0.85, "zhang: the per-view poses of the stereo solution");
  BundleSettings poses_only;
  poses_only.hold_cameras = true;
  poses_only.hold_right_from_left = true;
  const BundleReport fitted = SolveBundle(bundle, observations, poses_only);
  if (!fitted.usable) return Refusal{"zhang: the stereo poses did not converge: " + fitted.message};
  // The standard deviations of the joint solution (evaluated there, nothing moved): both cameras
  // and the pair, replacing the single-camera ones.
  BundleSettings covariance_only;
  covariance_only.max_iterations = 0;
  covariance_only.covariance = true;
  const BundleReport covariance = SolveBundle(bundle, observations, covariance_only);
  if (!covariance.left_sigma.empty() && !covariance.right_sigma.empty()) {
    solution.standard_deviations["left"] = CameraSigmas(bundle.model, covariance.left_sigma);
    solution.standard_deviations["right"] = CameraSigmas(bundle.model, covariance.right_sigma);
  }
  if (!covariance.right_from_left_sigma.empty()) {
    solution.standard_deviations["right_from_left"] = PairSigmas(covariance.right_from_left_sigma);
  }
  progress.Report(1, "zhang: done");
  return solution;
}

}  // namespace rovdepth::calibration::internal
