// ELAS support points: the lattice search on a pair with a known shift, and the lattice filters.

#include <algorithm>
#include <cstdint>
#include <random>
#include <vector>

#include <gtest/gtest.h>

#include <opencv2/imgproc.hpp>

#include "stereo/elas_support.h"

namespace rovdepth::stereo::elas {
namespace {

// Smoothed random texture; the right image is the left one shifted by `shift` px: a left pixel u
// is seen at u - shift in the right image.
void ShiftedPair(int width, int height, int shift, cv::Mat& left, cv::Mat& right) {
  cv::Mat noise(height, width + shift, CV_8UC1);
  cv::RNG random(7);
  random.fill(noise, cv::RNG::UNIFORM, 0, 256);
  cv::GaussianBlur(noise, noise, cv::Size(3, 3), 0.8);
  left = noise(cv::Rect(0, 0, width, height)).clone();
  right = cv::Mat(height, width, CV_8UC1);
  for (int v = 0; v < height; ++v) {
    for (int u = 0; u < width; ++u) right.at<uint8_t>(v, u) = noise.at<uint8_t>(v, u + shift);
  }
  // right(u) = noise(u + shift) = left(u + shift): left u appears at right u - shift.
}

struct Described {
  DescriptorImage left, right;
  SobelPlanes left_planes, right_planes;  // companded, as the matcher gives the search
};

void Describe(const cv::Mat& left, const cv::Mat& right, Described& out) {
  out.left.Compute(left.data, left.cols, left.rows, static_cast<int>(left.step[0]),
                   ResponseScale::kCompanded);
  out.right.Compute(right.data, right.cols, right.rows, static_cast<int>(right.step[0]),
                    ResponseScale::kCompanded);
  out.left_planes.Compute(left.data, left.cols, left.rows, static_cast<int>(left.step[0]),
                          ResponseScale::kCompanded);
  out.right_planes.Compute(right.data, right.cols, right.rows, static_cast<int>(right.step[0]),
                           ResponseScale::kCompanded);
}

TEST(ElasSupport, KnownShiftIsFound) {
  cv::Mat left, right;
  ShiftedPair(160, 100, 13, left, right);
  Described described;
  Describe(left, right, described);
  ElasParams params = ElasParams::Robotics();
  params.disp_max = 40;
  ThreadPool pool(2);
  SupportSearch search;
  std::vector<SupportPoint> points;
  search.Compute(described.left_planes, described.right_planes, params, pool, points);
  ASSERT_GT(points.size(), 20u);
  for (const SupportPoint& p : points) {
    EXPECT_EQ(p.d, 13) << "at " << p.u << "," << p.v;
    EXPECT_GE(p.u - p.d, kSupportMargin);
  }
  // The single-point search agrees in both directions.
  std::vector<int> costs(params.disp_max + 1);
  EXPECT_EQ(
      SearchSupportDisparity(described.left, described.right, 80, 50, -1, params, costs.data()),
      13);
  EXPECT_EQ(SearchSupportDisparity(described.right, described.left, 80 - 13, 50, +1, params,
                                   costs.data()),
            13);
}

// The AVX2 cost loop must reproduce the SSE2 one exactly (costs and the chosen disparity).
// The wider kernels give the SSE2 costs and result for every disparity range remainder (the
// range lengths cover chunks of 16 and 8 with and without a rest).
TEST(ElasSupport, WideKernelsMatchSse2) {
  cv::Mat left, right;
  ShiftedPair(200, 60, 21, left, right);
  Described described;
  Describe(left, right, described);
  std::vector<SupportKernel> kernels;
  if (__builtin_cpu_supports("avx2")) kernels.push_back(SupportKernel::kAvx2);
  if (__builtin_cpu_supports("avx512f") && __builtin_cpu_supports("avx512bw")) {
    kernels.push_back(SupportKernel::kAvx512);
  }
  if (kernels.empty()) GTEST_SKIP() << "neither AVX2 nor AVX-512 on this CPU";
  for (const int disp_max : {77, 63, 40, 30}) {
    ElasParams params = ElasParams::Robotics();
    params.disp_min = 3;
    params.disp_max = disp_max;
    std::vector<int> sse2(params.disp_max + 1), wide(params.disp_max + 1);
    for (const SupportKernel kernel : kernels) {
      for (int u = kSupportMargin; u < 200 - kSupportMargin; u += 3) {
        for (int direction : {-1, +1}) {
          const DescriptorImage& self = direction < 0 ? described.left : described.right;
          const DescriptorImage& other = direction < 0 ? described.right : described.left;
          const int a = SearchSupportDisparity(self, other, u, 30, direction, params, sse2.data());
          const int b =
              SearchSupportDisparity(self, other, u, 30, direction, params, wide.data(), kernel);
          ASSERT_EQ(a, b) << "u " << u << " direction " << direction;
          const int last = std::min(
              params.disp_max, direction < 0 ? u - kSupportMargin : 200 - 1 - kSupportMargin - u);
          for (int d = params.disp_min; d <= last; ++d) {
            ASSERT_EQ(sse2[d], wide[d]) << "u " << u << " d " << d << " direction " << direction
                                        << " kernel " << static_cast<int>(kernel);
          }
        }
      }
    }
  }
}

TEST(ElasSupport, FlatImagesGiveNoSupport) {
  cv::Mat flat(60, 80, CV_8UC1, cv::Scalar(90));
  Described described;
  Describe(flat, flat, described);
  ElasParams params = ElasParams::Robotics();
  params.disp_max = 20;
  ThreadPool pool(1);
  SupportSearch search;
  std::vector<SupportPoint> points;
  search.Compute(described.left_planes, described.right_planes, params, pool, points);
  EXPECT_TRUE(points.empty());
}

TEST(ElasSupport, InconsistentPointsAreRemoved) {
  ElasParams params;
  params.incon_window_size = 1;
  params.incon_threshold = 2;
  params.incon_min_support = 2;
  // 4 x 3 lattice: a plateau at 10 with one outlier (40) and one lonely point.
  std::vector<int16_t> lattice = {10, 10, 10, -1,  //
                                  10, 40, 11, -1,  //
                                  10, 10, -1, 25};
  std::vector<int16_t> scratch;
  RemoveInconsistentSupport(lattice, 4, 3, params, scratch);
  const std::vector<int16_t> expected = {10, 10, 10, -1,  //
                                         10, -1, 11, -1,  //
                                         10, 10, -1, -1};
  EXPECT_EQ(lattice, expected);
}

// The vectorised filter against the rule written out plainly, on random lattices whose widths
// are not multiples of 8, for several windows and thresholds.
TEST(ElasSupport, InconsistencyFilterMatchesPlainRule) {
  std::mt19937 random(21);
  for (int trial = 0; trial < 40; ++trial) {
    const int columns = 1 + static_cast<int>(random() % 37);
    const int rows = 1 + static_cast<int>(random() % 23);
    ElasParams params;
    params.incon_window_size = 1 + static_cast<int>(random() % 6);
    params.incon_threshold = static_cast<int>(random() % 6);
    params.incon_min_support = static_cast<int>(random() % 8);
    std::vector<int16_t> lattice(static_cast<size_t>(columns) * rows);
    for (auto& d : lattice) d = random() % 3 == 0 ? -1 : static_cast<int16_t>(random() % 30);
    std::vector<int16_t> expected = lattice;
    const int reach = params.incon_window_size;
    for (int j = 0; j < rows; ++j) {
      for (int i = 0; i < columns; ++i) {
        const int d = lattice[static_cast<size_t>(j) * columns + i];
        if (d < 0) continue;
        int agreeing = -1;  // not the point itself
        for (int jj = std::max(0, j - reach); jj <= std::min(rows - 1, j + reach); ++jj) {
          for (int ii = std::max(0, i - reach); ii <= std::min(columns - 1, i + reach); ++ii) {
            const int dn = lattice[static_cast<size_t>(jj) * columns + ii];
            agreeing += dn >= 0 && std::abs(dn - d) <= params.incon_threshold;
          }
        }
        if (agreeing < params.incon_min_support)
          expected[static_cast<size_t>(j) * columns + i] = -1;
      }
    }
    std::vector<int16_t> scratch;
    ThreadPool pool(2);
    RemoveInconsistentSupport(lattice, columns, rows, params, scratch, trial % 2 ? &pool : nullptr);
    ASSERT_EQ(lattice, expected) << "trial " << trial << ": " << columns << " x " << rows;
  }
}

TEST(ElasSupport, RedundantPointsAreRemoved) {
  // One column of equal disparities: in scan order a point is dropped while it still sees kept
  // points within kRedundantReach cells on both sides, so every (reach+1)-th point survives.
  const int rows = 14;
  std::vector<int16_t> column(rows, 30);
  RemoveRedundantSupport(column, 1, rows);
  std::vector<int16_t> expected(rows, -1);
  expected[0] = 30;
  for (int j = kRedundantReach + 1; j < rows; j += kRedundantReach + 1) expected[j] = 30;
  expected[rows - 1] = 30;  // the last point has nothing below it
  EXPECT_EQ(column, expected);
  // A point between different disparities is kept.
  std::vector<int16_t> row = {10, 20, 30};
  RemoveRedundantSupport(row, 3, 1);
  EXPECT_EQ(row, (std::vector<int16_t>{10, 20, 30}));
  // Within the tolerance of 1 px on both sides: redundant.
  row = {10, 11, 12};
  RemoveRedundantSupport(row, 3, 1);
  EXPECT_EQ(row, (std::vector<int16_t>{10, -1, 12}));
}

TEST(ElasSupport, CornersTakeTheNearestDisparity) {
  std::vector<SupportPoint> points = {{10, 10, 5}, {90, 10, 7}, {10, 50, 9}, {90, 50, 11}};
  AddCornerSupport(100, 60, points);
  ASSERT_EQ(points.size(), 8u);
  EXPECT_EQ(points[4].u, 0);
  EXPECT_EQ(points[4].v, 0);
  EXPECT_EQ(points[4].d, 5);
  EXPECT_EQ(points[5].u, 99);
  EXPECT_EQ(points[5].d, 7);
  EXPECT_EQ(points[6].v, 59);
  EXPECT_EQ(points[6].d, 9);
  EXPECT_EQ(points[7].d, 11);
  std::vector<SupportPoint> none;
  AddCornerSupport(100, 60, none);
  EXPECT_TRUE(none.empty());
}

}  // namespace
}  // namespace rovdepth::stereo::elas
