#include "camera/model_conversion.h"

#include <Eigen/Dense>
#include <cmath>
#include <vector>

namespace rovdepth::camera {
namespace {

constexpr int kGridStepPx = 8;

// The image circle, as the synthetic dive draws it: where the lens still resolves, i.e. a
// pixel spans at most 20 times the angle it spans at the centre in any direction. Beyond it
// a strongly distorting polynomial is about to fold back and the two models cannot agree.
constexpr double kMinRelativeMagnification = 0.05;

// d pixel / d ideal of `project` (ideal normalised point -> pixel) at `ideal`, by central
// differences.
template <class Project>
Eigen::Matrix2d PixelFromIdealJacobian(const Project& project, const Eigen::Vector2d& ideal) {
  constexpr double kStep = 1e-6;
  Eigen::Matrix2d jacobian;
  for (int axis = 0; axis < 2; ++axis) {
    Eigen::Vector2d plus = ideal, minus = ideal;
    plus(axis) += kStep;
    minus(axis) -= kStep;
    jacobian.col(axis) = (project(plus) - project(minus)) / (2 * kStep);
  }
  return jacobian;
}

double SmallestSingularValue(const Eigen::Matrix2d& m) {
  return Eigen::JacobiSVD<Eigen::Matrix2d>(m).singularValues()(1);
}

// Pixel centres every kGridStepPx across the image, both edges included.
std::vector<Eigen::Vector2d> ImageGrid(cv::Size image) {
  std::vector<Eigen::Vector2d> grid;
  const auto axis = [](int pixels) {
    std::vector<double> values;
    for (int i = 0; i < pixels - 1; i += kGridStepPx) values.push_back(i);
    values.push_back(pixels - 1);
    return values;
  };
  const std::vector<double> us = axis(image.width), vs = axis(image.height);
  grid.reserve(us.size() * vs.size());
  for (double v : vs)
    for (double u : us) grid.emplace_back(u, v);
  return grid;
}

// Accumulates pixel disagreements into a report.
struct ErrorTally {
  double max_px = 0, sum_squares = 0;
  int count = 0;
  void Add(double error_px) {
    max_px = std::max(max_px, error_px);
    sum_squares += error_px * error_px;
    ++count;
  }
  void Into(ConversionReport& report) const {
    report.max_px = max_px;
    report.rms_px = count > 0 ? std::sqrt(sum_squares / count) : 0;
  }
};

CameraIntrinsics LinearOpenCv(const PhotogrammetricModel& m) {
  CameraIntrinsics camera;
  camera.fx_px = m.principal_distance_px / (1 + m.b1);
  camera.fy_px = m.principal_distance_px;
  camera.skew = -m.b2;
  camera.cx_px = m.x0_px;
  camera.cy_px = m.y0_px;
  return camera;
}

}  // namespace

CameraIntrinsics OpenCvFromPhotogrammetric(const PhotogrammetricModel& model, cv::Size image,
                                           ConversionReport* report) {
  CameraIntrinsics camera = LinearOpenCv(model);
  // With the linear part fixed, OpenCV's distorted normalised point of pixel (u, v) is exact:
  // yd = (v − cy)/fy, xd = (u − cx)/fx − skew·yd. The model gives the ideal point of the same
  // pixel; OpenCV's distortion maps ideal → distorted, linearly in k1 k2 p1 p2 k3. Each row is
  // multiplied by K's upper 2×2, so the residuals are in pixels.
  std::vector<Eigen::Vector2d> ideals, distorted, pixels;
  const std::vector<Eigen::Vector2d> grid = ImageGrid(image);
  for (const Eigen::Vector2d& pixel : grid) {
    // Inside the image circle: the model resolves here (the inverse of d ideal / d pixel).
    Eigen::Matrix2d ideal_from_pixel;
    const Eigen::Vector2d ideal = model.IdealFromPixel(pixel.x(), pixel.y(), ideal_from_pixel);
    if (!(ideal_from_pixel.determinant() > 0)) continue;
    if (SmallestSingularValue(ideal_from_pixel.inverse()) <
        kMinRelativeMagnification * model.principal_distance_px) {
      continue;
    }
    const double yd = (pixel.y() - camera.cy_px) / camera.fy_px;
    distorted.emplace_back((pixel.x() - camera.cx_px) / camera.fx_px - camera.skew * yd, yd);
    ideals.push_back(ideal);
    pixels.push_back(pixel);
  }
  const int n = static_cast<int>(ideals.size());
  Eigen::MatrixXd a(2 * n, 5);
  Eigen::VectorXd b(2 * n);
  for (int i = 0; i < n; ++i) {
    const double x = ideals[i].x(), y = ideals[i].y();
    const double r2 = x * x + y * y;
    // Columns k1 k2 p1 p2 k3 of (xd − x, yd − y).
    const Eigen::Matrix<double, 1, 5> row_x(x * r2, x * r2 * r2, 2 * x * y, r2 + 2 * x * x,
                                            x * r2 * r2 * r2);
    const Eigen::Matrix<double, 1, 5> row_y(y * r2, y * r2 * r2, r2 + 2 * y * y, 2 * x * y,
                                            y * r2 * r2 * r2);
    const Eigen::Vector2d target = distorted[i] - ideals[i];
    a.row(2 * i) = camera.fx_px * (row_x + camera.skew * row_y);
    a.row(2 * i + 1) = camera.fy_px * row_y;
    b(2 * i) = camera.fx_px * (target.x() + camera.skew * target.y());
    b(2 * i + 1) = camera.fy_px * target.y();
  }
  if (n > 0) {
    const Eigen::VectorXd k = a.colPivHouseholderQr().solve(b);
    camera.k1 = k(0);
    camera.k2 = k(1);
    camera.p1 = k(2);
    camera.p2 = k(3);
    camera.k3 = k(4);
  }
  if (report != nullptr) {
    ErrorTally tally;
    for (int i = 0; i < n; ++i) {
      const cv::Point2d projected =
          camera.Project(Eigen::Vector3d(ideals[i].x(), ideals[i].y(), 1));
      tally.Add(std::hypot(projected.x - pixels[i].x(), projected.y - pixels[i].y()));
    }
    tally.Into(*report);
    report->inside_circle_fraction = static_cast<double>(n) / static_cast<double>(grid.size());
    report->lost.clear();
    if (model.b1 != 0 || model.b2 != 0) {
      report->lost =
          "affinity b1 and shear b2 become fx/fy and skew applied after OpenCV's distortion "
          "(exact without distortion, approximate with it); ";
    }
    report->lost +=
        "the Fraser correction (measured to ideal) is fitted by OpenCV's distortion polynomial "
        "(ideal to distorted), approximate";
  }
  return camera;
}

PhotogrammetricModel PhotogrammetricFromOpenCv(const CameraIntrinsics& camera, cv::Size image,
                                               ConversionReport* report) {
  CameraIntrinsics opencv = camera;
  opencv.photogrammetric.reset();
  PhotogrammetricModel model;
  model.principal_distance_px = opencv.fy_px;
  model.x0_px = opencv.cx_px;
  model.y0_px = opencv.cy_px;
  model.b1 = opencv.fy_px / opencv.fx_px - 1;
  model.b2 = -opencv.skew;
  const double c = model.principal_distance_px;
  const auto project_opencv = [&opencv](const Eigen::Vector2d& ideal) {
    const cv::Point2d pixel = opencv.Project(Eigen::Vector3d(ideal.x(), ideal.y(), 1));
    return Eigen::Vector2d(pixel.x, pixel.y);
  };
  // The ideal point of each pixel under OpenCV (Newton, from the neighbour's answer along the
  // row); the Fraser correction without b1, b2 is linear in K1 K2 K3 P1 P2. An error in ideal
  // coordinates is worth d pixel / d ideal pixels there: each pair of rows is weighted by that
  // Jacobian (of OpenCV's projection, by central differences), so that the fit minimises pixel
  // errors to first order and the steep rim of a wide-angle lens, where a tiny pixel step spans
  // a large ideal one, does not dominate it.
  std::vector<Eigen::Vector2d> ideals, measured, pixels;
  std::vector<Eigen::Matrix2d> pixel_from_ideal;
  std::optional<Eigen::Vector2d> guess;
  double previous_v = -1;
  const std::vector<Eigen::Vector2d> grid = ImageGrid(image);
  for (const Eigen::Vector2d& pixel : grid) {
    if (pixel.y() != previous_v) guess.reset();
    previous_v = pixel.y();
    const auto ideal = opencv.IdealFromPixel(pixel.x(), pixel.y(), guess);
    guess = ideal;
    if (!ideal) continue;
    const Eigen::Matrix2d jacobian = PixelFromIdealJacobian(project_opencv, *ideal);
    if (SmallestSingularValue(jacobian) < kMinRelativeMagnification * c) continue;
    ideals.push_back(*ideal);
    measured.emplace_back((pixel.x() - model.x0_px) / c, (pixel.y() - model.y0_px) / c);
    pixels.push_back(pixel);
    pixel_from_ideal.push_back(jacobian);
  }
  const int n = static_cast<int>(ideals.size());
  Eigen::MatrixXd a(2 * n, 5);
  Eigen::VectorXd b(2 * n);
  for (int i = 0; i < n; ++i) {
    const double x = measured[i].x(), y = measured[i].y();
    const double r2 = x * x + y * y;
    // Columns K1 K2 K3 P1 P2 of the correction minus its linear part.
    Eigen::Matrix<double, 2, 5> rows;
    rows << x * r2, x * r2 * r2, x * r2 * r2 * r2, r2 + 2 * x * x, 2 * x * y,  //
        y * r2, y * r2 * r2, y * r2 * r2 * r2, 2 * x * y, r2 + 2 * y * y;
    const Eigen::Vector2d target(ideals[i].x() - ((1 + model.b1) * x + model.b2 * y),
                                 ideals[i].y() - y);
    a.middleRows<2>(2 * i) = pixel_from_ideal[i] * rows;
    b.segment<2>(2 * i) = pixel_from_ideal[i] * target;
  }
  if (n > 0) {
    const Eigen::VectorXd k = a.colPivHouseholderQr().solve(b);
    model.k1 = k(0);
    model.k2 = k(1);
    model.k3 = k(2);
    model.p1 = k(3);
    model.p2 = k(4);
  }
  if (report != nullptr) {
    ErrorTally tally;
    int without_pixel = 0;
    for (int i = 0; i < n; ++i) {
      const auto projected = model.PixelFromIdeal(ideals[i], pixels[i]);
      if (!projected) {
        ++without_pixel;
        continue;
      }
      tally.Add((*projected - pixels[i]).norm());
    }
    tally.Into(*report);
    report->inside_circle_fraction = static_cast<double>(n) / static_cast<double>(grid.size());
    report->lost =
        "OpenCV's distortion (ideal to distorted) is fitted by the Fraser correction (measured "
        "to ideal), approximate";
    if (without_pixel > 0) {
      report->lost += "; " + std::to_string(without_pixel) + " of " + std::to_string(n) +
                      " grid points have no pixel under the converted model (it folds there)";
    }
  }
  return model;
}

}  // namespace rovdepth::camera
