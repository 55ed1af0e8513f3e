#include "camera/rectifier.h"

#include <gtest/gtest.h>

#include <Eigen/Core>
#include <chrono>
#include <cmath>
#include <cstdio>
#include <opencv2/calib3d.hpp>
#include <opencv2/imgproc.hpp>

#include "camera/model_conversion.h"

namespace rovdepth::camera {
namespace {

// The rig of config/synthetic-dive.json: wide-angle lenses, a rotation of a few tenths of a
// degree between the cameras, so that rectification has work to do.
StereoRig DiveRig() {
  StereoRig rig;
  rig.image_size = {1280, 960};
  rig.left.fx_px = rig.left.fy_px = 700;
  rig.left.cx_px = 641.2;
  rig.left.cy_px = 481.7;
  rig.left.k1 = -0.28;
  rig.left.k2 = 0.09;
  rig.left.p1 = 0.0006;
  rig.left.p2 = -0.0004;
  rig.left.k3 = -0.012;
  rig.right.fx_px = 702.5;
  rig.right.fy_px = 701.8;
  rig.right.cx_px = 636.4;
  rig.right.cy_px = 478.9;
  rig.right.k1 = -0.276;
  rig.right.k2 = 0.087;
  rig.right.p1 = 0.0004;
  rig.right.p2 = -0.0002;
  rig.right.k3 = -0.011;
  rig.right_from_left = geometry::RigidTransform::Rotation({0.25, -0.35, 0.15}, 0.0076) *
                        geometry::RigidTransform::Translation({-100.2, 0.3, -0.5});
  return rig;
}

// Each camera given in the photogrammetric model (with affinity and shear OpenCV cannot carry),
// its OpenCV fields holding the nearest equivalent, as the config reader sets them.
StereoRig PhotogrammetricDiveRig() {
  StereoRig rig = DiveRig();
  for (CameraIntrinsics* camera : {&rig.left, &rig.right}) {
    PhotogrammetricModel model = PhotogrammetricFromOpenCv(*camera, rig.image_size);
    model.b1 = camera == &rig.left ? 0.004 : -0.003;
    model.b2 = 0.002;
    *camera = OpenCvFromPhotogrammetric(model, rig.image_size);
    camera->photogrammetric = model;
  }
  return rig;
}

// Images whose values are their own pixel coordinates: remapping them gives, at each rectified
// pixel, the source pixel the maps read (bilinear interpolation of a ramp is exact).
void CoordinateImages(cv::Size size, cv::Mat& us, cv::Mat& vs) {
  us.create(size, CV_32FC1);
  vs.create(size, CV_32FC1);
  for (int v = 0; v < size.height; ++v) {
    for (int u = 0; u < size.width; ++u) {
      us.at<float>(v, u) = static_cast<float>(u);
      vs.at<float>(v, u) = static_cast<float>(v);
    }
  }
}

// Points that fall on whole rectified pixels in both images (whole disparities): for each, the
// source pixel the rectifier reads there must be where the camera's model in force projects it,
// so the point lands on the same rectified row in both images. Returns the worst miss [px].
double WorstRowMiss(const StereoRig& rig) {
  const Rectifier rectifier(rig);
  const RectifiedGeometry& g = rectifier.geometry();
  cv::Mat us, vs, left_us, right_us, left_vs, right_vs;
  CoordinateImages(rig.image_size, us, vs);
  rectifier.Rectify(us, us, left_us, right_us);
  rectifier.Rectify(vs, vs, left_vs, right_vs);
  const Eigen::Matrix3d camera_from_rectified = [&] {
    Eigen::Matrix3d m;
    for (int i = 0; i < 3; ++i)
      for (int j = 0; j < 3; ++j) m(i, j) = g.rectified_from_camera(j, i);
    return m;
  }();
  double worst_px = 0;
  int points = 0;
  for (int v = 120; v < rig.image_size.height - 120; v += 60) {
    for (int u = 200; u < rig.image_size.width - 120; u += 60) {
      for (int disparity : {8, 40, 120}) {
        const double z_mm = g.focal_px * g.baseline_mm / disparity;
        const Eigen::Vector3d in_rectified((u - g.cx_px) / g.focal_px * z_mm,
                                           (v - g.cy_px) / g.focal_px * z_mm, z_mm);
        const Eigen::Vector3d in_left = camera_from_rectified * in_rectified;
        const Eigen::Vector3d in_right = rig.right_from_left * in_left;
        const cv::Point2d seen_left = rig.left.Project(in_left);
        const cv::Point2d seen_right = rig.right.Project(in_right);
        const int right_u = u - disparity;
        worst_px = std::max({worst_px,
                             std::hypot(left_us.at<float>(v, u) - seen_left.x,
                                        left_vs.at<float>(v, u) - seen_left.y),
                             std::hypot(right_us.at<float>(v, right_u) - seen_right.x,
                                        right_vs.at<float>(v, right_u) - seen_right.y)});
        ++points;
      }
    }
  }
  EXPECT_GT(points, 200);
  return worst_px;
}

TEST(Rectifier, PhotogrammetricRigPutsPointsOnTheSameRow) {
  const double worst_px = WorstRowMiss(PhotogrammetricDiveRig());
  std::printf("photogrammetric dive rig: worst miss %.4f px\n", worst_px);
  // The maps are fixed point (1/32 px): 0.022 px at worst from that alone.
  EXPECT_LT(worst_px, 0.05);
}

TEST(Rectifier, OpenCvRigPutsPointsOnTheSameRow) {
  const double worst_px = WorstRowMiss(DiveRig());
  std::printf("OpenCV dive rig: worst miss %.4f px\n", worst_px);
  EXPECT_LT(worst_px, 0.05);
}

// An OpenCV rig's maps are still initUndistortRectifyMap's, bit for bit.
TEST(Rectifier, OpenCvRigIsUnchanged) {
  const StereoRig rig = DiveRig();
  const Rectifier rectifier(rig);
  cv::Mat us, vs, left_us, right_us;
  CoordinateImages(rig.image_size, us, vs);
  rectifier.Rectify(us, us, left_us, right_us);

  cv::Matx33d r;
  for (int i = 0; i < 3; ++i)
    for (int j = 0; j < 3; ++j) r(i, j) = rig.right_from_left.rotation()(i, j);
  const Eigen::Vector3d& t = rig.right_from_left.translation_mm();
  cv::Mat r1, r2, p1, p2, q, map1, map2, expected;
  cv::stereoRectify(rig.left.CameraMatrix(), rig.left.DistortionCoefficients(),
                    rig.right.CameraMatrix(), rig.right.DistortionCoefficients(), rig.image_size, r,
                    cv::Vec3d(t.x(), t.y(), t.z()), r1, r2, p1, p2, q, cv::CALIB_ZERO_DISPARITY, 0,
                    rig.image_size);
  cv::initUndistortRectifyMap(rig.left.CameraMatrix(), rig.left.DistortionCoefficients(), r1, p1,
                              rig.image_size, CV_16SC2, map1, map2);
  cv::remap(us, expected, map1, map2, cv::INTER_LINEAR, cv::BORDER_CONSTANT);
  EXPECT_EQ(cv::norm(left_us, expected, cv::NORM_INF), 0);
}

// The rectified images of a photogrammetric rig differ from its OpenCV equivalent's by that
// equivalent's conversion error, not by anything larger: both choose the same rectified cameras.
TEST(Rectifier, PhotogrammetricRigSharesItsEquivalentsGeometry) {
  StereoRig rig = PhotogrammetricDiveRig();
  const Rectifier exact(rig);
  rig.left.photogrammetric.reset();
  rig.right.photogrammetric.reset();
  const Rectifier equivalent(rig);
  EXPECT_EQ(exact.geometry().focal_px, equivalent.geometry().focal_px);
  EXPECT_EQ(exact.geometry().cx_px, equivalent.geometry().cx_px);
  EXPECT_EQ(exact.geometry().disparity_to_depth, equivalent.geometry().disparity_to_depth);
}

TEST(Rectifier, PhotogrammetricMapsBuildTime) {
  const StereoRig rig = PhotogrammetricDiveRig();
  const auto start = std::chrono::steady_clock::now();
  const Rectifier rectifier(rig);
  const double ms =
      std::chrono::duration<double, std::milli>(std::chrono::steady_clock::now() - start).count();
  std::printf("photogrammetric maps at 1280x960: %.0f ms (%d threads)\n", ms, cv::getNumThreads());
  EXPECT_GT(rectifier.geometry().focal_px, 0);
}

}  // namespace
}  // namespace rovdepth::camera
