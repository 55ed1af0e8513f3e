#pragma once
// Stereo sources deliver raw (distorted, unrectified) stereo pairs with capture timestamps.

#include <chrono>
#include <cstdint>
#include <string>

#include <opencv2/core.hpp>

#include "camera/stereo_rig.h"

namespace rovdepth::sources {

using SteadyTime = std::chrono::steady_clock::time_point;

struct StereoFrame {
  cv::Mat left, right;          // CV_8UC3 (BGR) or CV_8UC1, the rig's image size
  uint64_t sequence = 0;        // increases by one per captured frame
  SteadyTime capture_time;      // monotonic, for latency and staleness
  int64_t capture_unix_us = 0;  // wall clock of the same instant, for X-Timestamp headers
};

class StereoSource {
 public:
  virtual ~StereoSource() = default;
  virtual std::string name() const = 0;
  virtual const camera::StereoRig& rig() const = 0;
  // Blocks until the next frame (paced at the source's frame rate) or until `deadline`; false
  // when no frame came. Reuses `frame`'s buffers when the size is unchanged.
  virtual bool Grab(StereoFrame& frame, SteadyTime deadline) = 0;
};

}  // namespace rovdepth::sources
