// Issue 11 §5: on opencv-doc's 13 chessboard pairs, both methods are no worse than OpenCV's own
// calibration in the same run (per-camera calibrateCamera, then stereoCalibrate, default flags,
// on the same corners), and no worse than the figures measured with OpenCV's classic detector
// (findChessboardCorners + cornerSubPix: left 0.408 px, right 0.458 px, stereo 0.444 px).
// Skipped where the Debian opencv-doc package is absent.

#include <gtest/gtest.h>

#include <chrono>
#include <cstdio>

#include "calibration/calibration.h"
#include "calibration/opencv_doc_pairs.h"

namespace rovdepth::calibration {
namespace {

// Generous: the methods differ (Rahman–Krouglicof minimises in the ideal plane, with a robust
// loss, and its model is not OpenCV's), so "no worse" is held to 15 % plus 0.02 px.
constexpr double kMarginFactor = 1.15, kMarginPx = 0.02;
constexpr double kClassicLeftPx = 0.408, kClassicRightPx = 0.458, kClassicStereoPx = 0.444;

TEST(OpenCvDocPairs, BothMethodsNoWorseThanOpenCv) {
  if (auto why = testing::WhyOpenCvDocMissing()) GTEST_SKIP() << *why;
  const Board board{Board::Kind::kChessboard, 9, 6, 25};
  const testing::OpenCvDocSet set = testing::DetectOpenCvDoc(board);
  ASSERT_TRUE(set.refusal.empty()) << set.refusal;
  ASSERT_EQ(set.views.size(), 13u);
  const testing::OpenCvBaseline baseline =
      testing::CalibrateWithOpenCv(set.views, board, set.image_size);
  std::printf("%-20s %9s %9s %9s %8s\n", "method", "left px", "right px", "stereo px", "seconds");
  std::printf("%-20s %9.3f %9.3f %9.3f %8.2f\n", "opencv (baseline)", baseline.left_px,
              baseline.right_px, baseline.stereo_px, baseline.seconds);
  for (Method method : {Method::kZhang, Method::kRahmanKrouglicof}) {
    Options options;
    options.method = method;
    const auto outcome = Calibrate(set.views, board, set.image_size, true, options);
    ASSERT_TRUE(std::holds_alternative<Result>(outcome)) << std::get<Refusal>(outcome).reason;
    const Result& result = std::get<Result>(outcome);
    std::printf("%-20s %9.3f %9.3f %9.3f %8.2f\n", MethodName(method), result.rms_left_px,
                result.rms_right_px, result.rms_px, result.seconds);
    EXPECT_LE(result.rms_left_px, kMarginFactor * baseline.left_px + kMarginPx)
        << MethodName(method);
    EXPECT_LE(result.rms_right_px, kMarginFactor * baseline.right_px + kMarginPx)
        << MethodName(method);
    EXPECT_LE(result.rms_px, kMarginFactor * baseline.stereo_px + kMarginPx) << MethodName(method);
    EXPECT_LE(result.rms_left_px, kClassicLeftPx) << MethodName(method);
    EXPECT_LE(result.rms_right_px, kClassicRightPx) << MethodName(method);
    EXPECT_LE(result.rms_px, kClassicStereoPx) << MethodName(method);
    // The rig is the opencv-doc pair's: about 3.3 squares apart (a known property of the set,
    // whose stereo_calib sample reports T ≈ (−3.3, 0.04, −0.02) in squares).
    EXPECT_NEAR(result.rig.baseline_mm() / board.square_mm, 3.3, 0.3) << MethodName(method);
    for (const ViewResult& view : result.views) EXPECT_TRUE(view.used) << view.name;
    if (method == Method::kZhang) {
      // The joint refinement starts where the baseline's stereoCalibrate (intrinsics fixed)
      // ends, so it can only lower the RMS; by little, since these views cover the image.
      EXPECT_LE(result.rms_px, baseline.stereo_px + 1e-6);
      EXPECT_GE(result.rms_px, 0.9 * baseline.stereo_px);
    }
  }
}

}  // namespace
}  // namespace rovdepth::calibration
