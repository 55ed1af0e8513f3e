#pragma once
// Stereo sources deliver raw (distorted, unrectified) stereo pairs with capture timestamps.

#include <chrono>
#include <cstdint>
#include <string>

#include <opencv2/core.hpp>

#include "camera/stereo_rig.h"
#include "sources/source_health.h"
#include "sources/steady_time.h"

namespace rovdepth::sources {

struct StereoFrame {
  cv::Mat left, right;          // CV_8UC3 (BGR) or CV_8UC1, the rig's image size
  uint64_t sequence = 0;        // increases by one per captured frame
  SteadyTime capture_time;      // monotonic, for latency and staleness
  int64_t capture_unix_us = 0;  // wall clock of the same instant, for X-Timestamp headers
};

// A feed of stereo pairs with a lifecycle. Start() returns at once: devices are opened (and
// reopened after a loss) by the source's own thread, so a camera that is not there yet shows in
// health() and frames come by themselves when it returns. Stop() joins within a few tens of ms.
class StereoSource {
 public:
  virtual ~StereoSource() = default;
  virtual std::string name() const = 0;  // "synthetic dive", "GigE Aravis-ROVL + Aravis-ROVR"
  virtual std::string type() const = 0;  // the config's source.type: "synthetic", "gige", ...
  virtual const camera::StereoRig& rig() const = 0;
  virtual void Start() = 0;
  virtual void Stop() = 0;
  // Per camera (channels "left", "right"), with counters such as frames, unpaired, resent
  // packets and bytes/s where the device reports them.
  virtual SourceHealth health() const = 0;
  // Blocks until the next frame (paced at the source's frame rate) or until `deadline`; false
  // when no frame came. Reuses `frame`'s buffers when the size is unchanged. Called by one
  // thread, only between Start() and Stop().
  virtual bool Grab(StereoFrame& frame, SteadyTime deadline) = 0;
};

}  // namespace rovdepth::sources
