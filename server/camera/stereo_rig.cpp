#include "camera/stereo_rig.h"

#include <Eigen/Dense>

namespace rovdepth::camera {

namespace {

// OpenCV's distortion of ideal normalised coordinates, and its Jacobian.
Eigen::Vector2d DistortOpenCv(const CameraIntrinsics& c, const Eigen::Vector2d& xy,
                              Eigen::Matrix2d* jacobian) {
  const double x = xy.x(), y = xy.y();
  const double r2 = x * x + y * y;
  const double radial = 1 + r2 * (c.k1 + r2 * (c.k2 + r2 * c.k3));
  const double d_radial = c.k1 + r2 * (2 * c.k2 + 3 * r2 * c.k3);  // d radial / d r²
  if (jacobian != nullptr) {
    const double cross = 2 * x * y * d_radial + 2 * c.p1 * x + 2 * c.p2 * y;
    *jacobian << radial + 2 * x * x * d_radial + 2 * c.p1 * y + 6 * c.p2 * x, cross, cross,
        radial + 2 * y * y * d_radial + 6 * c.p1 * y + 2 * c.p2 * x;
  }
  return {x * radial + 2 * c.p1 * x * y + c.p2 * (r2 + 2 * x * x),
          y * radial + c.p1 * (r2 + 2 * y * y) + 2 * c.p2 * x * y};
}

}  // namespace

std::optional<Eigen::Vector2d> CameraIntrinsics::IdealFromPixel(
    double u, double v, const std::optional<Eigen::Vector2d>& guess) const {
  if (photogrammetric) return photogrammetric->IdealFromPixel(u, v);
  const double yd = (v - cy_px) / fy_px;
  const Eigen::Vector2d target((u - cx_px) / fx_px - skew * yd, yd);
  Eigen::Vector2d xy = guess.value_or(target);
  Eigen::Matrix2d jacobian;
  for (int iteration = 0; iteration < 40; ++iteration) {
    const Eigen::Vector2d residual = DistortOpenCv(*this, xy, &jacobian) - target;
    // A Jacobian that is singular or flips orientation: the polynomial folds back here.
    if (!(jacobian.determinant() > 1e-3)) return std::nullopt;
    if (residual.squaredNorm() < 1e-24) return xy;
    Eigen::Vector2d step = jacobian.inverse() * residual;
    // Damped, so that Newton stays on the branch that starts at the centre.
    if (step.norm() > 0.25) step *= 0.25 / step.norm();
    xy -= step;
    if (!xy.allFinite()) return std::nullopt;
  }
  return std::nullopt;
}

cv::Point2d CameraIntrinsics::Project(const Eigen::Vector3d& point_in_camera) const {
  const double x = point_in_camera.x() / point_in_camera.z();
  const double y = point_in_camera.y() / point_in_camera.z();
  if (photogrammetric) {
    // Newton from the ideal point's own pixel; a point beyond the fold has no pixel, and its
    // ideal pixel is a safe answer for a renderer (it lands outside the image).
    const Eigen::Vector2d ideal(x, y);
    const auto pixel = photogrammetric->PixelFromIdeal(ideal);
    if (pixel) return {pixel->x(), pixel->y()};
    return {photogrammetric->x0_px + photogrammetric->principal_distance_px * x,
            photogrammetric->y0_px + photogrammetric->principal_distance_px * y};
  }
  const double r2 = x * x + y * y;
  const double radial = 1 + r2 * (k1 + r2 * (k2 + r2 * k3));
  const double xd = x * radial + 2 * p1 * x * y + p2 * (r2 + 2 * x * x);
  const double yd = y * radial + p1 * (r2 + 2 * y * y) + 2 * p2 * x * y;
  return {fx_px * (xd + skew * yd) + cx_px, fy_px * yd + cy_px};
}

}  // namespace rovdepth::camera
