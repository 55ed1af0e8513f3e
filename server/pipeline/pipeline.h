#pragma once
// The live frame loop: capture+rectify -> match -> depth/overlay/encode on three named threads
// joined by latest-value slots. Capture never waits for matching; each stage drops what it cannot
// keep up with and counts it. Every frame carries its monotonic capture time from start to encode.
// A stereo frame or arm pose older than its limit is never shown silently: the overlay gets a
// banner and the status says so.
//
// Changes while running (issue 8): Apply() installs new live settings and, when given, a new
// rectifier and matcher, built by the caller off the frame threads. Each captured frame is stamped
// with the FrameParts in force when it was grabbed and keeps them to the end, so the swap happens
// at a frame boundary without blocking any stage, and frames already in flight finish with the
// parts they began with. Replaced parts are released on the pipeline's "retire" thread once no
// frame holds them (a matcher's destructor joins its threads).

#include <algorithm>
#include <array>
#include <atomic>
#include <chrono>
#include <condition_variable>
#include <deque>
#include <functional>
#include <map>
#include <memory>
#include <mutex>
#include <optional>
#include <string>
#include <thread>
#include <utility>
#include <vector>

#include "base/encoded_image.h"
#include "base/log.h"
#include "depth/colormap.h"
#include "depth/depth_options.h"
#include "depth/point_cloud.h"
#include "pipeline/frame_processor.h"
#include "pipeline/latest_slot.h"
#include "pipeline/pipeline_options.h"
#include "pipeline/product_registry.h"
#include "sources/joint_source.h"
#include "sources/stereo_source.h"

namespace rovdepth::pipeline {

// The pipeline's stages, each on its own thread but encode (on the depth thread). A stage whose
// work throws is counted, logged (throttled), shown on the video and retried with the next frame;
// one that keeps failing is reported down and retried at a slow pace, never in a hot loop.
enum class Stage { kCapture = 0, kMatch, kDepth, kEncode };
constexpr int kStageCount = 4;
const char* StageName(Stage stage);  // "capture", "match", "depth", "encode"

struct StageHealth {
  std::string stage;
  uint64_t errors = 0;            // failures since the start
  uint64_t consecutive = 0;       // failures since its last success
  bool down = false;              // consecutive >= kStageDownAfterFailures
  std::string last_error;         // what the last failure said; empty if none
  double last_error_age_ms = -1;  // -1 = never failed
};
constexpr uint64_t kStageDownAfterFailures = 10;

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
  double capture_ms = 0;            // the source's own work on the frame
  sources::SteadyTime queued_at{};  // when the capture thread handed it to the match thread
};

// A consistent copy of everything the status document reports.
struct PipelineSnapshot {
  std::string source_name;
  std::string matcher_name;  // the matcher of the newest processed frame (before one: the first)
  int width = 0, height = 0;
  bool has_frame = false;
  uint64_t frame_sequence = 0;
  int64_t capture_unix_us = 0;
  double stereo_age_ms = -1;  // now - capture time of the newest processed frame; -1 = none yet
  double fps = 0;
  double latency_last_ms = 0, latency_p50_ms = 0, latency_p95_ms = 0;  // capture -> encoded
  // Frames a stage dropped because the next one came before it was free. (Capture drops none of
  // its own: the source paces itself.)
  uint64_t match_drops = 0, depth_drops = 0;
  std::vector<stereo::StageTime> stage_times;
  std::optional<sources::JointSample> joints;  // used for the newest frame
  double arm_offset_ms = -1;  // |joint sample time - capture time| of that frame; -1 = none
  double arm_age_ms = -1;     // now - newest joint sample; -1 = none
  // The joint feed itself: what it is and how it is doing (a silent CAN node names itself here).
  std::string joints_name, joints_type;
  sources::SourceHealth joints_health;
  // The stereo feed likewise (a lost camera names itself here; its name is source_name).
  std::string stereo_type;
  sources::SourceHealth stereo_health;
  std::vector<int> joints_outside_limits;
  geometry::RigidTransform base_from_tool;
  // The kinematic chain of that joint sample (ArmModel::BaseFromChainFrames); none without one.
  std::optional<geometry::ArmChain> arm_chain;
  // The camera of the newest frame: its pose on the base and its rectified geometry (none
  // before a frame).
  geometry::RigidTransform base_from_camera;
  std::optional<camera::RectifiedGeometry> rectified;
  std::optional<double> nearest_surface_mm;
  std::optional<cv::Point> nearest_surface_pixel;               // rectified left image
  std::optional<Eigen::Vector3d> nearest_surface_in_camera_mm;  // that pixel's point in {C}
  double valid_pixel_fraction = 0;
  bool stereo_fresh = false, arm_fresh = false;
  std::string rejected_frame_reason;  // last reason a source frame was refused, if any
  uint64_t rejected_frames = 0;
  std::array<StageHealth, kStageCount> stage_health;  // indexed by Stage
  PipelineSettings settings;  // the newest applied (frames from applies_from_frame on use them)
  int overlay_viewers = 0;
  // Revision of the FrameParts the newest processed frame used (0: those built at start).
  uint64_t settings_revision = 0;
  // Of the newest Apply: its revision, and the first frame sequence processed with it.
  uint64_t applied_revision = 0;
  uint64_t applies_from_frame = 0;
};

// At most `max_fps` on average, without thinning a feed that is a little slower but uneven: a
// frame is due from half an interval before its slot, and each publication moves the slot on by
// one interval (from now, once it has fallen behind). A plain "an interval since the last" test
// halves a 22 fps feed at a 30 fps limit, since every frame that comes early is dropped.
class PublicationPace {
 public:
  bool Due(sources::SteadyTime now, double max_fps) const {
    return !next_slot_ || now >= *next_slot_ - Interval(max_fps) / 2;
  }
  void Published(sources::SteadyTime now, double max_fps) {
    const auto interval = Interval(max_fps);
    next_slot_ = std::max(next_slot_.value_or(now), now) + interval;
  }

 private:
  static std::chrono::nanoseconds Interval(double max_fps) {
    return std::chrono::duration_cast<std::chrono::nanoseconds>(
        std::chrono::duration<double>(1.0 / max_fps));
  }
  std::optional<sources::SteadyTime> next_slot_;
};

class Pipeline {
 public:
  Pipeline(sources::StereoSource& source, const sources::JointSource& joints,
           std::unique_ptr<FrameProcessor> processor, const PipelineSettings& settings);
  ~Pipeline();  // stops and joins

  void Start();
  void Stop();

  // Called whenever a new overlay JPEG, distance PNG, PLY or product is published, and after
  // every processed frame while telemetry has subscribers (from the encode thread).
  void SetPublishCallback(std::function<void()> on_publish);
  // The products other than the plain overlay stream (base/product.h): the network side sets
  // subscriber counts, the depth thread encodes each wanted variant once per frame, at most at
  // its stream's max_fps (videos) or streams.cloud_max_fps (clouds). Telemetry is made by the
  // caller from Snapshot() (JSON is not the pipeline's business): the pipeline only wakes it.
  ProductRegistry& products() { return products_; }
  // Make the PLY of the next measured frame (see LatestCloudPly).
  void RequestCloudPly();
  // The latest cloud as binary PLY (depth::WritePly), made on request; `frame_sequence` and
  // `sequence` are its frame's sequence.
  std::shared_ptr<const EncodedImage> LatestCloudPly() const;
  // Number of clients watching the overlay: JPEGs are encoded only while it is > 0 or a
  // snapshot is wanted.
  void SetOverlayViewers(int viewers);
  // Encode the overlay JPEG of the next frames (for a few seconds) even without viewers.
  void RequestOverlaySnapshot();
  // Encode the distance map as a PNG once: of the newest frame measured, or of the next one if
  // the newest already has its PNG.
  void RequestDistanceSnapshot();

  std::shared_ptr<const EncodedImage> LatestOverlayJpeg() const;
  // The distance map as a 16-bit PNG in millimetres, encoded on the depth thread for frames
  // measured while a snapshot was wanted; `sequence` is the frame sequence.
  std::shared_ptr<const EncodedImage> LatestDistancePng() const;
  // The newest per-pixel distance map (CV_16UC1 mm, 0 = none) with its capture times.
  struct DistanceImage {
    cv::Mat millimetres;
    uint64_t frame_sequence = 0;
    uint64_t settings_revision = 0;  // of the FrameParts the frame was processed with
    int64_t capture_unix_us = 0;
    sources::SteadyTime capture_time;
    FrameMeasurement measurement;  // of that frame, at full size (the PNG is never scaled)
  };
  std::shared_ptr<const DistanceImage> LatestDistance() const;
  // Called on the capture thread with every frame the source delivers, before any stage (a
  // recording's writer, the calibration's detector: each must only copy, never wait on a disk).
  // One tap per `owner` ("recording", "calibration"), so that one never removes another's; an
  // empty tap removes the owner's. Any thread.
  using FrameTap = std::function<void(const sources::StereoFrame&)>;
  void SetFrameTap(const std::string& owner, FrameTap tap);
  PipelineSnapshot Snapshot() const;

  PipelineSettings settings() const;
  // Apply(settings) without new components.
  uint64_t SetSettings(const PipelineSettings& settings);
  // Brings new frames to `settings` and, when not null, to `rectifier` (of the source's rig)
  // and `matcher` (not shared with anything else: the match thread calls it). Returns
  // applies_from_frame: every frame with a sequence >= it is rectified, matched, measured and
  // shown with all of them (earlier ones may or may not be). Never waits for a frame: a short
  // lock, microseconds. Thread-safe; calls are serialised. Precondition: each Check() passed.
  uint64_t Apply(const PipelineSettings& settings,
                 std::shared_ptr<const camera::Rectifier> rectifier = nullptr,
                 std::shared_ptr<stereo::Matcher> matcher = nullptr);
  // The parts new frames are stamped with.
  std::shared_ptr<const FrameParts> parts() const { return processor_->parts(); }

 private:
  // Calls the publish callback (the server's wake-up) outside the lock.
  void NotifyPublished();
  void CaptureLoop();
  void MatchLoop();
  void DepthLoop();
  void RetireLoop();
  // Destroys the retired parts that no frame holds any more.
  void ReleaseRetired();
  // The depth thread's state between iterations.
  struct DepthState {
    MatchedFrame current;
    DepthFrame depth;
    bool have_frame = false;  // `current` holds a matched frame
    bool measured = false;    // `depth` holds the measurement of `current` (its stage did not fail)
    sources::SteadyTime last_refresh;
  };
  void DepthIteration(DepthState& state);
  // A new frame could not be measured: viewers see its plain image with the reason.
  void PublishUnmeasured(const MatchedFrame& frame);
  // No new frame came: re-send the newest picture with its banner, and a distance PNG that was
  // asked for of the newest measurement.
  void RefreshWhileWaiting(DepthState& state, bool encode_wanted, const PipelineSettings& settings);
  // The banner for a picture of `frame` at `now`: staleness first (what the pilot must not
  // miss), then a failing stage, then joints outside their limits.
  std::string BannerFor(const MatchedFrame& frame, const std::vector<int>& joints_outside_limits,
                        const StalenessOptions& limits, sources::SteadyTime now) const;
  // The frame's figures into the status (and its distance map as the latest).
  void RecordFrame(const MatchedFrame& current, const DepthFrame& depth,
                   std::shared_ptr<DistanceImage> distance, sources::SteadyTime encode_start,
                   sources::SteadyTime done, bool encoded);
  // Encodes and publishes; false if encoding threw (counted as an encode failure).
  // depth: the frame's measurement (for the image's FrameMeasurement), or nullptr when it has none.
  bool PublishOverlay(const cv::Mat& overlay_bgr, const MatchedFrame& frame,
                      const DepthFrame* depth, const std::string& banner, bool placeholder = false);
  void PublishNoFrame(const std::string& banner);  // a dark frame with `banner`, no frame yet
  void PublishDistancePng(const DistanceImage& distance);
  // The wanted video variants of `frame` (depth: its measurement, or nullptr when it has none)
  // with `banner`, each at most at its stream's max_fps.
  void PublishVideoProducts(const MatchedFrame& frame, const DepthFrame* depth,
                            const std::string& banner, const PipelineSettings& settings);
  // The wanted cloud variants of a measured frame, and the PLY if one was asked for.
  void PublishCloudProducts(const MatchedFrame& frame, const DepthFrame& depth,
                            const PipelineSettings& settings);
  // True (and the time noted) when `key` may be published at `max_fps` now.
  bool DueForPublication(const ProductKey& key, double max_fps, sources::SteadyTime now);
  // " - <the source's reason>" when the stereo source reports a fault, else empty.
  std::string StereoFault() const;
  std::string StalenessBanner(const MatchedFrame& frame, const StalenessOptions& limits,
                              sources::SteadyTime now) const;
  // The banner of the first stage that failed in the last few seconds, or empty.
  std::string StageErrorBanner(sources::SteadyTime now) const;

  // Runs `work` as one iteration of `stage`: an exception is recorded, not propagated. Returns
  // whether it completed; after a failure the calling thread waits before its next try, longer
  // the more failures there were in a row.
  template <typename Work>
  bool Guarded(Stage stage, Work&& work);
  void RecordFailure(Stage stage, const std::string& what);
  void RecordSuccess(Stage stage);
  void BackOff(Stage stage);

  sources::StereoSource& source_;
  std::mutex tap_mutex_;
  std::vector<std::pair<std::string, FrameTap>> taps_;  // by owner, guarded by tap_mutex_
  sources::SteadyTime started_at_{};                    // of the newest Start()
  const sources::JointSource& joints_;
  std::unique_ptr<FrameProcessor> processor_;

  LatestSlot<CapturedFrame> captured_;
  LatestSlot<MatchedFrame> matched_;
  std::atomic<bool> stopping_{false};
  // When the matcher is expected to finish the frame it is working on (steady-clock ticks since
  // the clock's epoch; 0 while it waits for a frame).
  std::atomic<int64_t> matcher_free_at_ticks_{0};
  std::thread capture_thread_, match_thread_, depth_thread_, retire_thread_;
  // The sequence of the newest frame the capture thread grabbed (-1: none yet), stored before
  // it reads the parts to stamp the frame with: Apply's applies_from_frame is this + 1.
  std::atomic<int64_t> last_grabbed_sequence_{-1};
  std::mutex apply_mutex_;  // one Apply at a time

  std::mutex retired_mutex_;  // guards the two below
  std::condition_variable retire_wake_;
  std::vector<std::shared_ptr<const FrameParts>> retired_parts_;

  mutable std::mutex mutex_;  // guards everything below
  PipelineSettings settings_;
  std::function<void()> on_publish_;
  int overlay_viewers_ = 0;
  sources::SteadyTime snapshot_wanted_until_{};
  PublicationPace overlay_pace_;  // of the plain overlay stream
  bool distance_png_wanted_ = false;
  // Written only by the encode thread before publishing; everyone else gets them as const.
  std::shared_ptr<EncodedImage> latest_jpeg_;
  std::shared_ptr<EncodedImage> latest_distance_png_;
  std::shared_ptr<DistanceImage> latest_distance_;
  uint64_t image_sequence_ = 0;
  PipelineSnapshot stats_;
  std::deque<sources::SteadyTime> frame_times_;  // for fps over the last seconds
  std::deque<double> latencies_ms_;
  sources::SteadyTime last_capture_time_{};
  cv::Mat banner_scratch_;  // encode thread only
  cv::Mat no_frame_bgr_;    // encode thread only: what viewers see before any frame
  // Encode thread only: the images published before the newest, reused once no reader holds
  // them any more, so that a frame does not allocate (and page-fault in) megabytes.
  std::shared_ptr<EncodedImage> spare_jpeg_;
  std::shared_ptr<EncodedImage> spare_distance_png_;
  // Products (depth thread only, but for the registry): per variant, when it was last
  // published (its pace), and per cloud variant the message published last and the one before
  // (reused).
  ProductRegistry products_;
  std::map<ProductKey, PublicationPace> product_pace_;
  uint64_t product_sequence_ = 0;
  std::array<std::shared_ptr<EncodedImage>, 2> published_cloud_, spare_cloud_;
  depth::CloudEncoder cloud_encoder_;
  depth::PointCloud ply_cloud_;
  std::optional<depth::DistanceColormap> product_colormap_;
  cv::Mat black_grey_, distance_bgr_, scaled_scratch_, product_banner_scratch_;
  bool cloud_ply_wanted_ = false;                         // guarded by mutex_
  std::shared_ptr<const EncodedImage> latest_cloud_ply_;  // guarded by mutex_
  std::shared_ptr<DistanceImage> spare_distance_;
  struct StageFailures {
    uint64_t errors = 0, consecutive = 0;
    std::string last_error;
    std::optional<sources::SteadyTime> last_error_time;
  };
  std::array<StageFailures, kStageCount> failures_;  // guarded by mutex_
  std::array<std::unique_ptr<log::Throttle>, kStageCount> error_logs_;
};

}  // namespace rovdepth::pipeline
