#include "camera/rectifier.h"

#include <cassert>
#include <opencv2/calib3d.hpp>
#include <opencv2/core/utility.hpp>
#include <opencv2/imgproc.hpp>

namespace rovdepth::camera {
namespace {

// Where a rectified camera's maps send nothing: outside any source image, so BORDER_CONSTANT
// paints it black, as initUndistortRectifyMap's maps do beyond the lens.
constexpr float kNoSourcePixel = -1e5f;

// The remap tables of one camera under its photogrammetric model, exactly: each rectified pixel's
// ray (through the rectified camera `new_camera` and back by `rectified_from_camera`), to the
// pixel the model says sees it. Newton starts from the previous pixel's answer along the row.
void PhotogrammetricRectifyMaps(const PhotogrammetricModel& model,
                                const cv::Matx33d& rectified_from_camera,
                                const cv::Matx33d& new_camera, cv::Size size, cv::Mat& map1,
                                cv::Mat& map2) {
  cv::Mat map_x(size, CV_32FC1), map_y(size, CV_32FC1);
  // Camera ray of rectified pixel (u, v) = camera_from_pixel * (u, v, 1).
  const cv::Matx33d camera_from_pixel = rectified_from_camera.t() * new_camera.inv();
  cv::parallel_for_(cv::Range(0, size.height), [&](const cv::Range& rows) {
    for (int v = rows.start; v < rows.end; ++v) {
      auto* xs = map_x.ptr<float>(v);
      auto* ys = map_y.ptr<float>(v);
      std::optional<Eigen::Vector2d> previous;
      for (int u = 0; u < size.width; ++u) {
        const cv::Vec3d ray = camera_from_pixel * cv::Vec3d(u, v, 1);
        std::optional<Eigen::Vector2d> pixel;
        if (ray[2] > 0) {
          const Eigen::Vector2d ideal(ray[0] / ray[2], ray[1] / ray[2]);
          if (previous) pixel = model.PixelFromIdeal(ideal, *previous);
          if (!pixel) pixel = model.PixelFromIdeal(ideal);
        }
        previous = pixel;
        xs[u] = pixel ? static_cast<float>(pixel->x()) : kNoSourcePixel;
        ys[u] = pixel ? static_cast<float>(pixel->y()) : kNoSourcePixel;
      }
    }
  });
  cv::convertMaps(map_x, map_y, map1, map2, CV_16SC2);
}

void RectifyMaps(const CameraIntrinsics& camera, const cv::Mat& rectified_from_camera,
                 const cv::Mat& projection, cv::Size size, cv::Mat& map1, cv::Mat& map2) {
  if (camera.photogrammetric) {
    PhotogrammetricRectifyMaps(*camera.photogrammetric, cv::Matx33d(rectified_from_camera),
                               cv::Matx33d(projection(cv::Rect(0, 0, 3, 3))), size, map1, map2);
  } else {
    cv::initUndistortRectifyMap(camera.CameraMatrix(), camera.DistortionCoefficients(),
                                rectified_from_camera, projection, size, CV_16SC2, map1, map2);
  }
}

}  // namespace

std::optional<std::string> RectificationOptions::Check() const {
  if (alpha >= 0 && alpha <= 1) return std::nullopt;
  return "rectification.alpha = " + std::to_string(alpha) + " is outside 0 .. 1";
}

Rectifier::Rectifier(const StereoRig& rig, const RectificationOptions& options)
    : rig_(rig), options_(options) {
  assert(!options.Check());
  const Eigen::Matrix3d& rotation = rig.right_from_left.rotation();
  const Eigen::Vector3d& translation = rig.right_from_left.translation_mm();
  cv::Matx33d r;
  for (int i = 0; i < 3; ++i)
    for (int j = 0; j < 3; ++j) r(i, j) = rotation(i, j);
  cv::Vec3d t(translation.x(), translation.y(), translation.z());
  cv::Mat r1, r2, p1, p2, q;
  cv::stereoRectify(rig.left.CameraMatrix(), rig.left.DistortionCoefficients(),
                    rig.right.CameraMatrix(), rig.right.DistortionCoefficients(), rig.image_size, r,
                    t, r1, r2, p1, p2, q, cv::CALIB_ZERO_DISPARITY, options.alpha, rig.image_size);
  // A photogrammetric camera's OpenCV fields hold its nearest OpenCV equivalent: good enough to
  // choose the rectified cameras above, while its maps below follow its own model exactly.
  RectifyMaps(rig.left, r1, p1, rig.image_size, left_map_x_, left_map_y_);
  RectifyMaps(rig.right, r2, p2, rig.image_size, right_map_x_, right_map_y_);
  geometry_.image_size = rig.image_size;
  geometry_.focal_px = p1.at<double>(0, 0);
  geometry_.cx_px = p1.at<double>(0, 2);
  geometry_.cy_px = p1.at<double>(1, 2);
  geometry_.baseline_mm = rig.baseline_mm();
  geometry_.disparity_to_depth = cv::Matx44d(q);
  geometry_.rectified_from_camera = cv::Matx33d(r1);
}

void Rectifier::Rectify(const cv::Mat& left, const cv::Mat& right, cv::Mat& left_rectified,
                        cv::Mat& right_rectified) const {
  assert(left.size() == rig_.image_size && right.size() == rig_.image_size);
  cv::remap(left, left_rectified, left_map_x_, left_map_y_, cv::INTER_LINEAR, cv::BORDER_CONSTANT);
  cv::remap(right, right_rectified, right_map_x_, right_map_y_, cv::INTER_LINEAR,
            cv::BORDER_CONSTANT);
}

void Rectifier::RectifyForMatching(const cv::Mat& left, const cv::Mat& right,
                                   cv::Mat& left_rectified, cv::Mat& left_rectified_grey,
                                   cv::Mat& right_rectified_grey,
                                   cv::Mat& right_grey_scratch) const {
  assert(left.size() == rig_.image_size && right.size() == rig_.image_size);
  cv::remap(left, left_rectified, left_map_x_, left_map_y_, cv::INTER_LINEAR, cv::BORDER_CONSTANT);
  if (left_rectified.channels() == 3)
    cv::cvtColor(left_rectified, left_rectified_grey, cv::COLOR_BGR2GRAY);
  else
    left_rectified.copyTo(left_rectified_grey);
  const cv::Mat* right_grey = &right;
  if (right.channels() == 3) {
    cv::cvtColor(right, right_grey_scratch, cv::COLOR_BGR2GRAY);
    right_grey = &right_grey_scratch;
  }
  cv::remap(*right_grey, right_rectified_grey, right_map_x_, right_map_y_, cv::INTER_LINEAR,
            cv::BORDER_CONSTANT);
}

}  // namespace rovdepth::camera
