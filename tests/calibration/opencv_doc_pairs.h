#pragma once
// Debian opencv-doc's chessboard stereo pairs (left01.jpg … left14.jpg and right…, no pair 10;
// 9x6 inner corners, 640x480): detection with the library's DetectView, and OpenCV's own
// calibration of the same corners as the baseline (per-camera calibrateCamera, then
// stereoCalibrate, default flags).

#include <filesystem>
#include <optional>
#include <string>
#include <vector>

#include <opencv2/calib3d.hpp>
#include <opencv2/imgcodecs.hpp>

#include "calibration/calibration.h"

namespace rovdepth::calibration::testing {

inline const std::filesystem::path kOpenCvDocData = "/usr/share/doc/opencv-doc/examples/data";

inline std::vector<std::string> OpenCvDocPairIds() {
  return {"01", "02", "03", "04", "05", "06", "07", "08", "09", "11", "12", "13", "14"};
}

// Why the pairs are not here, or nullopt.
inline std::optional<std::string> WhyOpenCvDocMissing() {
  for (const std::string& id : OpenCvDocPairIds()) {
    for (const char* side : {"left", "right"}) {
      const auto file = kOpenCvDocData / (side + id + ".jpg");
      if (!std::filesystem::exists(file)) {
        return file.string() + " is missing (Debian package opencv-doc)";
      }
    }
  }
  return std::nullopt;
}

struct OpenCvDocSet {
  std::vector<View> views;
  cv::Size image_size;
  std::string refusal;  // set when a pair could not be detected
};

inline OpenCvDocSet DetectOpenCvDoc(const Board& board) {
  OpenCvDocSet set;
  int number = 0;
  for (const std::string& id : OpenCvDocPairIds()) {
    ++number;
    const cv::Mat left =
        cv::imread((kOpenCvDocData / ("left" + id + ".jpg")).string(), cv::IMREAD_GRAYSCALE);
    const cv::Mat right =
        cv::imread((kOpenCvDocData / ("right" + id + ".jpg")).string(), cv::IMREAD_GRAYSCALE);
    set.image_size = left.size();
    auto view = DetectView(number, "left" + id + ".jpg", left, right, board);
    if (const auto* refusal = std::get_if<Refusal>(&view)) {
      set.refusal = refusal->reason;
      return set;
    }
    set.views.push_back(std::get<View>(std::move(view)));
  }
  return set;
}

struct OpenCvBaseline {
  double left_px = 0, right_px = 0, stereo_px = 0, seconds = 0;
};

// OpenCV's calibration of the same corners with default flags: what ours is compared with.
inline OpenCvBaseline CalibrateWithOpenCv(const std::vector<View>& views, const Board& board,
                                          cv::Size image_size) {
  std::vector<std::vector<cv::Point3f>> objects(views.size(), board.ObjectPoints());
  std::vector<std::vector<cv::Point2f>> left, right;
  for (const View& view : views) {
    left.push_back(view.left);
    right.push_back(view.right);
  }
  const auto started = std::chrono::steady_clock::now();
  cv::Mat k1, d1, k2, d2, rotation, translation, essential, fundamental;
  std::vector<cv::Mat> rvecs, tvecs;
  OpenCvBaseline baseline;
  baseline.left_px = cv::calibrateCamera(objects, left, image_size, k1, d1, rvecs, tvecs);
  baseline.right_px = cv::calibrateCamera(objects, right, image_size, k2, d2, rvecs, tvecs);
  baseline.stereo_px = cv::stereoCalibrate(objects, left, right, k1, d1, k2, d2, image_size,
                                           rotation, translation, essential, fundamental);
  baseline.seconds =
      std::chrono::duration<double>(std::chrono::steady_clock::now() - started).count();
  return baseline;
}

}  // namespace rovdepth::calibration::testing
