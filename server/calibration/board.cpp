// The target and its detection (calibration.h: Board, DetectBoard, DetectView).

#include <algorithm>
#include <cmath>
#include <limits>
#include <opencv2/calib3d.hpp>
#include <opencv2/imgproc.hpp>
#include <sstream>

#include "calibration/calibration.h"

namespace rovdepth::calibration {
namespace {

std::string SizeText(int cols, int rows) {
  return std::to_string(cols) + "x" + std::to_string(rows);
}

cv::Mat Grey(const cv::Mat& image) {
  if (image.channels() == 1) return image;
  cv::Mat grey;
  cv::cvtColor(image, grey, image.channels() == 4 ? cv::COLOR_BGRA2GRAY : cv::COLOR_BGR2GRAY);
  return grey;
}

// Whether the board is seen at `size`, quickly (no sub-pixel refinement): for the guesses of a
// board size mismatch only.
bool SeenAt(const cv::Mat& grey, Board::Kind kind, cv::Size size) {
  std::vector<cv::Point2f> corners;
  if (kind == Board::Kind::kCircleGrid) {
    return cv::findCirclesGrid(grey, size, corners, cv::CALIB_CB_SYMMETRIC_GRID);
  }
  return cv::findChessboardCornersSB(grey, size, corners, cv::CALIB_CB_NORMALIZE_IMAGE);
}

// What the image shows instead of `board`, when it is a nearby size or the other orientation.
std::optional<cv::Size> SizeSeenInstead(const cv::Mat& image, const Board& board) {
  const cv::Mat grey = Grey(image);
  const int c = board.cols, r = board.rows;
  const std::vector<cv::Size> guesses = {{r, c},         {c + 1, r},     {c - 1, r},
                                         {c, r + 1},     {c, r - 1},     {c + 1, r + 1},
                                         {c - 1, r - 1}, {c + 1, r - 1}, {c - 1, r + 1}};
  for (const cv::Size& guess : guesses) {
    if (guess.width < 3 || guess.height < 3) continue;
    if (guess == cv::Size(c, r)) continue;
    if (SeenAt(grey, board.kind, guess)) return guess;
  }
  return std::nullopt;
}

}  // namespace

std::vector<cv::Point3f> Board::ObjectPoints() const {
  std::vector<cv::Point3f> points;
  points.reserve(static_cast<size_t>(cols) * rows);
  for (int row = 0; row < rows; ++row) {
    for (int col = 0; col < cols; ++col) {
      points.emplace_back(static_cast<float>(col * square_mm), static_cast<float>(row * square_mm),
                          0.0f);
    }
  }
  return points;
}

std::optional<std::string> Board::Check() const {
  // OpenCV's detectors need at least 3 corners each way; 200 is beyond any printable target.
  if (cols < 3 || rows < 3 || cols > 200 || rows > 200) {
    return "board " + SizeText(cols, rows) + ": expected 3x3 .. 200x200 inner corners";
  }
  if (!(square_mm > 0) || !std::isfinite(square_mm)) {
    std::ostringstream why;
    why << "square_mm = " << square_mm << ": expected a spacing > 0 mm";
    return why.str();
  }
  return std::nullopt;
}

namespace {

std::optional<std::vector<cv::Point2f>> DetectChessboardFast(const cv::Mat& grey, cv::Size size) {
  constexpr int kMaxWidthPx = 800;
  const double scale = grey.cols > kMaxWidthPx ? double(kMaxWidthPx) / grey.cols : 1.0;
  cv::Mat small = grey;
  if (scale < 1) cv::resize(grey, small, cv::Size(), scale, scale, cv::INTER_AREA);
  std::vector<cv::Point2f> corners;
  if (!cv::findChessboardCorners(
          small, size, corners,
          cv::CALIB_CB_ADAPTIVE_THRESH | cv::CALIB_CB_NORMALIZE_IMAGE | cv::CALIB_CB_FAST_CHECK)) {
    return std::nullopt;
  }
  for (cv::Point2f& corner : corners) corner *= 1 / scale;
  // A window well inside one square at full size, however large the board appears.
  const int window = std::max(2, static_cast<int>(std::lround(3 / scale)));
  cv::cornerSubPix(grey, corners, cv::Size(window, window), cv::Size(-1, -1),
                   cv::TermCriteria(cv::TermCriteria::EPS | cv::TermCriteria::COUNT, 30, 0.01));
  return corners;
}

}  // namespace

// cv::cornerSubPix over what findChessboardCornersSB found: the saddle point fitted on the
// gradients of a window as wide as ~0.6 of the shortest corner spacing (never reaching a
// neighbour). Measured: opencv-doc's 13 pairs 0.256 -> 0.20 px stereo RMS, the rendered dive's
// views a third less principal-distance error (tests/bench/calibration_accuracy_main.cpp).
void RefineCorners(const cv::Mat& grey, cv::Size size, std::vector<cv::Point2f>& corners) {
  double spacing = std::numeric_limits<double>::max();
  for (int row = 0; row < size.height; ++row) {
    for (int col = 0; col < size.width; ++col) {
      const cv::Point2f& corner = corners[row * size.width + col];
      if (col + 1 < size.width)
        spacing = std::min(spacing, cv::norm(corners[row * size.width + col + 1] - corner));
      if (row + 1 < size.height)
        spacing = std::min(spacing, cv::norm(corners[(row + 1) * size.width + col] - corner));
    }
  }
  const int half = std::clamp(static_cast<int>(0.3 * spacing), 2, 12);
  const cv::TermCriteria stop(cv::TermCriteria::EPS | cv::TermCriteria::COUNT, 50, 1e-4);
  cv::cornerSubPix(grey, corners, cv::Size(half, half), cv::Size(-1, -1), stop);
}

std::optional<std::vector<cv::Point2f>> DetectBoard(const cv::Mat& image, const Board& board,
                                                    DetectionMode mode) {
  if (image.empty() || board.Check()) return std::nullopt;
  const cv::Mat grey = Grey(image);
  const cv::Size size(board.cols, board.rows);
  std::vector<cv::Point2f> corners;
  if (board.kind == Board::Kind::kCircleGrid) {
    if (!cv::findCirclesGrid(grey, size, corners, cv::CALIB_CB_SYMMETRIC_GRID)) return std::nullopt;
    return corners;
  }
  if (mode == DetectionMode::kFast) return DetectChessboardFast(grey, size);
  // Flags chosen by measurement on opencv-doc's pairs (calibration.h).
  if (!cv::findChessboardCornersSB(grey, size, corners, cv::CALIB_CB_ACCURACY) &&
      !cv::findChessboardCornersSB(grey, size, corners,
                                   cv::CALIB_CB_NORMALIZE_IMAGE | cv::CALIB_CB_ACCURACY)) {
    return std::nullopt;
  }
  RefineCorners(grey, size, corners);
  return corners;
}

std::variant<View, Refusal> DetectView(int number, const std::string& name, const cv::Mat& left,
                                       const cv::Mat& right, const Board& board) {
  if (auto why = board.Check()) return Refusal{*why};
  View view;
  view.name = name;
  const bool stereo = !right.empty();
  for (const bool is_left : {true, false}) {
    if (!is_left && !stereo) break;
    const cv::Mat& image = is_left ? left : right;
    const std::string which = stereo ? (is_left ? " (left image)" : " (right image)") : "";
    const std::string where = "view " + std::to_string(number) + " (" + name + ")" + which;
    if (image.empty()) return Refusal{where + ": the image is empty"};
    auto corners = DetectBoard(image, board);
    if (!corners) {
      if (const auto seen = SizeSeenInstead(image, board)) {
        return Refusal{"board size mismatch: in " + where + " the board is not found as " +
                           SizeText(board.cols, board.rows) + " but is as " +
                           SizeText(seen->width, seen->height) +
                           " inner corners: expected --board " +
                           SizeText(seen->width, seen->height) +
                           "? (count the inner corners, where four squares meet)",
                       Refusal::Cause::kBoardSizeMismatch};
      }
      return Refusal{"no corners found in " + where + ": expected the whole " +
                         SizeText(board.cols, board.rows) +
                         " board in sight, sharp and not cut by the image border",
                     Refusal::Cause::kBoardNotSeen};
    }
    (is_left ? view.left : view.right) = std::move(*corners);
  }
  return view;
}

}  // namespace rovdepth::calibration
