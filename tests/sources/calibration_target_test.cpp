// The synthetic calibration target (sources/calibration_target.h): its poses, its pattern, and
// its accuracy claim: OpenCV's corner detector finds the rendered inner corners within about
// 0.1 px of their true projections.

#include "sources/calibration_target.h"

#include <gtest/gtest.h>

#include <algorithm>
#include <chrono>
#include <cmath>
#include <cstdlib>
#include <filesystem>
#include <iostream>

#include <opencv2/calib3d.hpp>
#include <opencv2/imgproc.hpp>

#include "config/rovdepth_config.h"

namespace rovdepth::sources {
namespace {

camera::StereoRig DiveRig() {
  const auto loaded =
      config::LoadConfig(std::filesystem::path(ROVDEPTH_SOURCE_DIR) / "config/synthetic-dive.json");
  EXPECT_TRUE(loaded.ok()) << loaded.error;
  return loaded.config->rig;
}

// Distances between detected and true corners; the detector may number the board from either
// end (a 9x6 board looks the same turned by 180 deg), so the closer of the two orders counts.
std::vector<double> CornerErrors(const std::vector<cv::Point2f>& detected,
                                 const std::vector<cv::Point2d>& truth) {
  std::vector<double> forward, backward;
  for (size_t i = 0; i < truth.size(); ++i) {
    const cv::Point2d d(detected[i].x, detected[i].y);
    forward.push_back(cv::norm(d - truth[i]));
    backward.push_back(cv::norm(d - truth[truth.size() - 1 - i]));
  }
  const auto sum = [](const std::vector<double>& e) {
    double s = 0;
    for (double x : e) s += x;
    return s;
  };
  return sum(forward) <= sum(backward) ? forward : backward;
}

struct ErrorSummary {
  double rms = 0, max = 0;
  int corners = 0;
  int images = 0, detected = 0;
  double sb_only_rms = 0;  // findChessboardCornersSB's own corners, before cornerSubPix
};

// Renders `views` views of `rig`, detects the board with findChessboardCornersSB (default
// flags), refines the corners with cornerSubPix (9x9 window) as a calibration would, and
// compares them with the true projections.
ErrorSummary DetectionErrors(const camera::StereoRig& rig, int views, double noise_sigma_dn) {
  CalibrationTargetOptions options;
  options.views = views;
  options.noise_sigma_dn = noise_sigma_dn;
  const CalibrationTargetRenderer renderer(rig, options);
  std::string error;
  const auto poses = renderer.ChoosePoses(error);
  EXPECT_TRUE(poses) << error;
  ErrorSummary summary;
  double sum_sq = 0, sb_sum_sq = 0;
  if (!poses) return summary;
  for (size_t i = 0; i < poses->size(); ++i) {
    const CalibrationView view = renderer.Render((*poses)[i], 100 + i);
    for (const bool right : {false, true}) {
      ++summary.images;
      const cv::Mat& image = right ? view.right : view.left;
      std::vector<cv::Point2f> detected;
      if (!cv::findChessboardCornersSB(image, cv::Size(options.cols, options.rows), detected)) {
        std::cout << "view " << i << (right ? " right" : " left") << ": board not found\n";
        continue;
      }
      ++summary.detected;
      const std::vector<cv::Point2d> truth = renderer.ProjectCorners((*poses)[i], right);
      for (double e : CornerErrors(detected, truth)) sb_sum_sq += e * e;
      cv::cornerSubPix(image, detected, cv::Size(4, 4), cv::Size(-1, -1),
                       cv::TermCriteria(cv::TermCriteria::EPS + cv::TermCriteria::COUNT, 50, 1e-4));
      double view_max = 0;
      for (double e : CornerErrors(detected, truth)) {
        sum_sq += e * e;
        view_max = std::max(view_max, e);
        ++summary.corners;
      }
      summary.max = std::max(summary.max, view_max);
      if (view_max > 0.3)
        std::cout << "view " << i << (right ? " right" : " left") << ": max error " << view_max
                  << " px\n";
    }
  }
  if (summary.corners > 0) {
    summary.rms = std::sqrt(sum_sq / summary.corners);
    summary.sb_only_rms = std::sqrt(sb_sum_sq / summary.corners);
  }
  return summary;
}

TEST(CalibrationTarget, OptionsRefuseValuesOutOfRange) {
  EXPECT_FALSE(CalibrationTargetOptions{}.Check());
  CalibrationTargetOptions options;
  options.cols = 1;
  EXPECT_EQ(options.Check().value_or(""), "cols = 1: expected 2 .. 40");
  options = {};
  options.square_mm = 0;
  EXPECT_EQ(options.Check().value_or(""), "square_mm = 0: expected > 0 and <= 1000");
  options = {};
  options.views = 0;
  EXPECT_EQ(options.Check().value_or(""), "views = 0: expected 1 .. 200");
  options = {};
  options.noise_sigma_dn = -1;
  EXPECT_EQ(options.Check().value_or(""), "noise_sigma_dn = -1: expected 0 .. 20");
}

TEST(CalibrationTarget, BoardCornersRowByRowFromTheFirstInnerCorner) {
  CalibrationTargetOptions options;
  options.cols = 3;
  options.rows = 2;
  options.square_mm = 10;
  const auto corners = BoardCorners(options);
  ASSERT_EQ(corners.size(), 6u);
  EXPECT_EQ(corners[0], Eigen::Vector3d(0, 0, 0));
  EXPECT_EQ(corners[2], Eigen::Vector3d(20, 0, 0));
  EXPECT_EQ(corners[3], Eigen::Vector3d(0, 10, 0));
  EXPECT_EQ(corners[5], Eigen::Vector3d(20, 10, 0));
}

TEST(CalibrationTarget, RadialDistortionRescaledKeepsTheLensShape) {
  const camera::StereoRig rig = DiveRig();
  std::string error;
  const auto scaled = WithRadialDistortionScaled(rig, -0.14, error);
  ASSERT_TRUE(scaled) << error;
  EXPECT_DOUBLE_EQ(scaled->left.k1, -0.14);
  EXPECT_DOUBLE_EQ(scaled->left.k2, rig.left.k2 * 0.5);
  EXPECT_DOUBLE_EQ(scaled->left.k3, rig.left.k3 * 0.5);
  // The right lens by the left's factor: the pair keeps its difference.
  EXPECT_DOUBLE_EQ(scaled->right.k1, rig.right.k1 * 0.5);
  EXPECT_DOUBLE_EQ(scaled->right.k2, rig.right.k2 * 0.5);
  EXPECT_EQ(scaled->left.p1, rig.left.p1);
  // At the rig's own k1 it is the rig.
  const auto same = WithRadialDistortionScaled(rig, rig.left.k1, error);
  ASSERT_TRUE(same);
  EXPECT_DOUBLE_EQ(same->right.k1, rig.right.k1);
  EXPECT_DOUBLE_EQ(same->right.k3, rig.right.k3);
  const auto none = WithRadialDistortionScaled(rig, 0, error);
  ASSERT_TRUE(none);
  EXPECT_EQ(none->left.k1, 0);
  EXPECT_EQ(none->left.k2, 0);
  EXPECT_EQ(none->right.k3, 0);
  EXPECT_FALSE(WithRadialDistortionScaled(*none, -0.2, error));
  EXPECT_EQ(error, "the left camera has k1 = 0: nothing to scale k2, k3 from");
}

TEST(CalibrationTarget, PosesCoverTheImageCornersAndKeepEveryCornerInside) {
  const camera::StereoRig rig = DiveRig();
  CalibrationTargetOptions options;
  const CalibrationTargetRenderer renderer(rig, options);
  std::string error;
  const auto poses = renderer.ChoosePoses(error);
  ASSERT_TRUE(poses) << error;
  ASSERT_EQ(poses->size(), 15u);
  const cv::Size size = rig.image_size;
  // Corners seen near each image corner (within a fifth of the image), and tilts that differ.
  std::array<bool, 4> near_corner{};
  double min_tilt_deg = 90, max_tilt_deg = 0;
  for (const auto& pose : *poses) {
    for (const bool right : {false, true}) {
      for (const cv::Point2d& p : renderer.ProjectCorners(pose, right)) {
        EXPECT_GE(p.x, options.margin_px);
        EXPECT_GE(p.y, options.margin_px);
        EXPECT_LE(p.x, size.width - 1 - options.margin_px);
        EXPECT_LE(p.y, size.height - 1 - options.margin_px);
        if (right) continue;
        const bool left_side = p.x < size.width / 5.0, top = p.y < size.height / 5.0;
        const bool right_side = p.x > size.width * 0.8, bottom = p.y > size.height * 0.8;
        near_corner[0] = near_corner[0] || (left_side && top);
        near_corner[1] = near_corner[1] || (right_side && top);
        near_corner[2] = near_corner[2] || (left_side && bottom);
        near_corner[3] = near_corner[3] || (right_side && bottom);
      }
    }
    const double tilt_deg = std::acos(std::abs(pose.rotation()(2, 2))) * 180 / 3.14159265358979;
    min_tilt_deg = std::min(min_tilt_deg, tilt_deg);
    max_tilt_deg = std::max(max_tilt_deg, tilt_deg);
  }
  for (int c = 0; c < 4; ++c) EXPECT_TRUE(near_corner[c]) << "image corner " << c;
  EXPECT_GT(max_tilt_deg - min_tilt_deg, 15);
  EXPECT_GT(min_tilt_deg, 5);  // never a frontal view, which Zhang's method cannot use
}

TEST(CalibrationTarget, SquaresAreBlackAndWhiteWhereTheyProject) {
  const camera::StereoRig rig = DiveRig();
  CalibrationTargetOptions options;
  options.views = 1;
  options.noise_sigma_dn = 0;
  const CalibrationTargetRenderer renderer(rig, options);
  std::string error;
  const auto poses = renderer.ChoosePoses(error);
  ASSERT_TRUE(poses) << error;
  const CalibrationView view = renderer.Render(poses->front(), 1);
  ASSERT_EQ(view.left.type(), CV_8UC1);
  ASSERT_EQ(view.left.size(), rig.image_size);
  const double s = options.square_mm;
  const auto grey_at = [&](const cv::Mat& image, const camera::CameraIntrinsics& camera,
                           const geometry::RigidTransform& camera_from_world, double x, double y) {
    const cv::Point2d p = camera.Project(camera_from_world * Eigen::Vector3d(x, y, 0));
    return static_cast<int>(image.at<uint8_t>(cvRound(p.y), cvRound(p.x)));
  };
  const geometry::RigidTransform& pose = poses->front();
  const geometry::RigidTransform right_pose = rig.right_from_left * pose;
  // Square (0, 0) is black, (1, 0) and (0, 1) white, the margin white.
  EXPECT_LT(grey_at(view.left, rig.left, pose, 0.5 * s, 0.5 * s), 50);
  EXPECT_GT(grey_at(view.left, rig.left, pose, 1.5 * s, 0.5 * s), 170);
  EXPECT_GT(grey_at(view.left, rig.left, pose, 0.5 * s, 1.5 * s), 170);
  EXPECT_GT(grey_at(view.left, rig.left, pose, -1.5 * s, 0.5 * s), 170);
  EXPECT_LT(grey_at(view.right, rig.right, right_pose, 0.5 * s, 0.5 * s), 50);
  EXPECT_GT(grey_at(view.right, rig.right, right_pose, 1.5 * s, 0.5 * s), 170);
}

// The accuracy claim, on the dive's wide-angle lens with its sensor noise and without
// distortion. The detector may miss a board now and then (most often small, tilted ones near an
// image corner), which is the detector's matter; the corners it finds must be where the truth
// puts them. (findChessboardCornersSB's own corners, before cornerSubPix, are printed: about
// 0.25 px RMS on the dive lens, measured.)
TEST(CalibrationTarget, DetectedCornersLieWithinATenthOfAPixelOfTheTruth) {
  std::string error;
  for (const double k1 : {-0.28, 0.0}) {
    const auto rig = WithRadialDistortionScaled(DiveRig(), k1, error);
    ASSERT_TRUE(rig) << error;
    const auto start = std::chrono::steady_clock::now();
    const ErrorSummary errors = DetectionErrors(*rig, 9, 2.0);
    const double seconds =
        std::chrono::duration<double>(std::chrono::steady_clock::now() - start).count();
    std::cout << "k1 " << k1 << ", 9 stereo views: board found in " << errors.detected << "/"
              << errors.images << " images; " << errors.corners << " corners, RMS " << errors.rms
              << " px, max " << errors.max << " px (findChessboardCornersSB alone: RMS "
              << errors.sb_only_rms << " px); " << seconds << " s with detection\n";
    EXPECT_GE(errors.detected, errors.images - 2) << "k1 " << k1;
    EXPECT_EQ(errors.corners, errors.detected * 54);
    EXPECT_LT(errors.rms, 0.1) << "k1 " << k1;
    EXPECT_LT(errors.max, 0.35) << "k1 " << k1;
  }
}

TEST(CalibrationTarget, RefusesABoardNoPoseOfWhichFitsTheImages) {
  CalibrationTargetOptions options;
  options.cols = 40;
  options.rows = 40;
  options.square_mm = 100;
  options.views = 1;
  options.margin_px = 200;
  camera::StereoRig rig = DiveRig();
  rig.image_size = {160, 120};
  rig.left.cx_px = rig.right.cx_px = 80;
  rig.left.cy_px = rig.right.cy_px = 60;
  const CalibrationTargetRenderer renderer(rig, options);
  std::string error;
  EXPECT_FALSE(renderer.ChoosePoses(error));
  EXPECT_NE(error.find("no pose of the 40x40 board"), std::string::npos) << error;
}

}  // namespace
}  // namespace rovdepth::sources
