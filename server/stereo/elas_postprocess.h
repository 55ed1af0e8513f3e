#pragma once
// ELAS post-processing (Geiger et al., ACCV 2010, Sec. 3.4): left-right consistency, removal of
// small segments, interpolation of small gaps, and the adaptive mean / median filters. All maps
// are CV_32FC1 with kInvalidDisparity where there is none; scratch buffers are passed in so that a
// frame of an unchanged size allocates nothing.

#include <cstdint>
#include <vector>

#include <opencv2/core.hpp>

namespace rovdepth::stereo::elas {

// Invalidates left pixels whose right-map partner (column u - d) disagrees by more than
// `threshold` px or has no disparity, and likewise right pixels against the left map. The maps
// are sampled every `step` image columns (2 when subsampling): output column c is image column
// c * step. Both maps are read before either is changed.
void LeftRightCheck(cv::Mat& left, cv::Mat& right, float threshold, int step, cv::Mat& scratch_left,
                    cv::Mat& scratch_right);

// One direction of the check into `checked` (direction -1: self is the left map). Both maps are
// left unchanged, so the two directions can run in parallel.
void LeftRightCheckOneWay(const cv::Mat& self, const cv::Mat& other, int direction, float threshold,
                          int step, cv::Mat& checked);

// 4-connected segments (neighbours whose rounded disparities differ by at most similarity px)
// smaller than min_size px become invalid. labels/queue: scratch, resized once per size.
void RemoveSmallSegments(cv::Mat& map, float similarity, int min_size,
                         std::vector<uint8_t>& visited, std::vector<int32_t>& queue);

// Fills runs of at most max_gap invalid pixels between two valid ones, first along rows then
// along columns: with the mean of the two ends when they differ by less than kSimilarEnds px,
// otherwise with the smaller one (the background side of a depth edge). last_valid_row: scratch.
inline constexpr float kSimilarEnds = 3.0f;
void InterpolateGaps(cv::Mat& map, int max_gap, std::vector<int32_t>& last_valid_row);

// Adaptive mean along rows then columns over the 8 taps at +-1..+-4 plus the centre; tap weight
// max(0, 4 - |d_tap - d_centre|) (centre weight 4), invalid taps skipped. Invalid pixels stay.
void AdaptiveMeanFilter(cv::Mat& map, cv::Mat& scratch);
// One pass of it over rows row_begin .. row_end-1 of `out` (in and out of one size, distinct), so
// that rows can be split between threads.
void AdaptiveMeanPass(const cv::Mat& in, cv::Mat& out, bool along_rows, int row_begin, int row_end);

// Median of the valid values of a 7-tap window along rows then columns (for an even count the
// lower of the two middle values). Invalid pixels stay.
void MedianFilter(cv::Mat& map, cv::Mat& scratch);

}  // namespace rovdepth::stereo::elas
