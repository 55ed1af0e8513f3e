// The synthetic dive through a rig in the photogrammetric model (issue 11 §1): it renders
// through the model in force, so its ground truth agrees with that model's own projection.

#include <gtest/gtest.h>

#include <Eigen/Core>
#include <cmath>

#include <opencv2/core.hpp>
#include <opencv2/imgproc.hpp>

#include "camera/model_conversion.h"
#include "sources/dive_testing.h"
#include "sources/shared_dive.h"
#include "sources/synthetic_dive.h"

namespace rovdepth::sources {
namespace {

namespace dt = rovdepth::sources::testing;

// The shipped rig at 1/4 size, each camera given in the photogrammetric model (affinity and shear
// too, which OpenCV's model cannot carry), its OpenCV fields the nearest equivalent as the config
// reader sets them.
camera::StereoRig PhotogrammetricRig(const dt::ShippedDive& shipped) {
  camera::StereoRig rig = dt::ScaledRig(shipped.rig, 4);
  for (camera::CameraIntrinsics* c : {&rig.left, &rig.right}) {
    camera::PhotogrammetricModel model = camera::PhotogrammetricFromOpenCv(*c, rig.image_size);
    model.b1 = c == &rig.left ? 0.006 : -0.004;
    model.b2 = 0.003;
    *c = camera::OpenCvFromPhotogrammetric(model, rig.image_size);
    c->photogrammetric = model;
  }
  return rig;
}

struct Render {
  dt::ShippedDive shipped = dt::LoadShippedDive();
  camera::StereoRig rig = PhotogrammetricRig(shipped);
  SyntheticDive dive{rig, dt::TestOptions(), dt::ShippedWorkspace(shipped)};
};

const Render& Rendered() {
  static const Render render;
  return render;
}

// The ray of a pixel under the photogrammetric model: its closed form, not the renderer's.
Eigen::Vector3d Ray(const camera::CameraIntrinsics& c, double u, double v) {
  const Eigen::Vector2d ideal = c.photogrammetric->IdealFromPixel(u, v);
  return Eigen::Vector3d(ideal.x(), ideal.y(), 1).normalized();
}

TEST(PhotogrammetricDive, RendersAScene) {
  const Render& r = Rendered();
  const cv::Mat& depth = r.dive.GroundTruthDepthLeft();
  ASSERT_EQ(depth.size(), r.rig.image_size);
  EXPECT_GT(cv::countNonZero(depth > 0), 0.5 * depth.total()) << "most pixels see a surface";
  cv::Scalar mean, spread;
  cv::meanStdDev(r.dive.CleanLeft(), mean, spread);
  EXPECT_GT(spread[1], 5) << "a textured image, not a flat one";
}

TEST(PhotogrammetricDive, GroundTruthDepthAgreesWithTheModelsProjection) {
  const Render& r = Rendered();
  const cv::Mat& depth = r.dive.GroundTruthDepthLeft();
  int checked = 0;
  for (int v = 1; v < depth.rows; v += 5) {
    for (int u = 2; u < depth.cols; u += 6) {
      const float z = depth.at<float>(v, u);
      if (z <= 0) continue;
      const Eigen::Vector3d ray = Ray(r.rig.left, u, v);
      const double distance = r.dive.RayDistance(Eigen::Vector3d::Zero(), ray);
      ASSERT_TRUE(std::isfinite(distance)) << "pixel " << u << "," << v;
      EXPECT_NEAR(distance * ray.z(), z, 0.01) << "pixel " << u << "," << v;
      // The point projects back onto its pixel through the model (Newton, the other direction).
      const cv::Point2d pixel = r.rig.left.Project(distance * ray);
      EXPECT_NEAR(pixel.x, u, 1e-4);
      EXPECT_NEAR(pixel.y, v, 1e-4);
      ++checked;
    }
  }
  EXPECT_GT(checked, 1000);
}

TEST(PhotogrammetricDive, RightGroundTruthAgreesWithTheRightModel) {
  const Render& r = Rendered();
  const cv::Mat& depth = r.dive.GroundTruthDepthLeft();
  const cv::Mat& right_depth = r.dive.GroundTruthDepthRight();
  const Eigen::Vector3d right_centre = r.rig.right_from_left.inverse().translation_mm();
  int samples = 0, agree = 0, agree_through_equivalent = 0;
  for (int v = 10; v < depth.rows - 10; v += 6) {
    for (int u = 10; u < depth.cols - 10; u += 7) {
      const float z = depth.at<float>(v, u);
      if (z <= 0) continue;
      const Eigen::Vector3d ray = Ray(r.rig.left, u, v);
      const Eigen::Vector3d point = ray * (z / ray.z());
      const Eigen::Vector3d to_point = point - right_centre;
      if (std::abs(r.dive.RayDistance(right_centre, to_point.normalized()) - to_point.norm()) >
          0.05) {
        continue;  // occluded in the right view
      }
      const Eigen::Vector3d in_right = r.rig.right_from_left * point;
      const cv::Point2d pixel = r.rig.right.Project(in_right);
      if (pixel.x < 0.5 || pixel.y < 0.5 || pixel.x > right_depth.cols - 1.5 ||
          pixel.y > right_depth.rows - 1.5) {
        continue;
      }
      ++samples;
      // Bilinear ground truth at the projected point, against the point's own depth.
      cv::Mat patch;
      cv::getRectSubPix(right_depth, {1, 1}, cv::Point2f(pixel.x, pixel.y), patch, CV_32F);
      agree += std::abs(patch.at<float>(0, 0) - in_right.z()) < 0.005 * in_right.z();
      // The same through the OpenCV equivalent lands elsewhere often enough to tell.
      camera::CameraIntrinsics equivalent = r.rig.right;
      equivalent.photogrammetric.reset();
      const cv::Point2d elsewhere = equivalent.Project(in_right);
      agree_through_equivalent += std::hypot(elsewhere.x - pixel.x, elsewhere.y - pixel.y) < 0.02;
    }
  }
  ASSERT_GT(samples, 500);
  EXPECT_GT(agree, 0.95 * samples);
  EXPECT_LT(agree_through_equivalent, 0.5 * samples)
      << "the rig's OpenCV equivalent should differ from its model by more than 0.02 px";
}

}  // namespace
}  // namespace rovdepth::sources
