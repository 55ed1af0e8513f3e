#pragma once
// ELAS support points (Geiger et al., ACCV 2010, Sec. 3.1): robust sparse matches on a regular
// lattice of the left image, kept only when unique, left-right consistent and in agreement with
// their lattice neighbours.

#include <cstdint>
#include <vector>

#include "stereo/elas_descriptor.h"
#include "stereo/elas_params.h"
#include "stereo/elas_thread_pool.h"

namespace rovdepth::stereo::elas {

struct SupportPoint {
  int u = 0;  // left-image column [px]
  int v = 0;  // row [px]
  int d = 0;  // disparity [px]; the point is at column u - d of the right image
};

// Margin of the lattice [px]: the diagonal descriptors at (u +- 2, v +- 2) of a lattice point
// stay outside the neutral descriptor border.
inline constexpr int kSupportMargin = kDescriptorBorder + 2;
// Redundancy pass reach [lattice cells] and disparity tolerance [px] (paper: a support point
// whose neighbours on both sides share its disparity adds nothing to the triangulation).
inline constexpr int kRedundantReach = 5;
inline constexpr int kRedundantTolerance = 1;

// Best disparity of the lattice point (u, v) of image `self` against image `other` (other column
// = u + direction * d; direction -1 searches left-to-right matches, +1 right-to-left), or -1 when
// there is no unique one. The cost of d is the SAD of the four diagonal descriptors (u +- 2,
// v +- 2). Unique: best < support_threshold * second best, where the second best is the lowest
// cost among disparities at least 2 away from the best. costs: scratch of disp_max + 1 ints.
// The kernels give the same costs and result; the wider ones only where the CPU has them.
enum class SupportKernel { kSse2, kAvx2, kAvx512 };
SupportKernel BestSupportKernel();  // checked at run time
int SearchSupportDisparity(const DescriptorImage& self, const DescriptorImage& other, int u, int v,
                           int direction, const ElasParams& params, int* costs,
                           SupportKernel kernel = SupportKernel::kSse2);

class SupportSearch {
 public:
  // Fills `points` (cleared first, capacity kept) in raster order from the companded Sobel planes
  // of both images. Uses the pool for the lattice rows; each worker builds the descriptors of the
  // rows it searches (v - 2, v, v + 2 of the left image, v - 2 and v + 2 of the right one).
  void Compute(const SobelPlanes& left, const SobelPlanes& right, const ElasParams& params,
               ThreadPool& pool, std::vector<SupportPoint>& points);
  // Data pointers of the per-worker buffers (to check that frames of one size allocate nothing).
  std::vector<const void*> BufferAddresses() const;

  // The lattice after the last Compute (disparity or -1), for tests and diagnostics.
  int lattice_columns() const { return columns_; }
  int lattice_rows() const { return rows_; }
  const std::vector<int16_t>& lattice() const { return lattice_; }

 private:
  int columns_ = 0;
  int rows_ = 0;
  std::vector<int16_t> lattice_;
  std::vector<int16_t> scratch_;
  std::vector<std::vector<int>> costs_per_worker_;
  std::vector<DescriptorImage> left_rows_per_worker_;
  std::vector<DescriptorImage> right_rows_per_worker_;
};

// Lattice filters, exposed for tests. `lattice` holds a disparity or -1 per cell, row-major.
// Drops points with fewer than incon_min_support neighbours (within incon_window_size cells, the
// point itself excluded) whose disparity is within incon_threshold. `scratch` gets a copy.
void RemoveInconsistentSupport(std::vector<int16_t>& lattice, int columns, int rows,
                               const ElasParams& params, std::vector<int16_t>& scratch,
                               ThreadPool* pool = nullptr);
// A vertical then a horizontal pass, in place in scan order: a point that has a neighbour within
// kRedundantTolerance of its disparity on both sides along the pass (within kRedundantReach
// cells) is dropped.
void RemoveRedundantSupport(std::vector<int16_t>& lattice, int columns, int rows);
// The 4 image corners with the disparity of the nearest support point (nothing when empty).
void AddCornerSupport(int width, int height, std::vector<SupportPoint>& points);

}  // namespace rovdepth::stereo::elas
