#pragma once
// Stereo rectification: maps built once per rig and RectificationOptions (cv::stereoRectify +
// initUndistortRectifyMap, or the photogrammetric model's own maps), then each frame is remapped.
// Rectified images keep the input size. A Rectifier is immutable once built: a new alpha means a
// new Rectifier (the pipeline swaps it in at a frame boundary, issue 8), so a frame's
// rectification, Q and R1 always belong together.

#include <optional>
#include <string>

#include <opencv2/core.hpp>

#include "camera/stereo_rig.h"

namespace rovdepth::camera {

struct RectifiedGeometry {
  cv::Size image_size;
  double focal_px = 0;          // of both rectified cameras
  double cx_px = 0, cy_px = 0;  // principal point of the rectified left camera
  double baseline_mm = 0;
  // Q of cv::stereoRectify: [u v d 1] -> homogeneous point in the rectified left frame (mm).
  cv::Matx44d disparity_to_depth;
  // Rotation from the original left camera frame {C} to the rectified left frame (R1). A point
  // from reprojection is in the rectified frame: point_in_camera = R1^T * point_in_rectified.
  cv::Matx33d rectified_from_camera;
};

// How much of the images rectification keeps: cv::stereoRectify's free scaling parameter.
// 0 = zoomed so that only valid pixels remain (the crop), 1 = every source pixel kept (black
// borders), in between proportionally.
struct RectificationOptions {
  double alpha = 0;  // 0 .. 1
  std::optional<std::string> Check() const;
  bool operator==(const RectificationOptions&) const = default;
};

class Rectifier {
 public:
  // Precondition: options.Check() passed. cv::stereoRectify chooses the rectified cameras from
  // the cameras' OpenCV fields (a photogrammetric camera's nearest OpenCV equivalent); the maps
  // of an OpenCV camera are initUndistortRectifyMap's (about 10 ms per camera at 1280x960),
  // those of a photogrammetric camera are built exactly through its model, by Newton per
  // rectified pixel (measured 0.6 s for both cameras at 1280x960 on 2 busy cores, in
  // tests/camera/rectifier_test.cpp): build it off the frame threads.
  explicit Rectifier(const StereoRig& rig, const RectificationOptions& options = {});

  const RectifiedGeometry& geometry() const { return geometry_; }
  const StereoRig& rig() const { return rig_; }
  const RectificationOptions& options() const { return options_; }
  // Precondition: inputs have the rig's image size (callers check and report).
  void Rectify(const cv::Mat& left, const cv::Mat& right, cv::Mat& left_rectified,
               cv::Mat& right_rectified) const;

  // What matching and the overlay need, with the least work: the left image rectified as given
  // (BGR or grey) and in grey, the right one only in grey. A BGR right image is converted to grey
  // before remapping, so only one channel is interpolated. `right_grey_scratch` holds that
  // conversion (reused while the size holds). Outputs must not share buffers with each other.
  void RectifyForMatching(const cv::Mat& left, const cv::Mat& right, cv::Mat& left_rectified,
                          cv::Mat& left_rectified_grey, cv::Mat& right_rectified_grey,
                          cv::Mat& right_grey_scratch) const;

 private:
  StereoRig rig_;
  RectificationOptions options_;
  RectifiedGeometry geometry_;
  cv::Mat left_map_x_, left_map_y_, right_map_x_, right_map_y_;
};

}  // namespace rovdepth::camera
