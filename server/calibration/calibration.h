#pragma once
// Camera calibration from views of a planar target (issue 11): Zhang (1999) through OpenCV, and
// Rahman & Krouglicof (2012) — residuals in the distortion-free image plane, unit-quaternion
// orientations, the photogrammetric model (camera/photogrammetric_model.h) — with Ceres.
// Mono and stereo. Used by rovdepth-calibrate and by the server's Calibrate window (REST).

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
  std::optional<std::string> Check() const;  // "board 1x6: expected at least 2x2 corners"
};

// Corners of `board` in `image` (grey or BGR), sub-pixel, in Board::ObjectPoints order; nullopt
// when the whole board is not seen.
std::optional<std::vector<cv::Point2f>> DetectBoard(const cv::Mat& image, const Board& board);

// One view: where it came from and the corners seen in it (right empty for mono).
struct View {
  std::string name;  // a file name, or "capture 3"
  std::vector<cv::Point2f> left, right;
};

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
};

struct ViewResult {
  std::string name;
  double rms_left_px = 0, rms_right_px = 0;
  bool used = true;  // false when flagged an outlier and left out
  bool outlier = false;
  // Per-corner reprojection residuals in the image [px], Board::ObjectPoints order.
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
  std::vector<ViewResult> views;
  // Standard deviations from the covariance, keyed as the rig's JSON fields
  // ({"left": {"fx_px": 0.4, ...}, "right": {...}, "right_from_left": {...}}).
  nlohmann::json standard_deviations;
  double seconds = 0;  // wall time of the solve
};

// Why a calibration could not be done, for a person: "no corners found in view 3 (left03.png)",
// "too few views: 2 usable, expected at least 3", "degenerate poses: ...".
struct Refusal {
  std::string reason;
};

std::variant<Result, Refusal> Calibrate(const std::vector<View>& views, const Board& board,
                                        cv::Size image_size, bool stereo, const Options& options);

// The result as rovdepth-calibrate writes it: method, rms_px, rig (the config's rig shape; mono:
// "camera" in the intrinsics shape), views, standard_deviations, seconds.
nlohmann::json ToJson(const Result& result);

}  // namespace rovdepth::calibration
