#include "camera/stereo_rig.h"

namespace rovdepth::camera {

cv::Point2d CameraIntrinsics::Project(const Eigen::Vector3d& point_in_camera) const {
  const double x = point_in_camera.x() / point_in_camera.z();
  const double y = point_in_camera.y() / point_in_camera.z();
  const double r2 = x * x + y * y;
  const double radial = 1 + r2 * (k1 + r2 * (k2 + r2 * k3));
  const double xd = x * radial + 2 * p1 * x * y + p2 * (r2 + 2 * x * x);
  const double yd = y * radial + p1 * (r2 + 2 * y * y) + 2 * p2 * x * y;
  return {fx_px * (xd + skew * yd) + cx_px, fy_px * yd + cy_px};
}

}  // namespace rovdepth::camera
