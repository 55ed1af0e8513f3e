#pragma once
// ELAS post-processing (Geiger et al., ACCV 2010, Sec. 3.4): left-right consistency, removal of
// small segments, interpolation of small gaps, and the adaptive mean / median filters. All maps
// are CV_32FC1 with kInvalidDisparity where there is none; scratch buffers are passed in so that a
// frame of an unchanged size allocates nothing.

#include <cstdint>
#include <vector>

#include <opencv2/core.hpp>

#include "stereo/elas_thread_pool.h"

namespace rovdepth::stereo::elas {

// Runs f(task, worker) for tasks 0..tasks-1 on `pool`, or in order on the calling thread when
// pool is nullptr (worker 0), so that tests can run every stage below single-threaded.
template <typename F>
void ForEachTask(ThreadPool* pool, int tasks, F&& f) {
  if (pool != nullptr) {
    pool->Run(tasks, f);
  } else {
    for (int task = 0; task < tasks; ++task) f(task, 0);
  }
}
inline int WorkerCount(const ThreadPool* pool) { return pool != nullptr ? pool->threads() : 1; }

// Invalidates left pixels whose right-map partner (column u - d) disagrees by more than
// `threshold` px or has no disparity, and likewise right pixels against the left map (unless
// check_right is false: the right map is then left as it is). The maps are sampled every `step`
// image columns (1 or 2, 2 when subsampling): output column c is image column c * step. Each
// check reads the other map as it was before the check. Rows are split over the pool;
// row_scratch: one byte row per worker, resized once per size.
void LeftRightCheck(cv::Mat& left, cv::Mat& right, float threshold, int step,
                    std::vector<uint8_t>& row_scratch, ThreadPool* pool = nullptr,
                    bool check_right = true);

// 4-connected segments (neighbours whose rounded disparities differ by at most similarity px)
// smaller than min_size px become invalid. Found by union-find over horizontal strips of rows
// split over the pool, then joined along the strip borders. Scratch: resized once per size.
struct SegmentScratch {
  std::vector<int32_t> parent;  // per pixel: union-find parent, or -(segment size) at a root
  std::vector<float> rounded;   // per worker: two rows of rounded disparities
};
void RemoveSmallSegments(cv::Mat& map, float similarity, int min_size, SegmentScratch& scratch,
                         ThreadPool* pool = nullptr);

// Fills runs of at most max_gap invalid pixels between two valid ones, first along rows then
// along columns: with the mean of the two ends when they differ by less than kSimilarEnds px,
// otherwise with the smaller one (the background side of a depth edge). Rows, then blocks of
// columns, are split over the pool. last_valid_row: scratch.
inline constexpr float kSimilarEnds = 3.0f;
void InterpolateGaps(cv::Mat& map, int max_gap, std::vector<int32_t>& last_valid_row,
                     ThreadPool* pool = nullptr);

// Adaptive mean along rows then columns over the 8 taps at +-1..+-4 plus the centre; tap weight
// max(0, 4 - |d_tap - d_centre|) (centre weight 4), invalid taps skipped. Invalid pixels stay.
// Rows are split over the pool.
void AdaptiveMeanFilter(cv::Mat& map, cv::Mat& scratch, ThreadPool* pool = nullptr);
// One pass of it over rows row_begin .. row_end-1 of `out` (in and out of one size, distinct), so
// that rows can be split between threads.
void AdaptiveMeanPass(const cv::Mat& in, cv::Mat& out, bool along_rows, int row_begin, int row_end);

// Median of the valid values of a 7-tap window along rows then columns (for an even count the
// lower of the two middle values). Invalid pixels stay. Rows are split over the pool.
void MedianFilter(cv::Mat& map, cv::Mat& scratch, ThreadPool* pool = nullptr);

}  // namespace rovdepth::stereo::elas
