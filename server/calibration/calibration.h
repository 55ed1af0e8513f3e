#pragma once
// Camera calibration from views of a planar target (issue 11): Zhang (1999) through OpenCV, and
// Rahman & Krouglicof (2012) — residuals in the distortion-free image plane, unit-quaternion
// orientations, the photogrammetric model (camera/photogrammetric_model.h) — with Ceres.
// Mono and stereo. Used by rovdepth-calibrate and by the server's Calibrate window (REST).
//
// Zhang: cv::calibrateCamera per camera (k1 k2 p1 p2 k3, default flags, run to convergence),
// then, for a stereo pair, cv::stereoCalibrate with those intrinsics fixed for the pair's pose,
// then cv::stereoCalibrate again with everything free from there: the joint solution is what
// the rig gets (the single-camera ones left the synthetic dive's depth up to 3.8x worse than the
// true rig's over 8 rendered pose sets; jointly 0.92-1.10x). The per-view poses of the stereo solve
// (which OpenCV 4.6 does not return) are re-fitted with Ceres over both images with everything else
// held, so that the per-corner residuals and the standard deviations are those of the stereo
// solution.
//
// Rahman–Krouglicof. What the paper's abstract states and is implemented as stated:
//  - parameters are estimated by minimising the error between reconstructed and measured image
//    points in "distortion-free" space: each measured corner is taken to the ideal plane by the
//    photogrammetric model (measured → ideal is its closed-form direction, so the exact model is
//    used, never an approximate inverse) and compared with the board point's ideal projection
//    X/Z, Y/Z;
//  - orientation by unit quaternions (ceres::QuaternionManifold): minimal, no singularities;
//  - meant for a wide range of lens distortion (tests/calibration and the render helper's
//    accuracy evaluation measure it).
// Our choices (the full text is not at hand): the residual is multiplied by the principal
// distance c, so it is in pixel-like units; a Huber loss of 1 px (robust to a mis-detected
// corner, quadratic for every ordinary one); the closed-form start is cv::initCameraMatrix2D
// (Zhang's closed form from the homographies, square pixels, principal point at the centre) and
// cv::solvePnP per view; the solve runs in two stages, first with the distortion terms held at
// zero, then with all ten per camera; for a pair, each camera alone first, then one joint solve
// with the right camera's poses written as right_from_left × left pose. The result's OpenCV
// fields hold the exact linear part of the model (fx = c/(1+b1), fy = c, skew = −b2, cx = x0,
// cy = y0) and no distortion, until camera/model_conversion.h gives the fitted equivalent.
// rms_px is measured in the IMAGE (the model's projection, PixelFromIdeal) to compare with
// Zhang's; rms_ideal_px is the minimised ideal-plane error.
//
// Both: a view whose RMS exceeds Options::outlier_factor × the median view's is flagged and the
// calibration solved again without it (if 3 views remain). Standard deviations are the square
// roots of the covariance's diagonal scaled by the residual variance (OpenCV's for Zhang's
// mono intrinsics, ceres::Covariance for the rest); rotations as a rotation vector in degrees.

#include <functional>
#include <optional>
#include <string>
#include <variant>
#include <vector>

#include <nlohmann/json.hpp>
#include <opencv2/core.hpp>

#include "camera/stereo_rig.h"
#include "geometry/rigid_transform.h"

namespace rovdepth::calibration {

// The target: a chessboard's inner corners (cols × rows, as OpenCV counts them) or a symmetric
// circle grid's centres, `square_mm` apart.
struct Board {
  enum class Kind { kChessboard, kCircleGrid };
  Kind kind = Kind::kChessboard;
  int cols = 9, rows = 6;
  double square_mm = 25;
  // The target's points in its own frame {W}: z = 0, row by row, in detection order.
  std::vector<cv::Point3f> ObjectPoints() const;
  // "board 1x6: expected at least 3x3 inner corners", "square_mm = 0: expected > 0".
  std::optional<std::string> Check() const;
};

// Why a calibration could not be done, for a person: "no corners found in view 3 (left03.png)",
// "too few views: 2 usable, expected at least 3", "degenerate poses: ...".
struct Refusal {
  std::string reason;
  // For DetectView's callers: a view whose board is not seen can be left out, a size mismatch
  // holds for every view.
  enum class Cause { kOther, kBoardNotSeen, kBoardSizeMismatch };
  Cause cause = Cause::kOther;
};

// Corners of `board` in `image` (grey or BGR), sub-pixel, in Board::ObjectPoints order; nullopt
// when the whole board is not seen. Chessboards: cv::findChessboardCornersSB with
// CALIB_CB_ACCURACY (measured on opencv-doc's 26 images: all found, calibrateCamera RMS 0.234 px
// against 0.258 px with CALIB_CB_NORMALIZE_IMAGE alone and 0.408 px for findChessboardCorners +
// cornerSubPix), then CALIB_CB_NORMALIZE_IMAGE | CALIB_CB_ACCURACY for an image that fails
// (also 26 of 26 alone; EXHAUSTIVE found fewer, 25). Circle grids: cv::findCirclesGrid,
// symmetric, dark circles on a light ground.
//
// kFast is for a live preview several times a second: the classic detector with its quick
// rejection of frames without a board (cv::findChessboardCorners, CALIB_CB_FAST_CHECK) on the
// image scaled to at most 800 px wide, then cv::cornerSubPix at full size. Measured at 640x480
// on opencv-doc's images: 4-17 ms, against 0.6-1 s for kAccurate, at 0.408 px calibration RMS
// instead of 0.234 px — so calibrations re-detect their views with kAccurate.
enum class DetectionMode { kAccurate, kFast };
std::optional<std::vector<cv::Point2f>> DetectBoard(const cv::Mat& image, const Board& board,
                                                    DetectionMode mode = DetectionMode::kAccurate);

// One view: where it came from and the corners seen in it (right empty for mono).
struct View {
  std::string name;  // a file name, or "capture 3"
  std::vector<cv::Point2f> left, right;
};

// The corners of view number `number` (1-based, for messages) named `name`, from its left image
// and, for stereo, its right one (`right` empty for mono). A refusal when the board is not seen
// whole in either image: "board size mismatch" when it is found at a nearby size or the other
// orientation of the given one instead ("... found as 9x6: expected --board 9x6?"), otherwise
// "no corners found in view 3 (left03.png)".
std::variant<View, Refusal> DetectView(int number, const std::string& name, const cv::Mat& left,
                                       const cv::Mat& right, const Board& board);

enum class Method { kZhang, kRahmanKrouglicof };
const char* MethodName(Method method);  // "zhang", "rahman-krouglicof"
std::optional<Method> ParseMethod(const std::string& name);

struct Options {
  Method method = Method::kZhang;
  // A view whose RMS exceeds this many times the median view's is flagged an outlier and left
  // out of a second solve.
  double outlier_factor = 3.0;
  // Progress of a long solve: (fraction 0 .. 1, what it is doing). May be empty.
  std::function<void(double, const std::string&)> progress;
  std::optional<std::string> Check() const;  // "outlier_factor = 0.5: expected > 1"
};

struct ViewResult {
  std::string name;
  double rms_left_px = 0, rms_right_px = 0;
  bool used = true;  // false when flagged an outlier and left out
  bool outlier = false;
  // Per-corner residuals in the image, detected − reprojected [px], Board::ObjectPoints order.
  std::vector<cv::Point2f> residuals_left, residuals_right;
  geometry::RigidTransform camera_from_world;  // the board {W} in the left camera {C}
};

struct Result {
  Method method = Method::kZhang;
  bool stereo = false;
  cv::Size image_size;
  camera::StereoRig rig;  // mono: rig.left only
  double rms_px = 0;      // over every used corner of both cameras, in the image
  double rms_left_px = 0, rms_right_px = 0;
  // Rahman–Krouglicof: the minimised error, c × (ideal from measured − ideal projection), over
  // every used corner of both cameras. Zhang: nullopt (it minimises in the image).
  std::optional<double> rms_ideal_px;
  std::vector<ViewResult> views;
  // Standard deviations from the covariance, keyed as the camera model's fields ({"left":
  // {"fx_px": 0.4, ...}} for Zhang, {"left": {"principal_distance_px": 0.3, ..., "b2": 1e-5}}
  // for Rahman–Krouglicof, "right" likewise, "right_from_left": {"rotation_deg": [3 numbers, a
  // rotation vector], "translation_mm": [3]}).
  nlohmann::json standard_deviations;
  double seconds = 0;  // wall time of the solve
};

// Refuses: fewer than 3 views; a view without its corners (or, for stereo, without its right
// ones), or with another count than the board's; corners outside `image_size`; degenerate poses
// (every board within 5° of parallel to the others: the focal length is then undetermined); a
// solve that does not converge.
std::variant<Result, Refusal> Calibrate(const std::vector<View>& views, const Board& board,
                                        cv::Size image_size, bool stereo, const Options& options);

// The result as rovdepth-calibrate writes it: method, stereo, rms_px, rms_left_px, rms_right_px
// (stereo), rms_ideal_px (Rahman–Krouglicof), rig (config::RigToJson: the config's rig shape;
// mono: "camera", the left camera in the intrinsics shape, with image_width_px/height_px),
// photogrammetric ({"left": {"model": "photogrammetric", "principal_distance_px", ...},
// "right"}: the model beside the rig, Rahman–Krouglicof only), views ([{file, rms_px,
// rms_left_px, rms_right_px, used, outlier, camera_from_world {rotation, translation_mm},
// residuals_left_px [[dx, dy], ...], residuals_right_px}]), standard_deviations, seconds.
nlohmann::json ToJson(const Result& result);

}  // namespace rovdepth::calibration
