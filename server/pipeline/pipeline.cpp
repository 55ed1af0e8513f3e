#include "pipeline/pipeline.h"

#include <pthread.h>

#include <algorithm>
#include <atomic>
#include <chrono>
#include <cmath>
#include <cstdio>
#include <iterator>
#include <thread>
#include <utility>

#include <opencv2/imgcodecs.hpp>
#include <opencv2/imgproc.hpp>

#include "depth/overlay.h"

namespace rovdepth::pipeline {
namespace {
using Clock = std::chrono::steady_clock;
using namespace std::chrono_literals;

double MsBetween(Clock::time_point earlier, Clock::time_point later) {
  return std::chrono::duration<double, std::milli>(later - earlier).count();
}

double Percentile(std::vector<double> values, double percentile) {
  if (values.empty()) return 0;
  const size_t rank =
      static_cast<size_t>(std::lround(percentile / 100.0 * static_cast<double>(values.size() - 1)));
  std::nth_element(values.begin(), values.begin() + rank, values.end());
  return values[rank];
}

std::string SecondsText(double ms) {
  char text[32];
  std::snprintf(text, sizeof text, "%.1f s", ms / 1000.0);
  return text;
}

// `spare` if no one else holds it any more (it is no longer published, so no one can start to),
// else a new one.
template <typename T>
std::shared_ptr<T> Reuse(std::shared_ptr<T>& spare) {
  if (spare && spare.use_count() == 1) {
    // The last reader's release of its reference happens before we write into the buffers.
    std::atomic_thread_fence(std::memory_order_acquire);
    return std::move(spare);
  }
  spare.reset();
  return std::make_shared<T>();
}

int64_t SteadyNanoseconds(Clock::time_point t) {
  return std::chrono::duration_cast<std::chrono::nanoseconds>(t.time_since_epoch()).count();
}

// What `frame` measured (depth: its measurement, or nullptr), for an image of it `image` large.
// The nearest surface only with a pose, as the status and telemetry report it.
FrameMeasurement MeasurementOf(const MatchedFrame& frame, const DepthFrame* depth, cv::Size image) {
  FrameMeasurement m;
  m.frame_width_px = frame.left_rectified_bgr.cols;
  m.frame_height_px = frame.left_rectified_bgr.rows;
  m.image_width_px = image.width;
  m.image_height_px = image.height;
  if (frame.joints) {
    m.arm_offset_ms = std::abs(MsBetween(frame.joints->sample_time, frame.capture_time));
    if (depth && depth->nearest.distance_mm) {
      m.nearest_surface_mm = depth->nearest.distance_mm;
      if (depth->nearest.pixel)
        m.nearest_surface_pixel =
            std::array<int, 2>{depth->nearest.pixel->x, depth->nearest.pixel->y};
    }
  }
  return m;
}

const VideoStreamOptions& VideoOptionsOf(const StreamOptions& streams, ProductKind kind) {
  switch (kind) {
    case ProductKind::kLeftVideo:
      return streams.left;
    case ProductKind::kRightVideo:
      return streams.right;
    case ProductKind::kDistanceVideo:
      return streams.distance;
    default:
      return streams.overlay;
  }
}

constexpr auto kPollInterval = 200ms;
constexpr auto kBannerRefresh = 500ms;     // how often a frozen picture is re-sent with its banner
constexpr auto kErrorBannerHold = 3s;      // a stage's failure stays on the video this long
constexpr size_t kBannerDetailChars = 72;  // of the failure's message, on the video
constexpr auto kErrorLogInterval = 5s;     // one log line per stage per interval while failing
constexpr auto kFpsWindow = 2s;
constexpr size_t kLatencyWindow = 100;
constexpr auto kSnapshotInterest = 3s;
constexpr auto kRetireInterval = 250ms;  // how soon replaced parts are released
}  // namespace

Pipeline::Pipeline(sources::StereoSource& source, const sources::JointSource& joints,
                   std::unique_ptr<FrameProcessor> processor, const PipelineSettings& settings)
    : source_(source), joints_(joints), processor_(std::move(processor)), settings_(settings) {
  if (processor_->parts()->settings != settings) {
    auto parts = std::make_shared<FrameParts>(*processor_->parts());
    parts->settings = settings;
    processor_->SetParts(std::move(parts));
  }
  stats_.source_name = source.name();
  stats_.matcher_name = processor_->matcher().name();
  stats_.width = source.rig().image_size.width;
  stats_.height = source.rig().image_size.height;
  for (auto& throttle : error_logs_) throttle = std::make_unique<log::Throttle>(kErrorLogInterval);
}

Pipeline::~Pipeline() { Stop(); }

void Pipeline::Start() {
  stopping_ = false;
  started_at_ = Clock::now();
  capture_thread_ = std::thread([this] { CaptureLoop(); });
  match_thread_ = std::thread([this] { MatchLoop(); });
  depth_thread_ = std::thread([this] { DepthLoop(); });
  retire_thread_ = std::thread([this] { RetireLoop(); });
  // Named, so that top -H, perf and gdb show which stage uses the CPU (at most 15 characters).
  pthread_setname_np(capture_thread_.native_handle(), "capture");
  pthread_setname_np(match_thread_.native_handle(), "match");
  pthread_setname_np(depth_thread_.native_handle(), "depth+encode");
  pthread_setname_np(retire_thread_.native_handle(), "retire");
}

void Pipeline::Stop() {
  stopping_ = true;
  captured_.Close();
  matched_.Close();
  {
    std::lock_guard lock(retired_mutex_);  // the retire thread checks stopping_ under it
  }
  retire_wake_.notify_all();
  for (std::thread* t : {&capture_thread_, &match_thread_, &depth_thread_, &retire_thread_})
    if (t->joinable()) t->join();
  ReleaseRetired();
}

uint64_t Pipeline::SetSettings(const PipelineSettings& settings) { return Apply(settings); }

uint64_t Pipeline::Apply(const PipelineSettings& settings,
                         std::shared_ptr<const camera::Rectifier> rectifier,
                         std::shared_ptr<stereo::Matcher> matcher) {
  std::lock_guard apply_lock(apply_mutex_);
  auto next = std::make_shared<FrameParts>(*processor_->parts());
  ++next->settings_revision;
  next->settings = settings;
  if (rectifier) next->rectifier = std::move(rectifier);
  if (matcher) next->matcher = std::move(matcher);
  const uint64_t revision = next->settings_revision;
  {
    std::lock_guard lock(mutex_);
    settings_ = settings;
  }
  std::shared_ptr<const FrameParts> previous = processor_->SetParts(std::move(next));
  // Every frame grabbed after this load is stamped after SetParts (the capture thread stores the
  // sequence before it reads the parts), so it has the new ones.
  const int64_t last_grabbed = last_grabbed_sequence_.load();
  const uint64_t applies_from_frame = static_cast<uint64_t>(last_grabbed + 1);
  {
    std::lock_guard lock(mutex_);
    stats_.applied_revision = revision;
    stats_.applies_from_frame = applies_from_frame;
  }
  {
    std::lock_guard lock(retired_mutex_);
    retired_parts_.push_back(std::move(previous));
  }
  return applies_from_frame;
}

void Pipeline::RetireLoop() {
  std::unique_lock lock(retired_mutex_);
  while (!stopping_) {
    retire_wake_.wait_for(lock, kRetireInterval, [&] { return stopping_.load(); });
    lock.unlock();
    ReleaseRetired();
    lock.lock();
  }
}

void Pipeline::ReleaseRetired() {
  std::vector<std::shared_ptr<const FrameParts>> released;
  {
    std::lock_guard lock(retired_mutex_);
    // Parts held only here are no longer published, so no frame can pick them up again.
    auto unused = std::partition(retired_parts_.begin(), retired_parts_.end(),
                                 [](const auto& parts) { return parts.use_count() > 1; });
    std::move(unused, retired_parts_.end(), std::back_inserter(released));
    retired_parts_.erase(unused, retired_parts_.end());
  }
  released.clear();  // destroyed here, outside the lock
}

void Pipeline::NotifyPublished() {
  std::function<void()> notify;
  {
    std::lock_guard lock(mutex_);
    notify = on_publish_;
  }
  if (notify) notify();  // outside the lock: it may call back into the pipeline
}

void Pipeline::SetPublishCallback(std::function<void()> on_publish) {
  std::lock_guard lock(mutex_);
  on_publish_ = std::move(on_publish);
}

void Pipeline::SetOverlayViewers(int viewers) {
  std::lock_guard lock(mutex_);
  overlay_viewers_ = viewers;
}

void Pipeline::RequestOverlaySnapshot() {
  std::lock_guard lock(mutex_);
  snapshot_wanted_until_ = Clock::now() + kSnapshotInterest;
}

void Pipeline::RequestDistanceSnapshot() {
  std::lock_guard lock(mutex_);
  distance_png_wanted_ = true;
}

std::shared_ptr<const EncodedImage> Pipeline::LatestOverlayJpeg() const {
  std::lock_guard lock(mutex_);
  return latest_jpeg_;
}

std::shared_ptr<const EncodedImage> Pipeline::LatestDistancePng() const {
  std::lock_guard lock(mutex_);
  return latest_distance_png_;
}

void Pipeline::RequestCloudPly() {
  std::lock_guard lock(mutex_);
  cloud_ply_wanted_ = true;
}

std::shared_ptr<const EncodedImage> Pipeline::LatestCloudPly() const {
  std::lock_guard lock(mutex_);
  return latest_cloud_ply_;
}

std::shared_ptr<const Pipeline::DistanceImage> Pipeline::LatestDistance() const {
  std::lock_guard lock(mutex_);
  return latest_distance_;
}

PipelineSettings Pipeline::settings() const {
  std::lock_guard lock(mutex_);
  return settings_;
}

void Pipeline::SetFrameTap(const std::string& owner, FrameTap tap) {
  std::lock_guard lock(tap_mutex_);
  std::erase_if(taps_, [&](const auto& entry) { return entry.first == owner; });
  if (tap) taps_.emplace_back(owner, std::move(tap));
}

PipelineSnapshot Pipeline::Snapshot() const {
  const auto now = Clock::now();
  const std::optional<sources::JointSample> newest_joint = joints_.history().Latest();
  std::lock_guard lock(mutex_);
  PipelineSnapshot snapshot = stats_;
  snapshot.settings = settings_;
  snapshot.overlay_viewers = overlay_viewers_;
  snapshot.match_drops = captured_.drops();
  snapshot.depth_drops = matched_.drops();
  // Fps over the last window, falling to 0 when frames stop coming.
  size_t recent = 0;
  for (auto t : frame_times_)
    if (now - t <= kFpsWindow) ++recent;
  snapshot.fps = recent / std::chrono::duration<double>(kFpsWindow).count();
  snapshot.arm_age_ms = newest_joint ? MsBetween(newest_joint->sample_time, now) : -1;
  snapshot.joints_name = joints_.name();
  snapshot.joints_type = joints_.type();
  snapshot.joints_health = joints_.health();
  snapshot.stereo_type = source_.type();
  snapshot.stereo_health = source_.health();
  snapshot.stereo_age_ms = stats_.has_frame ? MsBetween(last_capture_time_, now) : -1;
  snapshot.stereo_fresh =
      snapshot.has_frame && snapshot.stereo_age_ms <= settings_.staleness.stereo_limit_ms;
  for (int stage = 0; stage < kStageCount; ++stage) {
    const StageFailures& failures = failures_[stage];
    StageHealth& health = snapshot.stage_health[stage];
    health.stage = StageName(static_cast<Stage>(stage));
    health.errors = failures.errors;
    health.consecutive = failures.consecutive;
    health.down = failures.consecutive >= kStageDownAfterFailures;
    health.last_error = failures.last_error;
    // A failure recorded after `now` was read is a moment old, not from the future.
    health.last_error_age_ms =
        failures.last_error_time ? std::max(0.0, MsBetween(*failures.last_error_time, now)) : -1;
  }
  snapshot.arm_fresh = snapshot.joints.has_value() && snapshot.arm_offset_ms >= 0 &&
                       snapshot.arm_offset_ms <= settings_.staleness.arm_limit_ms;
  return snapshot;
}

bool WorthRectifyingNow(const RectifyDecision& decision) {
  if (!decision.matcher_free_at) return true;
  return *decision.matcher_free_at <=
         decision.now + decision.frame_interval + decision.rectify_time;
}

const char* StageName(Stage stage) {
  switch (stage) {
    case Stage::kCapture:
      return "capture";
    case Stage::kMatch:
      return "match";
    case Stage::kDepth:
      return "depth";
    case Stage::kEncode:
      return "encode";
  }
  return "?";
}

template <typename Work>
bool Pipeline::Guarded(Stage stage, Work&& work) {
  try {
    work();
    RecordSuccess(stage);
    return true;
  } catch (const cv::Exception& error) {
    // OpenCV's what() is a paragraph with the source path; its parts are enough for people.
    RecordFailure(stage, error.err + (error.func.empty() ? "" : " in " + error.func));
  } catch (const std::exception& error) {
    RecordFailure(stage, error.what());
  } catch (...) {
    RecordFailure(stage, "unknown exception");
  }
  // An encode is retried with the next frame, at the frame rate: waiting here would hold up the
  // depth thread, and with it the distances and the status for everyone.
  if (stage != Stage::kEncode) BackOff(stage);
  return false;
}

void Pipeline::RecordFailure(Stage stage, const std::string& what) {
  uint64_t consecutive;
  {
    std::lock_guard lock(mutex_);
    StageFailures& failures = failures_[static_cast<int>(stage)];
    ++failures.errors;
    consecutive = ++failures.consecutive;
    failures.last_error = what;
    failures.last_error_time = Clock::now();
  }
  if (consecutive == kStageDownAfterFailures) {
    log::Error("pipeline", StageName(stage), " is down: ", consecutive,
               " failures in a row, the last: ", what, "; retrying once a second");
  } else {
    error_logs_[static_cast<int>(stage)]->Write(
        log::Level::kError, "pipeline",
        log::Concat(StageName(stage), " failed (", consecutive, " in a row): ", what));
  }
}

void Pipeline::RecordSuccess(Stage stage) {
  uint64_t was_failing;
  {
    std::lock_guard lock(mutex_);
    was_failing = std::exchange(failures_[static_cast<int>(stage)].consecutive, 0);
  }
  if (was_failing >= kStageDownAfterFailures)
    log::Info("pipeline", StageName(stage), " works again after ", was_failing, " failures");
}

void Pipeline::BackOff(Stage stage) {
  uint64_t consecutive;
  {
    std::lock_guard lock(mutex_);
    consecutive = failures_[static_cast<int>(stage)].consecutive;
  }
  // One failure costs nothing (the next frame is tried at once); a run of them slows the retries
  // down to one a second, so a broken stage neither spins a core nor floods the log.
  if (consecutive <= 1) return;
  const auto delay =
      std::min<Clock::duration>(1s, 20ms * (1 << std::min<uint64_t>(consecutive - 2, 6)));
  const auto until = Clock::now() + delay;
  while (!stopping_ && Clock::now() < until)
    std::this_thread::sleep_for(std::min<Clock::duration>(50ms, until - Clock::now()));
}

std::string Pipeline::StageErrorBanner(sources::SteadyTime now) const {
  static constexpr std::array<const char*, kStageCount> kLabels = {"CAMERA ERROR", "MATCHER ERROR",
                                                                   "DEPTH ERROR", "ENCODER ERROR"};
  std::lock_guard lock(mutex_);
  for (int stage = 0; stage < kStageCount; ++stage) {
    const StageFailures& failures = failures_[stage];
    if (!failures.last_error_time || now - *failures.last_error_time > kErrorBannerHold) continue;
    std::string what = failures.last_error;
    if (what.size() > kBannerDetailChars) what = what.substr(0, kBannerDetailChars - 3) + "...";
    std::string banner = std::string(kLabels[stage]) + ": " + what;
    if (failures.consecutive >= kStageDownAfterFailures) banner += " (down)";
    return banner;
  }
  return {};
}

void Pipeline::CaptureLoop() {
  CapturedFrame captured;
  std::optional<Clock::time_point> previous_grab;
  Clock::duration frame_interval{}, rectify_time{};
  while (!stopping_) {
    Guarded(Stage::kCapture, [&] {
      if (!source_.Grab(captured.raw, Clock::now() + kPollInterval)) return;
      last_grabbed_sequence_.store(static_cast<int64_t>(captured.raw.sequence));
      {
        std::lock_guard tap_lock(tap_mutex_);
        for (const auto& [owner, tap] : taps_) tap(captured.raw);
      }
      captured.rectified.parts = processor_->parts();
      const auto grabbed = Clock::now();
      captured.capture_ms = MsBetween(captured.raw.capture_time, grabbed);
      if (previous_grab) frame_interval = grabbed - *previous_grab;
      previous_grab = grabbed;
      if (auto why = processor_->WhyUnusable(captured.raw)) {
        std::lock_guard lock(mutex_);
        stats_.rejected_frame_reason = *why;
        ++stats_.rejected_frames;
        return;
      }
      const int64_t free_at_ticks = matcher_free_at_ticks_.load();
      std::optional<Clock::time_point> matcher_free_at;
      if (free_at_ticks != 0) matcher_free_at = Clock::time_point(Clock::duration(free_at_ticks));
      captured.is_rectified =
          WorthRectifyingNow({grabbed, matcher_free_at, frame_interval, rectify_time});
      if (captured.is_rectified) {
        processor_->Rectify(captured.raw, captured.rectified);
        rectify_time = Clock::now() - grabbed;
      }
      captured.queued_at = Clock::now();
      captured_.Put(captured);
    });
  }
}

void Pipeline::MatchLoop() {
  CapturedFrame captured;
  MatchedFrame matched;
  Clock::duration match_time{};
  while (!stopping_) {
    if (!captured_.Take(captured, Clock::now() + kPollInterval)) continue;
    const auto start = Clock::now();
    matcher_free_at_ticks_ = (start + match_time).time_since_epoch().count();
    const bool matched_ok = Guarded(Stage::kMatch, [&] {
      RectifiedFrame& rectified = captured.rectified;
      // Where latency hides: how long the frame waited for this thread, in time order with the
      // rectification (done in the capture thread before the wait, or here after it).
      const stereo::StageTime waited{"wait.match", MsBetween(captured.queued_at, start)};
      if (captured.is_rectified) {
        rectified.stage_times.push_back(waited);
      } else {
        processor_->Rectify(captured.raw, rectified);
        rectified.stage_times.insert(rectified.stage_times.begin(), waited);
      }
      rectified.stage_times.insert(rectified.stage_times.begin(), {"capture", captured.capture_ms});
      processor_->Match(rectified, matched);
    });
    match_time = Clock::now() - start;
    matcher_free_at_ticks_ = 0;  // waiting for the next frame from here on
    if (!matched_ok) continue;
    matched.joints = joints_.history().Nearest(matched.capture_time);
    matched.queued_at = Clock::now();
    matched_.Put(matched);
  }
}

std::string Pipeline::StereoFault() const {
  const sources::SourceHealth health = source_.health();
  if (health.state == sources::HealthState::kOk || health.reason.empty()) return {};
  return " - " + health.reason;
}

std::string Pipeline::StalenessBanner(const MatchedFrame& frame, const StalenessOptions& limits,
                                      sources::SteadyTime now) const {
  const double stereo_age_ms = MsBetween(frame.capture_time, now);
  if (stereo_age_ms > limits.stereo_limit_ms)
    return "NO SIGNAL: stereo frame " + SecondsText(stereo_age_ms) + " old" + StereoFault();
  if (!frame.joints) return "NO ARM POSE: no joint samples - distances unknown";
  const double arm_offset_ms = std::abs(MsBetween(frame.joints->sample_time, frame.capture_time));
  if (arm_offset_ms > limits.arm_limit_ms)
    return "STALE: arm pose " + SecondsText(arm_offset_ms) + " older than the image";
  return {};
}

bool Pipeline::PublishOverlay(const cv::Mat& overlay_bgr, const MatchedFrame& frame,
                              const DepthFrame* depth, const std::string& banner,
                              bool placeholder) {
  int quality;
  {
    std::lock_guard lock(mutex_);
    quality = settings_.streams.overlay.jpeg_quality;
  }
  std::shared_ptr<EncodedImage> encoded = Reuse(spare_jpeg_);
  const bool encoded_ok = Guarded(Stage::kEncode, [&] {
    const cv::Mat* image = &overlay_bgr;
    if (!banner.empty()) {
      overlay_bgr.copyTo(banner_scratch_);
      depth::DrawWarningBanner(banner_scratch_, banner);
      image = &banner_scratch_;
    }
    cv::imencode(".jpg", *image, encoded->bytes, {cv::IMWRITE_JPEG_QUALITY, quality});
  });
  if (!encoded_ok) return false;
  encoded->frame_sequence = frame.sequence;
  encoded->settings_revision = frame.parts ? frame.parts->settings_revision : 0;
  encoded->placeholder = placeholder;
  encoded->capture_steady_ns = SteadyNanoseconds(frame.capture_time);
  encoded->capture_unix_us = frame.capture_unix_us;
  encoded->measurement = MeasurementOf(frame, depth, overlay_bgr.size());
  std::function<void()> notify;
  {
    std::lock_guard lock(mutex_);
    encoded->sequence = ++image_sequence_;
    spare_jpeg_ = std::exchange(latest_jpeg_, std::move(encoded));
    notify = on_publish_;
  }
  if (notify) notify();
  return true;
}

void Pipeline::PublishNoFrame(const std::string& banner) {
  if (no_frame_bgr_.empty()) {
    no_frame_bgr_.create(source_.rig().image_size, CV_8UC3);
    no_frame_bgr_.setTo(cv::Scalar(40, 40, 40));
  }
  MatchedFrame none;  // no stereo frame behind it: stamped with the time it was made
  none.capture_time = Clock::now();
  none.capture_unix_us = std::chrono::duration_cast<std::chrono::microseconds>(
                             std::chrono::system_clock::now().time_since_epoch())
                             .count();
  PublishOverlay(no_frame_bgr_, none, nullptr, banner, /*placeholder=*/true);
}

void Pipeline::PublishDistancePng(const DistanceImage& distance) {
  std::shared_ptr<EncodedImage> encoded = Reuse(spare_distance_png_);
  const bool encoded_ok = Guarded(Stage::kEncode, [&] {
    cv::imencode(".png", distance.millimetres, encoded->bytes, {cv::IMWRITE_PNG_COMPRESSION, 1});
  });
  if (!encoded_ok) return;
  encoded->sequence = distance.frame_sequence;
  encoded->frame_sequence = distance.frame_sequence;
  encoded->settings_revision = distance.settings_revision;
  encoded->capture_unix_us = distance.capture_unix_us;
  encoded->capture_steady_ns = SteadyNanoseconds(distance.capture_time);
  encoded->measurement = distance.measurement;
  std::function<void()> notify;
  {
    std::lock_guard lock(mutex_);
    spare_distance_png_ = std::exchange(latest_distance_png_, std::move(encoded));
    distance_png_wanted_ = false;
    notify = on_publish_;
  }
  if (notify) notify();
}

std::string Pipeline::BannerFor(const MatchedFrame& frame,
                                const std::vector<int>& joints_outside_limits,
                                const StalenessOptions& limits, sources::SteadyTime now) const {
  std::string banner = StalenessBanner(frame, limits, now);
  if (banner.empty()) banner = StageErrorBanner(now);
  if (banner.empty() && !joints_outside_limits.empty()) {
    banner = "JOINT OUTSIDE LIMITS:";
    for (int joint : joints_outside_limits) banner += " q" + std::to_string(joint + 1);
  }
  return banner;
}

bool Pipeline::DueForPublication(const ProductKey& key, double max_fps, sources::SteadyTime now) {
  PublicationPace& pace = product_pace_[key];
  if (!pace.Due(now, max_fps)) return false;
  pace.Published(now, max_fps);
  return true;
}

void Pipeline::PublishVideoProducts(const MatchedFrame& frame, const DepthFrame* depth,
                                    const std::string& banner, const PipelineSettings& settings) {
  const auto now = Clock::now();
  // The picture of each kind, made at most once for all its variants.
  std::array<const cv::Mat*, 4> pictures{};
  bool published = false;
  auto picture_of = [&](ProductKind kind) -> const cv::Mat* {
    const cv::Mat*& picture = pictures[static_cast<int>(kind)];
    if (picture) return picture;
    switch (kind) {
      case ProductKind::kOverlayVideo:
        picture = depth && depth->has_overlay ? &depth->overlay_bgr : &frame.left_rectified_bgr;
        break;
      case ProductKind::kLeftVideo:
        picture = &frame.left_rectified_bgr;
        break;
      case ProductKind::kRightVideo:
        picture = frame.right_rectified_grey.empty() ? &frame.left_rectified_bgr
                                                     : &frame.right_rectified_grey;
        break;
      default: {
        // The colour map alone: black where there is no distance (or no measurement).
        black_grey_.create(frame.left_rectified_bgr.size(), CV_8UC1);
        black_grey_.setTo(0);
        if (depth) {
          const depth::OverlayOptions& overlay = settings.overlay;
          if (!product_colormap_ ||
              product_colormap_->min_distance_mm() != overlay.min_distance_mm ||
              product_colormap_->max_distance_mm() != overlay.max_distance_mm)
            product_colormap_.emplace(overlay.min_distance_mm, overlay.max_distance_mm);
          depth::RenderOverlay(black_grey_, depth->distances.distance_mm, *product_colormap_, 1.0,
                               distance_bgr_);
        } else {
          cv::cvtColor(black_grey_, distance_bgr_, cv::COLOR_GRAY2BGR);
        }
        picture = &distance_bgr_;
      }
    }
    return picture;
  };
  for (const ProductKey& key : products_.Wanted()) {
    if (!IsVideo(key.kind)) continue;
    const VideoStreamOptions& options = VideoOptionsOf(settings.streams, key.kind);
    if (!DueForPublication(key, options.max_fps, now)) continue;
    auto encoded = std::make_shared<EncodedImage>();
    cv::Size image_size;
    const bool encoded_ok = Guarded(Stage::kEncode, [&] {
      const cv::Mat* image = picture_of(key.kind);
      if (key.width_px > 0 && key.width_px < image->cols) {
        const int height = std::max(1, image->rows * key.width_px / image->cols);
        cv::resize(*image, scaled_scratch_, {key.width_px, height}, 0, 0, cv::INTER_AREA);
        image = &scaled_scratch_;
      }
      if (!banner.empty()) {
        if (image->channels() == 1)
          cv::cvtColor(*image, product_banner_scratch_, cv::COLOR_GRAY2BGR);
        else
          image->copyTo(product_banner_scratch_);
        depth::DrawWarningBanner(product_banner_scratch_, banner);
        image = &product_banner_scratch_;
      }
      const int quality = key.jpeg_quality > 0 ? key.jpeg_quality : options.jpeg_quality;
      image_size = image->size();
      cv::imencode(".jpg", *image, encoded->bytes, {cv::IMWRITE_JPEG_QUALITY, quality});
    });
    if (!encoded_ok) continue;
    encoded->measurement = MeasurementOf(frame, depth, image_size);
    encoded->frame_sequence = frame.sequence;
    encoded->capture_unix_us = frame.capture_unix_us;
    encoded->capture_steady_ns = SteadyNanoseconds(frame.capture_time);
    encoded->sequence = ++product_sequence_;
    products_.Publish(key, std::move(encoded));
    published = true;
  }
  if (published) NotifyPublished();
}

void Pipeline::PublishCloudProducts(const MatchedFrame& frame, const DepthFrame& depth,
                                    const PipelineSettings& settings) {
  bool ply_wanted;
  {
    std::lock_guard lock(mutex_);
    ply_wanted = cloud_ply_wanted_;
  }
  if (!frame.joints) return;  // no pose, no distances: no cloud
  const depth::CloudSource source{frame.disparity,
                                  depth.distances.distance_mm,
                                  frame.left_rectified_bgr,
                                  frame.parts->rectifier->geometry(),
                                  processor_->base_from_camera(),
                                  depth.base_from_tool,
                                  frame.sequence,
                                  frame.capture_unix_us};
  const auto now = Clock::now();
  bool published = false;
  for (int variant = 0; variant < 2; ++variant) {
    const ProductKey key{variant == 0 ? ProductKind::kCloudFull : ProductKind::kCloudThin};
    if (products_.Subscribers(key) == 0) {
      published_cloud_[variant].reset();
      continue;
    }
    if (!DueForPublication(key, settings.streams.cloud_max_fps, now)) continue;
    std::shared_ptr<EncodedImage> encoded = Reuse(spare_cloud_[variant]);
    const bool encoded_ok = Guarded(Stage::kEncode, [&] {
      cloud_encoder_.Encode(
          source, variant == 0 ? depth::CloudEncoding::Full() : depth::CloudEncoding::Thin(),
          encoded->bytes);
    });
    if (!encoded_ok) continue;
    encoded->frame_sequence = frame.sequence;
    encoded->capture_unix_us = frame.capture_unix_us;
    encoded->capture_steady_ns = SteadyNanoseconds(frame.capture_time);
    encoded->sequence = ++product_sequence_;
    products_.Publish(key, encoded);
    spare_cloud_[variant] = std::exchange(published_cloud_[variant], std::move(encoded));
    published = true;
  }
  if (ply_wanted) {
    auto ply = std::make_shared<EncodedImage>();
    const bool made = Guarded(Stage::kEncode, [&] {
      depth::ExtractPointCloud(source, 1, ply_cloud_);
      ply->bytes = depth::WritePly(ply_cloud_);
    });
    if (made) {
      ply->sequence = ply->frame_sequence = frame.sequence;
      ply->capture_unix_us = frame.capture_unix_us;
      ply->capture_steady_ns = SteadyNanoseconds(frame.capture_time);
      std::lock_guard lock(mutex_);
      latest_cloud_ply_ = std::move(ply);
      cloud_ply_wanted_ = false;
      published = true;
    }
  }
  if (published) NotifyPublished();
}

void Pipeline::DepthLoop() {
  DepthState state;
  state.last_refresh = Clock::now();
  while (!stopping_) DepthIteration(state);
}

void Pipeline::PublishUnmeasured(const MatchedFrame& frame) {
  std::string banner = StalenessBanner(frame, frame.parts->settings.staleness, Clock::now());
  if (banner.empty()) banner = StageErrorBanner(Clock::now());
  PublishOverlay(frame.left_rectified_bgr, frame, nullptr, banner);
}

void Pipeline::RefreshWhileWaiting(DepthState& state, bool encode_wanted,
                                   const PipelineSettings& settings) {
  std::shared_ptr<const DistanceImage> newest_distance;
  {
    std::lock_guard lock(mutex_);
    const bool png_behind =
        latest_distance_ && (!latest_distance_png_ || latest_distance_png_->frame_sequence !=
                                                          latest_distance_->frame_sequence);
    if (distance_png_wanted_ && png_behind) newest_distance = latest_distance_;
  }
  // A PNG asked for while no frame comes: the newest measurement is the answer.
  if (newest_distance) PublishDistancePng(*newest_distance);

  const auto now = Clock::now();
  bool videos_wanted = false;
  for (const ProductKey& key : products_.Wanted())
    videos_wanted = videos_wanted || IsVideo(key.kind);
  if ((!encode_wanted && !videos_wanted) || now - state.last_refresh < kBannerRefresh) return;
  state.last_refresh = now;
  if (!state.have_frame) {
    // Nothing was ever matched: a failing stage, or a camera that never sent a frame, says why
    // on a dark picture.
    std::string banner = StageErrorBanner(now);
    const double waited_ms = MsBetween(started_at_, now);
    if (banner.empty() && waited_ms > settings.staleness.stereo_limit_ms &&
        last_grabbed_sequence_.load() < 0)
      banner = "NO SIGNAL: no stereo frame in " + SecondsText(waited_ms) + StereoFault();
    if (!banner.empty() && encode_wanted) PublishNoFrame(banner);
    return;
  }
  DepthFrame& depth = state.depth;
  const std::vector<int> no_joints;
  // A frozen picture is judged by the limits in force now, not by those of its frame.
  const std::string banner =
      BannerFor(state.current, state.measured ? depth.joints_outside_limits : no_joints,
                settings.staleness, now);
  if (banner.empty()) return;  // the picture last sent is current and needs no word
  // A viewer may have come since the frame was measured unwatched.
  const bool have_overlay =
      state.measured && (depth.has_overlay || Guarded(Stage::kDepth, [&] {
                           processor_->RenderOverlay(state.current, settings.overlay, depth);
                         }));
  if (encode_wanted)
    PublishOverlay(have_overlay ? depth.overlay_bgr : state.current.left_rectified_bgr,
                   state.current, state.measured ? &depth : nullptr, banner);
  // The other videos say it too (a thin-link viewer must not take a frozen picture for live).
  PublishVideoProducts(state.current, state.measured ? &depth : nullptr, banner, settings);
}

void Pipeline::DepthIteration(DepthState& state) {
  const bool got = matched_.Take(state.current, Clock::now() + kPollInterval);
  if (stopping_) return;
  if (got) {
    state.current.stage_times.push_back(
        {"wait.depth", MsBetween(state.current.queued_at, Clock::now())});
  }
  const PipelineSettings settings_now = settings();
  bool encode_wanted, distance_png_wanted, overlay_stream_due;
  {
    std::lock_guard lock(mutex_);
    const bool snapshot_wanted = Clock::now() < snapshot_wanted_until_;
    encode_wanted = overlay_viewers_ > 0 || snapshot_wanted;
    distance_png_wanted = distance_png_wanted_;
    // The plain overlay stream at most at streams.overlay.max_fps (a snapshot takes any frame).
    overlay_stream_due =
        snapshot_wanted || overlay_pace_.Due(Clock::now(), settings_now.streams.overlay.max_fps);
  }
  const bool overlay_products_wanted = products_.AnyOf(ProductKind::kOverlayVideo);
  if (!got) {
    // Keep telling viewers, so a frozen picture is never mistaken for live, and a failing stage
    // is seen on the video and not only in the status.
    RefreshWhileWaiting(state, encode_wanted, settings_now);
    return;
  }
  MatchedFrame& current = state.current;
  DepthFrame& depth = state.depth;
  state.have_frame = true;
  // A new frame is measured and shown with the settings it was stamped with at capture.
  const PipelineSettings& frame_settings = current.parts->settings;
  std::shared_ptr<DistanceImage> distance;
  state.measured = Guarded(Stage::kDepth, [&] {
    // The overlay is rendered only for viewers or a snapshot; the distances always.
    processor_->ComputeDepth(current, frame_settings.overlay, frame_settings.nearest_surface, depth,
                             encode_wanted || overlay_products_wanted);
    distance = Reuse(spare_distance_);
    depth::DistanceToMillimetres16(depth.distances.distance_mm, distance->millimetres);
    distance->frame_sequence = current.sequence;
    distance->settings_revision = current.parts->settings_revision;
    distance->capture_unix_us = current.capture_unix_us;
    distance->capture_time = current.capture_time;
    distance->measurement = MeasurementOf(current, &depth, distance->millimetres.size());
  });
  if (!state.measured) {
    if (encode_wanted) PublishUnmeasured(current);
    std::string banner = StalenessBanner(current, frame_settings.staleness, Clock::now());
    if (banner.empty()) banner = StageErrorBanner(Clock::now());
    PublishVideoProducts(current, nullptr, banner, frame_settings);
    state.last_refresh = Clock::now();
    return;
  }

  const auto encode_start = Clock::now();
  const std::string banner =
      BannerFor(current, depth.joints_outside_limits, frame_settings.staleness, encode_start);
  if (distance_png_wanted) PublishDistancePng(*distance);
  if (encode_wanted && overlay_stream_due &&
      PublishOverlay(depth.overlay_bgr, current, &depth, banner)) {
    std::lock_guard lock(mutex_);
    overlay_pace_.Published(Clock::now(), settings_now.streams.overlay.max_fps);
  }
  PublishVideoProducts(current, &depth, banner, frame_settings);
  PublishCloudProducts(current, depth, frame_settings);
  const auto done = Clock::now();
  state.last_refresh = done;
  RecordFrame(current, depth, std::move(distance), encode_start, done,
              encode_wanted || distance_png_wanted);
  // Telemetry subscribers get this frame's numbers (from Snapshot) as soon as they are in.
  if (products_.AnyOf(ProductKind::kTelemetry)) NotifyPublished();
}

void Pipeline::RecordFrame(const MatchedFrame& current, const DepthFrame& depth,
                           std::shared_ptr<DistanceImage> distance,
                           sources::SteadyTime encode_start, sources::SteadyTime done,
                           bool encoded) {
  std::lock_guard lock(mutex_);
  spare_distance_ = std::exchange(latest_distance_, std::move(distance));
  stats_.has_frame = true;
  stats_.frame_sequence = current.sequence;
  stats_.settings_revision = current.parts->settings_revision;
  stats_.matcher_name = current.parts->matcher->name();
  stats_.capture_unix_us = current.capture_unix_us;
  last_capture_time_ = current.capture_time;
  stats_.stage_times = current.stage_times;
  stats_.stage_times.insert(stats_.stage_times.end(), depth.stage_times.begin(),
                            depth.stage_times.end());
  if (encoded) stats_.stage_times.push_back({"encode", MsBetween(encode_start, done)});
  stats_.joints = current.joints;
  stats_.arm_offset_ms =
      current.joints ? std::abs(MsBetween(current.joints->sample_time, current.capture_time)) : -1;
  stats_.joints_outside_limits = depth.joints_outside_limits;
  stats_.base_from_tool = depth.base_from_tool;
  stats_.arm_chain =
      current.joints ? std::optional(processor_->arm().BaseFromChainFrames(current.joints->q_rad))
                     : std::nullopt;
  stats_.base_from_camera = processor_->base_from_camera();
  stats_.rectified = current.parts->rectifier->geometry();
  stats_.nearest_surface_mm = current.joints ? depth.nearest.distance_mm : std::nullopt;
  stats_.nearest_surface_pixel = current.joints ? depth.nearest.pixel : std::nullopt;
  stats_.nearest_surface_in_camera_mm =
      current.joints ? depth.nearest_point_in_camera_mm : std::nullopt;
  stats_.valid_pixel_fraction = depth.nearest.valid_fraction;
  frame_times_.push_back(done);
  while (!frame_times_.empty() && done - frame_times_.front() > kFpsWindow)
    frame_times_.pop_front();
  const double latency = MsBetween(current.capture_time, done);
  latencies_ms_.push_back(latency);
  if (latencies_ms_.size() > kLatencyWindow) latencies_ms_.pop_front();
  stats_.latency_last_ms = latency;
  std::vector<double> window(latencies_ms_.begin(), latencies_ms_.end());
  stats_.latency_p50_ms = Percentile(window, 50);
  stats_.latency_p95_ms = Percentile(window, 95);
}

}  // namespace rovdepth::pipeline
