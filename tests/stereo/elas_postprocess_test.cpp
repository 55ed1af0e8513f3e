// ELAS post-processing: left-right check, small-segment removal, gap interpolation rules, filters.

#include <algorithm>
#include <cmath>
#include <vector>

#include <gtest/gtest.h>

#include "stereo/disparity.h"
#include "stereo/elas_postprocess.h"

namespace rovdepth::stereo::elas {
namespace {

constexpr float kX = kInvalidDisparity;

cv::Mat Row(const std::vector<float>& values) {
  cv::Mat row(1, static_cast<int>(values.size()), CV_32FC1);
  for (size_t k = 0; k < values.size(); ++k) row.at<float>(0, static_cast<int>(k)) = values[k];
  return row;
}

std::vector<float> Values(const cv::Mat& m) {
  std::vector<float> out;
  for (int v = 0; v < m.rows; ++v) {
    for (int u = 0; u < m.cols; ++u) out.push_back(m.at<float>(v, u));
  }
  return out;
}

TEST(ElasInterpolation, SimilarEndsGetTheirMean) {
  cv::Mat map = Row({10, kX, kX, 12, kX, 30});
  std::vector<int32_t> scratch;
  InterpolateGaps(map, 3, scratch);
  // 10 .. 12 differ by less than 3: mean 11. 12 .. 30: the background (smaller) 12.
  EXPECT_EQ(Values(map), (std::vector<float>{10, 11, 11, 12, 12, 30}));
}

TEST(ElasInterpolation, WideGapsAndOpenEndsStay) {
  cv::Mat map = Row({kX, 5, kX, kX, kX, kX, 6, kX});
  std::vector<int32_t> scratch;
  InterpolateGaps(map, 3, scratch);
  EXPECT_EQ(Values(map), (std::vector<float>{kX, 5, kX, kX, kX, kX, 6, kX}));
  InterpolateGaps(map, 4, scratch);
  EXPECT_EQ(Values(map), (std::vector<float>{kX, 5, 5.5f, 5.5f, 5.5f, 5.5f, 6, kX}));
}

TEST(ElasInterpolation, ColumnsAfterRows) {
  cv::Mat map(3, 2, CV_32FC1, cv::Scalar(kX));
  map.at<float>(0, 0) = 20;
  map.at<float>(2, 0) = 40;  // differ by >= 3: background
  map.at<float>(0, 1) = 7;
  map.at<float>(2, 1) = 8;
  std::vector<int32_t> scratch;
  InterpolateGaps(map, 1, scratch);
  EXPECT_EQ(map.at<float>(1, 0), 20);
  EXPECT_EQ(map.at<float>(1, 1), 7.5f);
}

TEST(ElasSpeckle, SmallSegmentsAreRemoved) {
  cv::Mat map(20, 20, CV_32FC1, cv::Scalar(10));
  // A 3x3 island at 30 and a 2-pixel one at 50 inside the large segment, and a pixel at 11.4
  // that rounds to 11 and belongs to the big segment.
  map(cv::Rect(2, 2, 3, 3)).setTo(30);
  map.at<float>(15, 15) = 50;
  map.at<float>(15, 16) = 50.9f;
  map.at<float>(10, 10) = 11.4f;
  std::vector<uint8_t> visited;
  std::vector<int32_t> queue;
  RemoveSmallSegments(map, 1.0f, 10, visited, queue);
  EXPECT_FALSE(IsValidDisparity(map.at<float>(3, 3)));
  EXPECT_FALSE(IsValidDisparity(map.at<float>(15, 15)));
  EXPECT_FALSE(IsValidDisparity(map.at<float>(15, 16)));
  EXPECT_EQ(map.at<float>(10, 10), 11.4f);
  EXPECT_EQ(map.at<float>(0, 0), 10);
  // A 9-pixel segment survives a limit of 9.
  map(cv::Rect(2, 2, 3, 3)).setTo(30);
  RemoveSmallSegments(map, 1.0f, 9, visited, queue);
  EXPECT_EQ(map.at<float>(3, 3), 30);
}

TEST(ElasLeftRight, InconsistentPixelsAreDropped) {
  // Left pixel u with d looks at right pixel u - d.
  cv::Mat left = Row({kX, kX, 2, 2, 3, 1});
  cv::Mat right = Row({2, 2, 2, 9, kX, kX});
  cv::Mat scratch_left, scratch_right;
  LeftRightCheck(left, right, 1.0f, 1, scratch_left, scratch_right);
  // u=2 -> 0 (2 ok), u=3 -> 1 (2 ok), u=4 -> 1 (2 vs 3 ok), u=5 -> 4 (invalid).
  EXPECT_EQ(Values(left), (std::vector<float>{kX, kX, 2, 2, 3, kX}));
  // Right pixel u_r with d looks at left u_r + d (the left map before the check).
  // 0 -> 2 (2 ok), 1 -> 3 (2 ok), 2 -> 4 (3 ok), 3 -> 12 (outside).
  EXPECT_EQ(Values(right), (std::vector<float>{2, 2, 2, kX, kX, kX}));
}

TEST(ElasFilters, AdaptiveMeanWeightsByDisparityDifference) {
  // Centre 10 with neighbours 11 (weight 3) and 20 (weight 0): along the row only 11 counts.
  cv::Mat map = Row({kX, kX, kX, 11, 10, 20, kX, kX, kX});
  cv::Mat scratch;
  AdaptiveMeanFilter(map, scratch);
  EXPECT_FLOAT_EQ(map.at<float>(0, 4), (4 * 10.0f + 3 * 11.0f) / 7.0f);
  EXPECT_FLOAT_EQ(map.at<float>(0, 5), 20.0f);  // no neighbour within 4 px of disparity
  EXPECT_FALSE(IsValidDisparity(map.at<float>(0, 0)));
}

// The 4-wide SIMD interior must give exactly what the plain definition gives.
TEST(ElasFilters, AdaptiveMeanMatchesPlainDefinition) {
  cv::Mat map(23, 37, CV_32FC1);
  cv::RNG random(9);
  for (int v = 0; v < map.rows; ++v) {
    for (int u = 0; u < map.cols; ++u) {
      map.at<float>(v, u) = random.uniform(0, 5) == 0 ? kX : 20.0f + random.uniform(-3.0f, 3.0f);
    }
  }
  auto pass = [](const cv::Mat& in, bool along_rows) {
    cv::Mat out = in.clone();
    for (int v = 0; v < in.rows; ++v) {
      for (int u = 0; u < in.cols; ++u) {
        const float centre = in.at<float>(v, u);
        if (centre < 0) continue;
        float weight_sum = 4.0f, sum = 4.0f * centre;
        for (int k = -4; k <= 4; ++k) {
          const int uu = along_rows ? u + k : u, vv = along_rows ? v : v + k;
          if (k == 0 || uu < 0 || vv < 0 || uu >= in.cols || vv >= in.rows) continue;
          const float tap = in.at<float>(vv, uu);
          const float weight = tap >= 0 ? std::max(0.0f, 4.0f - std::abs(tap - centre)) : 0.0f;
          weight_sum += weight;
          sum += weight * tap;
        }
        out.at<float>(v, u) = sum / weight_sum;
      }
    }
    return out;
  };
  const cv::Mat expected = pass(pass(map, true), false);
  cv::Mat scratch;
  AdaptiveMeanFilter(map, scratch);
  for (int v = 0; v < map.rows; ++v) {
    for (int u = 0; u < map.cols; ++u) {
      ASSERT_EQ(map.at<float>(v, u), expected.at<float>(v, u)) << "at " << u << "," << v;
    }
  }
}

TEST(ElasFilters, MedianRemovesASpike) {
  cv::Mat map = Row({5, 5, 5, 40, 5, 5, 5, kX});
  cv::Mat scratch;
  MedianFilter(map, scratch);
  EXPECT_EQ(map.at<float>(0, 3), 5);
  EXPECT_FALSE(IsValidDisparity(map.at<float>(0, 7)));
}

}  // namespace
}  // namespace rovdepth::stereo::elas
