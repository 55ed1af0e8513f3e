#pragma once
// Camera and stereo-rig models as OpenCV uses them (pinhole with Brown–Conrady distortion).
//
// Pixel coordinates: origin at the centre of the top-left pixel, u right, v down. A camera frame
// has x right, y down, z forward (OpenCV). The rig's reference is the left camera: the paper's
// frame {C}.

#include <array>
#include <opencv2/core.hpp>
#include <optional>

#include "camera/photogrammetric_model.h"
#include "geometry/rigid_transform.h"

namespace rovdepth::camera {

struct CameraIntrinsics {
  double fx_px = 0, fy_px = 0;  // focal lengths
  double cx_px = 0, cy_px = 0;  // principal point
  double skew = 0;              // K(0,1) = skew * fx: the pixel axes' shear
  // Radial k1 k2 k3 and decentring (tangential) p1 p2, in OpenCV's order k1 k2 p1 p2 k3.
  double k1 = 0, k2 = 0, p1 = 0, p2 = 0, k3 = 0;

  cv::Matx33d CameraMatrix() const {
    return {fx_px, skew * fx_px, cx_px, 0, fy_px, cy_px, 0, 0, 1};
  }
  cv::Mat DistortionCoefficients() const { return (cv::Mat_<double>(1, 5) << k1, k2, p1, p2, k3); }
  // When set, this is the camera's model (a Rahman–Krouglicof calibration, or given so in the
  // config as "model": "photogrammetric") and the OpenCV fields above hold its nearest OpenCV
  // equivalent (camera/model_conversion.h), used only where OpenCV needs a K and distortion
  // coefficients (cv::stereoRectify's choice of the rectified cameras).
  std::optional<PhotogrammetricModel> photogrammetric;

  // Distorted pixel of a point in this camera's frame (z > 0), under the model in force.
  cv::Point2d Project(const Eigen::Vector3d& point_in_camera) const;
  // Ideal normalised coordinates (X/Z, Y/Z) seen by pixel (u, v), under the model in force:
  // closed form for the photogrammetric model, Newton on the distortion for OpenCV's, from
  // `guess` if given (the neighbouring pixel's answer when called for every pixel). nullopt where
  // the model folds over (beyond the lens's image circle).
  std::optional<Eigen::Vector2d> IdealFromPixel(
      double u, double v, const std::optional<Eigen::Vector2d>& guess = std::nullopt) const;
};

struct StereoRig {
  cv::Size image_size;  // both cameras
  CameraIntrinsics left, right;
  geometry::RigidTransform right_from_left;  // p_in_right = right_from_left * p_in_left

  double baseline_mm() const { return right_from_left.translation_mm().norm(); }
};

}  // namespace rovdepth::camera
