#include "stereo/elas_postprocess.h"

#include <immintrin.h>

#include <algorithm>
#include <cassert>
#include <cmath>
#include <limits>

#include "stereo/disparity.h"

namespace rovdepth::stereo::elas {
namespace {

// Row blocks per task for the stages that split rows: big enough that taking a task costs
// nothing, small enough that two threads end together.
constexpr int kRowsPerTask = 16;
int RowTasks(int rows) { return (rows + kRowsPerTask - 1) / kRowsPerTask; }

// Whether pixel c of a map (disparity d) agrees with its partner in `partner_row`: the partner of
// output column c (image column c * kStep) is image column c * kStep + direction * d. kStep is a
// constant so that the division by it becomes exact multiplication (1 or 2 only).
template <int kStep>
inline bool Consistent(float d, int c, const float* partner_row, int partner_cols, int direction,
                       float threshold) {
  static_assert(kStep == 1 || kStep == 2);
  if (!IsValidDisparity(d)) return false;
  const float partner_column = (static_cast<float>(c * kStep) + direction * d) / kStep;
  if (!(partner_column > -0.5f)) return false;
  const int p = static_cast<int>(partner_column + 0.5f);  // rounded, non-negative
  if (p >= partner_cols) return false;
  const float d_partner = partner_row[p];
  return IsValidDisparity(d_partner) && !(std::abs(d_partner - d) > threshold);
}

// Rows row_begin .. row_end-1 of the check; keep_left: one row of scratch, nullptr to check the
// left map only. Row r of either check reads only row r of both maps. Within a row the left
// verdicts are taken first, then the right map is checked in place (it reads the still unchanged
// left row, and each right pixel only itself), then the left verdicts applied.
template <int kStep>
void CheckRows(cv::Mat& left, cv::Mat& right, float threshold, uint8_t* keep_left, int row_begin,
               int row_end) {
  for (int r = row_begin; r < row_end; ++r) {
    float* left_row = left.ptr<float>(r);
    float* right_row = right.ptr<float>(r);
    if (keep_left == nullptr) {
      for (int c = 0; c < left.cols; ++c) {
        const float d = left_row[c];
        left_row[c] =
            Consistent<kStep>(d, c, right_row, right.cols, -1, threshold) ? d : kInvalidDisparity;
      }
      continue;
    }
    for (int c = 0; c < left.cols; ++c) {
      keep_left[c] = Consistent<kStep>(left_row[c], c, right_row, right.cols, -1, threshold);
    }
    for (int c = 0; c < right.cols; ++c) {
      const float d = right_row[c];
      right_row[c] =
          Consistent<kStep>(d, c, left_row, left.cols, +1, threshold) ? d : kInvalidDisparity;
    }
    for (int c = 0; c < left.cols; ++c) {
      if (!keep_left[c]) left_row[c] = kInvalidDisparity;
    }
  }
}

}  // namespace

void LeftRightCheck(cv::Mat& left, cv::Mat& right, float threshold, int step,
                    std::vector<uint8_t>& row_scratch, ThreadPool* pool, bool check_right) {
  assert(step == 1 || step == 2);
  const int width = left.cols;
  if (check_right) row_scratch.resize(static_cast<size_t>(WorkerCount(pool)) * width);
  ForEachTask(pool, RowTasks(left.rows), [&](int task, int worker) {
    uint8_t* keep_left =
        check_right ? row_scratch.data() + static_cast<size_t>(worker) * width : nullptr;
    const int row_begin = task * kRowsPerTask;
    const int row_end = std::min(left.rows, row_begin + kRowsPerTask);
    if (step == 1) {
      CheckRows<1>(left, right, threshold, keep_left, row_begin, row_end);
    } else {
      CheckRows<2>(left, right, threshold, keep_left, row_begin, row_end);
    }
  });
}

namespace {

// Rounded disparities of a row as the segments compare them: std::nearbyint of a valid value,
// -inf for an invalid one. Adding and subtracting 2^23 rounds a value below 2^23 to an integer
// in the current rounding mode exactly as nearbyint does (it may give +0 for -0, which no
// difference below can tell apart), without nearbyint's library call.
inline float SegmentValue(float d) {
  constexpr float kTwoPow23 = 8388608.0f;
  if (!IsValidDisparity(d)) return -std::numeric_limits<float>::infinity();
  return d < kTwoPow23 ? (d + kTwoPow23) - kTwoPow23 : d;
}
void SegmentValues(const float* row, int width, float* values) {
  // Four at a time: the same operations as SegmentValue, so the same bits.
  const __m128 two_pow_23 = _mm_set1_ps(8388608.0f);
  const __m128 invalid = _mm_set1_ps(-std::numeric_limits<float>::infinity());
  int u = 0;
  for (; u + 4 <= width; u += 4) {
    const __m128 d = _mm_loadu_ps(row + u);
    const __m128 valid = _mm_cmpge_ps(d, _mm_setzero_ps());
    const __m128 small = _mm_cmplt_ps(d, two_pow_23);
    const __m128 rounded = _mm_sub_ps(_mm_add_ps(d, two_pow_23), two_pow_23);
    const __m128 value = _mm_or_ps(_mm_and_ps(small, rounded), _mm_andnot_ps(small, d));
    _mm_storeu_ps(values + u, _mm_or_ps(_mm_and_ps(valid, value), _mm_andnot_ps(valid, invalid)));
  }
  for (; u < width; ++u) values[u] = SegmentValue(row[u]);
}
// Whether two 4-neighbours belong to one segment, `b` valid: false when `a` is invalid (-inf),
// and for two valid values !(|a - b| > similarity), the rule of the definition (so that two
// +inf link, as they did in a breadth-first search).
inline bool Linked(float a, float b, float similarity) { return !(std::abs(a - b) > similarity); }
// Linked for four lanes (limit: similarity in every lane).
inline __m128 Linked4(__m128 a, __m128 b, __m128 limit) {
  return _mm_cmpngt_ps(_mm_andnot_ps(_mm_set1_ps(-0.0f), _mm_sub_ps(a, b)), limit);
}

// Union-find over pixel indices: parent >= 0 points up, a root holds -(its size).
inline int32_t FindRoot(int32_t* parent, int32_t x) {
  for (;;) {  // path halving
    const int32_t up = parent[x];
    if (up < 0) return x;
    const int32_t up_up = parent[up];
    if (up_up < 0) return up;
    parent[x] = up_up;
    x = up_up;
  }
}
inline void Unite(int32_t* parent, int32_t a, int32_t b) {
  a = FindRoot(parent, a);
  b = FindRoot(parent, b);
  if (a == b) return;
  if (parent[a] > parent[b]) std::swap(a, b);  // the smaller tree goes under the larger
  parent[a] += parent[b];
  parent[b] = a;
}

// Joins the segments of row `base / width` (values `here`) with those of the row above (values
// `above`). Where a column links and so did the one before it, with both rows linked across the
// two columns, the two pixels are already in one set: no union. The links are found four columns
// at a time, so that only the columns that need a union are visited one by one.
void LinkToRowAbove(int32_t* parent, const float* above, const float* here, int32_t base, int width,
                    float similarity) {
  const __m128 limit = _mm_set1_ps(similarity);
  auto unite_column = [&](int u) { Unite(parent, base - width + u, base + u); };
  // Column 0 has no column before it.
  bool previous_linked = here[0] >= 0.0f && Linked(above[0], here[0], similarity);
  if (previous_linked) unite_column(0);
  int u = 1;
  for (; u + 4 <= width; u += 4) {
    const __m128 value = _mm_loadu_ps(here + u);
    const __m128 value_above = _mm_loadu_ps(above + u);
    const int vertical = _mm_movemask_ps(
        _mm_and_ps(_mm_cmpge_ps(value, _mm_setzero_ps()), Linked4(value_above, value, limit)));
    const int joined_before =
        _mm_movemask_ps(_mm_and_ps(Linked4(_mm_loadu_ps(here + u - 1), value, limit),
                                   Linked4(_mm_loadu_ps(above + u - 1), value_above, limit)));
    const int vertical_before = ((vertical << 1) | (previous_linked ? 1 : 0)) & 0xF;
    for (int needed = vertical & ~(vertical_before & joined_before); needed != 0;
         needed &= needed - 1) {
      unite_column(u + __builtin_ctz(needed));
    }
    previous_linked = (vertical & 0x8) != 0;
  }
  for (; u < width; ++u) {
    const float value = here[u];
    if (value < 0.0f || !Linked(above[u], value, similarity)) {
      previous_linked = false;
      continue;
    }
    if (!(previous_linked && Linked(here[u - 1], value, similarity) &&
          Linked(above[u - 1], above[u], similarity))) {
      unite_column(u);
    }
    previous_linked = true;
  }
}

}  // namespace

void RemoveSmallSegments(cv::Mat& map, float similarity, int min_size, SegmentScratch& scratch,
                         ThreadPool* pool) {
  const int width = map.cols;
  const int height = map.rows;
  if (min_size <= 1 || width == 0 || height == 0) return;  // no segment is smaller than 1 px
  const int workers = WorkerCount(pool);
  scratch.parent.resize(static_cast<size_t>(width) * height);
  scratch.rounded.resize(static_cast<size_t>(workers) * 2 * width);
  int32_t* parent = scratch.parent.data();
  const __m128 limit = _mm_set1_ps(similarity);
  // More strips than threads, so that a thread held up elsewhere on the machine delays less.
  const int strips = workers == 1 ? 1 : std::min(height, 4 * workers);
  auto strip_begin = [&](int strip) {
    return static_cast<int>(static_cast<int64_t>(height) * strip / strips);
  };

  // 1. Each strip alone: horizontal runs become trees of one level, then rows are joined to the
  // row above. Only the strip's own entries of `parent` are touched.
  ForEachTask(pool, strips, [&](int strip, int worker) {
    float* above = scratch.rounded.data() + static_cast<size_t>(worker) * 2 * width;
    float* here = above + width;
    for (int v = strip_begin(strip); v < strip_begin(strip + 1); ++v) {
      const int32_t base = v * width;
      SegmentValues(map.ptr<float>(v), width, here);
      int run_start = here[0] >= 0.0f ? 0 : -1;  // -1: no run open
      auto add_pixel = [&](int u) {
        const float value = here[u];
        if (run_start >= 0 && value >= 0.0f && Linked(here[u - 1], value, similarity)) {
          parent[base + u] = base + run_start;
          return;
        }
        if (run_start >= 0) parent[base + run_start] = run_start - u;  // -(run length)
        run_start = value >= 0.0f ? u : -1;
      };
      int u = 1;
      for (; u + 4 <= width; u += 4) {
        // Inside a run, four pixels that all continue it are written at once.
        if (run_start >= 0) {
          const __m128 value = _mm_loadu_ps(here + u);
          const __m128 continues = _mm_and_ps(_mm_cmpge_ps(value, _mm_setzero_ps()),
                                              Linked4(_mm_loadu_ps(here + u - 1), value, limit));
          if (_mm_movemask_ps(continues) == 0xF) {
            _mm_storeu_si128(reinterpret_cast<__m128i*>(parent + base + u),
                             _mm_set1_epi32(base + run_start));
            continue;
          }
        }
        for (int k = 0; k < 4; ++k) add_pixel(u + k);
      }
      for (; u < width; ++u) add_pixel(u);
      if (run_start >= 0) parent[base + run_start] = run_start - width;
      if (v > strip_begin(strip)) LinkToRowAbove(parent, above, here, base, width, similarity);
      std::swap(above, here);
    }
  });

  // 2. The strips joined along their borders, on one thread.
  float* above = scratch.rounded.data();
  float* here = above + width;
  for (int strip = 1; strip < strips; ++strip) {
    const int v = strip_begin(strip);
    SegmentValues(map.ptr<float>(v - 1), width, above);
    SegmentValues(map.ptr<float>(v), width, here);
    LinkToRowAbove(parent, above, here, v * width, width, similarity);
  }

  // 3. Pixels of small segments invalidated. `parent` is only read now, so strips run in
  // parallel; the pixels of a run mostly share one parent, whose root is looked up once.
  ForEachTask(pool, strips, [&](int strip, int) {
    int32_t cached_parent = -1;
    bool cached_small = false;  // the segment of cached_parent is smaller than min_size
    const __m128 invalid = _mm_set1_ps(kInvalidDisparity);
    for (int v = strip_begin(strip); v < strip_begin(strip + 1); ++v) {
      float* row = map.ptr<float>(v);
      const int32_t base = v * width;
      auto check_pixel = [&](int u) {
        if (!IsValidDisparity(row[u])) return;
        const int32_t up = parent[base + u];
        bool small = -up < min_size;  // when the pixel is a root
        if (up >= 0) {
          if (up != cached_parent) {
            int32_t root = up;
            while (parent[root] >= 0) root = parent[root];
            cached_parent = up;
            cached_small = -parent[root] < min_size;
          }
          small = cached_small;
        }
        if (small) row[u] = kInvalidDisparity;
      };
      int u = 0;
      for (; u + 4 <= width; u += 4) {
        // Four pixels whose valid ones all have the cached parent are decided at once (the
        // entries of invalid pixels are stale, and ignored).
        const __m128 d = _mm_loadu_ps(row + u);
        const __m128 valid = _mm_cmpge_ps(d, _mm_setzero_ps());
        const int valid_lanes = _mm_movemask_ps(valid);
        if (valid_lanes == 0) continue;
        const __m128i same =
            _mm_cmpeq_epi32(_mm_loadu_si128(reinterpret_cast<const __m128i*>(parent + base + u)),
                            _mm_set1_epi32(cached_parent));
        if (cached_parent >= 0 &&
            (_mm_movemask_ps(_mm_castsi128_ps(same)) & valid_lanes) == valid_lanes) {
          if (cached_small) {
            _mm_storeu_ps(row + u, _mm_or_ps(_mm_and_ps(valid, invalid), _mm_andnot_ps(valid, d)));
          }
          continue;
        }
        for (int k = 0; k < 4; ++k) check_pixel(u + k);
      }
      for (; u < width; ++u) check_pixel(u);
    }
  });
}

namespace {
// Fills a gap of a line: the mean of its ends when they are similar, else the background.
inline float GapFill(float d_start, float d_end) {
  return std::abs(d_end - d_start) < kSimilarEnds ? 0.5f * (d_end + d_start)
                                                  : std::min(d_end, d_start);
}
}  // namespace

void InterpolateGaps(cv::Mat& map, int max_gap, std::vector<int32_t>& last_valid_row,
                     ThreadPool* pool) {
  if (max_gap <= 0) return;
  ForEachTask(pool, RowTasks(map.rows), [&](int task, int) {
    const int row_end = std::min(map.rows, (task + 1) * kRowsPerTask);
    for (int v = task * kRowsPerTask; v < row_end; ++v) {
      float* row = map.ptr<float>(v);
      int last_valid = -1;
      auto add_pixel = [&](int u) {
        if (!IsValidDisparity(row[u])) return;
        const int gap = u - last_valid - 1;
        if (last_valid >= 0 && gap > 0 && gap <= max_gap) {
          const float fill = GapFill(row[last_valid], row[u]);
          for (int k = last_valid + 1; k < u; ++k) row[k] = fill;
        }
        last_valid = u;
      };
      int u = 0;
      for (; u + 4 <= map.cols; u += 4) {
        // Four invalid pixels change nothing; four valid ones straight after a valid one only
        // move last_valid.
        const int valid = _mm_movemask_ps(_mm_cmpge_ps(_mm_loadu_ps(row + u), _mm_setzero_ps()));
        if (valid == 0) continue;
        if (valid == 0xF && last_valid == u - 1) {
          last_valid = u + 3;
          continue;
        }
        for (int k = 0; k < 4; ++k) add_pixel(u + k);
      }
      for (; u < map.cols; ++u) add_pixel(u);
    }
  });
  // Columns, each task owning a block of them (cache-line aligned, so no line is written by two
  // threads), visited row by row so that memory is read in order.
  last_valid_row.assign(map.cols, -1);
  const int blocks = std::min((map.cols + 15) / 16, 2 * WorkerCount(pool));
  auto block_begin = [&](int block) {
    return block == blocks ? map.cols : (map.cols * block / blocks) & ~15;
  };
  ForEachTask(pool, blocks, [&](int block, int) {
    const int u_begin = block_begin(block);
    const int u_end = block_begin(block + 1);
    for (int v = 0; v < map.rows; ++v) {
      const float* row = map.ptr<float>(v);
      auto add_pixel = [&](int u) {
        if (!IsValidDisparity(row[u])) return;
        const int last_valid = last_valid_row[u];
        const int gap = v - last_valid - 1;
        if (last_valid >= 0 && gap > 0 && gap <= max_gap) {
          const float fill = GapFill(map.ptr<float>(last_valid)[u], row[u]);
          for (int k = last_valid + 1; k < v; ++k) map.ptr<float>(k)[u] = fill;
        }
        last_valid_row[u] = v;
      };
      const __m128i previous_row = _mm_set1_epi32(v - 1);
      int u = u_begin;
      for (; u + 4 <= u_end; u += 4) {
        // As along rows: four invalid pixels change nothing, four valid ones below valid ones
        // only move last_valid_row.
        const int valid = _mm_movemask_ps(_mm_cmpge_ps(_mm_loadu_ps(row + u), _mm_setzero_ps()));
        if (valid == 0) continue;
        __m128i* last = reinterpret_cast<__m128i*>(last_valid_row.data() + u);
        if (valid == 0xF &&
            _mm_movemask_epi8(_mm_cmpeq_epi32(_mm_loadu_si128(last), previous_row)) == 0xFFFF) {
          _mm_storeu_si128(last, _mm_set1_epi32(v));
          continue;
        }
        for (int k = 0; k < 4; ++k) add_pixel(u + k);
      }
      for (; u < u_end; ++u) add_pixel(u);
    }
  });
}

namespace {
// One separable filter pass: along rows, or along columns (then visited row by row so that memory
// is read in order).
template <typename Filter>
void SeparablePass(const cv::Mat& in, cv::Mat& out, bool along_rows, int reach, Filter filter,
                   int row_begin, int row_end) {
  float taps[16];
  for (int v = row_begin; v < row_end; ++v) {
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
// Eight pixels at once from u on while all taps are inside (u + 8 <= last), with AVX2: lane by
// lane the operations of Accumulate4 / StoreMean4, so the same bits. Returns the next pixel.
__attribute__((target("avx2"))) int MeanEightAtATime(const float* const* rows, const int* shifts,
                                                     const float* src, float* dst, int u,
                                                     int last) {
  const __m256 zero = _mm256_setzero_ps();
  const __m256 sign = _mm256_set1_ps(-0.0f);
  const __m256 four = _mm256_set1_ps(4.0f);
  for (; u + 8 <= last; u += 8) {
    const __m256 centre = _mm256_loadu_ps(src + u);
    __m256 weight_sum = _mm256_set1_ps(kCentreWeight);
    __m256 sum = _mm256_mul_ps(weight_sum, centre);
    for (int t = 0; t < 2 * kMeanReach; ++t) {
      const __m256 tap = _mm256_loadu_ps(rows[t] + u + shifts[t]);
      const __m256 magnitude = _mm256_andnot_ps(sign, _mm256_sub_ps(tap, centre));
      __m256 weight = _mm256_max_ps(zero, _mm256_sub_ps(four, magnitude));
      weight = _mm256_and_ps(weight, _mm256_cmp_ps(tap, zero, _CMP_GE_OQ));
      weight_sum = _mm256_add_ps(weight_sum, weight);
      sum = _mm256_add_ps(sum, _mm256_mul_ps(weight, tap));
    }
    const __m256 mean = _mm256_div_ps(sum, weight_sum);
    const __m256 valid = _mm256_cmp_ps(centre, zero, _CMP_GE_OQ);
    _mm256_storeu_ps(dst + u,
                     _mm256_or_ps(_mm256_and_ps(valid, mean), _mm256_andnot_ps(valid, centre)));
  }
  return u;
}
bool HaveAvx2() {
  static const bool have = __builtin_cpu_supports("avx2");
  return have;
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
      if (HaveAvx2()) u = MeanEightAtATime(rows, shifts, src, dst, u, last);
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

void AdaptiveMeanFilter(cv::Mat& map, cv::Mat& scratch, ThreadPool* pool) {
  scratch.create(map.size(), CV_32FC1);
  auto pass = [&](const cv::Mat& in, cv::Mat& out, bool along_rows) {
    ForEachTask(pool, RowTasks(map.rows), [&](int task, int) {
      AdaptiveMeanPass(in, out, along_rows, task * kRowsPerTask,
                       std::min(map.rows, (task + 1) * kRowsPerTask));
    });
  };
  pass(map, scratch, true);
  pass(scratch, map, false);
}

namespace {
// The median (lower middle) of n <= 7 valid disparities, as taps[(n - 1) / 2] after std::sort
// (which for so few values is a stable insertion sort). Without branches: padded with +inf to 7
// and put through a 16-comparator sorting network. Values that compare equal then have equal
// bits, except -0 and +0, for which the stable order decides: with a -0 among them, the stable
// sort itself.
float MedianOfValid(float* taps, int n) {
  assert(n >= 1 && n <= 7);
  bool negative_zero = false;
  for (int i = 0; i < n; ++i) negative_zero |= std::signbit(taps[i]);  // valid: >= 0
  if (negative_zero) {
    for (int i = 1; i < n; ++i) {
      const float value = taps[i];
      int j = i;
      for (; j > 0 && value < taps[j - 1]; --j) taps[j] = taps[j - 1];
      taps[j] = value;
    }
    return taps[(n - 1) / 2];
  }
  for (int i = n; i < 7; ++i) taps[i] = std::numeric_limits<float>::infinity();
  constexpr int kNetwork[16][2] = {{0, 6}, {2, 3}, {4, 5}, {0, 2}, {1, 4}, {3, 6}, {0, 1}, {2, 5},
                                   {3, 4}, {1, 2}, {4, 6}, {2, 3}, {4, 5}, {1, 2}, {3, 4}, {5, 6}};
  for (const auto& [i, j] : kNetwork) {
    const float a = taps[i], b = taps[j];
    taps[i] = std::min(a, b);
    taps[j] = std::max(a, b);
  }
  return taps[(n - 1) / 2];
}
}  // namespace

void MedianFilter(cv::Mat& map, cv::Mat& scratch, ThreadPool* pool) {
  scratch.create(map.size(), CV_32FC1);
  auto median = [](float centre, float* taps, int n) {
    taps[n++] = centre;
    return MedianOfValid(taps, n);
  };
  auto pass = [&](const cv::Mat& in, cv::Mat& out, bool along_rows) {
    ForEachTask(pool, RowTasks(map.rows), [&](int task, int) {
      SeparablePass(in, out, along_rows, 3, median, task * kRowsPerTask,
                    std::min(map.rows, (task + 1) * kRowsPerTask));
    });
  };
  pass(map, scratch, true);
  pass(scratch, map, false);
}

}  // namespace rovdepth::stereo::elas
