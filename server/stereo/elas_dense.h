#pragma once
// ELAS dense matching (Geiger et al., ACCV 2010, Sec. 3.3-3.4): every pixel inside a triangle
// takes the disparity minimising E(d) = SAD(descriptors) + P(|d - mu|) over the candidates of its
// grid cell and the disparities within the prior radius of its triangle's plane mu (Eq. 5; the
// prior only where the plane is trusted). Optional sub-pixel refinement by a parabola through the
// energies at d-1, d, d+1 (not in the original).

#include <cstdint>
#include <vector>

#include <opencv2/core.hpp>

#include "stereo/elas_descriptor.h"
#include "stereo/elas_grid.h"
#include "stereo/elas_params.h"
#include "stereo/elas_triangulation.h"

namespace rovdepth::stereo::elas {

// Faint pixels: their linear descriptor has less texture than kFaintTexture (every gradient
// truncated away) while their texture on the unquantised linear scale reaches kFaintMinTexture.
// They add the SAD of their companded descriptors to the matching cost, which keeps the faint
// texture; fainter pixels (smooth shading) are left to the plane prior.
inline constexpr int kFaintTexture = 1;
inline constexpr int kFaintMinTexture = 1;
// The first minimum over i < count of the energy SAD(a, a_base + stride * disparities[i]) (+ SAD(b,
// b_base + ...) when b is not null) + bonus[i]. Both kernels return the same index: ties go to the
// smaller i. The arrays must be valid up to the next multiple of 8 past count (the AVX2 kernel
// reads whole chunks of 8; repeats of the last candidate never change the result).
inline constexpr int kArgminPadding = 7;  // pad to the next multiple of 8
// Ints of DenseMatchInputs::scratch a band needs: candidate disparities and their priors.
inline constexpr size_t kDenseScratchInts =
    2 * (kMaxDisparityRange + 2 * kMaxPriorRadius + 1 + kArgminPadding);
struct Minimum {
  int energy = 0;
  int index = -1;
};
struct SadSource {
  __m128i descriptor;
  const uint8_t* base;  // the other image's descriptor row at this pixel's column
};
using ArgminFunction = Minimum (*)(const SadSource& a, const SadSource* b, ptrdiff_t stride,
                                   const int32_t* disparities, const int32_t* bonus, int count);
Minimum ArgminSse2(const SadSource& a, const SadSource* b, ptrdiff_t stride,
                   const int32_t* disparities, const int32_t* bonus, int count);
Minimum ArgminAvx2(const SadSource& a, const SadSource* b, ptrdiff_t stride,
                   const int32_t* disparities, const int32_t* bonus, int count);  // needs AVX2
// The same minimum over the contiguous disparities first .. first + count - 1 (the plane
// candidates), bonus[i] for disparity first + i; direction -1 / +1 as the matched view. Every
// energy is also written to energies[i] (reused by the sub-pixel refinement).
using RangeArgminFunction = Minimum (*)(const SadSource& a, const SadSource* b, int direction,
                                        int first, const int32_t* bonus, int count,
                                        int32_t* energies);
Minimum RangeArgminSse2(const SadSource& a, const SadSource* b, int direction, int first,
                        const int32_t* bonus, int count, int32_t* energies);
Minimum RangeArgminAvx2(const SadSource& a, const SadSource* b, int direction, int first,
                        const int32_t* bonus, int count, int32_t* energies);  // needs AVX2
// The plane range in one step: exactly 8 disparities first .. first + 7, all of whose
// descriptors exist in the other row. Lanes the caller does not want carry kRangePadBonus in
// bonus8 and can never win; energies8 gets all 8. Same minimum as RangeArgminSse2 over the wanted
// lanes (ties to the lower index).
inline constexpr int kRangeLanes = 8;
inline constexpr int kRangePadBonus = 1 << 14;  // above any SAD energy (<= 2 * 16 * 255)
Minimum RangeArgminEightAvx2(const SadSource& a, const SadSource* b, int direction, int first,
                             const int32_t* bonus8, int32_t* energies8);  // needs AVX2
// The AVX2 kernels where the CPU has them (checked at run time), else SSE2.
ArgminFunction BestArgmin();
RangeArgminFunction BestRangeArgmin();

struct DenseMatchInputs {
  const DescriptorImage* self = nullptr;   // the image whose disparity map is computed
  const DescriptorImage* other = nullptr;  // matched at column u + direction * d
  // Companded descriptors of `self`: their texture (DescriptorTexture, any gradient counts) is
  // compared with match_texture, so only truly flat pixels are skipped.
  const DescriptorImage* texture = nullptr;
  // Companded descriptors of `other` (for faint pixels, see kFaintTexture).
  const DescriptorImage* other_companded = nullptr;
  int direction = -1;  // -1: left map, +1: right map
  const std::vector<int32_t>* triangle_of_pixel = nullptr;
  const std::vector<Triangle>* triangles = nullptr;
  const CandidateGrid* grid = nullptr;
  const PriorTable* prior = nullptr;
  const ElasParams* params = nullptr;
  int step = 1;                                // 2: every second row and column (subsampling)
  ArgminFunction argmin = nullptr;             // nullptr: SSE2
  RangeArgminFunction range_argmin = nullptr;  // nullptr: SSE2
  // Scratch of the calling worker for the candidate list (resized once).
  std::vector<int32_t>* scratch = nullptr;
};

// Output rows row_begin .. row_end-1 of `disparity` (CV_32FC1, (width / step) x (height / step));
// output pixel (c, r) is image pixel (c * step, r * step). kInvalidDisparity where no candidate
// exists or the descriptor has less than match_texture.
void MatchDenseRows(const DenseMatchInputs& in, int row_begin, int row_end, cv::Mat& disparity);

}  // namespace rovdepth::stereo::elas
