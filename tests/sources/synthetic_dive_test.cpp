#include "sources/synthetic_dive.h"

#include <gmock/gmock.h>
#include <gtest/gtest.h>

#include <Eigen/Core>
#include <algorithm>
#include <chrono>
#include <cmath>
#include <map>
#include <memory>
#include <random>
#include <thread>
#include <vector>

#include <opencv2/calib3d.hpp>
#include <opencv2/imgproc.hpp>

#include "sources/dive_testing.h"
#include "sources/shared_dive.h"

namespace rovdepth::sources {
namespace {

namespace dt = rovdepth::sources::testing;
using dt::kFullSize;
using dt::kSanitized;
using dt::ScaledRig;
using dt::Shared;
using dt::TestOptions;
using ::testing::HasSubstr;

// Unit ray of a left pixel, independently of the renderer: OpenCV's iterative undistortion run
// to convergence.
Eigen::Vector3d LeftPixelRay(const camera::StereoRig& rig, double u, double v) {
  const std::vector<cv::Point2d> pixel = {{u, v}};
  std::vector<cv::Point2d> normalised;
  cv::undistortPoints(
      pixel, normalised, cv::Mat(rig.left.CameraMatrix()), rig.left.DistortionCoefficients(),
      cv::noArray(), cv::noArray(),
      cv::TermCriteria(cv::TermCriteria::COUNT | cv::TermCriteria::EPS, 200, 1e-15));
  return Eigen::Vector3d(normalised[0].x, normalised[0].y, 1).normalized();
}

double Ncc(const cv::Mat& a, const cv::Mat& b) {
  cv::Scalar mean_a, std_a, mean_b, std_b;
  cv::meanStdDev(a, mean_a, std_a);
  cv::meanStdDev(b, mean_b, std_b);
  if (std_a[0] <= 0 || std_b[0] <= 0) return 0;
  return cv::mean((a - mean_a[0]).mul(b - mean_b[0]))[0] / (std_a[0] * std_b[0]);
}

// --------------------------------------------------------------------------------- options

TEST(SyntheticDiveOptions, DefaultsAreValid) {
  EXPECT_EQ(SyntheticDiveOptions().Check(), std::nullopt);
}

TEST(SyntheticDiveOptions, CheckNamesTheBadFieldAndValue) {
  auto why = [](auto modify) {
    SyntheticDiveOptions options;
    modify(options);
    return options.Check().value_or("(accepted)");
  };
  EXPECT_THAT(why([](auto& o) { o.fps = 0; }), HasSubstr("fps = 0"));
  EXPECT_THAT(why([](auto& o) { o.fps = 500; }), HasSubstr("fps = 500"));
  EXPECT_THAT(why([](auto& o) { o.noise_sigma_dn = -1; }), HasSubstr("noise_sigma_dn = -1"));
  EXPECT_THAT(why([](auto& o) { o.haze = std::nan(""); }), HasSubstr("haze = nan"));
  EXPECT_THAT(why([](auto& o) { o.approach_clearance_mm = 0; }),
              HasSubstr("approach_clearance_mm = 0"));
  EXPECT_THAT(why([](auto& o) { o.max_range_mm = 100; }), HasSubstr("max_range_mm = 100"));
  EXPECT_THAT(why([](auto& o) { o.texture_samples_per_axis = 0; }),
              HasSubstr("texture_samples_per_axis = 0 is outside [1, 4]"));
  EXPECT_THAT(why([](auto& o) { o.render_threads = 0; }), HasSubstr("render_threads = 0"));
  EXPECT_THAT(why([](auto& o) { o.marine_snow_specks = -5; }),
              HasSubstr("marine_snow_specks = -5"));
  EXPECT_THAT(why([](auto& o) { o.vignetting = 1; }), HasSubstr("vignetting = 1"));
}

TEST(DiveWorkspace, CheckRefusesWhatCannotPlaceAScene) {
  EXPECT_EQ(DiveWorkspace().Check(), std::nullopt);
  DiveWorkspace behind;
  behind.tool_tip_at_approach_in_camera_mm.z() = -300;
  EXPECT_THAT(behind.Check().value_or(""), HasSubstr("tool_tip_at_approach_in_camera_mm"));
  DiveWorkspace long_axis;
  long_axis.tool_axis_at_approach_in_camera *= 2;
  EXPECT_THAT(long_axis.Check().value_or(""), HasSubstr("tool_axis_at_approach_in_camera"));
  DiveWorkspace vertical;
  vertical.tool_axis_at_approach_in_camera = -vertical.up_in_camera;
  EXPECT_THAT(vertical.Check().value_or(""), HasSubstr("within 10 deg of up_in_camera"));
}

// --------------------------------------------------------------------------------- render

TEST(SyntheticDive, RendersTheShippedRigOnceAsAnUnderwaterScene) {
  const SyntheticDive& dive = *Shared(kFullSize).dive;
  RecordProperty("render_seconds", std::to_string(dive.render_seconds()));

  const cv::Size size = Shared(kFullSize).rig.image_size;
  for (const cv::Mat* image : {&dive.CleanLeft(), &dive.CleanRight()}) {
    EXPECT_EQ(image->size(), size);
    EXPECT_EQ(image->type(), CV_8UC3);
  }
  for (const cv::Mat* depth : {&dive.GroundTruthDepthLeft(), &dive.GroundTruthDepthRight()}) {
    EXPECT_EQ(depth->size(), size);
    EXPECT_EQ(depth->type(), CV_32FC1);
    // Most of the view is scene, 0.5-3 m away.
    EXPECT_GT(cv::countNonZero(*depth > 0), 0.85 * size.area());
    double min_mm = 0, max_mm = 0;
    cv::minMaxLoc(*depth, &min_mm, &max_mm, nullptr, nullptr, *depth > 0);
    EXPECT_GT(min_mm, 400);
    EXPECT_LT(max_mm, dive.options().max_range_mm);
  }

  const cv::Mat& image = dive.CleanLeft();
  const cv::Mat& depth = dive.GroundTruthDepthLeft();
  const cv::Mat near = (depth > 0) & (depth < 1100);
  const cv::Mat far = depth > 2000;
  ASSERT_GT(cv::countNonZero(near), 0.02 * size.area());
  ASSERT_GT(cv::countNonZero(far), 0.02 * size.area());
  const cv::Scalar mean_all = cv::mean(image, depth > 0);  // B, G, R
  EXPECT_GT(mean_all[0], 1.3 * mean_all[2]);
  EXPECT_GT(mean_all[1], 1.3 * mean_all[2]);
  // Red dies first: the red share falls with range.
  const cv::Scalar mean_near = cv::mean(image, near), mean_far = cv::mean(image, far);
  EXPECT_GT(mean_near[2] / mean_near[1], 1.2 * mean_far[2] / mean_far[1]);
  // Haze: local contrast (texture) is lower far away.
  cv::Mat gray, local_mean, local_sq;
  cv::cvtColor(image, gray, cv::COLOR_BGR2GRAY);
  gray.convertTo(gray, CV_32F);
  cv::blur(gray, local_mean, {7, 7});
  cv::blur(gray.mul(gray), local_sq, {7, 7});
  cv::Mat local_std;
  cv::sqrt(cv::max(local_sq - local_mean.mul(local_mean), 0), local_std);
  const double contrast_near = cv::mean(local_std, near)[0];
  const double contrast_far = cv::mean(local_std, far)[0];
  EXPECT_GT(contrast_near, 1.5 * contrast_far);
  // Rich texture: no large flat areas where there is scene (the far, hazy seabed is the worst).
  const cv::Mat flat = (local_std < 0.6) & (depth > 0);
  EXPECT_LT(cv::countNonZero(flat), 0.02 * image.total());
}

TEST(SyntheticDive, ReportsRenderProgressUpToOne) {
  const dt::ShippedDive shipped = dt::LoadShippedDive();
  std::vector<double> reported;
  const SyntheticDive dive(ScaledRig(shipped.rig, 8), TestOptions(), dt::ShippedWorkspace(shipped),
                           [&](double fraction) { reported.push_back(fraction); });
  ASSERT_FALSE(reported.empty());
  EXPECT_TRUE(std::is_sorted(reported.begin(), reported.end()));
  EXPECT_GE(reported.front(), 0.0);
  EXPECT_EQ(reported.back(), 1.0);
}

TEST(SyntheticDive, RayDistanceAgreesWithGroundTruthDepth) {
  const SyntheticDive& dive = *Shared(4).dive;
  const camera::StereoRig& rig = Shared(4).rig;
  const cv::Mat& depth = dive.GroundTruthDepthLeft();
  int checked = 0;
  for (int v = 1; v < depth.rows; v += 7) {
    for (int u = 2; u < depth.cols; u += 8) {
      const float z = depth.at<float>(v, u);
      if (z <= 0) continue;
      const Eigen::Vector3d ray = LeftPixelRay(rig, u, v);
      const double distance = dive.RayDistance(Eigen::Vector3d::Zero(), ray);
      ASSERT_TRUE(std::isfinite(distance)) << "pixel " << u << "," << v;
      EXPECT_NEAR(distance * ray.z(), z, 0.01) << "pixel " << u << "," << v;
      // The point projects back onto its pixel.
      const cv::Point2d pixel = rig.left.Project(distance * ray);
      EXPECT_NEAR(pixel.x, u, 1e-4);
      EXPECT_NEAR(pixel.y, v, 1e-4);
      ++checked;
    }
  }
  EXPECT_GT(checked, 1000);
}

TEST(SyntheticDive, RightViewSeesTheSameSurfacesAndTexture) {
  const SyntheticDive& dive = *Shared(2).dive;
  const camera::StereoRig& rig = Shared(2).rig;
  const Eigen::Vector3d right_centre = rig.right_from_left.inverse().translation_mm();
  cv::Mat left_gray, right_gray;
  cv::cvtColor(dive.CleanLeft(), left_gray, cv::COLOR_BGR2GRAY);
  cv::cvtColor(dive.CleanRight(), right_gray, cv::COLOR_BGR2GRAY);
  left_gray.convertTo(left_gray, CV_32F);
  right_gray.convertTo(right_gray, CV_32F);
  const cv::Mat& depth = dive.GroundTruthDepthLeft();
  const cv::Mat& right_depth = dive.GroundTruthDepthRight();
  constexpr int kPatch = 11;
  int samples = 0, visible = 0, seen_through = 0, right_depth_agrees = 0;
  std::vector<double> nccs;
  for (int v = 20; v < depth.rows - 20; v += 12) {
    for (int u = 20; u < depth.cols - 20; u += 14) {
      const float z = depth.at<float>(v, u);
      if (z <= 0) continue;
      const Eigen::Vector3d ray = LeftPixelRay(rig, u, v);
      const Eigen::Vector3d point = ray * (z / ray.z());
      const Eigen::Vector3d in_right = rig.right_from_left * point;
      const cv::Point2d pixel = rig.right.Project(in_right);
      if (pixel.x < 10 || pixel.y < 10 || pixel.x > rig.image_size.width - 11 ||
          pixel.y > rig.image_size.height - 11) {
        continue;
      }
      ++samples;
      const Eigen::Vector3d to_point = point - right_centre;
      const double expected = to_point.norm();
      const double seen = dive.RayDistance(right_centre, to_point / expected);
      if (seen > expected + 0.05) ++seen_through;      // the right camera looked through it
      if (std::abs(seen - expected) > 0.05) continue;  // occluded in the right view
      ++visible;
      // The right ground truth at the nearest pixel is that point's depth (to within the
      // depth change across half a pixel, so not at depth edges).
      const float right_z = right_depth.at<float>(static_cast<int>(std::lround(pixel.y)),
                                                  static_cast<int>(std::lround(pixel.x)));
      right_depth_agrees += std::abs(right_z - in_right.z()) < 0.02 * in_right.z();
      cv::Mat left_patch = left_gray(cv::Rect(u - kPatch / 2, v - kPatch / 2, kPatch, kPatch));
      cv::Mat right_patch;
      cv::getRectSubPix(right_gray, {kPatch, kPatch}, cv::Point2f(pixel.x, pixel.y), right_patch);
      nccs.push_back(Ncc(left_patch, right_patch));
    }
  }
  ASSERT_GT(samples, 500);
  EXPECT_GT(visible, 0.85 * samples);
  EXPECT_LT(seen_through, 0.01 * samples);
  EXPECT_GT(right_depth_agrees, 0.97 * visible);
  std::sort(nccs.begin(), nccs.end());
  const double median = nccs[nccs.size() / 2];
  const double tenth = nccs[nccs.size() / 10];
  EXPECT_GT(median, 0.9);
  EXPECT_GT(tenth, 0.7);
  RecordProperty("ncc_median", std::to_string(median));
  RecordProperty("ncc_10th_percentile", std::to_string(tenth));
}

// Sphere tracing against a brute-force scan: Intersect finds the first surface along the ray.
TEST(DiveScene, IntersectFindsTheFirstSurface) {
  const dt::ShippedDive shipped = dt::LoadShippedDive();
  const SyntheticDiveOptions options;
  const DiveScene scene(dt::ShippedWorkspace(shipped), options.approach_clearance_mm,
                        options.max_range_mm, options.seed);
  const camera::StereoRig& rig = shipped.rig;
  std::mt19937 random(3);
  std::uniform_real_distribution<double> u(100, rig.image_size.width - 100);
  std::uniform_real_distribution<double> v(100, rig.image_size.height - 100);
  constexpr double kStepMm = 0.5;
  for (int i = 0; i < 40; ++i) {
    const Eigen::Vector3d ray = LeftPixelRay(rig, u(random), v(random));
    const SurfaceHit hit = scene.Intersect(Eigen::Vector3d::Zero(), ray);
    double first_inside = std::numeric_limits<double>::infinity();
    for (double t = 0; t < scene.max_range_mm(); t += kStepMm) {
      if (scene.SignedDistance(t * ray) < 0) {
        first_inside = t;
        break;
      }
    }
    if (!std::isfinite(first_inside)) {
      EXPECT_FALSE(hit.hit());
      continue;
    }
    ASSERT_TRUE(hit.hit()) << "ray " << i << " missed a surface at " << first_inside << " mm";
    EXPECT_LE(hit.distance_mm, first_inside + 1e-3) << "ray " << i;
    EXPECT_GE(hit.distance_mm, first_inside - kStepMm - 1e-3) << "ray " << i;
  }
}

// --------------------------------------------------------------------------------- placement

TEST(DiveScene, ToolTipAtApproachIsInViewAndJustOffTheAmphora) {
  const dt::ShippedDive shipped = dt::LoadShippedDive();
  const SyntheticDiveOptions options;
  const DiveWorkspace workspace = dt::ShippedWorkspace(shipped);
  const DiveScene scene(workspace, options.approach_clearance_mm, options.max_range_mm,
                        options.seed);
  const Eigen::Vector3d& tip = workspace.tool_tip_at_approach_in_camera_mm;
  EXPECT_TRUE(dt::InLeftView(shipped.rig, tip)) << tip.transpose();
  EXPECT_GT(tip.z(), 500);
  EXPECT_LT(tip.z(), 1200);
  // Nothing between the camera and the tip, and the tip is in the water.
  EXPECT_GT(scene.Intersect(Eigen::Vector3d::Zero(), tip.normalized()).distance_mm, tip.norm());
  EXPECT_GT(scene.SignedDistance(tip), 0);
  // Along the tool: the amphora, exactly the clearance away; and that is the nearest point.
  const SurfaceHit ahead = scene.Intersect(tip, workspace.tool_axis_at_approach_in_camera);
  EXPECT_EQ(ahead.object, SceneObject::kAmphora);
  EXPECT_NEAR(ahead.distance_mm, options.approach_clearance_mm, 0.01);
  const double nearest = dt::NearestSurfaceDistance(scene, tip, SceneObject::kAmphora);
  EXPECT_GE(nearest, 20);
  EXPECT_LE(nearest, 40);
  EXPECT_NEAR(nearest, options.approach_clearance_mm, 0.5);
  // The amphora's contact point is visible from the camera.
  const Eigen::Vector3d contact = scene.amphora_contact_point();
  EXPECT_NEAR(scene.Intersect(Eigen::Vector3d::Zero(), contact.normalized()).distance_mm,
              contact.norm(), 1.0);
}

// --------------------------------------------------------------------------------- grab

// Pixels where noise is not clipped by 0 or 255 and no marine snow was drawn.
cv::Mat NoiseMask(const cv::Mat& clean, const cv::Mat& a, const cv::Mat& b) {
  cv::Mat clean16, a16, b16;
  clean.reshape(1).convertTo(clean16, CV_16S);
  a.reshape(1).convertTo(a16, CV_16S);
  b.reshape(1).convertTo(b16, CV_16S);
  return (clean16 >= 16) & (clean16 <= 239) & (cv::abs(a16 - clean16) <= 14) &
         (cv::abs(b16 - clean16) <= 14);
}

TEST(SyntheticDive, GrabAddsFreshGaussianNoiseEveryFrame) {
  SyntheticDive& dive = *Shared(4).dive;
  StereoFrame first, second;
  ASSERT_TRUE(dive.Grab(first, SteadyTime::max()));
  ASSERT_TRUE(dive.Grab(second, SteadyTime::max()));
  const double sigma = dive.options().noise_sigma_dn;
  for (int view = 0; view < 2; ++view) {
    const cv::Mat& clean = view == 0 ? dive.CleanLeft() : dive.CleanRight();
    const cv::Mat& a = view == 0 ? first.left : first.right;
    const cv::Mat& b = view == 0 ? second.left : second.right;
    ASSERT_EQ(a.size(), clean.size());
    ASSERT_EQ(a.type(), CV_8UC3);
    const cv::Mat mask = NoiseMask(clean, a, b);
    ASSERT_GT(cv::countNonZero(mask), 0.8 * clean.total() * 3);
    cv::Mat a32, b32, clean32;
    a.reshape(1).convertTo(a32, CV_32F);
    b.reshape(1).convertTo(b32, CV_32F);
    clean.reshape(1).convertTo(clean32, CV_32F);
    cv::Scalar mean, deviation;
    cv::meanStdDev(a32 - b32, mean, deviation, mask);
    EXPECT_NEAR(mean[0], 0, 0.05) << "view " << view;
    // Quantised N(0, sigma): variance sigma^2 + 1/12 per frame, twice that for a difference.
    const double expected = std::sqrt(2 * (sigma * sigma + 1.0 / 12));
    EXPECT_NEAR(deviation[0], expected, 0.05 * expected) << "view " << view;
    cv::meanStdDev(a32 - clean32, mean, deviation, mask);
    EXPECT_NEAR(mean[0], 0, 0.05) << "view " << view;
    EXPECT_NEAR(deviation[0], expected / std::sqrt(2.0), 0.05 * expected) << "view " << view;
    // Fresh, not the same pattern again: frame-to-frame differences are everywhere.
    EXPECT_GT(cv::countNonZero(a.reshape(1) != b.reshape(1)), 0.4 * clean.total() * 3);
  }
  // The two views of one frame carry independent noise.
  cv::Mat left32, right32, left_clean, right_clean;
  first.left.reshape(1).convertTo(left32, CV_32F);
  first.right.reshape(1).convertTo(right32, CV_32F);
  dive.CleanLeft().reshape(1).convertTo(left_clean, CV_32F);
  dive.CleanRight().reshape(1).convertTo(right_clean, CV_32F);
  const cv::Mat mask = NoiseMask(dive.CleanLeft(), first.left, first.left) &
                       NoiseMask(dive.CleanRight(), first.right, first.right);
  cv::Mat correlation = (left32 - left_clean).mul(right32 - right_clean);
  EXPECT_LT(std::abs(cv::mean(correlation, mask)[0]), 0.05 * sigma * sigma);
}

TEST(SyntheticDive, GrabReusesTheBuffers) {
  SyntheticDive& dive = *Shared(4).dive;
  StereoFrame frame;
  ASSERT_TRUE(dive.Grab(frame, SteadyTime::max()));
  const uint8_t* left_data = frame.left.data;
  const uint8_t* right_data = frame.right.data;
  for (int i = 0; i < 3; ++i) {
    ASSERT_TRUE(dive.Grab(frame, SteadyTime::max()));
    EXPECT_EQ(frame.left.data, left_data);
    EXPECT_EQ(frame.right.data, right_data);
  }
}

TEST(SyntheticDive, MarineSnowAppearsInBothViewsAtItsPositionsAndDrifts) {
  SyntheticDive& dive = *Shared(2).dive;
  const camera::StereoRig& rig = Shared(2).rig;
  StereoFrame frame;
  ASSERT_TRUE(dive.Grab(frame, SteadyTime::max()));
  const std::vector<Eigen::Vector3d> specks = dive.MarineSnowPositions(frame);
  ASSERT_EQ(specks.size(), static_cast<size_t>(dive.options().marine_snow_specks));
  int visible = 0, found = 0;
  for (const Eigen::Vector3d& speck : specks) {
    // Near and in front of the scene in both views (one speck can hide another: rare).
    const Eigen::Vector3d in_right = rig.right_from_left * speck;
    if (speck.z() < 300 || speck.z() > 1200 || !dt::InLeftView(rig, speck)) continue;
    if (in_right.z() < 300 || std::hypot(in_right.x(), in_right.y()) > in_right.z()) continue;
    const cv::Point2d left_pixel = rig.left.Project(speck);
    const cv::Point2d right_pixel = rig.right.Project(in_right);
    auto bump = [](const cv::Mat& image, const cv::Mat& clean, const cv::Mat& depth,
                   cv::Point2d pixel, double z) -> std::optional<int> {
      const int u = static_cast<int>(std::lround(pixel.x)),
                v = static_cast<int>(std::lround(pixel.y));
      if (u < 1 || v < 1 || u >= image.cols - 1 || v >= image.rows - 1) return std::nullopt;
      const float surface = depth.at<float>(v, u);
      if (surface > 0 && surface < z + 50) return std::nullopt;  // behind or at a surface
      int brightest = -255;
      for (int dv = -1; dv <= 1; ++dv) {
        for (int du = -1; du <= 1; ++du) {
          brightest = std::max(brightest, image.at<cv::Vec3b>(v + dv, u + du)[1] -
                                              clean.at<cv::Vec3b>(v + dv, u + du)[1]);
        }
      }
      return brightest;
    };
    const auto left_bump =
        bump(frame.left, dive.CleanLeft(), dive.GroundTruthDepthLeft(), left_pixel, speck.z());
    const auto right_bump = bump(frame.right, dive.CleanRight(), dive.GroundTruthDepthRight(),
                                 right_pixel, in_right.z());
    if (!left_bump || !right_bump) continue;
    ++visible;
    if (*left_bump >= 7 && *right_bump >= 7) ++found;
  }
  ASSERT_GT(visible, 5);
  EXPECT_GE(found, 0.8 * visible);
  // The snow moves: the same speck is elsewhere in the next frame.
  StereoFrame next;
  ASSERT_TRUE(dive.Grab(next, SteadyTime::max()));
  const std::vector<Eigen::Vector3d> moved = dive.MarineSnowPositions(next);
  int displaced = 0;
  for (size_t i = 0; i < specks.size(); ++i) displaced += (moved[i] - specks[i]).norm() > 0.1;
  EXPECT_GT(displaced, 0.9 * specks.size());
}

}  // namespace
}  // namespace rovdepth::sources
