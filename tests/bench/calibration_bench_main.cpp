// rovdepth-calibration-bench: both calibration methods on Debian opencv-doc's 13 chessboard pairs
// (issue 11 §5), side by side with OpenCV's own calibration in the same run:
//   opencv            calibrateCamera per camera then stereoCalibrate, default flags, on the
//                     corners our detector found (DetectBoard: findChessboardCornersSB)
//   opencv classic    the same on findChessboardCorners + cornerSubPix corners (how the issue's
//                     figures, left 0.408 / right 0.458 / stereo 0.444 px, were measured)
//   zhang, r-k        ours, stereo (left/right: each camera's RMS in the joint solution) and
//                     mono (each camera calibrated alone, like calibrateCamera's figure);
//                     for Rahman–Krouglicof also the minimised error in the ideal plane
// RMS in the image [px], over every corner: sqrt(sum |detected − reprojected|² / corners).
// Prints a line and exits 0 where opencv-doc is not installed.

#include <chrono>
#include <cstdio>
#include <opencv2/calib3d.hpp>
#include <opencv2/imgcodecs.hpp>
#include <opencv2/imgproc.hpp>
#include <string>
#include <vector>

#include "app/command_line.h"
#include "calibration/calibration.h"
#include "calibration/opencv_doc_pairs.h"

namespace {

namespace calibration = rovdepth::calibration;
using Clock = std::chrono::steady_clock;

double SecondsSince(Clock::time_point start) {
  return std::chrono::duration<double>(Clock::now() - start).count();
}

void Row(const char* name, double left, double right, double stereo, double seconds) {
  const auto cell = [](double value) {
    char text[16];
    if (value < 0) return std::string("        -");
    std::snprintf(text, sizeof text, "%9.3f", value);
    return std::string(text);
  };
  std::printf("| %-37s | %s | %s | %s | %s |\n", name, cell(left).c_str(), cell(right).c_str(),
              cell(stereo).c_str(), cell(seconds).substr(1).c_str());
}

// Corners by OpenCV's classic detector, as its stereo_calib sample finds them.
std::vector<calibration::View> ClassicCorners(const std::vector<calibration::View>& views) {
  std::vector<calibration::View> classic;
  for (const std::string& id : calibration::testing::OpenCvDocPairIds()) {
    calibration::View view;
    view.name = "left" + id + ".jpg";
    for (const bool left : {true, false}) {
      const cv::Mat image = cv::imread(
          (calibration::testing::kOpenCvDocData / ((left ? "left" : "right") + id + ".jpg"))
              .string(),
          cv::IMREAD_GRAYSCALE);
      std::vector<cv::Point2f> corners;
      if (!cv::findChessboardCorners(image, {9, 6}, corners,
                                     cv::CALIB_CB_ADAPTIVE_THRESH | cv::CALIB_CB_NORMALIZE_IMAGE)) {
        return {};
      }
      cv::cornerSubPix(image, corners, {11, 11}, {-1, -1},
                       {cv::TermCriteria::COUNT + cv::TermCriteria::EPS, 30, 0.01});
      (left ? view.left : view.right) = corners;
    }
    classic.push_back(view);
  }
  return classic.size() == views.size() ? classic : std::vector<calibration::View>{};
}

int Run() {
  if (auto why = calibration::testing::WhyOpenCvDocMissing()) {
    std::printf("rovdepth-calibration-bench: skipped: %s\n", why->c_str());
    return 0;
  }
  const calibration::Board board{calibration::Board::Kind::kChessboard, 9, 6, 25};
  const auto detect_start = Clock::now();
  const calibration::testing::OpenCvDocSet set = calibration::testing::DetectOpenCvDoc(board);
  const double detect_seconds = SecondsSince(detect_start);
  if (!set.refusal.empty()) {
    std::fprintf(stderr, "rovdepth-calibration-bench: %s\n", set.refusal.c_str());
    return 1;
  }
  std::printf(
      "opencv-doc: %zu pairs %dx%d, board 9x6; detection (DetectBoard) of %zu images: "
      "%.2f s\n\n",
      set.views.size(), set.image_size.width, set.image_size.height, 2 * set.views.size(),
      detect_seconds);
  std::printf("| %-37s | %9s | %9s | %9s | %8s |\n", "method", "left px", "right px", "stereo px",
              "seconds");
  std::printf("|%s|%s|%s|%s|%s|\n", std::string(39, '-').c_str(), std::string(11, '-').c_str(),
              std::string(11, '-').c_str(), std::string(11, '-').c_str(),
              std::string(10, '-').c_str());
  const auto opencv = calibration::testing::CalibrateWithOpenCv(set.views, board, set.image_size);
  Row("opencv (baseline, same corners)", opencv.left_px, opencv.right_px, opencv.stereo_px,
      opencv.seconds);
  const std::vector<calibration::View> classic = ClassicCorners(set.views);
  if (!classic.empty()) {
    const auto old = calibration::testing::CalibrateWithOpenCv(classic, board, set.image_size);
    Row("opencv, classic corners", old.left_px, old.right_px, old.stereo_px, old.seconds);
  }
  int status = 0;
  for (calibration::Method method :
       {calibration::Method::kZhang, calibration::Method::kRahmanKrouglicof}) {
    calibration::Options options;
    options.method = method;
    const auto stereo = calibration::Calibrate(set.views, board, set.image_size, true, options);
    if (const auto* refusal = std::get_if<calibration::Refusal>(&stereo)) {
      std::fprintf(stderr, "%s: %s\n", calibration::MethodName(method), refusal->reason.c_str());
      status = 1;
      continue;
    }
    const calibration::Result& pair = std::get<calibration::Result>(stereo);
    Row((std::string(calibration::MethodName(method)) + " stereo").c_str(), pair.rms_left_px,
        pair.rms_right_px, pair.rms_px, pair.seconds);
    // Each camera alone, for the figure calibrateCamera gives.
    double mono_rms[2] = {0, 0}, mono_seconds = 0;
    for (const bool left : {true, false}) {
      std::vector<calibration::View> views = set.views;
      for (calibration::View& view : views) {
        if (!left) view.left = view.right;
        view.right.clear();
      }
      const auto mono = calibration::Calibrate(views, board, set.image_size, false, options);
      if (const auto* result = std::get_if<calibration::Result>(&mono)) {
        mono_rms[left ? 0 : 1] = result->rms_px;
        mono_seconds += result->seconds;
      }
    }
    Row((std::string(calibration::MethodName(method)) + " mono, each camera").c_str(), mono_rms[0],
        mono_rms[1], -1, mono_seconds);
    if (pair.rms_ideal_px) {
      Row("rahman-krouglicof stereo, ideal plane", -1, -1, *pair.rms_ideal_px, -1);
    }
  }
  return status;
}

}  // namespace

int main(int argc, char** argv) {
  rovdepth::app::CommandLine parser(
      "rovdepth-calibration-bench", "",
      "Calibrates Debian opencv-doc's 13 chessboard stereo pairs with Zhang's method and\n"
      "Rahman-Krouglicof's and prints their RMS and run time beside OpenCV's own\n"
      "calibration of the same corners (and of its classic detector's corners).");
  if (auto exit_code = parser.Parse(argc, argv)) return *exit_code;
  return Run();
}
