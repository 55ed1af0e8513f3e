#include "camera/photogrammetric_model.h"

#include <Eigen/Dense>
#include <cmath>
#include <sstream>

namespace rovdepth::camera {
namespace {

// The correction in normalised measured coordinates (x̄, ȳ) and its Jacobian d ideal / d (x̄, ȳ).
Eigen::Vector2d Ideal(const PhotogrammetricModel& m, const Eigen::Vector2d& xy,
                      Eigen::Matrix2d* jacobian) {
  const double x = xy.x(), y = xy.y();
  const double r2 = x * x + y * y;
  const double radial = r2 * (m.k1 + r2 * (m.k2 + r2 * m.k3));
  const Eigen::Vector2d ideal(
      x + x * radial + m.p1 * (r2 + 2 * x * x) + 2 * m.p2 * x * y + m.b1 * x + m.b2 * y,
      y + y * radial + 2 * m.p1 * x * y + m.p2 * (r2 + 2 * y * y));
  if (jacobian != nullptr) {
    const double d_radial = m.k1 + r2 * (2 * m.k2 + 3 * r2 * m.k3);  // d radial / d r²
    const double cross = 2 * x * y * d_radial;
    *jacobian << 1 + radial + 2 * x * x * d_radial + 6 * m.p1 * x + 2 * m.p2 * y + m.b1,
        cross + 2 * m.p1 * y + 2 * m.p2 * x + m.b2, cross + 2 * m.p1 * y + 2 * m.p2 * x,
        1 + radial + 2 * y * y * d_radial + 2 * m.p1 * x + 6 * m.p2 * y;
  }
  return ideal;
}

}  // namespace

void PhotogrammetricModel::ToArray(double* parameters) const {
  const double values[kParameterCount] = {
      principal_distance_px, x0_px, y0_px, k1, k2, k3, p1, p2, b1, b2};
  for (int i = 0; i < kParameterCount; ++i) parameters[i] = values[i];
}

PhotogrammetricModel PhotogrammetricModel::FromArray(const double* parameters) {
  PhotogrammetricModel m;
  m.principal_distance_px = parameters[0];
  m.x0_px = parameters[1];
  m.y0_px = parameters[2];
  m.k1 = parameters[3];
  m.k2 = parameters[4];
  m.k3 = parameters[5];
  m.p1 = parameters[6];
  m.p2 = parameters[7];
  m.b1 = parameters[8];
  m.b2 = parameters[9];
  return m;
}

Eigen::Vector2d PhotogrammetricModel::IdealFromPixel(double u, double v) const {
  return Ideal(*this, {(u - x0_px) / principal_distance_px, (v - y0_px) / principal_distance_px},
               nullptr);
}

Eigen::Vector2d PhotogrammetricModel::IdealFromPixel(double u, double v,
                                                     Eigen::Matrix2d& ideal_from_pixel) const {
  Eigen::Matrix2d ideal_from_measured;
  const Eigen::Vector2d ideal =
      Ideal(*this, {(u - x0_px) / principal_distance_px, (v - y0_px) / principal_distance_px},
            &ideal_from_measured);
  ideal_from_pixel = ideal_from_measured / principal_distance_px;
  return ideal;
}

std::optional<Eigen::Vector2d> PhotogrammetricModel::PixelFromIdeal(
    const Eigen::Vector2d& ideal) const {
  const double c = principal_distance_px;
  if (auto pixel = PixelFromIdeal(ideal, {x0_px + c * ideal.x(), y0_px + c * ideal.y()})) {
    return pixel;
  }
  // Far off axis under strong distortion the ideal point's own pixel can lie where the model
  // has folded over, and Newton cannot come back from there. Start instead on the radial
  // part's one-to-one branch: the measured radius ρ with ρ(1 + K1ρ² + K2ρ⁴ + K3ρ⁶) = |ideal|,
  // by bisection below the radius where that stops increasing.
  const double target = ideal.norm();
  const auto radial = [this](double rho) {
    const double rho2 = rho * rho;
    return rho * (1 + rho2 * (k1 + rho2 * (k2 + rho2 * k3)));
  };
  const auto slope = [this](double rho) {
    const double rho2 = rho * rho;
    return 1 + rho2 * (3 * k1 + rho2 * (5 * k2 + rho2 * 7 * k3));
  };
  constexpr double kMaxRadius = 3, kScanStep = 0.01;
  double high = 0;
  while (high < kMaxRadius && slope(high + kScanStep) > 0) high += kScanStep;
  if (!(radial(high) >= target) || target == 0) return std::nullopt;
  double low = 0;
  for (int i = 0; i < 60; ++i) {
    const double middle = 0.5 * (low + high);
    (radial(middle) < target ? low : high) = middle;
  }
  const Eigen::Vector2d start = ideal * (low / target);
  return PixelFromIdeal(ideal, {x0_px + c * start.x(), y0_px + c * start.y()});
}

std::optional<Eigen::Vector2d> PhotogrammetricModel::PixelFromIdeal(
    const Eigen::Vector2d& ideal, const Eigen::Vector2d& guess) const {
  const double c = principal_distance_px;
  Eigen::Vector2d xy((guess.x() - x0_px) / c, (guess.y() - y0_px) / c);
  Eigen::Matrix2d jacobian;
  // 1e-6 px at the principal distance, in normalised units.
  const double tolerance = 1e-6 / c;
  for (int iteration = 0; iteration < 40; ++iteration) {
    const Eigen::Vector2d residual = Ideal(*this, xy, &jacobian) - ideal;
    // A Jacobian that is singular or flips orientation means the model folds over here.
    const double det = jacobian.determinant();
    if (!(det > 1e-3)) return std::nullopt;
    const Eigen::Vector2d step = jacobian.inverse() * residual;
    // Damped: a step that would leave the region where the model is one to one is halved.
    xy -= step.norm() > 0.5 ? step * (0.5 / step.norm()) : step;
    if (step.norm() < tolerance) {
      return Eigen::Vector2d(x0_px + c * xy.x(), y0_px + c * xy.y());
    }
  }
  return std::nullopt;
}

std::optional<std::string> PhotogrammetricModel::Check() const {
  const double values[kParameterCount] = {
      principal_distance_px, x0_px, y0_px, k1, k2, k3, p1, p2, b1, b2};
  for (double value : values) {
    if (!std::isfinite(value)) return "a photogrammetric model parameter is not finite";
  }
  if (!(principal_distance_px > 0)) {
    std::ostringstream why;
    why << "principal_distance_px = " << principal_distance_px << ": expected > 0";
    return why.str();
  }
  // |b1| or |b2| near 1 would collapse an image axis: no real sensor comes near.
  if (!(std::abs(b1) < 0.5 && std::abs(b2) < 0.5)) {
    std::ostringstream why;
    why << "b1 = " << b1 << ", b2 = " << b2 << ": expected affinity and shear within ±0.5";
    return why.str();
  }
  return std::nullopt;
}

}  // namespace rovdepth::camera
