#include "stereo/elas_dense.h"

#include <algorithm>
#include <climits>
#include <cmath>
#include <cstdlib>
#include <cstring>

#include "stereo/disparity.h"

namespace rovdepth::stereo::elas {

namespace {
// Energies are packed with their candidate index into one unsigned key, (energy + kEnergyBias) <<
// kIndexBits | index, so that one unsigned minimum finds the lowest energy and, among equals, the
// first index. Energies stay within [-kEnergyBias, 2 * 16 * 255] (priors are clamped).
constexpr int kIndexBits = 11;
constexpr int kEnergyBias = kMaxPriorBonus;
static_assert(kMaxDisparityRange <= (1 << kIndexBits));
static_assert((2 * 16 * 255 + kEnergyBias) < (1 << (32 - kIndexBits)));

inline uint32_t Key(int energy, int index) {
  return (static_cast<uint32_t>(energy + kEnergyBias) << kIndexBits) | static_cast<uint32_t>(index);
}
// std::floor for |x| < 2^31 without the library call (SSE2 has no rounding instruction).
inline int FloorToInt(double x) {
  const int truncated = static_cast<int>(x);
  return truncated - (static_cast<double>(truncated) > x ? 1 : 0);
}
inline Minimum FromKey(uint32_t key) {
  return {static_cast<int>(key >> kIndexBits) - kEnergyBias,
          static_cast<int>(key & ((1u << kIndexBits) - 1))};
}
// The minimum of four packed keys (their lowest energy, the first index among equals); AVX2
// kernels only (pminud is SSE4.1).
__attribute__((target("avx2"))) inline Minimum MinimumOfKeys(__m128i keys) {
  keys = _mm_min_epu32(keys, _mm_shuffle_epi32(keys, _MM_SHUFFLE(1, 0, 3, 2)));
  keys = _mm_min_epu32(keys, _mm_shuffle_epi32(keys, _MM_SHUFFLE(2, 3, 0, 1)));
  return FromKey(static_cast<uint32_t>(_mm_cvtsi128_si32(keys)));
}
}  // namespace

Minimum ArgminSse2(const SadSource& a, const SadSource* b, ptrdiff_t stride,
                   const int32_t* disparities, const int32_t* bonus, int count) {
  uint32_t best = UINT32_MAX;
  for (int i = 0; i < count; ++i) {
    const ptrdiff_t offset = stride * disparities[i];
    int energy = DescriptorSad(a.descriptor, a.base + offset);
    if (b != nullptr) energy += DescriptorSad(b->descriptor, b->base + offset);
    energy += bonus[i];
    best = std::min(best, Key(energy, i));
  }
  return count > 0 ? FromKey(best) : Minimum{};
}

namespace {
// SADs of 8 candidates, two descriptors per 256-bit psadbw; the two horizontal adds leave them in
// the order 0 2 4 6 1 3 5 7, undone by one permute.
__attribute__((target("avx2"))) inline __m256i EightSads(__m256i twice, const uint8_t* base,
                                                         const ptrdiff_t* offsets) {
  __m256i sums[4];
  for (int k = 0; k < 4; ++k) {
    const __m128i first = LoadDescriptor(base + offsets[2 * k]);
    const __m128i second = LoadDescriptor(base + offsets[2 * k + 1]);
    sums[k] =
        _mm256_sad_epu8(twice, _mm256_inserti128_si256(_mm256_castsi128_si256(first), second, 1));
  }
  const __m256i reduced =
      _mm256_hadd_epi32(_mm256_hadd_epi32(sums[0], sums[1]), _mm256_hadd_epi32(sums[2], sums[3]));
  return _mm256_permutevar8x32_epi32(reduced, _mm256_setr_epi32(0, 4, 1, 5, 2, 6, 3, 7));
}
}  // namespace

__attribute__((target("avx2"))) Minimum ArgminAvx2(const SadSource& a, const SadSource* b,
                                                   ptrdiff_t stride, const int32_t* disparities,
                                                   const int32_t* bonus, int count) {
  const __m256i a_twice = _mm256_broadcastsi128_si256(a.descriptor);
  const __m256i b_twice = _mm256_broadcastsi128_si256(b != nullptr ? b->descriptor : a.descriptor);
  const __m256i bias = _mm256_set1_epi32(kEnergyBias);
  __m256i index = _mm256_setr_epi32(0, 1, 2, 3, 4, 5, 6, 7);
  __m256i best = _mm256_set1_epi32(-1);  // UINT32_MAX
  for (int i = 0; i < count; i += 8) {
    // Candidates i .. i+7 exist: the caller pads the lists (kArgminPadding).
    ptrdiff_t offsets[8];
    for (int k = 0; k < 8; ++k) offsets[k] = stride * disparities[i + k];
    __m256i energy = EightSads(a_twice, a.base, offsets);
    if (b != nullptr) energy = _mm256_add_epi32(energy, EightSads(b_twice, b->base, offsets));
    energy =
        _mm256_add_epi32(energy, _mm256_loadu_si256(reinterpret_cast<const __m256i*>(bonus + i)));
    const __m256i key =
        _mm256_or_si256(_mm256_slli_epi32(_mm256_add_epi32(energy, bias), kIndexBits), index);
    best = _mm256_min_epu32(best, key);
    index = _mm256_add_epi32(index, _mm256_set1_epi32(8));
  }
  return count > 0 ? MinimumOfKeys(_mm_min_epu32(_mm256_castsi256_si128(best),
                                                 _mm256_extracti128_si256(best, 1)))
                   : Minimum{};
}

ArgminFunction BestArgmin() { return __builtin_cpu_supports("avx2") ? ArgminAvx2 : ArgminSse2; }

Minimum RangeArgminSse2(const SadSource& a, const SadSource* b, int direction, int first,
                        const int32_t* bonus, int count, int32_t* energies) {
  const ptrdiff_t stride = static_cast<ptrdiff_t>(direction) * kDescriptorBytes;
  uint32_t best = UINT32_MAX;
  for (int i = 0; i < count; ++i) {
    const ptrdiff_t offset = stride * (first + i);
    int energy = DescriptorSad(a.descriptor, a.base + offset);
    if (b != nullptr) energy += DescriptorSad(b->descriptor, b->base + offset);
    energies[i] = energy + bonus[i];
    best = std::min(best, Key(energies[i], i));
  }
  return count > 0 ? FromKey(best) : Minimum{};
}

// Adjacent disparities are adjacent descriptors: one 32-byte load gives two candidates (searching
// leftwards the higher disparity comes first in memory).
__attribute__((target("avx2"))) Minimum RangeArgminAvx2(const SadSource& a, const SadSource* b,
                                                        int direction, int first,
                                                        const int32_t* bonus, int count,
                                                        int32_t* energies) {
  const __m256i a_twice = _mm256_broadcastsi128_si256(a.descriptor);
  const __m256i b_twice = _mm256_broadcastsi128_si256(b != nullptr ? b->descriptor : a.descriptor);
  const ptrdiff_t stride = static_cast<ptrdiff_t>(direction) * kDescriptorBytes;
  uint32_t best = UINT32_MAX;
  int i = 0;
  for (; i + 2 <= count; i += 2) {
    // Byte offset of the lower-addressed descriptor of the pair (first + i, first + i + 1).
    const ptrdiff_t low = direction < 0 ? stride * (first + i + 1) : stride * (first + i);
    __m256i sums = _mm256_sad_epu8(
        a_twice, _mm256_loadu_si256(reinterpret_cast<const __m256i*>(a.base + low)));
    if (b != nullptr) {
      sums = _mm256_add_epi64(
          sums, _mm256_sad_epu8(
                    b_twice, _mm256_loadu_si256(reinterpret_cast<const __m256i*>(b->base + low))));
    }
    sums = _mm256_add_epi64(sums, _mm256_shuffle_epi32(sums, _MM_SHUFFLE(1, 0, 3, 2)));
    const int lower_address = _mm256_extract_epi32(sums, 0);
    const int higher_address = _mm256_extract_epi32(sums, 4);
    const int energy_i = direction < 0 ? higher_address : lower_address;
    const int energy_next = direction < 0 ? lower_address : higher_address;
    energies[i] = energy_i + bonus[i];
    energies[i + 1] = energy_next + bonus[i + 1];
    best = std::min(best, Key(energies[i], i));
    best = std::min(best, Key(energies[i + 1], i + 1));
  }
  for (; i < count; ++i) {
    const ptrdiff_t offset = stride * (first + i);
    int energy = DescriptorSad(a.descriptor, a.base + offset);
    if (b != nullptr) energy += DescriptorSad(b->descriptor, b->base + offset);
    energies[i] = energy + bonus[i];
    best = std::min(best, Key(energies[i], i));
  }
  return count > 0 ? FromKey(best) : Minimum{};
}

// Eight consecutive disparities as four 32-byte loads of descriptor pairs; two horizontal adds and
// one permute put the 8 SADs in disparity order (the pair order in memory depends on the
// direction).
__attribute__((target("avx2"))) static inline __m256i EightConsecutiveSads(__m256i twice,
                                                                           const uint8_t* base,
                                                                           int direction,
                                                                           int first) {
  __m256i pairs[4];
  for (int k = 0; k < 4; ++k) {
    const int d = first + 2 * k;
    // Lower address of the pair (d, d + 1): leftwards d + 1 comes first in memory.
    const ptrdiff_t low = direction < 0 ? -static_cast<ptrdiff_t>(d + 1) * kDescriptorBytes
                                        : static_cast<ptrdiff_t>(d) * kDescriptorBytes;
    pairs[k] =
        _mm256_sad_epu8(twice, _mm256_loadu_si256(reinterpret_cast<const __m256i*>(base + low)));
  }
  const __m256i reduced = _mm256_hadd_epi32(_mm256_hadd_epi32(pairs[0], pairs[1]),
                                            _mm256_hadd_epi32(pairs[2], pairs[3]));
  const __m256i order = direction < 0 ? _mm256_setr_epi32(4, 0, 5, 1, 6, 2, 7, 3)
                                      : _mm256_setr_epi32(0, 4, 1, 5, 2, 6, 3, 7);
  return _mm256_permutevar8x32_epi32(reduced, order);
}

__attribute__((target("avx2"))) Minimum RangeArgminEightAvx2(const SadSource& a, const SadSource* b,
                                                             int direction, int first,
                                                             const int32_t* bonus8,
                                                             int32_t* energies8) {
  __m256i energy =
      EightConsecutiveSads(_mm256_broadcastsi128_si256(a.descriptor), a.base, direction, first);
  if (b != nullptr) {
    energy =
        _mm256_add_epi32(energy, EightConsecutiveSads(_mm256_broadcastsi128_si256(b->descriptor),
                                                      b->base, direction, first));
  }
  energy = _mm256_add_epi32(energy, _mm256_loadu_si256(reinterpret_cast<const __m256i*>(bonus8)));
  _mm256_storeu_si256(reinterpret_cast<__m256i*>(energies8), energy);
  const __m256i key = _mm256_or_si256(
      _mm256_slli_epi32(_mm256_add_epi32(energy, _mm256_set1_epi32(kEnergyBias)), kIndexBits),
      _mm256_setr_epi32(0, 1, 2, 3, 4, 5, 6, 7));
  return MinimumOfKeys(
      _mm_min_epu32(_mm256_castsi256_si128(key), _mm256_extracti128_si256(key, 1)));
}

RangeArgminFunction BestRangeArgmin() {
  return __builtin_cpu_supports("avx2") ? RangeArgminAvx2 : RangeArgminSse2;
}

namespace {

// The grid candidates of two horizontally adjacent pixels u and u + 1 with the same list, SAD
// alone (no faint term, no bonus): for a disparity d their partners u - d and u + 1 - d (or
// u + d and u + 1 + d) are adjacent descriptors, so one 32-byte load serves both pixels. Lane 0
// of every register is pixel u, lane 1 pixel u + 1. Same minimum and tie rule as ArgminAvx2.
__attribute__((target("avx2"))) inline void ArgminPairAvx2(__m128i descriptor_u,
                                                           __m128i descriptor_next,
                                                           const uint8_t* base_u, ptrdiff_t stride,
                                                           const int32_t* disparities, int count,
                                                           Minimum& best_u, Minimum& best_next) {
  const __m256i both =
      _mm256_inserti128_si256(_mm256_castsi128_si256(descriptor_u), descriptor_next, 1);
  const __m256i bias = _mm256_set1_epi32(kEnergyBias);
  __m256i index = _mm256_setr_epi32(0, 1, 2, 3, 0, 1, 2, 3);
  __m256i best = _mm256_set1_epi32(-1);  // UINT32_MAX
  for (int i = 0; i < count; i += 4) {   // lists are padded to multiples of 8
    __m256i sums[4];
    for (int k = 0; k < 4; ++k) {
      sums[k] = _mm256_sad_epu8(both, _mm256_loadu_si256(reinterpret_cast<const __m256i*>(
                                          base_u + stride * disparities[i + k])));
    }
    // Per 128-bit lane: [c0, c1, c2, c3] for its pixel.
    const __m256i energy =
        _mm256_hadd_epi32(_mm256_hadd_epi32(sums[0], sums[1]), _mm256_hadd_epi32(sums[2], sums[3]));
    const __m256i key =
        _mm256_or_si256(_mm256_slli_epi32(_mm256_add_epi32(energy, bias), kIndexBits), index);
    best = _mm256_min_epu32(best, key);
    index = _mm256_add_epi32(index, _mm256_set1_epi32(4));
  }
  best_u = MinimumOfKeys(_mm256_castsi256_si128(best));
  best_next = MinimumOfKeys(_mm256_extracti128_si256(best, 1));
}

// The dense loop; kAvx2 calls the AVX2 kernels directly, so that MatchDenseRowsAvx2 (compiled for
// AVX2 and flattened) inlines them instead of calling through the pointers per pixel.
template <bool kAvx2>
inline void MatchDenseRowsBody(const DenseMatchInputs& in, int row_begin, int row_end,
                               cv::Mat& disparity) {
  const DescriptorImage& self = *in.self;
  const DescriptorImage& other = *in.other;
  const ElasParams& params = *in.params;
  const PriorTable& prior = *in.prior;
  const CandidateGrid& grid = *in.grid;
  const ArgminFunction argmin = in.argmin != nullptr ? in.argmin : ArgminSse2;
  const RangeArgminFunction range_argmin =
      in.range_argmin != nullptr ? in.range_argmin : RangeArgminSse2;
  const int width = self.width();
  const int radius = prior.radius();
  const ptrdiff_t stride = static_cast<ptrdiff_t>(in.direction) * kDescriptorBytes;
  const int step = in.step;
  // Candidate disparities and their priors: the grid list plus the plane range.
  std::vector<int32_t>& candidates = *in.scratch;
  const int capacity = static_cast<int>(kDenseScratchInts / 2);
  candidates.resize(kDenseScratchInts);
  int32_t* disparities = candidates.data();
  int32_t* zero_bonus = disparities + capacity;
  int32_t plane_energies[2 * kMaxPriorRadius + 1 + kRangeLanes];
  const bool eight_lane_range = in.range_argmin == RangeArgminAvx2 && 2 * radius + 1 <= kRangeLanes;
  std::memset(zero_bonus, 0, sizeof(int32_t) * capacity);
  // prior_around_mu[delta] = P(|delta|) for delta = -radius .. radius, then pad lanes that never
  // win (read by the 8-lane range kernel past the plane range).
  int32_t prior_table[2 * kMaxPriorRadius + 1 + kRangeLanes];
  const int32_t* prior_around_mu = prior_table + radius;
  for (int delta = -radius; delta <= radius; ++delta) {
    prior_table[delta + radius] = prior[std::abs(delta)];
  }
  for (int k = 2 * radius + 1; k < 2 * radius + 1 + kRangeLanes; ++k) {
    prior_table[k] = kRangePadBonus;
  }

  for (int r = row_begin; r < row_end; ++r) {
    const int v = r * step;
    float* out = disparity.ptr<float>(r);
    const int32_t* triangle_row = in.triangle_of_pixel->data() + static_cast<size_t>(v) * width;
    const uint8_t* other_linear_row = other.Row(v);
    const uint8_t* other_companded_row = in.other_companded->Row(v);
    const uint16_t* linear_texture_row = self.TextureRow(v);
    const uint16_t* companded_texture_row = in.texture->TextureRow(v);
    // The grid result of the next pixel when it was computed together with this one.
    int paired_column = -1;
    Minimum paired_best;
    for (int c = 0; c < disparity.cols; ++c) {
      const int u = c * step;
      out[c] = kInvalidDisparity;
      const int triangle_index = triangle_row[u];
      if (triangle_index < 0) continue;
      if (companded_texture_row[u] < params.match_texture) continue;
      const __m128i descriptor = LoadDescriptor(self.At(u, v));
      const uint8_t* companded_bytes = in.texture->At(u, v);
      const bool faint = linear_texture_row[u] < kFaintTexture &&
                         CompandedTextureOnLinearScale(companded_bytes) >= kFaintMinTexture;
      const __m128i companded = faint ? LoadDescriptor(companded_bytes) : descriptor;
      const Triangle& triangle = (*in.triangles)[triangle_index];
      // Largest disparity whose match column stays inside the other image.
      const int d_max = std::min(params.disp_max, in.direction < 0 ? u : width - 1 - u);
      const int d_min = params.disp_min;
      if (d_max < d_min) continue;

      const uint8_t* linear_base = other_linear_row + static_cast<ptrdiff_t>(u) * kDescriptorBytes;
      const uint8_t* companded_base =
          other_companded_row + static_cast<ptrdiff_t>(u) * kDescriptorBytes;
      const SadSource linear_source{descriptor, linear_base};
      const SadSource companded_source{companded, companded_base};
      const SadSource* faint_source = faint ? &companded_source : nullptr;

      // One candidate list: the grid candidates (ascending: cut at d_max) with SAD alone, then the
      // plane candidates with their prior. A disparity in both lists gets its lower plane energy
      // from the second entry, or the same energy earlier: the winning disparity is the same.
      const int cell = grid.CellOf(u, v);
      const int32_t* grid_begin = grid.begin(cell);
      int count = static_cast<int>(grid.end(cell) - grid_begin);
      while (count > 0 && grid_begin[count - 1] > d_max) --count;
      Minimum best;
      int best_d = -1;
      const int full_count = static_cast<int>(grid.end(cell) - grid_begin);
      if (kAvx2 && paired_column == c) {
        best = paired_best;  // computed with the previous pixel: full list, not faint
        best_d = grid_begin[best.index];
      } else if (kAvx2 && step == 1 && count > 0 && count == full_count && !faint &&
                 u + 1 < width && triangle_row[u + 1] >= 0 &&
                 companded_texture_row[u + 1] >= params.match_texture &&
                 linear_texture_row[u + 1] >= kFaintTexture && grid.CellOf(u + 1, v) == cell &&
                 grid_begin[full_count - 1] <=
                     std::min(params.disp_max, in.direction < 0 ? u + 1 : width - 2 - u)) {
        // The next pixel is matched against the same whole list without the faint term: both
        // at once. (Its own remaining checks pass too: same cell, texture, inside the image.)
        ArgminPairAvx2(descriptor, LoadDescriptor(self.At(u + 1, v)), linear_base, stride,
                       grid_begin, count, best, paired_best);
        paired_column = c + 1;
        best_d = grid_begin[best.index];
      } else if (count > 0) {
        // The grid stores each list padded for the AVX2 kernel; a list cut at d_max (near the
        // image border) is copied and padded here.
        const int32_t* list = grid_begin;
        if (count < grid.end(cell) - grid_begin) {
          std::memcpy(disparities, grid_begin, sizeof(int32_t) * count);
          for (int i = count; i < ((count + kArgminPadding) & ~kArgminPadding); ++i) {
            disparities[i] = disparities[count - 1];
          }
          list = disparities;
        }
        best = kAvx2 ? ArgminAvx2(linear_source, faint_source, stride, list, zero_bonus, count)
                     : argmin(linear_source, faint_source, stride, list, zero_bonus, count);
        best_d = list[best.index];
      }
      // Then the plane candidates with their prior; on equal energy the grid candidate (listed
      // first) stays, as in one merged list.
      int mu = 0, lo = 1, hi = 0;
      if (triangle.use_prior) {
        const double predicted = std::clamp(triangle.plane.At(u, v), -1e6, 1e6);
        mu = FloorToInt(predicted + 0.5);
        lo = std::max(d_min, mu - radius);
        hi = std::min(d_max, mu + radius);
        if (lo <= hi) {
          const int32_t* plane_bonus = prior_around_mu + (lo - mu);
          // The 8-lane kernel when the range is not cut at d_max (the lanes past it are pad) and
          // all 8 descriptors lie inside the other row.
          const int reach = u + in.direction * (lo + kRangeLanes - 1);
          const Minimum plane =
              eight_lane_range && hi == mu + radius && reach >= 0 && reach < width
                  ? RangeArgminEightAvx2(linear_source, faint_source, in.direction, lo, plane_bonus,
                                         plane_energies)
              : kAvx2 ? RangeArgminAvx2(linear_source, faint_source, in.direction, lo, plane_bonus,
                                        hi - lo + 1, plane_energies)
                      : range_argmin(linear_source, faint_source, in.direction, lo, plane_bonus,
                                     hi - lo + 1, plane_energies);
          if (best.index < 0 || plane.energy < best.energy) {
            best = plane;
            best_d = lo + plane.index;
          }
        }
      }
      if (best_d < 0) continue;
      const int best_energy = best.energy;
      float result = static_cast<float>(best_d);
      if (params.subpixel && best_d - 1 >= d_min && best_d + 1 <= d_max) {
        auto energy = [&](int d) {
          // Plane candidates' energies were computed with the same terms by the range kernel.
          if (d >= lo && d <= hi) return static_cast<int>(plane_energies[d - lo]);
          int cost = DescriptorSad(descriptor, linear_base + stride * d);
          if (faint) cost += DescriptorSad(companded, companded_base + stride * d);
          return cost + (d >= lo && d <= hi ? prior[std::abs(d - mu)] : 0);
        };
        const int below = energy(best_d - 1);
        const int above = energy(best_d + 1);
        const int curvature = below - 2 * best_energy + above;
        if (curvature > 0) {
          const float offset = 0.5f * static_cast<float>(below - above) / curvature;
          result += std::clamp(offset, -0.5f, 0.5f);
        }
      }
      out[c] = result;
    }
  }
}

__attribute__((target("avx2"), flatten)) void MatchDenseRowsAvx2(const DenseMatchInputs& in,
                                                                 int row_begin, int row_end,
                                                                 cv::Mat& disparity) {
  MatchDenseRowsBody<true>(in, row_begin, row_end, disparity);
}

}  // namespace

void MatchDenseRows(const DenseMatchInputs& in, int row_begin, int row_end, cv::Mat& disparity) {
  if (in.argmin == ArgminAvx2 && in.range_argmin == RangeArgminAvx2) {
    MatchDenseRowsAvx2(in, row_begin, row_end, disparity);
  } else {
    MatchDenseRowsBody<false>(in, row_begin, row_end, disparity);
  }
}

}  // namespace rovdepth::stereo::elas
