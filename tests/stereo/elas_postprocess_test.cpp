// ELAS post-processing: left-right check, small-segment removal, gap interpolation rules, filters.

#include <algorithm>
#include <cmath>
#include <cstring>
#include <limits>
#include <vector>

#include <gtest/gtest.h>

#include "stereo/disparity.h"
#include "stereo/elas_postprocess.h"

namespace rovdepth::stereo::elas {
namespace {

constexpr float kX = kInvalidDisparity;

// Bit-for-bit equality (NaN included), with the first differing pixel in the message.
::testing::AssertionResult SameBits(const cv::Mat& a, const cv::Mat& b) {
  if (a.size() != b.size()) return ::testing::AssertionFailure() << "sizes differ";
  for (int v = 0; v < a.rows; ++v) {
    for (int u = 0; u < a.cols; ++u) {
      if (std::memcmp(&a.at<float>(v, u), &b.at<float>(v, u), sizeof(float)) != 0) {
        return ::testing::AssertionFailure() << "at " << u << "," << v << ": " << a.at<float>(v, u)
                                             << " vs " << b.at<float>(v, u);
      }
    }
  }
  return ::testing::AssertionSuccess();
}

// A disparity map of blocks with small slopes and noise, holes, values on rounding ties and a
// few oddities (-0, +inf, NaN): segments of every size, some joined only across block borders.
cv::Mat RandomMap(int rows, int cols, uint64_t seed) {
  cv::Mat map(rows, cols, CV_32FC1);
  cv::RNG random(seed);
  const int block = 1 + random.uniform(1, 9);
  for (int v = 0; v < rows; ++v) {
    for (int u = 0; u < cols; ++u) {
      cv::RNG cell(seed * 7919 + (v / block) * 104729 + u / block);
      const float base = cell.uniform(0.0f, 12.0f);
      float d = base + 0.2f * static_cast<float>(u % block) + random.uniform(-0.6f, 0.6f);
      const int odd = random.uniform(0, 100);
      if (odd < 15) d = kX;
      if (odd == 15) d = std::floor(d) + 0.5f;
      if (odd == 16) d = -0.0f;
      if (odd == 17) d = std::numeric_limits<float>::infinity();
      if (odd == 18) d = std::numeric_limits<float>::quiet_NaN();
      map.at<float>(v, u) = d;
    }
  }
  return map;
}

// The definition, as a breadth-first search from every unvisited valid pixel.
void ReferenceRemoveSmallSegments(cv::Mat& map, float similarity, int min_size) {
  std::vector<uint8_t> visited(map.total(), 0);
  std::vector<cv::Point> segment;
  for (int v0 = 0; v0 < map.rows; ++v0) {
    for (int u0 = 0; u0 < map.cols; ++u0) {
      if (visited[v0 * map.cols + u0] || !IsValidDisparity(map.at<float>(v0, u0))) continue;
      segment.assign(1, cv::Point(u0, v0));
      visited[v0 * map.cols + u0] = 1;
      for (size_t head = 0; head < segment.size(); ++head) {
        const cv::Point p = segment[head];
        const float d = std::nearbyint(map.at<float>(p));
        for (const cv::Point q : {p + cv::Point(-1, 0), p + cv::Point(1, 0), p + cv::Point(0, -1),
                                  p + cv::Point(0, 1)}) {
          if (q.x < 0 || q.y < 0 || q.x >= map.cols || q.y >= map.rows) continue;
          const float dq = map.at<float>(q);
          if (visited[q.y * map.cols + q.x] || !IsValidDisparity(dq)) continue;
          if (std::abs(std::nearbyint(dq) - d) > similarity) continue;
          visited[q.y * map.cols + q.x] = 1;
          segment.push_back(q);
        }
      }
      if (segment.size() < static_cast<size_t>(min_size)) {
        for (const cv::Point p : segment) map.at<float>(p) = kInvalidDisparity;
      }
    }
  }
}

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
  SegmentScratch scratch;
  RemoveSmallSegments(map, 1.0f, 10, scratch);
  EXPECT_FALSE(IsValidDisparity(map.at<float>(3, 3)));
  EXPECT_FALSE(IsValidDisparity(map.at<float>(15, 15)));
  EXPECT_FALSE(IsValidDisparity(map.at<float>(15, 16)));
  EXPECT_EQ(map.at<float>(10, 10), 11.4f);
  EXPECT_EQ(map.at<float>(0, 0), 10);
  // A 9-pixel segment survives a limit of 9.
  map(cv::Rect(2, 2, 3, 3)).setTo(30);
  RemoveSmallSegments(map, 1.0f, 9, scratch);
  EXPECT_EQ(map.at<float>(3, 3), 30);
}

// Union-find over strips, with any thread count, against the breadth-first search; sizes include
// fewer rows than strips and scratch reused across sizes.
TEST(ElasSpeckle, UnionFindMatchesBreadthFirstSearch) {
  ThreadPool one(1), two(2), three(3);
  ThreadPool* pools[] = {nullptr, &one, &two, &three};
  SegmentScratch scratch;
  const cv::Size sizes[] = {{1, 1}, {50, 1}, {1, 40}, {13, 7}, {61, 37}, {97, 120}, {200, 3}};
  uint64_t seed = 1;
  for (const cv::Size size : sizes) {
    for (const float similarity : {0.0f, 1.0f, 2.5f}) {
      for (const int min_size : {0, 2, 5, 30, 400}) {
        const cv::Mat input = RandomMap(size.height, size.width, seed++);
        cv::Mat expected = input.clone();
        ReferenceRemoveSmallSegments(expected, similarity, min_size);
        for (ThreadPool* pool : pools) {
          cv::Mat map = input.clone();
          RemoveSmallSegments(map, similarity, min_size, scratch, pool);
          ASSERT_TRUE(SameBits(map, expected))
              << size << " similarity " << similarity << " min_size " << min_size << " threads "
              << (pool ? pool->threads() : 0);
        }
      }
    }
  }
}

// One segment snaking across every strip border (20 rows of 9 px and 19 joints: 199 px), which
// only the border merge joins: it survives a limit of 199 and goes at 200.
TEST(ElasSpeckle, SegmentJoinedAcrossStrips) {
  cv::Mat snake(40, 9, CV_32FC1, cv::Scalar(kX));
  for (int v = 0; v + 1 < snake.rows; ++v) snake.at<float>(v, v % 4 == 1 ? 8 : 0) = 5;
  for (int v = 0; v < snake.rows; v += 2) snake.row(v).setTo(5);
  ThreadPool two(2);
  SegmentScratch scratch;
  for (const int min_size : {199, 200}) {
    cv::Mat map = snake.clone();
    RemoveSmallSegments(map, 1.0f, min_size, scratch, &two);
    EXPECT_EQ(IsValidDisparity(map.at<float>(38, 0)), min_size == 199);
    cv::Mat expected = snake.clone();
    ReferenceRemoveSmallSegments(expected, 1.0f, min_size);
    EXPECT_TRUE(SameBits(map, expected));
  }
}

TEST(ElasLeftRight, InconsistentPixelsAreDropped) {
  // Left pixel u with d looks at right pixel u - d.
  cv::Mat left = Row({kX, kX, 2, 2, 3, 1});
  cv::Mat right = Row({2, 2, 2, 9, kX, kX});
  std::vector<uint8_t> scratch;
  LeftRightCheck(left, right, 1.0f, 1, scratch);
  // u=2 -> 0 (2 ok), u=3 -> 1 (2 ok), u=4 -> 1 (2 vs 3 ok), u=5 -> 4 (invalid).
  EXPECT_EQ(Values(left), (std::vector<float>{kX, kX, 2, 2, 3, kX}));
  // Right pixel u_r with d looks at left u_r + d (the left map before the check).
  // 0 -> 2 (2 ok), 1 -> 3 (2 ok), 2 -> 4 (3 ok), 3 -> 12 (outside).
  EXPECT_EQ(Values(right), (std::vector<float>{2, 2, 2, kX, kX, kX}));
}

// The check as two maps written from the unchanged inputs.
void ReferenceLeftRightCheck(cv::Mat& left, cv::Mat& right, float threshold, int step) {
  auto check = [&](const cv::Mat& self, const cv::Mat& other, int direction) {
    cv::Mat out(self.size(), CV_32FC1, cv::Scalar(kInvalidDisparity));
    for (int r = 0; r < self.rows; ++r) {
      for (int c = 0; c < self.cols; ++c) {
        const float d = self.at<float>(r, c);
        if (!IsValidDisparity(d)) continue;
        const float partner_column = (static_cast<float>(c * step) + direction * d) / step;
        if (!(partner_column > -0.5f)) continue;
        const int p = static_cast<int>(partner_column + 0.5f);
        if (p >= other.cols) continue;
        const float d_partner = other.at<float>(r, p);
        if (!IsValidDisparity(d_partner) || std::abs(d_partner - d) > threshold) continue;
        out.at<float>(r, c) = d;
      }
    }
    return out;
  };
  const cv::Mat checked_left = check(left, right, -1);
  right = check(right, left, +1);
  left = checked_left;
}

TEST(ElasLeftRight, InPlaceRowsMatchTwoBufferCheck) {
  ThreadPool two(2);
  ThreadPool* pools[] = {nullptr, &two};
  std::vector<uint8_t> scratch;
  for (const int step : {1, 2}) {
    for (const float threshold : {0.0f, 1.0f, 2.0f}) {
      // Right map: the left one shifted by its disparity, with noise, so most pixels agree.
      cv::Mat left = RandomMap(45, 70, 100 + step);
      cv::Mat right(left.size(), CV_32FC1, cv::Scalar(kX));
      cv::RNG random(7);
      for (int r = 0; r < left.rows; ++r) {
        for (int c = 0; c < left.cols; ++c) {
          const float d = left.at<float>(r, c);
          const int partner = static_cast<int>(std::lround((c * step - d) / step));
          if (d >= 0 && d < 100 && partner >= 0 && random.uniform(0, 4) != 0) {
            right.at<float>(r, partner) = d + random.uniform(-2.5f, 2.5f);
          }
        }
      }
      cv::Mat expected_left = left.clone(), expected_right = right.clone();
      ReferenceLeftRightCheck(expected_left, expected_right, threshold, step);
      for (ThreadPool* pool : pools) {
        cv::Mat l = left.clone(), r = right.clone();
        LeftRightCheck(l, r, threshold, step, scratch, pool);
        EXPECT_TRUE(SameBits(l, expected_left)) << "step " << step << " threshold " << threshold;
        EXPECT_TRUE(SameBits(r, expected_right)) << "step " << step << " threshold " << threshold;
        // Left map only: the same left result, the right map untouched.
        l = left.clone();
        r = right.clone();
        LeftRightCheck(l, r, threshold, step, scratch, pool, false);
        EXPECT_TRUE(SameBits(l, expected_left));
        EXPECT_TRUE(SameBits(r, right));
      }
    }
  }
}

// The rows-then-columns definition on one thread.
void ReferenceInterpolateGaps(cv::Mat& map, int max_gap) {
  auto fill_line = [&](auto at, int length) {
    int last_valid = -1;
    for (int k = 0; k < length; ++k) {
      if (!IsValidDisparity(at(k))) continue;
      const int gap = k - last_valid - 1;
      if (last_valid >= 0 && gap > 0 && gap <= max_gap) {
        const float a = at(last_valid), b = at(k);
        const float fill = std::abs(b - a) < kSimilarEnds ? 0.5f * (b + a) : std::min(b, a);
        for (int j = last_valid + 1; j < k; ++j) at(j) = fill;
      }
      last_valid = k;
    }
  };
  for (int v = 0; v < map.rows; ++v) {
    fill_line([&](int u) -> float& { return map.at<float>(v, u); }, map.cols);
  }
  for (int u = 0; u < map.cols; ++u) {
    fill_line([&](int v) -> float& { return map.at<float>(v, u); }, map.rows);
  }
}

TEST(ElasInterpolation, ColumnBlocksMatchOneThread) {
  ThreadPool two(2), three(3);
  ThreadPool* pools[] = {nullptr, &two, &three};
  std::vector<int32_t> scratch;
  for (const cv::Size size : {cv::Size(1, 30), cv::Size(33, 1), cv::Size(70, 45)}) {
    for (const int max_gap : {1, 3, 5000}) {
      cv::Mat input = RandomMap(size.height, size.width, 300 + max_gap);
      // Longer holes than the random ones.
      cv::RNG random(3);
      for (int k = 0; k < size.area() / 20; ++k) {
        const int v = random.uniform(0, size.height), u = random.uniform(0, size.width);
        input(cv::Rect(u, v, std::min(size.width - u, random.uniform(1, 6)),
                       std::min(size.height - v, random.uniform(1, 6))))
            .setTo(kX);
      }
      cv::Mat expected = input.clone();
      ReferenceInterpolateGaps(expected, max_gap);
      for (ThreadPool* pool : pools) {
        cv::Mat map = input.clone();
        InterpolateGaps(map, max_gap, scratch, pool);
        EXPECT_TRUE(SameBits(map, expected)) << size << " max_gap " << max_gap;
      }
    }
  }
}

TEST(ElasFilters, RowTasksMatchOneThread) {
  ThreadPool two(2);
  const cv::Mat input = RandomMap(77, 53, 11);
  cv::Mat scratch;
  cv::Mat median_one = input.clone(), median_two = input.clone();
  MedianFilter(median_one, scratch);
  MedianFilter(median_two, scratch, &two);
  EXPECT_TRUE(SameBits(median_one, median_two));
  cv::Mat mean_one = input.clone(), mean_two = input.clone();
  AdaptiveMeanFilter(mean_one, scratch);
  AdaptiveMeanFilter(mean_two, scratch, &two);
  EXPECT_TRUE(SameBits(mean_one, mean_two));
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

// The median as std::sort and the lower middle value, on the definition's windows.
cv::Mat ReferenceMedian(const cv::Mat& map) {
  auto pass = [](const cv::Mat& in, bool along_rows) {
    cv::Mat out = in.clone();
    for (int v = 0; v < in.rows; ++v) {
      for (int u = 0; u < in.cols; ++u) {
        if (!IsValidDisparity(in.at<float>(v, u))) continue;
        std::vector<float> taps;
        for (int k = -3; k <= 3; ++k) {
          const int uu = along_rows ? u + k : u, vv = along_rows ? v : v + k;
          if (k == 0 || uu < 0 || vv < 0 || uu >= in.cols || vv >= in.rows) continue;
          if (IsValidDisparity(in.at<float>(vv, uu))) taps.push_back(in.at<float>(vv, uu));
        }
        taps.push_back(in.at<float>(v, u));
        std::sort(taps.begin(), taps.end());
        out.at<float>(v, u) = taps[(taps.size() - 1) / 2];
      }
    }
    return out;
  };
  return pass(pass(map, true), false);
}

// Sorting network and padding against std::sort, with +inf, ties and -0 next to +0.
TEST(ElasFilters, MedianMatchesSortedWindows) {
  for (const uint64_t seed : {21, 22, 23}) {
    cv::Mat map = RandomMap(41, 57, seed);
    cv::RNG random(seed);
    for (int k = 0; k < 200; ++k) {
      map.at<float>(random.uniform(0, map.rows), random.uniform(0, map.cols)) =
          random.uniform(0, 2) == 0 ? 0.0f : -0.0f;
    }
    const cv::Mat expected = ReferenceMedian(map);
    cv::Mat scratch;
    MedianFilter(map, scratch);
    EXPECT_TRUE(SameBits(map, expected)) << "seed " << seed;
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
