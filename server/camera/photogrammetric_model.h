#pragma once
// The photogrammetric camera model (Brown 1971, Fraser 1997; the paper's "pinhole camera with
// additional parameters: radial, decentring distortions, affinity and shear"), in MicMac's form
// of the Fraser model.
//
// Direction: it maps MEASURED (distorted) pixels to IDEAL (distortion-free) coordinates, in
// closed form. With x̄ = (u − x0)/c, ȳ = (v − y0)/c and r² = x̄² + ȳ²:
//
//   Δx = x̄(K1r² + K2r⁴ + K3r⁶) + P1(r² + 2x̄²) + 2P2x̄ȳ + b1x̄ + b2ȳ
//   Δy = ȳ(K1r² + K2r⁴ + K3r⁶) + 2P1x̄ȳ + P2(r² + 2ȳ²)
//   X/Z = x̄ + Δx,   Y/Z = ȳ + Δy
//
// where (X, Y, Z) is the point in the camera frame (x right, y down, z forward, as everywhere in
// rovdepth) and (u, v) its pixel (origin at the centre of the top-left pixel, u right, v down).
// Our choice: x̄, ȳ are divided by the principal distance c, so K1..K3 and P1, P2 are unitless
// and of the same size as OpenCV's k and p (MicMac keeps them in pixels: K1_micmac = K1 / c²,
// K2 / c⁴, K3 / c⁶, P1 / c, P2 / c; b1 and b2 are the same in both). The opposite direction
// (ideal → pixel, to project a point) has no closed form and is solved by Newton's method.
//
// OpenCV's model runs the other way (ideal → distorted in closed form) and has no b1/b2 terms,
// only fx ≠ fy and a skew in K applied after the distortion: see camera/model_conversion.h for
// the conversions and what each loses.

#include <Eigen/Core>
#include <optional>
#include <string>

namespace rovdepth::camera {

struct PhotogrammetricModel {
  double principal_distance_px = 0;  // c
  double x0_px = 0, y0_px = 0;       // principal point
  double k1 = 0, k2 = 0, k3 = 0;     // radial
  double p1 = 0, p2 = 0;             // decentring
  double b1 = 0, b2 = 0;             // affinity, shear

  static constexpr int kParameterCount = 10;
  // The parameters in the order above, for solvers: c x0 y0 K1 K2 K3 P1 P2 b1 b2.
  void ToArray(double* parameters) const;
  static PhotogrammetricModel FromArray(const double* parameters);

  // Ideal normalised coordinates (X/Z, Y/Z) seen by pixel (u, v). Closed form.
  Eigen::Vector2d IdealFromPixel(double u, double v) const;
  // The same, and d ideal / d (u, v) [1/px] (a renderer's pixel footprint, a fit's weights).
  Eigen::Vector2d IdealFromPixel(double u, double v, Eigen::Matrix2d& ideal_from_pixel) const;
  // The pixel that sees ideal normalised coordinates `ideal` (Newton from the ideal point's own
  // pixel, or if that fails from the radial part's inverse, found by bisection). nullopt where
  // the model folds over (no unique pixel, far outside any real lens's field) or Newton does not
  // converge to 1e-6 px.
  std::optional<Eigen::Vector2d> PixelFromIdeal(const Eigen::Vector2d& ideal) const;
  // As PixelFromIdeal, starting from `guess` (e.g. the neighbouring pixel's answer): faster when
  // called for every pixel of an image.
  std::optional<Eigen::Vector2d> PixelFromIdeal(const Eigen::Vector2d& ideal,
                                                const Eigen::Vector2d& guess) const;

  // nullopt, or what is wrong ("principal_distance_px = -3: expected > 0").
  std::optional<std::string> Check() const;
  bool operator==(const PhotogrammetricModel&) const = default;
};

// The same correction on any scalar type (double, ceres::Jet), for automatic differentiation:
// `parameters` as PhotogrammetricModel::ToArray, writes ideal[0] = X/Z, ideal[1] = Y/Z.
template <typename T>
void PhotogrammetricIdealFromPixel(const T* parameters, const T& u, const T& v, T* ideal) {
  const T& c = parameters[0];
  const T x = (u - parameters[1]) / c;
  const T y = (v - parameters[2]) / c;
  const T r2 = x * x + y * y;
  const T radial = r2 * (parameters[3] + r2 * (parameters[4] + r2 * parameters[5]));
  const T& p1 = parameters[6];
  const T& p2 = parameters[7];
  ideal[0] = x + x * radial + p1 * (r2 + T(2) * x * x) + T(2) * p2 * x * y + parameters[8] * x +
             parameters[9] * y;
  ideal[1] = y + y * radial + T(2) * p1 * x * y + p2 * (r2 + T(2) * y * y);
}

}  // namespace rovdepth::camera
