#pragma once
// The live frame loop: capture+rectify -> match -> depth/overlay/encode on three named threads
// joined by latest-value slots. Capture never waits for matching; each stage drops what it cannot
// keep up with and counts it. Every frame carries its monotonic capture time from start to encode.
// A stereo frame or arm pose older than its limit is never shown silently: the overlay gets a
// banner and the status says so.

#include <array>
#include <atomic>
#include <chrono>
#include <deque>
#include <functional>
#include <memory>
#include <mutex>
#include <optional>
#include <string>
#include <thread>
#include <vector>

#include "depth/depth_options.h"
#include "pipeline/frame_processor.h"
#include "pipeline/latest_slot.h"
#include "pipeline/pipeline_options.h"
#include "sources/joint_source.h"
#include "sources/stereo_source.h"

namespace rovdepth::pipeline {

struct EncodedFrame {
  std::vector<uint8_t> bytes;
  uint64_t image_sequence = 0;  // increases with every published image (also banner refreshes)
  uint64_t frame_sequence = 0;  // the stereo frame it shows
  sources::SteadyTime capture_time;
  int64_t capture_unix_us = 0;
};

// Whether the capture thread should rectify a frame it just got (overlapping with matching the
// previous one), or hand it over raw because the matcher will still be busy when the next frame
// has come and been rectified: a frame rectified but never matched is CPU taken from the
// matcher. Should the matcher take a raw frame after all, it rectifies it itself.
struct RectifyDecision {
  sources::SteadyTime now;
  std::optional<sources::SteadyTime> matcher_free_at;  // nullopt: the matcher is waiting
  std::chrono::nanoseconds frame_interval;             // expected time until the next frame
  std::chrono::nanoseconds rectify_time;               // what rectifying a frame takes
};
bool WorthRectifyingNow(const RectifyDecision& decision);

// What the capture thread hands to the matcher.
struct CapturedFrame {
  sources::StereoFrame raw;
  bool is_rectified = false;  // `rectified` holds this frame's rectification
  RectifiedFrame rectified;
  double capture_ms = 0;  // the source's own work on the frame
};

struct PipelineSettings {
  depth::OverlayOptions overlay;
  depth::NearestSurfaceOptions nearest_surface;
  StalenessOptions staleness;
};

// A consistent copy of everything the status document reports.
struct PipelineSnapshot {
  std::string source_name, matcher_name;
  int width = 0, height = 0;
  bool has_frame = false;
  uint64_t frame_sequence = 0;
  int64_t capture_unix_us = 0;
  double stereo_age_ms = -1;  // now - capture time of the newest processed frame; -1 = none yet
  double fps = 0;
  double latency_last_ms = 0, latency_p50_ms = 0, latency_p95_ms = 0;  // capture -> encoded
  uint64_t capture_drops = 0, match_drops = 0, depth_drops = 0;
  std::vector<stereo::StageTime> stage_times;
  std::optional<sources::JointSample> joints;  // used for the newest frame
  double arm_offset_ms = -1;  // |joint sample time - capture time| of that frame; -1 = none
  double arm_age_ms = -1;     // now - newest joint sample; -1 = none
  std::vector<int> joints_outside_limits;
  geometry::RigidTransform base_from_tool;
  std::optional<double> nearest_surface_mm;
  double valid_pixel_fraction = 0;
  bool stereo_fresh = false, arm_fresh = false;
  std::string rejected_frame_reason;  // last reason a source frame was refused, if any
  uint64_t rejected_frames = 0;
  PipelineSettings settings;
  int overlay_viewers = 0;
};

class Pipeline {
 public:
  Pipeline(sources::StereoSource& source, const sources::JointSource& joints,
           std::unique_ptr<FrameProcessor> processor, const PipelineSettings& settings);
  ~Pipeline();  // stops and joins

  void Start();
  void Stop();

  // Called whenever a new overlay image is published (from the encode thread).
  void SetPublishCallback(std::function<void()> on_publish);
  // Number of clients watching the overlay: JPEGs are encoded only while it is > 0 or a
  // snapshot is wanted.
  void SetOverlayViewers(int viewers);
  void RequestSnapshot();  // encode the next frames for a snapshot even without viewers

  std::shared_ptr<const EncodedFrame> LatestOverlayJpeg() const;
  // The newest per-pixel distance map (CV_16UC1 mm, 0 = none) with its capture times.
  struct DistanceImage {
    cv::Mat millimetres;
    uint64_t frame_sequence = 0;
    int64_t capture_unix_us = 0;
    sources::SteadyTime capture_time;
  };
  std::shared_ptr<const DistanceImage> LatestDistance() const;
  PipelineSnapshot Snapshot() const;

  PipelineSettings settings() const;
  void SetSettings(const PipelineSettings& settings);  // precondition: each Check() passed

 private:
  void CaptureLoop();
  void MatchLoop();
  void DepthLoop();
  void PublishOverlay(const cv::Mat& overlay_bgr, const MatchedFrame& frame,
                      const std::string& banner);
  std::string StalenessBanner(const MatchedFrame& frame, sources::SteadyTime now) const;

  sources::StereoSource& source_;
  const sources::JointSource& joints_;
  std::unique_ptr<FrameProcessor> processor_;

  LatestSlot<CapturedFrame> captured_;
  LatestSlot<MatchedFrame> matched_;
  std::atomic<bool> stopping_{false};
  // When the matcher is expected to finish the frame it is working on (steady-clock ticks since
  // the clock's epoch; 0 while it waits for a frame).
  std::atomic<int64_t> matcher_free_at_ticks_{0};
  std::thread capture_thread_, match_thread_, depth_thread_;

  mutable std::mutex mutex_;  // guards everything below
  PipelineSettings settings_;
  std::function<void()> on_publish_;
  int overlay_viewers_ = 0;
  sources::SteadyTime snapshot_wanted_until_{};
  // Written only by the encode thread before publishing; everyone else gets them as const.
  std::shared_ptr<EncodedFrame> latest_jpeg_;
  std::shared_ptr<DistanceImage> latest_distance_;
  uint64_t image_sequence_ = 0;
  PipelineSnapshot stats_;
  std::deque<sources::SteadyTime> frame_times_;  // for fps over the last seconds
  std::deque<double> latencies_ms_;
  sources::SteadyTime last_capture_time_{};
  cv::Mat banner_scratch_;  // encode thread only
  // Encode thread only: the images published before the newest, reused once no reader holds
  // them any more, so that a frame does not allocate (and page-fault in) megabytes.
  std::shared_ptr<EncodedFrame> spare_jpeg_;
  std::shared_ptr<DistanceImage> spare_distance_;
};

}  // namespace rovdepth::pipeline
