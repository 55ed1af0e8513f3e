#include "stereo/elas_grid.h"

#include <algorithm>
#include <cmath>

namespace rovdepth::stereo::elas {

void CandidateGrid::Compute(const std::vector<SupportPoint>& points, View view, int width,
                            int height, const ElasParams& params) {
  cell_size_ = params.grid_size;
  columns_ = (width + cell_size_ - 1) / cell_size_;
  rows_ = (height + cell_size_ - 1) / cell_size_;
  disp_min_ = params.disp_min;
  words_ = (params.disp_max - params.disp_min + 1 + 63) / 64;
  const size_t cells = static_cast<size_t>(columns_) * rows_;
  votes_.assign(cells * words_, 0);
  dilated_.assign(cells * words_, 0);
  offsets_.resize(cells + 1);
  counts_.resize(cells);
  if (values_.capacity() < cells * 3 * 9) values_.reserve(cells * 3 * 9);
  values_.clear();

  for (const SupportPoint& p : points) {
    const int column = std::clamp(ViewColumn(p, view), 0, width - 1) / cell_size_;
    const int row = std::clamp(p.v, 0, height - 1) / cell_size_;
    uint64_t* bits = votes_.data() + (static_cast<size_t>(row) * columns_ + column) * words_;
    for (int d = std::max(p.d - 1, params.disp_min); d <= std::min(p.d + 1, params.disp_max); ++d) {
      const int bit = d - params.disp_min;
      bits[bit / 64] |= uint64_t{1} << (bit % 64);
    }
  }
  for (int row = 0; row < rows_; ++row) {
    for (int column = 0; column < columns_; ++column) {
      uint64_t* out = dilated_.data() + (static_cast<size_t>(row) * columns_ + column) * words_;
      for (int r = std::max(0, row - 1); r <= std::min(rows_ - 1, row + 1); ++r) {
        for (int c = std::max(0, column - 1); c <= std::min(columns_ - 1, column + 1); ++c) {
          const uint64_t* in = votes_.data() + (static_cast<size_t>(r) * columns_ + c) * words_;
          for (int w = 0; w < words_; ++w) out[w] |= in[w];
        }
      }
    }
  }
  for (size_t cell = 0; cell < cells; ++cell) {
    offsets_[cell] = static_cast<uint32_t>(values_.size());
    const uint64_t* bits = dilated_.data() + cell * words_;
    for (int w = 0; w < words_; ++w) {
      for (uint64_t word = bits[w]; word != 0; word &= word - 1) {
        values_.push_back(disp_min_ + w * 64 + __builtin_ctzll(word));
      }
    }
    counts_[cell] = static_cast<uint32_t>(values_.size() - offsets_[cell]);
    while (counts_[cell] > 0 && (values_.size() - offsets_[cell]) % 8 != 0) {
      values_.push_back(values_.back());
    }
  }
  offsets_[cells] = static_cast<uint32_t>(values_.size());
}

bool CandidateGrid::Contains(int cell, int d) const {
  const int bit = d - disp_min_;
  if (bit < 0 || bit >= words_ * 64) return false;
  return (dilated_[static_cast<size_t>(cell) * words_ + bit / 64] >> (bit % 64)) & 1;
}

int PriorCost(const ElasParams& params, int delta) {
  const double gaussian =
      std::exp(-static_cast<double>(delta) * delta / (2.0 * params.sigma * params.sigma));
  const double cost = (std::log(params.gamma) - std::log(params.gamma + gaussian)) / params.beta;
  return static_cast<int>(cost);  // truncation toward zero
}

void PriorTable::Compute(const ElasParams& params) {
  const double wanted = std::ceil(params.sigma * params.sradius);
  const int radius =
      wanted >= kMaxPriorRadius ? kMaxPriorRadius : std::max(static_cast<int>(wanted), 2);
  values_.resize(radius + 1);
  for (int delta = 0; delta <= radius; ++delta) {
    values_[delta] = std::max(PriorCost(params, delta), -kMaxPriorBonus);
  }
}

}  // namespace rovdepth::stereo::elas
