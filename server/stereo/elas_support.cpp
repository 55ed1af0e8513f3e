#include "stereo/elas_support.h"

#include <algorithm>
#include <climits>
#include <cstdlib>

namespace rovdepth::stereo::elas {

namespace {
// Costs of disparities d_first .. (the returned d) - 1 in chunks of 8, two disparities per 32-byte
// load: adjacent disparities are adjacent descriptors of the other row. The rest is left to the
// caller's SSE2 loop.
__attribute__((target("avx2"))) int SupportCostsAvx2(const DescriptorImage& self,
                                                     const DescriptorImage& other, int u, int v,
                                                     int direction, int d_first, int d_last,
                                                     int* costs) {
  const int offset = 2;
  const __m256i taps[4] = {
      _mm256_broadcastsi128_si256(LoadDescriptor(self.At(u - offset, v - offset))),
      _mm256_broadcastsi128_si256(LoadDescriptor(self.At(u + offset, v - offset))),
      _mm256_broadcastsi128_si256(LoadDescriptor(self.At(u - offset, v + offset))),
      _mm256_broadcastsi128_si256(LoadDescriptor(self.At(u + offset, v + offset)))};
  const uint8_t* rows[4] = {other.Row(v - offset), other.Row(v - offset), other.Row(v + offset),
                            other.Row(v + offset)};
  const int tap_offsets[4] = {-offset, offset, -offset, offset};
  // Searching leftwards (direction -1) the pair (d, d+1) starts at column u - d - 1 (d+1 first);
  // rightwards at u + d (d first). After two horizontal adds the 8 costs are in the order
  // [low lanes of pairs 0..3 | high lanes of pairs 0..3].
  const __m256i order = direction < 0 ? _mm256_setr_epi32(4, 0, 5, 1, 6, 2, 7, 3)
                                      : _mm256_setr_epi32(0, 4, 1, 5, 2, 6, 3, 7);
  int d = d_first;
  for (; d + 7 <= d_last; d += 8) {
    __m256i pairs[4];
    for (int k = 0; k < 4; ++k) {
      const int first = d + 2 * k;
      const ptrdiff_t column = direction < 0 ? u - first - 1 : u + first;
      __m256i sum = _mm256_setzero_si256();
      for (int t = 0; t < 4; ++t) {
        const __m256i two = _mm256_loadu_si256(reinterpret_cast<const __m256i*>(
            rows[t] + (column + tap_offsets[t]) * kDescriptorBytes));
        sum = _mm256_add_epi64(sum, _mm256_sad_epu8(taps[t], two));
      }
      pairs[k] = sum;
    }
    const __m256i reduced = _mm256_hadd_epi32(_mm256_hadd_epi32(pairs[0], pairs[1]),
                                              _mm256_hadd_epi32(pairs[2], pairs[3]));
    _mm256_storeu_si256(reinterpret_cast<__m256i*>(costs + d),
                        _mm256_permutevar8x32_epi32(reduced, order));
  }
  return d;
}

// GCC 12's AVX-512 headers start some intrinsics from _mm512_undefined_epi32(), which its own
// -Wuninitialized flags inside them; the kernel reads nothing uninitialised.
#pragma GCC diagnostic push
#pragma GCC diagnostic ignored "-Wuninitialized"
#ifndef __clang__  // a GCC-only warning; clang would reject the unknown name under -Werror
#pragma GCC diagnostic ignored "-Wmaybe-uninitialized"
#endif
// Costs of disparities d_first .. (the returned d) - 1 in chunks of 16: one 64-byte load holds
// the descriptors of 4 adjacent disparities of one tap, so a chunk is 16 loads and 16 psadbw.
__attribute__((target("avx512f,avx512bw"))) int SupportCostsAvx512(const DescriptorImage& self,
                                                                   const DescriptorImage& other,
                                                                   int u, int v, int direction,
                                                                   int d_first, int d_last,
                                                                   int* costs) {
  const int offset = 2;
  const __m512i taps[4] = {_mm512_broadcast_i32x4(LoadDescriptor(self.At(u - offset, v - offset))),
                           _mm512_broadcast_i32x4(LoadDescriptor(self.At(u + offset, v - offset))),
                           _mm512_broadcast_i32x4(LoadDescriptor(self.At(u - offset, v + offset))),
                           _mm512_broadcast_i32x4(LoadDescriptor(self.At(u + offset, v + offset)))};
  const uint8_t* rows[4] = {other.Row(v - offset), other.Row(v - offset), other.Row(v + offset),
                            other.Row(v + offset)};
  const int tap_offsets[4] = {-offset, offset, -offset, offset};
  // After adding the qword halves, the cost of 128-bit lane j sits in dword 4j. Rightwards lane j
  // holds disparity d + j; leftwards the columns descend, so lane j holds d + 3 - j.
  const __m512i pick_low =
      direction < 0 ? _mm512_setr_epi32(12, 8, 4, 0, 28, 24, 20, 16, 0, 0, 0, 0, 0, 0, 0, 0)
                    : _mm512_setr_epi32(0, 4, 8, 12, 16, 20, 24, 28, 0, 0, 0, 0, 0, 0, 0, 0);
  const __m512i pick_high =
      direction < 0 ? _mm512_setr_epi32(0, 0, 0, 0, 0, 0, 0, 0, 12, 8, 4, 0, 28, 24, 20, 16)
                    : _mm512_setr_epi32(0, 0, 0, 0, 0, 0, 0, 0, 0, 4, 8, 12, 16, 20, 24, 28);
  int d = d_first;
  for (; d + 15 <= d_last; d += 16) {
    __m512i groups[4];
    for (int g = 0; g < 4; ++g) {
      const int first = d + 4 * g;
      // Lowest column of the 4 disparities first .. first + 3.
      const ptrdiff_t column = direction < 0 ? u - first - 3 : u + first;
      __m512i sum = _mm512_setzero_si512();
      for (int t = 0; t < 4; ++t) {
        const __m512i four =
            _mm512_loadu_si512(rows[t] + (column + tap_offsets[t]) * kDescriptorBytes);
        sum = _mm512_add_epi64(sum, _mm512_sad_epu8(taps[t], four));
      }
      groups[g] = _mm512_add_epi64(sum, _mm512_shuffle_epi32(sum, _MM_PERM_BADC));
    }
    const __m512i low = _mm512_permutex2var_epi32(groups[0], pick_low, groups[1]);
    const __m512i high = _mm512_permutex2var_epi32(groups[2], pick_high, groups[3]);
    _mm512_storeu_si512(costs + d, _mm512_mask_blend_epi32(0xFF00, low, high));
  }
  return d;
}
#pragma GCC diagnostic pop

// The first k in first .. last with costs[k] == value (which exists), 4 costs per compare.
int FirstIndexOf(const int* costs, int first, int last, int value) {
  const __m128i target = _mm_set1_epi32(value);
  int k = first;
  for (; k + 3 <= last; k += 4) {
    const __m128i equal =
        _mm_cmpeq_epi32(_mm_loadu_si128(reinterpret_cast<const __m128i*>(costs + k)), target);
    const int mask = _mm_movemask_ps(_mm_castsi128_ps(equal));
    if (mask != 0) return k + __builtin_ctz(static_cast<unsigned>(mask));
  }
  while (costs[k] != value) ++k;
  return k;
}

}  // namespace

SupportKernel BestSupportKernel() {
  if (__builtin_cpu_supports("avx512f") && __builtin_cpu_supports("avx512bw")) {
    return SupportKernel::kAvx512;
  }
  return __builtin_cpu_supports("avx2") ? SupportKernel::kAvx2 : SupportKernel::kSse2;
}

int SearchSupportDisparity(const DescriptorImage& self, const DescriptorImage& other, int u, int v,
                           int direction, const ElasParams& params, int* costs,
                           SupportKernel kernel) {
  const int width = self.width();
  const int offset = 2;  // the diagonal neighbours (u +- 2, v +- 2)
  // The other image's diagonal descriptors must lie in its non-neutral interior.
  const int lowest_column = kSupportMargin;
  const int highest_column = width - 1 - kSupportMargin;
  int d_first = params.disp_min;
  int d_last = params.disp_max;
  if (direction < 0) {
    d_last = std::min(d_last, u - lowest_column);
  } else {
    d_last = std::min(d_last, highest_column - u);
  }
  if (d_last < d_first) return -1;

  const uint8_t* other_top = other.Row(v - offset);
  const uint8_t* other_bottom = other.Row(v + offset);
  int best = INT_MAX;
  int best_d = -1;
  int d = d_first;
  if (kernel == SupportKernel::kAvx512) {
    d = SupportCostsAvx512(self, other, u, v, direction, d, d_last, costs);
  }
  if (kernel != SupportKernel::kSse2) {
    d = SupportCostsAvx2(self, other, u, v, direction, d, d_last, costs);
  }
  const __m128i top_left = LoadDescriptor(self.At(u - offset, v - offset));
  const __m128i top_right = LoadDescriptor(self.At(u + offset, v - offset));
  const __m128i bottom_left = LoadDescriptor(self.At(u - offset, v + offset));
  const __m128i bottom_right = LoadDescriptor(self.At(u + offset, v + offset));
  for (; d <= d_last; ++d) {
    const ptrdiff_t column = u + direction * d;
    const ptrdiff_t left_byte = (column - offset) * kDescriptorBytes;
    const ptrdiff_t right_byte = (column + offset) * kDescriptorBytes;
    __m128i sum = _mm_sad_epu8(top_left, LoadDescriptor(other_top + left_byte));
    sum = _mm_add_epi64(sum, _mm_sad_epu8(top_right, LoadDescriptor(other_top + right_byte)));
    sum = _mm_add_epi64(sum, _mm_sad_epu8(bottom_left, LoadDescriptor(other_bottom + left_byte)));
    sum = _mm_add_epi64(sum, _mm_sad_epu8(bottom_right, LoadDescriptor(other_bottom + right_byte)));
    costs[d] = _mm_cvtsi128_si32(sum) + _mm_extract_epi16(sum, 4);
  }
  // Plain min-reductions (vectorised by the compiler), then the first disparity with the minimum.
  for (int k = d_first; k <= d_last; ++k) best = std::min(best, costs[k]);
  best_d = FirstIndexOf(costs, d_first, d_last, best);
  int second = INT_MAX;
  for (int k = d_first; k <= best_d - 2; ++k) second = std::min(second, costs[k]);
  for (int k = best_d + 2; k <= d_last; ++k) second = std::min(second, costs[k]);
  if (second == INT_MAX) return -1;
  if (!(static_cast<double>(best) < params.support_threshold * static_cast<double>(second))) {
    return -1;
  }
  return best_d;
}

void RemoveInconsistentSupport(std::vector<int16_t>& lattice, int columns, int rows,
                               const ElasParams& params, std::vector<int16_t>& scratch,
                               ThreadPool* pool) {
  // A copy with a border of empty cells (and 8 spare columns for the last 8-lane load), so that
  // every window is read without clamping.
  const int reach = params.incon_window_size;
  constexpr int kLanes = 8;
  const int padded_columns = columns + 2 * reach + kLanes;
  const size_t padded_size = static_cast<size_t>(padded_columns) * (rows + 2 * reach);
  if (scratch.size() < padded_size) scratch.resize(padded_size);
  std::fill(scratch.begin(), scratch.begin() + static_cast<ptrdiff_t>(padded_size), int16_t{-1});
  for (int j = 0; j < rows; ++j) {
    std::copy_n(lattice.data() + static_cast<size_t>(j) * columns, columns,
                scratch.data() + static_cast<size_t>(j + reach) * padded_columns + reach);
  }
  // 8 lattice points at a time: count the window cells holding a disparity within
  // incon_threshold of each point's own (the point itself included, hence the - 1 below).
  // Counts stay below 129^2 < 2^15.
  const __m128i threshold_plus_one =
      _mm_set1_epi16(static_cast<int16_t>(params.incon_threshold + 1));
  const __m128i minus_one = _mm_set1_epi16(-1);
  // Reads only the copy, writes only row j: rows are independent.
  auto filter_row = [&](int j, int) {
    for (int i = 0; i < columns; i += kLanes) {
      const int16_t* centre =
          scratch.data() + static_cast<size_t>(j + reach) * padded_columns + reach + i;
      const __m128i d = _mm_loadu_si128(reinterpret_cast<const __m128i*>(centre));
      if (_mm_movemask_epi8(_mm_cmpgt_epi16(d, minus_one)) == 0) continue;  // all empty
      __m128i count = _mm_setzero_si128();
      for (int jj = -reach; jj <= reach; ++jj) {
        const int16_t* row = centre + static_cast<ptrdiff_t>(jj) * padded_columns;
        for (int ii = -reach; ii <= reach; ++ii) {
          const __m128i neighbour = _mm_loadu_si128(reinterpret_cast<const __m128i*>(row + ii));
          const __m128i difference =
              _mm_max_epi16(_mm_sub_epi16(neighbour, d), _mm_sub_epi16(d, neighbour));
          const __m128i agrees = _mm_and_si128(_mm_cmpgt_epi16(neighbour, minus_one),
                                               _mm_cmpgt_epi16(threshold_plus_one, difference));
          count = _mm_sub_epi16(count, agrees);  // agrees is -1 where true
        }
      }
      int16_t own[kLanes], agreeing[kLanes];
      _mm_storeu_si128(reinterpret_cast<__m128i*>(own), d);
      _mm_storeu_si128(reinterpret_cast<__m128i*>(agreeing), count);
      for (int lane = 0; lane < kLanes && i + lane < columns; ++lane) {
        if (own[lane] >= 0 && agreeing[lane] - 1 < params.incon_min_support) {
          lattice[static_cast<size_t>(j) * columns + i + lane] = -1;
        }
      }
    }
  };
  if (pool != nullptr) {
    pool->Run(rows, filter_row);
  } else {
    for (int j = 0; j < rows; ++j) filter_row(j, 0);
  }
}

namespace {
// True when cells start + k * step (k = 1 .. kRedundantReach, within 0 .. count-1) hold a
// disparity within kRedundantTolerance of d.
bool HasSimilarNeighbour(const std::vector<int16_t>& lattice, size_t base, ptrdiff_t stride,
                         int position, int count, int direction, int d) {
  for (int k = 1; k <= kRedundantReach; ++k) {
    const int p = position + direction * k;
    if (p < 0 || p >= count) return false;
    const int dn = lattice[base + static_cast<ptrdiff_t>(p) * stride];
    if (dn >= 0 && std::abs(dn - d) <= kRedundantTolerance) return true;
  }
  return false;
}
}  // namespace

void RemoveRedundantSupport(std::vector<int16_t>& lattice, int columns, int rows) {
  for (int i = 0; i < columns; ++i) {  // vertical pass, one column at a time
    for (int j = 0; j < rows; ++j) {
      const size_t cell = static_cast<size_t>(j) * columns + i;
      const int d = lattice[cell];
      if (d < 0) continue;
      if (HasSimilarNeighbour(lattice, i, columns, j, rows, -1, d) &&
          HasSimilarNeighbour(lattice, i, columns, j, rows, +1, d)) {
        lattice[cell] = -1;
      }
    }
  }
  for (int j = 0; j < rows; ++j) {  // horizontal pass
    const size_t base = static_cast<size_t>(j) * columns;
    for (int i = 0; i < columns; ++i) {
      const int d = lattice[base + i];
      if (d < 0) continue;
      if (HasSimilarNeighbour(lattice, base, 1, i, columns, -1, d) &&
          HasSimilarNeighbour(lattice, base, 1, i, columns, +1, d)) {
        lattice[base + i] = -1;
      }
    }
  }
}

void AddCornerSupport(int width, int height, std::vector<SupportPoint>& points) {
  if (points.empty()) return;
  const size_t original = points.size();
  const int corners[4][2] = {{0, 0}, {width - 1, 0}, {0, height - 1}, {width - 1, height - 1}};
  for (const auto& corner : corners) {
    long best_distance = LONG_MAX;
    int best_d = 0;
    for (size_t k = 0; k < original; ++k) {
      const long du = points[k].u - corner[0];
      const long dv = points[k].v - corner[1];
      const long distance = du * du + dv * dv;
      if (distance < best_distance) {
        best_distance = distance;
        best_d = points[k].d;
      }
    }
    points.push_back({corner[0], corner[1], best_d});
  }
}

void SupportSearch::Compute(const SobelPlanes& left_planes, const SobelPlanes& right_planes,
                            const ElasParams& params, ThreadPool& pool,
                            std::vector<SupportPoint>& points) {
  points.clear();
  const int width = left_planes.width();
  const int height = left_planes.height();
  const int step = params.candidate_stepsize;
  const int span_u = width - 1 - 2 * kSupportMargin;
  const int span_v = height - 1 - 2 * kSupportMargin;
  columns_ = span_u >= 0 ? span_u / step + 1 : 0;
  rows_ = span_v >= 0 ? span_v / step + 1 : 0;
  lattice_.assign(static_cast<size_t>(columns_) * rows_, -1);
  if (columns_ == 0 || rows_ == 0) return;
  costs_per_worker_.resize(pool.threads());
  for (auto& costs : costs_per_worker_) costs.resize(params.disp_max + 1);
  left_rows_per_worker_.resize(pool.threads());
  right_rows_per_worker_.resize(pool.threads());
  for (auto& rows : left_rows_per_worker_) rows.Reserve(width, 3);
  for (auto& rows : right_rows_per_worker_) rows.Reserve(width, 2);

  const SupportKernel kernel = BestSupportKernel();
  pool.Run(rows_, [&](int j, int worker) {
    int* costs = costs_per_worker_[worker].data();
    const int v = kSupportMargin + j * step;
    // The rows the search reads: the texture test at v, the diagonal taps at v +- 2.
    DescriptorImage& left = left_rows_per_worker_[worker];
    DescriptorImage& right = right_rows_per_worker_[worker];
    left.ComputeRows(left_planes, v - 2, 2, 3);
    right.ComputeRows(right_planes, v - 2, 4, 2);
    for (int i = 0; i < columns_; ++i) {
      const int u = kSupportMargin + i * step;
      if (CompandedTextureOnLinearScale(left.At(u, v)) < params.support_texture) continue;
      const int d = SearchSupportDisparity(left, right, u, v, -1, params, costs, kernel);
      if (d < 0) continue;
      const int d_back = SearchSupportDisparity(right, left, u - d, v, +1, params, costs, kernel);
      if (d_back < 0 || std::abs(d_back - d) > params.lr_threshold) continue;
      lattice_[static_cast<size_t>(j) * columns_ + i] = static_cast<int16_t>(d);
    }
  });

  RemoveInconsistentSupport(lattice_, columns_, rows_, params, scratch_, &pool);
  RemoveRedundantSupport(lattice_, columns_, rows_);
  for (int j = 0; j < rows_; ++j) {
    for (int i = 0; i < columns_; ++i) {
      const int d = lattice_[static_cast<size_t>(j) * columns_ + i];
      if (d >= 0) points.push_back({kSupportMargin + i * step, kSupportMargin + j * step, d});
    }
  }
  if (params.add_corners) AddCornerSupport(width, height, points);
}

std::vector<const void*> SupportSearch::BufferAddresses() const {
  std::vector<const void*> addresses = {lattice_.data(), scratch_.data()};
  for (const auto& costs : costs_per_worker_) addresses.push_back(costs.data());
  for (const auto& rows : left_rows_per_worker_) addresses.push_back(rows.data());
  for (const auto& rows : right_rows_per_worker_) addresses.push_back(rows.data());
  return addresses;
}

}  // namespace rovdepth::stereo::elas
