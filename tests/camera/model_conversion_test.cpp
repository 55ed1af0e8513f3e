#include "camera/model_conversion.h"

#include <gtest/gtest.h>

#include <Eigen/Core>
#include <cmath>
#include <cstdio>

namespace rovdepth::camera {
namespace {

const cv::Size kDiveImage(1280, 960);

// The left lens of config/synthetic-dive.json (wide angle, about 85 deg across).
CameraIntrinsics DiveLeftLens() {
  CameraIntrinsics c;
  c.fx_px = 700;
  c.fy_px = 700;
  c.cx_px = 641.2;
  c.cy_px = 481.7;
  c.k1 = -0.28;
  c.k2 = 0.09;
  c.p1 = 0.0006;
  c.p2 = -0.0004;
  c.k3 = -0.012;
  return c;
}

PhotogrammetricModel LinearModel() {
  PhotogrammetricModel m;
  m.principal_distance_px = 812.5;
  m.x0_px = 633.25;
  m.y0_px = 470.5;
  m.b1 = 0.0042;
  m.b2 = -0.0013;
  return m;
}

TEST(ModelConversion, LinearPartIsExactBothWays) {
  const PhotogrammetricModel m = LinearModel();
  ConversionReport to_opencv, back;
  const CameraIntrinsics opencv = OpenCvFromPhotogrammetric(m, kDiveImage, &to_opencv);
  EXPECT_DOUBLE_EQ(opencv.fx_px, 812.5 / 1.0042);
  EXPECT_DOUBLE_EQ(opencv.fy_px, 812.5);
  EXPECT_DOUBLE_EQ(opencv.skew, 0.0013);
  EXPECT_DOUBLE_EQ(opencv.cx_px, 633.25);
  EXPECT_DOUBLE_EQ(opencv.cy_px, 470.5);
  for (double k : {opencv.k1, opencv.k2, opencv.k3, opencv.p1, opencv.p2}) {
    EXPECT_NEAR(k, 0, 1e-12);
  }
  EXPECT_LT(to_opencv.max_px, 1e-9);
  EXPECT_FALSE(opencv.photogrammetric.has_value());

  const PhotogrammetricModel again = PhotogrammetricFromOpenCv(opencv, kDiveImage, &back);
  EXPECT_LT(back.max_px, 1e-9);
  EXPECT_NEAR(again.principal_distance_px, m.principal_distance_px, 1e-9);
  EXPECT_NEAR(again.x0_px, m.x0_px, 1e-9);
  EXPECT_NEAR(again.y0_px, m.y0_px, 1e-9);
  EXPECT_NEAR(again.b1, m.b1, 1e-12);
  EXPECT_NEAR(again.b2, m.b2, 1e-12);
  for (double k : {again.k1, again.k2, again.k3, again.p1, again.p2}) EXPECT_NEAR(k, 0, 1e-12);

  // Both project every point to the same pixel, to 1e-9 px.
  CameraIntrinsics in_force = opencv;
  in_force.photogrammetric = again;
  for (const Eigen::Vector3d& point :
       {Eigen::Vector3d(0, 0, 1), Eigen::Vector3d(-400, 250, 600), Eigen::Vector3d(3, -2, 4)}) {
    const cv::Point2d a = opencv.Project(point), b = in_force.Project(point);
    EXPECT_NEAR(a.x, b.x, 1e-9);
    EXPECT_NEAR(a.y, b.y, 1e-9);
  }
}

// Worst disagreement within `radius_px` of the principal point between `lens` (OpenCV) and
// `converted` (photogrammetric): the lens's ray of each pixel, to the converted model's pixel.
double WorstWithin(const CameraIntrinsics& lens, const PhotogrammetricModel& converted,
                   double radius_px) {
  double worst_px = 0;
  for (double v = 0; v < kDiveImage.height; v += 4) {
    for (double u = 0; u < kDiveImage.width; u += 4) {
      if (std::hypot(u - lens.cx_px, v - lens.cy_px) >= radius_px) continue;
      const auto ideal = lens.IdealFromPixel(u, v);
      EXPECT_TRUE(ideal) << u << ", " << v;
      if (!ideal) continue;
      const auto pixel = converted.PixelFromIdeal(*ideal, Eigen::Vector2d(u, v));
      EXPECT_TRUE(pixel) << u << ", " << v;
      if (pixel) worst_px = std::max(worst_px, (*pixel - Eigen::Vector2d(u, v)).norm());
    }
  }
  return worst_px;
}

// The bounds stated in camera/model_conversion.h, measured with this test.
TEST(ModelConversion, DiveLensToPhotogrammetricAndBackStaysWithinItsBound) {
  const CameraIntrinsics lens = DiveLeftLens();
  ConversionReport there, back;
  const PhotogrammetricModel m = PhotogrammetricFromOpenCv(lens, kDiveImage, &there);
  ASSERT_EQ(m.Check(), std::nullopt);
  EXPECT_NEAR(m.k1, 0.28, 0.1) << "barrel in OpenCV's direction is pincushion in Fraser's";
  const CameraIntrinsics again = OpenCvFromPhotogrammetric(m, kDiveImage, &back);
  const double central_px = WorstWithin(lens, m, 640);
  std::printf("dive lens -> photogrammetric: max %.3f px, rms %.3f px; within 640 px %.3f px\n",
              there.max_px, there.rms_px, central_px);
  std::printf("photogrammetric -> OpenCV: max %.3f px, rms %.3f px\n", back.max_px, back.rms_px);
  EXPECT_LT(there.rms_px, 1.0);
  EXPECT_LT(central_px, 1.5);
  EXPECT_GT(there.inside_circle_fraction, 0.999);
  EXPECT_LT(there.inside_circle_fraction, 1.0) << "the far corners are beyond this lens's circle";
  // The far corners, where this lens is about to fold, are what a Fraser polynomial of degree 7
  // cannot follow.
  EXPECT_LT(there.max_px, 35);
  EXPECT_LT(back.rms_px, 0.8);
  EXPECT_FALSE(there.lost.empty());

  // From the original pixels: the original lens's ray, through the twice-converted lens. The
  // image's far corners lie beyond that lens's image circle (its polynomial folds back there):
  // such pixels see nothing, in the dive too.
  double worst_px = 0;
  int outside_circle = 0, pixels = 0;
  for (double v = 0; v < kDiveImage.height; v += 4) {
    for (double u = 0; u < kDiveImage.width; u += 4) {
      ++pixels;
      const auto ideal = lens.IdealFromPixel(u, v);
      if (!ideal) {
        ++outside_circle;
        EXPECT_GT(std::hypot(u - lens.cx_px, v - lens.cy_px), 780) << u << ", " << v;
        continue;
      }
      if (std::hypot(u - lens.cx_px, v - lens.cy_px) >= 640) continue;
      const cv::Point2d p = again.Project(Eigen::Vector3d(ideal->x(), ideal->y(), 1));
      worst_px = std::max(worst_px, std::hypot(p.x - u, p.y - v));
    }
  }
  std::printf(
      "OpenCV -> photogrammetric -> OpenCV within 640 px: max %.3f px (%d of %d pixels "
      "beyond the image circle)\n",
      worst_px, outside_circle, pixels);
  EXPECT_LT(worst_px, 0.5);
  EXPECT_LT(outside_circle, pixels / 1000);
  // The centre is where the models agree best.
  const auto centre = lens.IdealFromPixel(700, 500);
  const cv::Point2d p = again.Project(Eigen::Vector3d(centre->x(), centre->y(), 1));
  EXPECT_LT(std::hypot(p.x - 700, p.y - 500), 0.02);
}

// A lens of a third of the dive's distortion converts to a tenth of a pixel.
TEST(ModelConversion, ModerateLensConvertsToATenthOfAPixel) {
  CameraIntrinsics lens = DiveLeftLens();
  lens.k1 = -0.1;
  lens.k2 = 0.09 / 2.8;
  lens.k3 = -0.012 / 2.8;
  ConversionReport there, back;
  const PhotogrammetricModel m = PhotogrammetricFromOpenCv(lens, kDiveImage, &there);
  OpenCvFromPhotogrammetric(m, kDiveImage, &back);
  EXPECT_LT(there.rms_px, 0.07);
  EXPECT_LT(there.max_px, 0.7);
  EXPECT_LT(WorstWithin(lens, m, 640), 0.1);
  EXPECT_LT(back.rms_px, 0.07);
}

TEST(ModelConversion, PhotogrammetricWithAffinityToOpenCvReportsWhatIsLost) {
  PhotogrammetricModel m = LinearModel();
  m.k1 = 0.2;
  m.k2 = 0.03;
  m.p1 = 2e-4;
  m.p2 = -3e-4;
  ConversionReport report;
  const CameraIntrinsics opencv = OpenCvFromPhotogrammetric(m, kDiveImage, &report);
  EXPECT_LT(opencv.k1, -0.1);
  EXPECT_NE(report.lost.find("b1"), std::string::npos) << report.lost;
  EXPECT_GT(report.max_px, 0);
  EXPECT_LT(report.max_px, 2.0);  // measured 1.54 px, at the far corners
  EXPECT_EQ(report.inside_circle_fraction, 1.0);
  EXPECT_LE(report.rms_px, report.max_px);
}

TEST(PhotogrammetricIntrinsics, IdealFromPixelAndProjectRoundTrip) {
  CameraIntrinsics camera = DiveLeftLens();
  camera.photogrammetric = PhotogrammetricFromOpenCv(camera, kDiveImage);
  camera.photogrammetric->b1 = 0.003;
  camera.photogrammetric->b2 = -0.002;
  for (double v = 0; v < kDiveImage.height; v += 60) {
    for (double u = 0; u < kDiveImage.width; u += 60) {
      // Closed form: every pixel has an ideal point, even beyond the lens's circle.
      const auto ideal = camera.IdealFromPixel(u, v);
      ASSERT_TRUE(ideal);
      if (std::hypot(u - camera.cx_px, v - camera.cy_px) > 700) continue;
      const cv::Point2d p = camera.Project(Eigen::Vector3d(ideal->x(), ideal->y(), 1) * 1234.5);
      EXPECT_NEAR(p.x, u, 1e-5);
      EXPECT_NEAR(p.y, v, 1e-5);
    }
  }
}

TEST(OpenCvIntrinsics, IdealFromPixelAndProjectRoundTrip) {
  CameraIntrinsics camera = DiveLeftLens();
  camera.skew = 0.001;
  for (double v = 0; v < kDiveImage.height; v += 60) {
    for (double u = 0; u < kDiveImage.width; u += 60) {
      const auto ideal = camera.IdealFromPixel(u, v);
      if (std::hypot(u - camera.cx_px, v - camera.cy_px) > 700) continue;
      ASSERT_TRUE(ideal) << u << ", " << v;
      const cv::Point2d p = camera.Project(Eigen::Vector3d(ideal->x(), ideal->y(), 1) * 50);
      EXPECT_NEAR(p.x, u, 1e-6);
      EXPECT_NEAR(p.y, v, 1e-6);
    }
  }
}

}  // namespace
}  // namespace rovdepth::camera
