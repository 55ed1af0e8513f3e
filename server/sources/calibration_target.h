#pragma once
// A synthetic calibration target (issue 11 §3, §5): a chessboard rendered at varied poses through
// a stereo rig's exact camera model, with the true poses, so that a calibration can be checked
// against the rig it should recover.
//
// The board {W}: origin at the first inner corner, x along the COLS inner corners, y along the
// ROWS, z = 0 on the board (the same points, in the same order, as calibration::Board's
// ObjectPoints: corner k at ((k % cols) square, (k / cols) square, 0)). It has (cols + 1) x
// (rows + 1) squares, the one before the first inner corner black, and a white margin one square
// wide around them; beyond the margin a grey background plane fills the view.
//
// Rendering: every pixel's viewing ray comes from CameraIntrinsics::IdealFromPixel (the camera's
// own model, OpenCV's or the photogrammetric one) and is intersected with the board plane. A
// pixel whose four corners land in the same square takes that square's shade at its centre;
// any other pixel (an edge crosses it) is integrated over samples_per_axis² sub-pixel rays, each
// from IdealFromPixel, so edges are anti-aliased with exact geometry. (Inside one square the
// shade is smooth, and a straight grid line through a pixel always separates its corners, so the
// test misses no edge.) Then a mild shading, a Gaussian blur for the optics (symmetric: it moves
// no corner) and Gaussian sensor noise. The right image is the
// board seen through rig.right_from_left.

#include <cstdint>
#include <functional>
#include <optional>
#include <string>
#include <vector>

#include <Eigen/Core>
#include <opencv2/core.hpp>

#include "camera/stereo_rig.h"
#include "geometry/rigid_transform.h"

namespace rovdepth::sources {

struct CalibrationTargetOptions {
  int cols = 9, rows = 6;       // inner corners, as OpenCV counts them; 2 .. 40 each
  double square_mm = 25;        // (0, 1000]
  int views = 15;               // stereo views, 1 .. 200
  uint64_t seed = 1;            // poses and noise
  double noise_sigma_dn = 2.0;  // Gaussian sensor noise [DN of 255], 0 .. 20
  int samples_per_axis = 4;     // sub-pixel rays per axis on edge pixels, 1 .. 16
  double blur_sigma_px = 0.6;   // the optics' point spread, a Gaussian [px], 0 .. 5
  // Every inner corner stays this far inside both images [px], 0 .. 200.
  double margin_px = 24;

  // nullopt, or what is wrong ("cols = 1: expected 2 .. 40").
  std::optional<std::string> Check() const;
};

// The inner corners in {W}, row by row (calibration::Board::ObjectPoints' order).
std::vector<Eigen::Vector3d> BoardCorners(const CalibrationTargetOptions& options);

// The rig's radial distortion rescaled so that the left camera's k1 is `k1`: both cameras'
// (k1, k2, k3) multiplied by k1 / the left's k1, so each lens keeps its shape, the pair its
// difference, and only the strength changes (k1 = 0: none; p1, p2 are kept; the rig's own k1
// gives the rig). nullopt and why when the left camera has k1 = 0 but the rig has distortion to
// scale, or a camera uses the photogrammetric model.
std::optional<camera::StereoRig> WithRadialDistortionScaled(const camera::StereoRig& rig, double k1,
                                                            std::string& error);

struct CalibrationView {
  cv::Mat left, right;                         // CV_8UC1 grey, the rig's image size
  geometry::RigidTransform camera_from_world;  // the board {W} in the left camera {C}
};

// Called with (views done, views wanted) after each view.
using CalibrationRenderProgress = std::function<void(int done, int total)>;

class CalibrationTargetRenderer {
 public:
  // Precomputes both cameras' rays at the pixel corners. Preconditions: options.Check() passed;
  // the rig has a positive image size and focal lengths.
  CalibrationTargetRenderer(const camera::StereoRig& rig, const CalibrationTargetOptions& options);

  // options.views poses (from options.seed) that together cover the image, its corners included:
  // the board's centre aimed in turn at the centre, corners and edges of the left image, at
  // distances where it would span 35 .. 60 % of the image width at the centre, tilted 12 .. 35 deg
  // about a random axis in its plane and turned up to 20 deg in it, so that the set is not
  // degenerate (Zhang needs tilt). Every inner
  // corner lies inside both images by options.margin_px and inside both lenses' image circles,
  // and the white margin's outer edge inside both images (detectors need the margin).
  // nullopt and why when no such pose can be found (e.g. a board too large for the rig).
  std::optional<std::vector<geometry::RigidTransform>> ChoosePoses(std::string& error) const;

  // The pair seen with the board at `camera_from_world`; `noise_seed` picks the noise.
  CalibrationView Render(const geometry::RigidTransform& camera_from_world,
                         uint64_t noise_seed) const;

  // ChoosePoses, then Render of each (noise seeds from options.seed and the view number).
  std::optional<std::vector<CalibrationView>> RenderViews(
      std::string& error, const CalibrationRenderProgress& progress = {}) const;

  // Where the inner corners appear in the left / right image (CameraIntrinsics::Project):
  // what a perfect corner detector would find, BoardCorners' order.
  std::vector<cv::Point2d> ProjectCorners(const geometry::RigidTransform& camera_from_world,
                                          bool right) const;

  const camera::StereoRig& rig() const { return rig_; }

 private:
  // Ideal normalised coordinates (X/Z, Y/Z) at each pixel corner (u - 0.5, v - 0.5), size
  // (width + 1) x (height + 1), CV_64FC2; NaN beyond the lens's image circle.
  struct RayGrid {
    cv::Mat ideal;
  };
  RayGrid ComputeRayGrid(const camera::CameraIntrinsics& camera) const;
  cv::Mat RenderCamera(const camera::CameraIntrinsics& camera, const RayGrid& grid,
                       const geometry::RigidTransform& camera_from_world,
                       uint64_t noise_seed) const;
  bool CornersFit(const geometry::RigidTransform& camera_from_world) const;

  camera::StereoRig rig_;
  CalibrationTargetOptions options_;
  RayGrid left_grid_, right_grid_;
};

}  // namespace rovdepth::sources
