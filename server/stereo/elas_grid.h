#pragma once
// ELAS candidate grid (Geiger et al., ACCV 2010, Sec. 3.3): disparities that support points
// vote for in their grid cell, dilated to the 3x3 neighbourhood of cells; every pixel of a cell
// evaluates them besides the disparities near its plane prior.

#include <cstdint>
#include <vector>

#include "stereo/elas_params.h"
#include "stereo/elas_triangulation.h"

namespace rovdepth::stereo::elas {

// Bounds that keep the dense matching's packed energy keys exact (elas_dense.cpp): disparity
// ranges up to 1024 (ElasParams::Check allows 0 .. 1023), plane radii up to 32 px (wider would only
// spread the prior thin), prior bonuses down to -4096 (a beta far below the presets' 0.02).
inline constexpr int kMaxDisparityRange = 1024;
inline constexpr int kMaxPriorRadius = 32;
inline constexpr int kMaxPriorBonus = 4096;

class CandidateGrid {
 public:
  // Each support point votes d-1, d, d+1 (within disp_min .. disp_max) into the cell of its
  // position in `view`; then every cell takes the union of its 3x3 neighbourhood (clamped at the
  // grid border).
  void Compute(const std::vector<SupportPoint>& points, View view, int width, int height,
               const ElasParams& params);

  int cell_size() const { return cell_size_; }
  int columns() const { return columns_; }
  int rows() const { return rows_; }
  int CellOf(int u, int v) const { return (v / cell_size_) * columns_ + u / cell_size_; }
  // The candidate disparities of a cell, ascending.
  const int32_t* begin(int cell) const { return values_.data() + offsets_[cell]; }
  const int32_t* end(int cell) const { return begin(cell) + counts_[cell]; }
  // Each list is followed by repeats of its last value up to a multiple of 8 (for the AVX2
  // matching kernel, which reads whole chunks of 8).
  bool Contains(int cell, int d) const;

 private:
  int cell_size_ = 1;
  int columns_ = 0;
  int rows_ = 0;
  int disp_min_ = 0;
  int words_ = 0;  // 64-bit words per cell bitset
  std::vector<uint64_t> votes_;
  std::vector<uint64_t> dilated_;
  std::vector<uint32_t> offsets_;
  std::vector<uint32_t> counts_;
  std::vector<int32_t> values_;
};

// Prior of Eq. 3-4 in SAD units: P(delta) = (ln gamma - ln(gamma + exp(-delta^2 / (2 sigma^2))))
// / beta, truncated toward zero, for delta = |d - mu| = 0 .. radius; radius =
// min(max(ceil(sigma * sradius), 2), kMaxPriorRadius). A bonus <= 0 near the plane, 0 far from
// it; the table clamps it at -kMaxPriorBonus.
// P(delta) of the table below, for any delta >= 0.
int PriorCost(const ElasParams& params, int delta);

class PriorTable {
 public:
  void Compute(const ElasParams& params);
  int radius() const { return static_cast<int>(values_.size()) - 1; }
  int operator[](int delta) const { return values_[delta]; }
  const std::vector<int>& values() const { return values_; }

 private:
  std::vector<int> values_;
};

}  // namespace rovdepth::stereo::elas
