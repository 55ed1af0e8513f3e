// The whole ELAS matcher: a slanted textured plane with known disparity, determinism, threads,
// failure statuses, subsampling, and no per-frame (re)allocation.

#include <atomic>
#include <cmath>
#include <cstdio>
#include <cstdlib>
#include <new>

#include <gtest/gtest.h>

#include <opencv2/imgproc.hpp>

#include "stereo/disparity.h"
#include "stereo/elas_matcher.h"

// GCC cannot see that the replaced operator new below pairs malloc with free.
#pragma GCC diagnostic ignored "-Wmismatched-new-delete"
// Counts heap allocations of this test binary, to check that a frame of an unchanged size
// allocates nothing (the matcher's own promise, not a property of the test harness).
namespace {
std::atomic<long> g_allocations{0};
}  // namespace
void* operator new(std::size_t size) {
  g_allocations.fetch_add(1, std::memory_order_relaxed);
  if (void* p = std::malloc(size == 0 ? 1 : size)) return p;
  throw std::bad_alloc();
}
void operator delete(void* p) noexcept { std::free(p); }
void operator delete(void* p, std::size_t) noexcept { std::free(p); }

namespace rovdepth::stereo {
namespace {

// Plane d(u, v) = d0 + a u + b v in left coordinates, on a smoothed random texture. The right
// image at (u_r, v) shows the left point u with u - d(u, v) = u_r, i.e. u = (u_r + d0 + b v) / (1 -
// a), sampled bilinearly.
struct SlantedPlane {
  double d0 = 18, a = 0.06, b = 0.03;
  cv::Mat left, right;
  double DisparityAt(int u, int v) const { return d0 + a * u + b * v; }
};

SlantedPlane MakeSlantedPlane(int width, int height) {
  SlantedPlane plane;
  cv::Mat noise(height, width + 64, CV_8UC1);
  cv::RNG random(12345);
  random.fill(noise, cv::RNG::UNIFORM, 0, 256);
  cv::GaussianBlur(noise, noise, cv::Size(5, 5), 1.0);
  plane.left = noise(cv::Rect(0, 0, width, height)).clone();
  cv::Mat map_x(height, width, CV_32FC1), map_y(height, width, CV_32FC1);
  for (int v = 0; v < height; ++v) {
    for (int u = 0; u < width; ++u) {
      map_x.at<float>(v, u) = static_cast<float>((u + plane.d0 + plane.b * v) / (1 - plane.a));
      map_y.at<float>(v, u) = static_cast<float>(v);
    }
  }
  cv::remap(noise, plane.right, map_x, map_y, cv::INTER_LINEAR, cv::BORDER_REFLECT);
  return plane;
}

ElasParams PlaneParams() {
  ElasParams params = ElasParams::Robotics();
  params.disp_max = 63;
  return params;
}

struct PlaneScore {
  double within_half_px = 0;  // share of valid pixels
  double density = 0;         // share of visible interior pixels with a disparity
  double mae = 0;
};

PlaneScore Score(const SlantedPlane& plane, const cv::Mat& disparity) {
  long visible = 0, valid = 0, close = 0;
  double error = 0;
  const int margin = 10;
  for (int v = margin; v < disparity.rows - margin; ++v) {
    for (int u = margin; u < disparity.cols - margin; ++u) {
      const double truth = plane.DisparityAt(u, v);
      if (u - truth < margin) continue;  // not seen by the right camera
      ++visible;
      const float d = disparity.at<float>(v, u);
      if (!IsValidDisparity(d)) continue;
      ++valid;
      error += std::abs(d - truth);
      if (std::abs(d - truth) <= 0.5) ++close;
    }
  }
  PlaneScore score;
  score.within_half_px = valid ? static_cast<double>(close) / valid : 0;
  score.density = visible ? static_cast<double>(valid) / visible : 0;
  score.mae = valid ? error / valid : 0;
  return score;
}

TEST(ElasMatcher, SlantedPlaneSubpixel) {
  const SlantedPlane plane = MakeSlantedPlane(320, 240);
  ElasParams params = PlaneParams();
  ElasMatcher matcher(params);
  cv::Mat disparity;
  matcher.Match(plane.left, plane.right, disparity);
  ASSERT_TRUE(matcher.last_ok()) << matcher.last_status();
  ASSERT_EQ(disparity.type(), CV_32FC1);
  ASSERT_EQ(disparity.size(), plane.left.size());
  const PlaneScore with = Score(plane, disparity);

  params.subpixel = false;
  ElasMatcher integer_matcher(params);
  integer_matcher.Match(plane.left, plane.right, disparity);
  const PlaneScore without = Score(plane, disparity);
  std::printf(
      "slanted plane: sub-pixel on: %.2f %% within 0.5 px, MAE %.3f px, density %.2f %%\n"
      "               sub-pixel off: %.2f %% within 0.5 px, MAE %.3f px, density %.2f %%\n",
      100 * with.within_half_px, with.mae, 100 * with.density, 100 * without.within_half_px,
      without.mae, 100 * without.density);
  EXPECT_GE(with.within_half_px, 0.99);
  EXPECT_GE(with.density, 0.95);
  EXPECT_LT(with.mae, without.mae);
}

TEST(ElasMatcher, RightMapAndStageTimes) {
  const SlantedPlane plane = MakeSlantedPlane(240, 160);
  ElasMatcher matcher(PlaneParams());
  cv::Mat left_map, right_map;
  ASSERT_TRUE(matcher.MatchBoth(plane.left, plane.right, left_map, right_map));
  // Right pixel u_r sees the left pixel u_r + d: the right map holds d(u) at u - d(u).
  long checked = 0, close = 0;
  for (int v = 20; v < 140; v += 7) {
    for (int u = 60; u < 220; u += 5) {
      const double d = plane.DisparityAt(u, v);
      const int u_r = static_cast<int>(std::lround(u - d));
      const float dr = right_map.at<float>(v, u_r);
      if (!IsValidDisparity(dr)) continue;
      ++checked;
      if (std::abs(dr - d) < 1.0) ++close;
    }
  }
  ASSERT_GT(checked, 300);
  EXPECT_GT(static_cast<double>(close) / checked, 0.97);
  const char* stages[] = {"descriptors", "support_points", "triangulation", "planes",
                          "grid",        "matching",       "lr_check",      "postprocess"};
  const auto times = matcher.stage_times();
  ASSERT_EQ(times.size(), 8u);
  for (int s = 0; s < 8; ++s) {
    EXPECT_EQ(times[s].stage, stages[s]);
    EXPECT_GE(times[s].ms, 0.0);
  }
  EXPECT_EQ(matcher.name(), "elas");
}

TEST(ElasMatcher, DeterministicAndThreadIndependent) {
  const SlantedPlane plane = MakeSlantedPlane(256, 192);
  ElasParams params = PlaneParams();
  params.threads = 2;
  ElasMatcher two(params);
  params.threads = 1;
  ElasMatcher one(params);
  cv::Mat first, second, single;
  two.Match(plane.left, plane.right, first);
  two.Match(plane.left, plane.right, second);
  one.Match(plane.left, plane.right, single);
  ASSERT_EQ(first.size(), second.size());
  const size_t bytes = first.total() * first.elemSize();
  EXPECT_EQ(0, std::memcmp(first.data, second.data, bytes));
  EXPECT_EQ(0, std::memcmp(first.data, single.data, bytes));
}

// The AVX2 dense loop (pairs of pixels per load, inlined kernels, 8-lane plane range) against the
// SSE2 kernels, bit for bit, on both maps, with and without subsampling.
TEST(ElasMatcher, WideDenseKernelsMatchBaseline) {
  if (!__builtin_cpu_supports("avx2")) GTEST_SKIP() << "no AVX2 on this CPU";
  // Random texture seen through a disparity staircase (8 .. 44 px in blocks): grid cells on the
  // steps hold long candidate lists, so every kernel path runs.
  const int width = 320, height = 240, margin = 64;
  cv::Mat texture(height, width + margin, CV_8UC1);
  cv::RNG random(11);
  random.fill(texture, cv::RNG::UNIFORM, 0, 256);
  cv::GaussianBlur(texture, texture, cv::Size(3, 3), 0.7);
  const cv::Mat left = texture(cv::Rect(0, 0, width, height)).clone();
  cv::Mat right(height, width, CV_8UC1);
  for (int v = 0; v < height; ++v) {
    for (int x = 0; x < width; ++x) {
      const int d = 8 + 12 * ((x / 37 + v / 29) % 4);
      right.at<uint8_t>(v, x) = texture.at<uint8_t>(v, x + d);
    }
  }
  for (const bool subsampling : {false, true}) {
    ElasParams params = ElasParams::Robotics();
    params.disp_max = 63;
    params.subsampling = subsampling;
    ElasMatcher wide(params);
    ElasMatcher baseline(params);
    baseline.UseBaselineDenseKernels();
    cv::Mat wide_left, wide_right, baseline_left, baseline_right;
    ASSERT_TRUE(wide.MatchBoth(left, right, wide_left, wide_right));
    ASSERT_TRUE(baseline.MatchBoth(left, right, baseline_left, baseline_right));
    const size_t bytes = wide_left.total() * wide_left.elemSize();
    EXPECT_EQ(0, std::memcmp(wide_left.data, baseline_left.data, bytes)) << subsampling;
    EXPECT_EQ(0, std::memcmp(wide_right.data, baseline_right.data, bytes)) << subsampling;
    // Match alone (right map neither checked nor post-processed) gives the same left map.
    cv::Mat left_only;
    wide.Match(left, right, left_only);
    EXPECT_EQ(0, std::memcmp(left_only.data, wide_left.data, bytes)) << subsampling;
  }
}

TEST(ElasMatcher, BlankImagesGiveInvalidMapAndStatus) {
  const cv::Mat blank(120, 160, CV_8UC1, cv::Scalar(128));
  ElasMatcher matcher(PlaneParams());
  cv::Mat disparity;
  matcher.Match(blank, blank, disparity);
  EXPECT_FALSE(matcher.last_ok());
  EXPECT_NE(matcher.last_status().find("support points"), std::string::npos)
      << matcher.last_status();
  ASSERT_EQ(disparity.size(), blank.size());
  EXPECT_EQ(cv::countNonZero(disparity != kInvalidDisparity), 0);
}

TEST(ElasMatcher, BadInputsGiveClearStatus) {
  ElasMatcher matcher(PlaneParams());
  cv::Mat disparity;
  const cv::Mat a(100, 120, CV_8UC1, cv::Scalar(1));
  matcher.Match(a, cv::Mat(100, 121, CV_8UC1, cv::Scalar(1)), disparity);
  EXPECT_FALSE(matcher.last_ok());
  EXPECT_NE(matcher.last_status().find("differ in size"), std::string::npos);
  EXPECT_EQ(disparity.size(), a.size());
  matcher.Match(cv::Mat(100, 120, CV_32FC1, cv::Scalar(1)), cv::Mat(100, 120, CV_32FC1), disparity);
  EXPECT_NE(matcher.last_status().find("unsupported image type"), std::string::npos);
  matcher.Match(cv::Mat(), cv::Mat(), disparity);
  EXPECT_NE(matcher.last_status().find("empty"), std::string::npos);
  EXPECT_TRUE(disparity.empty());
  matcher.Match(cv::Mat(5, 5, CV_8UC1), cv::Mat(5, 5, CV_8UC1), disparity);
  EXPECT_NE(matcher.last_status().find("too small"), std::string::npos);
  ElasParams bad = PlaneParams();
  bad.grid_size = 0;
  ElasMatcher refused(bad);
  refused.Match(a, a, disparity);
  EXPECT_FALSE(refused.last_ok());
  EXPECT_NE(refused.last_status().find("grid_size"), std::string::npos);
}

TEST(ElasMatcher, ColourInputIsConverted) {
  const SlantedPlane plane = MakeSlantedPlane(200, 140);
  cv::Mat left_bgr, right_bgr;
  cv::cvtColor(plane.left, left_bgr, cv::COLOR_GRAY2BGR);
  cv::cvtColor(plane.right, right_bgr, cv::COLOR_GRAY2BGR);
  ElasMatcher matcher(PlaneParams());
  cv::Mat grey, colour;
  matcher.Match(plane.left, plane.right, grey);
  matcher.Match(left_bgr, right_bgr, colour);
  ASSERT_TRUE(matcher.last_ok()) << matcher.last_status();
  EXPECT_EQ(0, std::memcmp(grey.data, colour.data, grey.total() * grey.elemSize()));
}

// Subsampling: (w/2) x (h/2) map, output pixel (c, r) = image pixel (2c, 2r), values in
// full-resolution pixels.
TEST(ElasMatcher, SubsamplingGivesHalfSizeFullResolutionDisparities) {
  const SlantedPlane plane = MakeSlantedPlane(320, 240);
  ElasParams params = PlaneParams();
  params.subsampling = true;
  ElasMatcher matcher(params);
  cv::Mat disparity;
  matcher.Match(plane.left, plane.right, disparity);
  ASSERT_TRUE(matcher.last_ok()) << matcher.last_status();
  ASSERT_EQ(disparity.cols, 160);
  ASSERT_EQ(disparity.rows, 120);
  long valid = 0, close = 0;
  for (int r = 5; r < disparity.rows - 5; ++r) {
    for (int c = 20; c < disparity.cols - 5; ++c) {
      const float d = disparity.at<float>(r, c);
      if (!IsValidDisparity(d)) continue;
      ++valid;
      if (std::abs(d - plane.DisparityAt(2 * c, 2 * r)) <= 0.5) ++close;
    }
  }
  ASSERT_GT(valid, 0.9 * (disparity.rows - 10) * (disparity.cols - 25));
  EXPECT_GE(static_cast<double>(close) / valid, 0.98);
}

TEST(ElasMatcher, NoReallocationAcrossFrames) {
  const SlantedPlane plane = MakeSlantedPlane(320, 240);
  ElasMatcher matcher(PlaneParams());
  cv::Mat disparity;
  matcher.Match(plane.left, plane.right, disparity);
  matcher.Match(plane.left, plane.right, disparity);  // the support set has settled
  const auto addresses = matcher.BufferAddresses();
  const uchar* output = disparity.data;
  const long before = g_allocations.load();
  matcher.Match(plane.left, plane.right, disparity);
  const long allocations = g_allocations.load() - before;
  EXPECT_EQ(matcher.BufferAddresses(), addresses);
  EXPECT_EQ(disparity.data, output);
  EXPECT_EQ(allocations, 0) << "heap allocations during one frame";
}

// Both maps post-processed (median, long gaps): the left map is the one Match gives, both maps
// are independent of the thread count, and a frame allocates nothing.
TEST(ElasMatcher, BothMapsPostprocessedDeterministicWithoutAllocation) {
  const SlantedPlane plane = MakeSlantedPlane(256, 192);
  ElasParams params = ElasParams::Middlebury();
  params.disp_max = 63;
  params.threads = 2;
  ElasMatcher two(params);
  params.threads = 1;
  ElasMatcher one(params);
  cv::Mat left_two, right_two, left_one, right_one, left_only;
  ASSERT_TRUE(two.MatchBoth(plane.left, plane.right, left_two, right_two));
  ASSERT_TRUE(one.MatchBoth(plane.left, plane.right, left_one, right_one));
  two.Match(plane.left, plane.right, left_only);
  const size_t bytes = left_two.total() * left_two.elemSize();
  EXPECT_EQ(0, std::memcmp(left_two.data, left_one.data, bytes));
  EXPECT_EQ(0, std::memcmp(right_two.data, right_one.data, bytes));
  EXPECT_EQ(0, std::memcmp(left_two.data, left_only.data, bytes));

  two.MatchBoth(plane.left, plane.right, left_two, right_two);
  const auto addresses = two.BufferAddresses();
  const long before = g_allocations.load();
  two.MatchBoth(plane.left, plane.right, left_two, right_two);
  EXPECT_EQ(g_allocations.load() - before, 0) << "heap allocations during one frame";
  EXPECT_EQ(two.BufferAddresses(), addresses);
}

}  // namespace
}  // namespace rovdepth::stereo
