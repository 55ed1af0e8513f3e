#pragma once
// What the bench programs share for timing matchers: repeated runs after a warm-up, their
// median/min/max, and OpenCV's StereoSGBM in MODE_SGBM_3WAY exactly as the issues state it
// (block 5, P1/P2 of OpenCV's sample, fixed-point output, never converted to float).

#include <algorithm>
#include <chrono>
#include <cmath>
#include <utility>
#include <vector>

#include <opencv2/calib3d.hpp>
#include <opencv2/core.hpp>

namespace rovdepth::bench {

struct RunTimes {
  std::vector<double> ms;  // one per timed run, in order
  double median_ms = 0, min_ms = 0, max_ms = 0;
};

// The median of `values` (the mean of the middle two for an even count); 0 when empty.
inline double Median(std::vector<double> values) {
  if (values.empty()) return 0;
  std::sort(values.begin(), values.end());
  const size_t n = values.size();
  return n % 2 == 1 ? values[n / 2] : 0.5 * (values[n / 2 - 1] + values[n / 2]);
}

// The nearest-rank percentile (0 < percent <= 100) of `values`; 0 when empty.
inline double Percentile(std::vector<double> values, double percent) {
  if (values.empty()) return 0;
  std::sort(values.begin(), values.end());
  const double rank = percent / 100.0 * static_cast<double>(values.size());
  const size_t index = static_cast<size_t>(std::max(1.0, std::ceil(rank))) - 1;
  return values[std::min(index, values.size() - 1)];
}

// Runs `work` once untimed (first-touch allocations, caches, thread start-up), then `runs` times
// on the steady clock.
template <typename Work>
RunTimes TimeRuns(int runs, Work&& work) {
  using Clock = std::chrono::steady_clock;
  work();
  RunTimes times;
  for (int run = 0; run < runs; ++run) {
    const auto start = Clock::now();
    work();
    times.ms.push_back(std::chrono::duration<double, std::milli>(Clock::now() - start).count());
  }
  if (!times.ms.empty()) {
    times.median_ms = Median(times.ms);
    times.min_ms = *std::min_element(times.ms.begin(), times.ms.end());
    times.max_ms = *std::max_element(times.ms.begin(), times.ms.end());
  }
  return times;
}

// OpenCV's StereoSGBM, MODE_SGBM_3WAY, block 5, disparities 0 .. disp_max (rounded up to
// OpenCV's multiple of 16).
inline cv::Ptr<cv::StereoSGBM> MakeOpencvSgbm3Way(int disp_max) {
  const int area = 5 * 5;
  return cv::StereoSGBM::create(0, ((disp_max + 1 + 15) / 16) * 16, 5, 8 * area, 32 * area, 1, 0,
                                10, 100, 2, cv::StereoSGBM::MODE_SGBM_3WAY);
}

// OpenCV's thread count for the scope (SGBM's parallel_for), restored on leaving it.
class OpencvThreads {
 public:
  explicit OpencvThreads(int threads) : previous_(cv::getNumThreads()) {
    cv::setNumThreads(threads);
  }
  ~OpencvThreads() { cv::setNumThreads(previous_); }
  OpencvThreads(const OpencvThreads&) = delete;
  OpencvThreads& operator=(const OpencvThreads&) = delete;

 private:
  int previous_;
};

}  // namespace rovdepth::bench
