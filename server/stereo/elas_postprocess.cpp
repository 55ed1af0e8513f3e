#include "stereo/elas_postprocess.h"

#include <emmintrin.h>

#include <algorithm>
#include <cmath>

#include "stereo/disparity.h"

namespace rovdepth::stereo::elas {
namespace {

// Checks `self` against `other`: the partner of output column c (image column c * step) with
// disparity d is image column c * step + direction * d.
void CheckOneWay(const cv::Mat& self, const cv::Mat& other, int direction, float threshold,
                 int step, cv::Mat& out) {
  for (int r = 0; r < self.rows; ++r) {
    const float* in = self.ptr<float>(r);
    const float* partner_row = other.ptr<float>(r);
    float* result = out.ptr<float>(r);
    for (int c = 0; c < self.cols; ++c) {
      const float d = in[c];
      result[c] = kInvalidDisparity;
      if (!IsValidDisparity(d)) continue;
      const float partner_column = (static_cast<float>(c * step) + direction * d) / step;
      if (!(partner_column > -0.5f)) continue;
      const int p = static_cast<int>(partner_column + 0.5f);  // rounded, non-negative
      if (p >= other.cols) continue;
      const float d_partner = partner_row[p];
      if (!IsValidDisparity(d_partner) || std::abs(d_partner - d) > threshold) continue;
      result[c] = d;
    }
  }
}

}  // namespace

void LeftRightCheckOneWay(const cv::Mat& self, const cv::Mat& other, int direction, float threshold,
                          int step, cv::Mat& checked) {
  checked.create(self.size(), CV_32FC1);
  CheckOneWay(self, other, direction, threshold, step, checked);
}

void LeftRightCheck(cv::Mat& left, cv::Mat& right, float threshold, int step, cv::Mat& scratch_left,
                    cv::Mat& scratch_right) {
  LeftRightCheckOneWay(left, right, -1, threshold, step, scratch_left);
  LeftRightCheckOneWay(right, left, +1, threshold, step, scratch_right);
  scratch_left.copyTo(left);
  scratch_right.copyTo(right);
}

void RemoveSmallSegments(cv::Mat& map, float similarity, int min_size,
                         std::vector<uint8_t>& visited, std::vector<int32_t>& queue) {
  const int width = map.cols;
  const int height = map.rows;
  const size_t pixels = static_cast<size_t>(width) * height;
  visited.assign(pixels, 0);
  if (queue.size() < pixels) queue.resize(pixels);
  float* data = map.ptr<float>(0);  // created continuous by the matcher
  for (size_t seed = 0; seed < pixels; ++seed) {
    if (visited[seed] || !IsValidDisparity(data[seed])) continue;
    size_t head = 0;
    size_t tail = 0;
    // Queue entries pack (v << 16) | u: no division per pixel.
    queue[tail++] = static_cast<int32_t>(((seed / width) << 16) | (seed % width));
    visited[seed] = 1;
    while (head < tail) {
      const int packed = queue[head++];
      const int u = packed & 0xFFFF;
      const int v = packed >> 16;
      const size_t index = static_cast<size_t>(v) * width + u;
      const float d = std::nearbyint(data[index]);
      auto visit = [&](int nu, int nv) {
        const size_t neighbour = static_cast<size_t>(nv) * width + nu;
        if (visited[neighbour] || !IsValidDisparity(data[neighbour])) return;
        // Compared as integer winners (sub-pixel refinement moves each by at most 0.5 px), so
        // that refinement does not split segments that the integer map would keep together.
        if (std::abs(std::nearbyint(data[neighbour]) - d) > similarity) return;
        visited[neighbour] = 1;
        queue[tail++] = (nv << 16) | nu;
      };
      if (u > 0) visit(u - 1, v);
      if (u + 1 < width) visit(u + 1, v);
      if (v > 0) visit(u, v - 1);
      if (v + 1 < height) visit(u, v + 1);
    }
    if (tail < static_cast<size_t>(min_size)) {
      for (size_t k = 0; k < tail; ++k) {
        data[static_cast<size_t>(queue[k] >> 16) * width + (queue[k] & 0xFFFF)] = kInvalidDisparity;
      }
    }
  }
}

namespace {
// Fills a gap of a line: the mean of its ends when they are similar, else the background.
inline float GapFill(float d_start, float d_end) {
  return std::abs(d_end - d_start) < kSimilarEnds ? 0.5f * (d_end + d_start)
                                                  : std::min(d_end, d_start);
}
}  // namespace

void InterpolateGaps(cv::Mat& map, int max_gap, std::vector<int32_t>& last_valid_row) {
  if (max_gap <= 0) return;
  for (int v = 0; v < map.rows; ++v) {
    float* row = map.ptr<float>(v);
    int last_valid = -1;
    for (int u = 0; u < map.cols; ++u) {
      if (!IsValidDisparity(row[u])) continue;
      const int gap = u - last_valid - 1;
      if (last_valid >= 0 && gap > 0 && gap <= max_gap) {
        const float fill = GapFill(row[last_valid], row[u]);
        for (int k = last_valid + 1; k < u; ++k) row[k] = fill;
      }
      last_valid = u;
    }
  }
  // Columns, visited row by row so that memory is read in order.
  last_valid_row.assign(map.cols, -1);
  for (int v = 0; v < map.rows; ++v) {
    const float* row = map.ptr<float>(v);
    for (int u = 0; u < map.cols; ++u) {
      if (!IsValidDisparity(row[u])) continue;
      const int last_valid = last_valid_row[u];
      const int gap = v - last_valid - 1;
      if (last_valid >= 0 && gap > 0 && gap <= max_gap) {
        const float fill = GapFill(map.ptr<float>(last_valid)[u], row[u]);
        for (int k = last_valid + 1; k < v; ++k) map.ptr<float>(k)[u] = fill;
      }
      last_valid_row[u] = v;
    }
  }
}

namespace {
// One separable filter pass: along rows, or along columns (then visited row by row so that memory
// is read in order).
template <typename Filter>
void SeparablePass(const cv::Mat& in, cv::Mat& out, bool along_rows, int reach, Filter filter) {
  float taps[16];
  for (int v = 0; v < in.rows; ++v) {
    const float* src = in.ptr<float>(v);
    float* dst = out.ptr<float>(v);
    const int v_lo = std::max(0, v - reach);
    const int v_hi = std::min(in.rows - 1, v + reach);
    for (int u = 0; u < in.cols; ++u) {
      const float centre = src[u];
      if (!IsValidDisparity(centre)) {
        dst[u] = centre;
        continue;
      }
      int n = 0;
      if (along_rows) {
        for (int k = std::max(0, u - reach); k <= std::min(in.cols - 1, u + reach); ++k) {
          if (k != u && IsValidDisparity(src[k])) taps[n++] = src[k];
        }
      } else {
        for (int k = v_lo; k <= v_hi; ++k) {
          const float d = in.ptr<float>(k)[u];
          if (k != v && IsValidDisparity(d)) taps[n++] = d;
        }
      }
      dst[u] = filter(centre, taps, n);
    }
  }
}
}  // namespace

namespace {
// Tap weight of the adaptive mean: max(0, 4 - |d_tap - d_centre|), 0 for an invalid tap.
inline float MeanWeight(float tap, float centre) {
  const float weight = std::max(0.0f, 4.0f - std::abs(tap - centre));
  return tap >= 0.0f ? weight : 0.0f;
}
constexpr int kMeanReach = 4;
constexpr float kCentreWeight = 4.0f;

inline void Accumulate(float tap, float centre, float& weight_sum, float& sum) {
  const float weight = MeanWeight(tap, centre);
  weight_sum += weight;
  sum += weight * tap;
}
inline float Mean(float centre, float weight_sum, float sum) {
  return centre >= 0.0f ? sum / weight_sum : centre;
}
// Four pixels at once: the same operations in the same order as Accumulate / Mean, so the
// result is bit-identical to the scalar code (no fused multiply-add in either).
inline void Accumulate4(__m128 tap, __m128 centre, __m128& weight_sum, __m128& sum) {
  const __m128 magnitude = _mm_andnot_ps(_mm_set1_ps(-0.0f), _mm_sub_ps(tap, centre));
  __m128 weight = _mm_max_ps(_mm_setzero_ps(), _mm_sub_ps(_mm_set1_ps(4.0f), magnitude));
  weight = _mm_and_ps(weight, _mm_cmpge_ps(tap, _mm_setzero_ps()));
  weight_sum = _mm_add_ps(weight_sum, weight);
  sum = _mm_add_ps(sum, _mm_mul_ps(weight, tap));
}
inline void StoreMean4(__m128 centre, __m128 weight_sum, __m128 sum, float* out) {
  const __m128 mean = _mm_div_ps(sum, weight_sum);  // weight_sum >= 4
  const __m128 valid = _mm_cmpge_ps(centre, _mm_setzero_ps());
  _mm_storeu_ps(out, _mm_or_ps(_mm_and_ps(valid, mean), _mm_andnot_ps(valid, centre)));
}
}  // namespace

void AdaptiveMeanPass(const cv::Mat& in, cv::Mat& out, bool along_rows, int row_begin,
                      int row_end) {
  const int width = in.cols;
  for (int v = row_begin; v < row_end; ++v) {
    const float* src = in.ptr<float>(v);
    float* dst = out.ptr<float>(v);
    // Taps in the order -4 .. -1, +1 .. +4 everywhere; where all 8 exist, 4 pixels at a time.
    // Tap t of pixel u is rows[t][u + shifts[t]].
    const float* rows[2 * kMeanReach] = {};
    int shifts[2 * kMeanReach] = {};
    int count = 0;
    for (int k = -kMeanReach; k <= kMeanReach; ++k) {
      if (k == 0) continue;
      if (along_rows) {
        rows[count] = src;
        shifts[count++] = k;
      } else if (v + k >= 0 && v + k < in.rows) {
        rows[count] = in.ptr<float>(v + k);
        shifts[count++] = 0;
      }
    }
    auto scalar_pixel = [&](int u) {
      const float centre = src[u];
      float weight_sum = kCentreWeight;
      float sum = kCentreWeight * centre;
      for (int t = 0; t < count; ++t) {
        const int column = u + shifts[t];
        if (column >= 0 && column < width) Accumulate(rows[t][column], centre, weight_sum, sum);
      }
      dst[u] = Mean(centre, weight_sum, sum);
    };
    // Pixels whose taps all lie inside the row.
    const int first = along_rows ? kMeanReach : 0;
    const int last = along_rows ? width - kMeanReach : width;  // exclusive
    int u = 0;
    for (; u < std::min(first, width); ++u) scalar_pixel(u);
    if (count == 2 * kMeanReach) {
      for (; u + 4 <= last; u += 4) {
        const __m128 centre = _mm_loadu_ps(src + u);
        __m128 weight_sum = _mm_set1_ps(kCentreWeight);
        __m128 sum = _mm_mul_ps(weight_sum, centre);
        for (int t = 0; t < 2 * kMeanReach; ++t) {
          Accumulate4(_mm_loadu_ps(rows[t] + u + shifts[t]), centre, weight_sum, sum);
        }
        StoreMean4(centre, weight_sum, sum, dst + u);
      }
    }
    for (; u < width; ++u) scalar_pixel(u);
  }
}

void AdaptiveMeanFilter(cv::Mat& map, cv::Mat& scratch) {
  scratch.create(map.size(), CV_32FC1);
  AdaptiveMeanPass(map, scratch, true, 0, map.rows);
  AdaptiveMeanPass(scratch, map, false, 0, map.rows);
}

void MedianFilter(cv::Mat& map, cv::Mat& scratch) {
  scratch.create(map.size(), CV_32FC1);
  auto median = [](float centre, float* taps, int n) {
    taps[n++] = centre;
    std::sort(taps, taps + n);
    return taps[(n - 1) / 2];
  };
  SeparablePass(map, scratch, true, 3, median);
  SeparablePass(scratch, map, false, 3, median);
}

}  // namespace rovdepth::stereo::elas
