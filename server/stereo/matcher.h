#pragma once
// The interface every dense stereo matcher implements (our ELAS and OpenCV's SGBM).

#include <string>
#include <utility>
#include <vector>

#include <opencv2/core.hpp>

#include "stereo/disparity.h"

namespace rovdepth::stereo {

// Wall time of one named stage of the last Match call, milliseconds.
struct StageTime {
  std::string stage;
  double ms = 0;
};

class Matcher {
 public:
  virtual ~Matcher() = default;
  virtual std::string name() const = 0;
  // left, right: rectified CV_8UC1 images of the same size. disparity: CV_32FC1 of that size
  // (reallocated only when the size changes), kInvalidDisparity where there is none; a matcher
  // that subsamples (ELAS's `subsampling`) gives every second row and column, (w/2)x(h/2), with
  // full-resolution values.
  virtual void Match(const cv::Mat& left, const cv::Mat& right, cv::Mat& disparity) = 0;
  // Per-stage timing of the last Match.
  virtual std::vector<StageTime> stage_times() const = 0;
};

}  // namespace rovdepth::stereo
