#include "sources/gige_stereo.h"

#include <arpa/inet.h>
#include <arv.h>

#include <algorithm>
#include <array>
#include <cassert>
#include <cmath>
#include <cstdio>
#include <deque>
#include <sstream>
#include <vector>

#include <opencv2/imgproc.hpp>

#include "base/log.h"
#include "sources/option_checks.h"

namespace rovdepth::sources {

using namespace std::chrono_literals;
using Clock = std::chrono::steady_clock;

std::string_view Name(GigeTrigger trigger) {
  switch (trigger) {
    case GigeTrigger::kFreeRun:
      return "free_run";
    case GigeTrigger::kSoftware:
      return "software";
    case GigeTrigger::kLine:
      return "line";
  }
  return "free_run";
}

std::optional<GigeTrigger> GigeTriggerFromName(std::string_view name) {
  for (GigeTrigger trigger : {GigeTrigger::kFreeRun, GigeTrigger::kSoftware, GigeTrigger::kLine})
    if (Name(trigger) == name) return trigger;
  return std::nullopt;
}

namespace {

constexpr std::array<const char*, 6> kPixelFormats = {"Mono8",    "BayerRG8", "BayerGR8",
                                                      "BayerGB8", "BayerBG8", "RGB8"};

bool IsIpv4Address(const std::string& text) {
  in_addr address{};
  return inet_pton(AF_INET, text.c_str(), &address) == 1;
}

std::string Message(GError* error) {
  std::string text = error ? error->message : "unknown error";
  return text;
}

// Takes a GError out of a call: its message (and frees it), or "" when none.
class ErrorSlot {
 public:
  ~ErrorSlot() { Clear(); }
  GError** out() {
    Clear();
    return &error_;
  }
  bool failed() const { return error_ != nullptr; }
  std::string message() const { return Message(error_); }
  void Clear() {
    if (error_) g_error_free(error_);
    error_ = nullptr;
  }

 private:
  GError* error_ = nullptr;
};

// Aravis's device list is one per process and its discovery is not documented as thread-safe:
// the openers (one per camera, on their own threads) take turns.
std::mutex& DiscoveryMutex() {
  static std::mutex mutex;
  return mutex;
}

// Wakes the worker: a stream's thread when a buffer is done, a camera's heartbeat thread when
// its control is lost, an opener when it finishes, Stop(). Shared with those threads, so it
// lives as long as the longest of them.
struct Wakeup {
  std::mutex mutex;
  std::condition_variable condition;
  uint64_t events = 0;
  std::array<std::atomic<bool>, 2> control_lost{};
  void Notify() {
    {
      std::lock_guard lock(mutex);
      ++events;
    }
    condition.notify_all();
  }
};

struct ControlLostToken {
  std::shared_ptr<Wakeup> wakeup;
  int side;
};

void OnBufferDone(void* user_data, ArvStreamCallbackType type, ArvBuffer*) {
  if (type == ARV_STREAM_CALLBACK_TYPE_BUFFER_DONE)
    static_cast<std::shared_ptr<Wakeup>*>(user_data)->get()->Notify();
}
void DeleteWakeupCopy(void* user_data) { delete static_cast<std::shared_ptr<Wakeup>*>(user_data); }
void OnControlLost(ArvDevice*, void* user_data) {
  auto* token = static_cast<ControlLostToken*>(user_data);
  token->wakeup->control_lost[token->side] = true;
  token->wakeup->Notify();
}
void DeleteControlLostToken(void* user_data, GClosure*) {
  delete static_cast<ControlLostToken*>(user_data);
}

// The instants at which both cameras are triggered in software: multiples of the period after an
// epoch, so the two cameras' trigger threads fire together without talking to each other.
class TriggerSchedule {
 public:
  void Set(double fps, SteadyTime epoch) {
    std::lock_guard lock(mutex_);
    period_ = std::chrono::duration_cast<Clock::duration>(std::chrono::duration<double>(1.0 / fps));
    epoch_ = epoch;
  }
  // The first trigger instant after `after`.
  SteadyTime Next(SteadyTime after) const {
    std::lock_guard lock(mutex_);
    if (after < epoch_) return epoch_;
    return epoch_ + ((after - epoch_) / period_ + 1) * period_;
  }

 private:
  mutable std::mutex mutex_;
  Clock::duration period_ = std::chrono::milliseconds(33);
  SteadyTime epoch_{};
};

}  // namespace

// The controls wanted (SetControls) and what each camera reported after taking them. Shared
// with the cameras' command threads, which may outlive the source by one blocked call.
namespace gige_detail {
struct ControlBoard {
  std::mutex mutex;
  GigeControls wanted;
  uint64_t generation = 1;
  std::array<GigeReadback, 2> readback{};
};
}  // namespace gige_detail

namespace {

using gige_detail::ControlBoard;

std::pair<GigeControls, uint64_t> Wanted(ControlBoard& board) {
  std::lock_guard lock(board.mutex);
  return {board.wanted, board.generation};
}

// Sends exposure, gain and (unless an external line sets the pace) frame rate to one camera and
// reads back what it took; `problems` names what it refused.
GigeReadback ApplyControls(ArvCamera* camera, const GigeControls& wanted, GigeTrigger trigger,
                           std::string& problems) {
  ErrorSlot failure;
  arv_camera_set_exposure_time(camera, wanted.exposure_us, failure.out());
  if (failure.failed()) problems += " exposure: " + failure.message() + ";";
  arv_camera_set_gain(camera, wanted.gain, failure.out());
  if (failure.failed()) problems += " gain: " + failure.message() + ";";
  if (trigger != GigeTrigger::kLine) {
    arv_camera_set_frame_rate(camera, wanted.fps, failure.out());
    if (failure.failed()) problems += " frame rate: " + failure.message() + ";";
  }
  GigeReadback read;
  read.valid = true;
  read.exposure_us = arv_camera_get_exposure_time(camera, failure.out());
  read.gain = arv_camera_get_gain(camera, failure.out());
  read.fps = arv_camera_get_frame_rate(camera, failure.out());
  return read;
}

// Everything said to one open camera once it is configured: new controls, and the software
// triggers. On a thread of its own, since a camera that is gone makes each command wait for its
// retries (seconds), which must hold up neither the worker nor the other camera. ArvCamera is
// not thread-safe: whoever talks to the camera holds camera_mutex. Stopped by a flag; the thread
// keeps its own reference to the camera.
struct CameraCommands {
  std::atomic<bool> stop{false};
  std::mutex camera_mutex;
  std::mutex wake_mutex;
  std::condition_variable wake;
  bool exited = false;  // the thread has let go of the camera (under wake_mutex)
  void Stop() {
    {
      std::lock_guard lock(wake_mutex);
      stop = true;
    }
    wake.notify_all();
  }
  bool WaitExited(std::chrono::milliseconds timeout) {
    std::unique_lock lock(wake_mutex);
    return wake.wait_for(lock, timeout, [this] { return exited; });
  }
};

void RunCameraCommands(const std::shared_ptr<CameraCommands>& commands, ArvCamera* camera,
                       const std::shared_ptr<ControlBoard>& board, int side, GigeTrigger trigger,
                       const std::shared_ptr<const TriggerSchedule>& schedule,
                       uint64_t applied_generation, const std::string& label) {
  constexpr auto kControlPoll = std::chrono::milliseconds(20);
  const bool software = trigger == GigeTrigger::kSoftware;
  SteadyTime due = software ? schedule->Next(Clock::now()) : SteadyTime::max();
  while (!commands->stop) {
    {
      std::unique_lock lock(commands->wake_mutex);
      if (commands->wake.wait_until(lock, std::min(due, Clock::now() + kControlPoll),
                                    [&] { return commands->stop.load(); }))
        break;
    }
    const auto [wanted, generation] = Wanted(*board);
    if (generation != applied_generation) {
      std::string problems;
      GigeReadback read;
      {
        std::lock_guard lock(commands->camera_mutex);
        read = ApplyControls(camera, wanted, trigger, problems);
      }
      if (!problems.empty()) log::Warning("gige", label, ": controls refused:", problems);
      std::lock_guard lock(board->mutex);
      board->readback[side] = read;
      applied_generation = generation;
    }
    if (software && Clock::now() >= due) {
      {
        std::lock_guard lock(commands->camera_mutex);
        ErrorSlot ignored;
        arv_camera_software_trigger(camera, ignored.out());
      }
      due = schedule->Next(std::max(due, Clock::now()));
    }
  }
  g_object_unref(camera);
  {
    std::lock_guard lock(commands->wake_mutex);
    commands->exited = true;
  }
  commands->wake.notify_all();
}

// A camera and its stream, released on another thread when it may block (a camera that is gone
// answers nothing, and Aravis waits for its replies).
struct Link {
  ArvCamera* camera = nullptr;
  ArvStream* stream = nullptr;
  std::shared_ptr<CameraCommands> commands;  // while open
  void ReleaseNow() {
    if (commands) commands->Stop();
    std::unique_lock<std::mutex> lock;
    if (commands) lock = std::unique_lock(commands->camera_mutex);
    if (stream) g_object_unref(stream);
    if (camera) g_object_unref(camera);
    stream = nullptr;
    camera = nullptr;
    if (lock.owns_lock()) lock.unlock();
    commands.reset();
  }
  void ReleaseInBackground() {
    if (commands) commands->Stop();
    if (camera || stream) std::thread([link = *this]() mutable { link.ReleaseNow(); }).detach();
    stream = nullptr;
    camera = nullptr;
    commands.reset();
  }
};

// One search for a camera, on a thread of its own (a discovery takes a second, an address that
// does not answer 2.5 s): the worker stays free to stop. If the worker has gone when it finishes,
// it closes what it opened.
struct OpenAttempt {
  std::mutex mutex;
  bool done = false, abandoned = false;
  ArvCamera* camera = nullptr;
  std::string device_id, address, error;
};

void RunOpenAttempt(const std::shared_ptr<OpenAttempt>& attempt, const std::string& selector,
                    const std::shared_ptr<Wakeup>& wakeup) {
  std::string device_id, address, error;
  ArvCamera* camera = nullptr;
  {
    std::lock_guard discovery(DiscoveryMutex());
    ErrorSlot failure;
    if (IsIpv4Address(selector)) {
      // Aravis asks the address itself: no discovery needed.
      camera = arv_camera_new(selector.c_str(), failure.out());
      if (camera) {
        address = selector;
        ErrorSlot ignored;
        const char* id = arv_camera_get_device_id(camera, ignored.out());
        const char* vendor = arv_camera_get_vendor_name(camera, ignored.out());
        device_id = std::string(vendor ? vendor : "") + (vendor ? "-" : "") + (id ? id : "");
      } else {
        error = selector + ": no GigE camera answers at this address (" + failure.message() + ")";
      }
    } else {
      arv_update_device_list();
      const unsigned count = arv_get_n_devices();
      std::string seen;
      for (unsigned i = 0; i < count; ++i) {
        const char* id = arv_get_device_id(i);
        const char* serial = arv_get_device_serial_nbr(i);
        const char* where = arv_get_device_address(i);
        if (id) seen += std::string(seen.empty() ? "" : ", ") + id;
        if ((id && selector == id) || (serial && selector == serial)) {
          device_id = id ? id : selector;
          address = where ? where : "";
          break;
        }
      }
      if (device_id.empty()) {
        error = selector + ": not found (" +
                (count ? std::to_string(count) + " camera(s) seen: " + seen : "no camera seen") +
                ")";
      } else {
        camera = arv_camera_new(device_id.c_str(), failure.out());
        if (!camera) error = device_id + ": found but cannot be opened: " + failure.message();
      }
    }
  }
  std::lock_guard lock(attempt->mutex);
  if (attempt->abandoned) {
    if (camera) g_object_unref(camera);
    return;
  }
  attempt->done = true;
  attempt->camera = camera;
  attempt->device_id = device_id;
  attempt->address = address;
  attempt->error = error;
  wakeup->Notify();
}

// Device timestamps into the steady clock, per camera. A frame's host arrival (Aravis's system
// timestamp of the buffer, a wall-clock reading, moved into the steady clock) is its capture
// time plus exposure readout, transfer and scheduling delays; those vary, but the least of them
// over a window is near the fixed part. So: offset = min over the last kWindow frames of
// (arrival − device time), and mapped = device time + offset. The device's clock keeps the
// frames' true spacing; the minimum follows drift between the clocks (the window is ~2 s at
// 30 fps). A camera that reopens (its clock may restart) starts a new window, and so does a
// mapping that would put a frame in the future or more than a second in the past.
class ClockMapping {
 public:
  static constexpr size_t kWindow = 64;
  void Reset() { offsets_.clear(); }
  // Returns the frame's steady time [ns since the steady epoch].
  int64_t Map(int64_t device_ns, int64_t arrival_ns) {
    if (device_ns == 0) return arrival_ns;  // a camera without timestamps
    const int64_t offset = arrival_ns - device_ns;
    offsets_.push_back(offset);
    if (offsets_.size() > kWindow) offsets_.pop_front();
    int64_t mapped = device_ns + *std::min_element(offsets_.begin(), offsets_.end());
    if (mapped > arrival_ns || arrival_ns - mapped > 1'000'000'000) {
      offsets_.assign(1, offset);
      mapped = arrival_ns;
    }
    return mapped;
  }

 private:
  std::deque<int64_t> offsets_;
};

int64_t SteadyNs(SteadyTime time) {
  return std::chrono::duration_cast<std::chrono::nanoseconds>(time.time_since_epoch()).count();
}

// Converts one buffer's image; "" or why it cannot be used.
std::string Convert(ArvBuffer* buffer, cv::Mat& out) {
  size_t size = 0;
  const void* data = arv_buffer_get_image_data(buffer, &size);
  const int width = arv_buffer_get_image_width(buffer);
  const int height = arv_buffer_get_image_height(buffer);
  const ArvPixelFormat format = arv_buffer_get_image_pixel_format(buffer);
  const auto wrap = [&](int type, size_t bytes_per_pixel) -> std::optional<cv::Mat> {
    if (!data || width <= 0 || height <= 0 ||
        size < static_cast<size_t>(width) * height * bytes_per_pixel)
      return std::nullopt;
    return cv::Mat(height, width, type, const_cast<void*>(data));
  };
  // OpenCV names a Bayer pattern by the second row's second and third pixels, GenICam by the
  // first row's first two: GenICam RG is OpenCV's BG, and so on.
  int bayer_code = -1;
  switch (format) {
    case ARV_PIXEL_FORMAT_MONO_8: {
      auto image = wrap(CV_8UC1, 1);
      if (!image) break;
      image->copyTo(out);
      return "";
    }
    case ARV_PIXEL_FORMAT_RGB_8_PACKED: {
      auto image = wrap(CV_8UC3, 3);
      if (!image) break;
      cv::cvtColor(*image, out, cv::COLOR_RGB2BGR);
      return "";
    }
    case ARV_PIXEL_FORMAT_BAYER_RG_8:
      bayer_code = cv::COLOR_BayerBG2BGR;
      break;
    case ARV_PIXEL_FORMAT_BAYER_GR_8:
      bayer_code = cv::COLOR_BayerGB2BGR;
      break;
    case ARV_PIXEL_FORMAT_BAYER_GB_8:
      bayer_code = cv::COLOR_BayerGR2BGR;
      break;
    case ARV_PIXEL_FORMAT_BAYER_BG_8:
      bayer_code = cv::COLOR_BayerRG2BGR;
      break;
    default: {
      char hex[16];
      std::snprintf(hex, sizeof hex, "0x%08x", static_cast<unsigned>(format));
      return std::string("pixel format ") + hex +
             " is not one of Mono8, Bayer??8, RGB8 (the camera did not take the configured one)";
    }
  }
  if (bayer_code >= 0) {
    if (auto image = wrap(CV_8UC1, 1)) {
      cv::cvtColor(*image, out, bayer_code);
      return "";
    }
  }
  return "a buffer of " + std::to_string(size) + " bytes is too small for " +
         std::to_string(width) + "x" + std::to_string(height);
}

// Which of two camera states describes the pair: a missing camera over a silent one over a
// failing one over one still starting.
int Severity(HealthState state) {
  switch (state) {
    case HealthState::kNoDevice:
      return 5;
    case HealthState::kTimedOut:
      return 4;
    case HealthState::kBusError:
      return 3;
    case HealthState::kStarting:
      return 2;
    case HealthState::kStopped:
      return 1;
    case HealthState::kOk:
      break;
  }
  return 0;
}

std::string FormatSeconds(double seconds) {
  char text[32];
  std::snprintf(text, sizeof text, "%.1f s", seconds);
  return text;
}

}  // namespace

std::optional<std::string> GigeOptions::Check() const {
  if (left_camera.empty()) return "left_camera is empty: expected a device id, serial or address";
  if (right_camera.empty()) return "right_camera is empty: expected a device id, serial or address";
  if (left_camera == right_camera)
    return "left_camera and right_camera are both \"" + left_camera + "\": expected two cameras";
  if (std::find(kPixelFormats.begin(), kPixelFormats.end(), pixel_format) == kPixelFormats.end())
    return "pixel_format = \"" + pixel_format +
           "\" is not one of Mono8, BayerRG8, BayerGR8, BayerGB8, BayerBG8, RGB8";
  if (auto why = WhyOutside("width_px", width_px, 16, 8192, " px")) return why;
  if (auto why = WhyOutside("height_px", height_px, 16, 8192, " px")) return why;
  if (auto why = WhyOutside("offset_x_px", offset_x_px, 0, 8192, " px")) return why;
  if (auto why = WhyOutside("offset_y_px", offset_y_px, 0, 8192, " px")) return why;
  if (auto why = WhyOutside("exposure_us", exposure_us, 1.0, 10'000'000.0, " us")) return why;
  if (auto why = WhyOutside("gain", gain, 0.0, 1000.0, "")) return why;
  if (auto why = WhyOutside("fps", fps, 0.0, 200.0, " Hz", true)) return why;
  if (trigger == GigeTrigger::kLine && trigger_line.empty())
    return "trigger_line is empty: trigger \"line\" needs the camera's line (\"Line1\")";
  if (auto why = WhyOutside("pairing_tolerance_ms", pairing_tolerance_ms, 0.0, 1000.0, " ms", true))
    return why;
  if (auto why = WhyOutside("frame_timeout_ms", frame_timeout_ms, 50, 60000, " ms")) return why;
  if (auto why = WhyOutside("reconnect_interval_ms", reconnect_interval_ms, 50, 60000, " ms"))
    return why;
  return std::nullopt;
}

int GigeStereoSource::PairDecision(double left_s, double right_s, double tolerance_s) {
  if (std::abs(left_s - right_s) <= tolerance_s) return 0;
  // The older frame can no longer find a partner: the other camera's later frames are later still.
  return left_s < right_s ? -1 : 1;
}

// ---------------------------------------------------------------------------------------------
// The worker's state: both cameras, their frames waiting for a partner, spare images.

struct GigeStereoSource::Worker {
  struct Pending {
    cv::Mat image;
    int64_t mapped_ns = 0;
  };
  struct Camera {
    int side = 0;
    std::string role, selector;  // "left", the configured selector
    std::string device_id, address;
    Link link;
    std::shared_ptr<OpenAttempt> attempt;
    SteadyTime next_attempt{};
    bool open = false;
    gulong control_lost_handler = 0;
    SteadyTime opened_at{}, last_frame{};
    bool framed = false;  // a frame since it opened
    ClockMapping clock;
    std::deque<Pending> queue;
    // Health.
    HealthState state = HealthState::kStarting;
    std::string problem;  // why not ok, naming the camera
    uint64_t frames = 0, failed_buffers = 0, failed_in_a_row = 0;
    uint64_t resent_total = 0, missing_total = 0;  // of closed streams, plus the open one's
    uint64_t resent_open = 0, missing_open = 0;
    std::deque<std::pair<SteadyTime, size_t>> recent;  // arrivals and bytes of the last second

    std::string Label() const {
      const std::string who = device_id.empty() ? selector : device_id;
      return address.empty() || address == who ? who : who + " at " + address;
    }
  };

  std::shared_ptr<Wakeup> wakeup = std::make_shared<Wakeup>();
  std::array<Camera, 2> cameras;
  std::vector<cv::Mat> spare;  // images to reuse
  std::shared_ptr<TriggerSchedule> schedule = std::make_shared<TriggerSchedule>();
  double scheduled_fps = 0;
  uint64_t pairs = 0, unpaired = 0;

  cv::Mat TakeSpare() {
    while (!spare.empty()) {
      cv::Mat image = std::move(spare.back());
      spare.pop_back();
      // An image still shared with someone (a caller keeping the frame it was given) is theirs.
      if (image.u && image.u->refcount == 1) return image;
    }
    return {};
  }
  void GiveBack(cv::Mat image) {
    if (spare.size() < 16) spare.push_back(std::move(image));
  }
};

GigeStereoSource::GigeStereoSource(const camera::StereoRig& rig, GigeOptions options)
    : rig_(rig), options_(std::move(options)) {
  assert(!options_.Check());
  controls_ = std::make_shared<gige_detail::ControlBoard>();
  controls_->wanted = {options_.exposure_us, options_.gain, options_.fps};
}

GigeStereoSource::~GigeStereoSource() { Stop(); }

std::string GigeStereoSource::name() const {
  return "GigE " + options_.left_camera + " + " + options_.right_camera;
}

void GigeStereoSource::Start() {
  if (thread_.joinable()) return;
  stop_.Reset();
  board_.Set(HealthState::kStarting,
             "looking for " + options_.left_camera + " and " + options_.right_camera, Clock::now());
  thread_ = std::thread([this] { Run(); });
}

void GigeStereoSource::Stop() {
  if (!thread_.joinable()) return;
  stop_.Request();
  thread_.join();
  board_.Set(HealthState::kStopped, "", Clock::now());
}

void GigeStereoSource::SetControls(const GigeControls& controls) {
  std::lock_guard lock(controls_->mutex);
  if (controls == controls_->wanted) return;
  controls_->wanted = controls;
  ++controls_->generation;
}

GigeControls GigeStereoSource::controls() const {
  std::lock_guard lock(controls_->mutex);
  return controls_->wanted;
}

GigeReadback GigeStereoSource::readback(int side) const {
  assert(side == 0 || side == 1);
  std::lock_guard lock(controls_->mutex);
  return controls_->readback[side];
}

GigePairingStats GigeStereoSource::pairing_stats() const {
  std::lock_guard lock(stats_mutex_);
  return pairing_stats_;
}

bool GigeStereoSource::Grab(StereoFrame& frame, SteadyTime deadline) {
  std::unique_lock lock(pair_mutex_);
  if (!pair_ready_.wait_until(lock, deadline, [&] { return pair_sequence_ > grabbed_sequence_; }))
    return false;
  grabbed_sequence_ = pair_sequence_;
  // Swapped: the caller's previous images become the worker's to fill (if nobody else holds them).
  std::swap(frame.left, pair_.left);
  std::swap(frame.right, pair_.right);
  frame.sequence = pair_.sequence;
  frame.capture_time = pair_.capture_time;
  frame.capture_unix_us = pair_.capture_unix_us;
  return true;
}

void GigeStereoSource::Run() {
  Worker worker;
  worker.cameras[0].side = 0;
  worker.cameras[0].role = "left";
  worker.cameras[0].selector = options_.left_camera;
  worker.cameras[1].side = 1;
  worker.cameras[1].role = "right";
  worker.cameras[1].selector = options_.right_camera;
  const auto frame_timeout = std::chrono::milliseconds(options_.frame_timeout_ms);
  const auto reconnect_interval = std::chrono::milliseconds(options_.reconnect_interval_ms);
  const int64_t tolerance_ns = std::llround(options_.pairing_tolerance_ms * 1e6);
  const auto close_camera = [&](Worker::Camera& camera, HealthState state, std::string problem) {
    if (camera.open) {
      log::Warning("gige", problem, "; looking for it every ", options_.reconnect_interval_ms,
                   " ms");
    }
    // A later control-lost of this camera must not close the one opened after it.
    if (camera.link.camera && camera.control_lost_handler)
      g_signal_handler_disconnect(arv_camera_get_device(camera.link.camera),
                                  camera.control_lost_handler);
    camera.control_lost_handler = 0;
    camera.resent_total += camera.resent_open;
    camera.missing_total += camera.missing_open;
    camera.resent_open = camera.missing_open = 0;
    camera.link.ReleaseInBackground();
    camera.open = false;
    camera.framed = false;
    camera.state = state;
    camera.problem = std::move(problem);
    camera.recent.clear();
    for (auto& pending : camera.queue) {
      ++worker.unpaired;
      worker.GiveBack(std::move(pending.image));
    }
    camera.queue.clear();
    camera.clock.Reset();
    camera.next_attempt = Clock::now() + reconnect_interval;
    worker.wakeup->control_lost[camera.side] = false;
  };

  // Configures a just-opened camera and starts its stream; "" or why it failed.
  const auto configure = [&](Worker::Camera& camera) -> std::string {
    ArvCamera* device = camera.link.camera;
    ErrorSlot failure;
    arv_camera_stop_acquisition(device, failure.out());  // a previous client may have left it on
    arv_camera_set_pixel_format_from_string(device, options_.pixel_format.c_str(), failure.out());
    if (failure.failed()) return "pixel format " + options_.pixel_format + ": " + failure.message();
    arv_camera_set_region(device, options_.offset_x_px, options_.offset_y_px, options_.width_px,
                          options_.height_px, failure.out());
    if (failure.failed()) return "region: " + failure.message();
    int x = 0, y = 0, width = 0, height = 0;
    arv_camera_get_region(device, &x, &y, &width, &height, failure.out());
    if (width != options_.width_px || height != options_.height_px)
      return "took a region of " + std::to_string(width) + "x" + std::to_string(height) +
             " for the configured " + std::to_string(options_.width_px) + "x" +
             std::to_string(options_.height_px);
    switch (options_.trigger) {
      case GigeTrigger::kFreeRun:
        arv_camera_clear_triggers(device, failure.out());
        break;
      case GigeTrigger::kSoftware:
        arv_camera_set_trigger(device, "Software", failure.out());
        break;
      case GigeTrigger::kLine:
        arv_camera_set_trigger(device, options_.trigger_line.c_str(), failure.out());
        break;
    }
    if (failure.failed())
      return "trigger " + std::string(Name(options_.trigger)) + ": " + failure.message();
    // The controls now (later ones come through the camera's command thread).
    const auto [wanted, generation] = Wanted(*controls_);
    std::string problems;
    const GigeReadback read = ApplyControls(device, wanted, options_.trigger, problems);
    if (!problems.empty())
      log::Warning("gige", camera.role, " camera ", camera.Label(),
                   ": controls refused:", problems);
    {
      std::lock_guard lock(controls_->mutex);
      controls_->readback[camera.side] = read;
    }
    if (arv_camera_is_gv_device(device))
      arv_camera_gv_set_stream_options(device, ARV_GV_STREAM_OPTION_PACKET_SOCKET_DISABLED);
    ArvStream* stream = arv_camera_create_stream_full(device, OnBufferDone,
                                                      new std::shared_ptr<Wakeup>(worker.wakeup),
                                                      DeleteWakeupCopy, failure.out());
    if (!stream) return "no stream: " + failure.message();
    camera.link.stream = stream;
    if (ARV_IS_GV_STREAM(stream))
      g_object_set(stream, "socket-buffer", ARV_GV_STREAM_SOCKET_BUFFER_AUTO, nullptr);
    const unsigned payload = arv_camera_get_payload(device, failure.out());
    if (failure.failed() || payload == 0) return "payload size: " + failure.message();
    for (int i = 0; i < 8; ++i) arv_stream_push_buffer(stream, arv_buffer_new(payload, nullptr));
    ArvDevice* arv_device = arv_camera_get_device(device);
    camera.control_lost_handler = g_signal_connect_data(
        arv_device, "control-lost", G_CALLBACK(OnControlLost),
        new ControlLostToken{worker.wakeup, camera.side}, DeleteControlLostToken, GConnectFlags(0));
    arv_camera_start_acquisition(device, failure.out());
    if (failure.failed()) return "acquisition start: " + failure.message();
    camera.link.commands = std::make_shared<CameraCommands>();
    g_object_ref(device);
    std::thread(RunCameraCommands, camera.link.commands, device, controls_, camera.side,
                options_.trigger, std::shared_ptr<const TriggerSchedule>(worker.schedule),
                generation, camera.role + " camera " + camera.Label())
        .detach();
    return "";
  };

  const auto emit_pair = [&](Worker::Pending& left, Worker::Pending& right) {
    ++worker.pairs;
    const int64_t mean_ns = left.mapped_ns + (right.mapped_ns - left.mapped_ns) / 2;
    const SteadyTime capture{std::chrono::nanoseconds(mean_ns)};
    const auto unix_now = std::chrono::system_clock::now();
    const int64_t unix_us =
        std::chrono::duration_cast<std::chrono::microseconds>(
            (unix_now - std::chrono::system_clock::time_point{}) - (Clock::now() - capture))
            .count();
    {
      std::lock_guard lock(pair_mutex_);
      std::swap(pair_.left, left.image);
      std::swap(pair_.right, right.image);
      pair_.sequence = ++pair_sequence_;
      pair_.capture_time = capture;
      pair_.capture_unix_us = unix_us;
    }
    pair_ready_.notify_all();
    {
      std::lock_guard lock(stats_mutex_);
      pairing_stats_.pairs = worker.pairs;
      pairing_stats_.last_skew_ms = std::abs(left.mapped_ns - right.mapped_ns) * 1e-6;
    }
    worker.GiveBack(std::move(left.image));
    worker.GiveBack(std::move(right.image));
  };

  const auto pair_up = [&] {
    auto& left = worker.cameras[0].queue;
    auto& right = worker.cameras[1].queue;
    while (!left.empty() && !right.empty()) {
      const int decision = PairDecision(left.front().mapped_ns * 1e-9,
                                        right.front().mapped_ns * 1e-9, tolerance_ns * 1e-9);
      if (decision == 0) {
        emit_pair(left.front(), right.front());
        left.pop_front();
        right.pop_front();
      } else {
        auto& older = decision < 0 ? left : right;
        ++worker.unpaired;
        worker.GiveBack(std::move(older.front().image));
        older.pop_front();
      }
    }
    // A camera alone (its partner lost) keeps only its newest few frames waiting.
    for (auto* queue : {&left, &right}) {
      while (queue->size() > 4) {
        ++worker.unpaired;
        worker.GiveBack(std::move(queue->front().image));
        queue->pop_front();
      }
    }
  };

  // Takes every finished buffer of one camera.
  const auto drain = [&](Worker::Camera& camera) {
    if (!camera.open) return;
    while (ArvBuffer* buffer = arv_stream_try_pop_buffer(camera.link.stream)) {
      const SteadyTime now = Clock::now();
      if (arv_buffer_get_status(buffer) != ARV_BUFFER_STATUS_SUCCESS) {
        ++camera.failed_buffers;
        ++camera.failed_in_a_row;
        arv_stream_push_buffer(camera.link.stream, buffer);
        continue;
      }
      Worker::Pending pending;
      pending.image = worker.TakeSpare();
      const std::string why = Convert(buffer, pending.image);
      if (!why.empty()) {
        ++camera.failed_buffers;
        ++camera.failed_in_a_row;
        camera.problem = camera.role + " camera " + camera.Label() + ": " + why;
        arv_stream_push_buffer(camera.link.stream, buffer);
        worker.GiveBack(std::move(pending.image));
        continue;
      }
      // Aravis stamps the buffer's arrival with the wall clock: moved into the steady clock.
      const int64_t system_ns = static_cast<int64_t>(arv_buffer_get_system_timestamp(buffer));
      const int64_t wall_now_ns = std::chrono::duration_cast<std::chrono::nanoseconds>(
                                      std::chrono::system_clock::now().time_since_epoch())
                                      .count();
      int64_t arrival_ns = SteadyNs(now);
      if (system_ns > 0 && system_ns <= wall_now_ns) arrival_ns -= wall_now_ns - system_ns;
      pending.mapped_ns =
          camera.clock.Map(static_cast<int64_t>(arv_buffer_get_timestamp(buffer)), arrival_ns);
      size_t bytes = 0;
      arv_buffer_get_data(buffer, &bytes);
      arv_stream_push_buffer(camera.link.stream, buffer);
      ++camera.frames;
      camera.failed_in_a_row = 0;
      camera.framed = true;
      camera.last_frame = now;
      camera.recent.emplace_back(now, bytes);
      camera.queue.push_back(std::move(pending));
    }
    guint64 resent = 0, missing = 0;
    if (ARV_IS_GV_STREAM(camera.link.stream))
      arv_gv_stream_get_statistics(ARV_GV_STREAM(camera.link.stream), &resent, &missing);
    camera.resent_open = resent;
    camera.missing_open = missing;
  };

  const auto report = [&](SteadyTime now) {
    std::vector<ChannelHealth> channels;
    std::map<std::string, uint64_t> counters;
    HealthState overall = HealthState::kOk;
    std::string reason;
    uint64_t bytes_per_second = 0;
    for (Worker::Camera& camera : worker.cameras) {
      while (!camera.recent.empty() && now - camera.recent.front().first > 1s)
        camera.recent.pop_front();
      ChannelHealth channel;
      channel.name = camera.role;
      size_t bytes = 0;
      for (const auto& [when, size] : camera.recent) bytes += size;
      bytes_per_second += bytes;
      if (camera.framed)
        channel.age_ms = std::chrono::duration<double, std::milli>(now - camera.last_frame).count();
      HealthState state = camera.state;
      if (camera.open && camera.framed && camera.failed_in_a_row >= 10) {
        state = HealthState::kBusError;
        camera.problem = camera.role + " camera " + camera.Label() + ": " +
                         std::to_string(camera.failed_in_a_row) + " failed buffers in a row";
      } else if (camera.open && camera.framed) {
        state = HealthState::kOk;
      }
      if (state == HealthState::kOk) {
        char rate[48];
        std::snprintf(rate, sizeof rate, ": %.1f frames/s",
                      static_cast<double>(camera.recent.size()));
        channel.ok = true;
        channel.detail = camera.Label() + rate;
      } else {
        channel.detail = camera.problem.empty()
                             ? camera.role + " camera " + camera.Label() + ": starting"
                             : camera.problem;
        // The worse of the two cameras' states is the source's; the reason names both if both fail.
        if (Severity(state) > Severity(overall)) overall = state;
        reason += (reason.empty() ? "" : "; ") + channel.detail;
      }
      channels.push_back(std::move(channel));
      counters[camera.role + " frames"] = camera.frames;
      counters[camera.role + " failed buffers"] = camera.failed_buffers;
      counters[camera.role + " resent packets"] = camera.resent_total + camera.resent_open;
      counters[camera.role + " missing packets"] = camera.missing_total + camera.missing_open;
    }
    counters["pairs"] = worker.pairs;
    counters["unpaired"] = worker.unpaired;
    counters["bytes/s"] = bytes_per_second;
    board_.Set(overall, reason, now);
    board_.SetChannels(std::move(channels));
    board_.SetCounters(std::move(counters));
  };

  uint64_t seen_events = 0;
  auto next_report = Clock::now();
  while (!stop_.requested()) {
    const SteadyTime now = Clock::now();
    for (Worker::Camera& camera : worker.cameras) {
      if (!camera.open) {
        if (camera.attempt) {
          std::unique_lock lock(camera.attempt->mutex);
          if (!camera.attempt->done) continue;
          auto attempt = std::move(camera.attempt);
          lock.unlock();
          camera.device_id = attempt->device_id;
          camera.address = attempt->address;
          if (!attempt->camera) {
            camera.state = HealthState::kNoDevice;
            camera.problem = camera.role + " camera " + attempt->error;
            camera.next_attempt = now + reconnect_interval;
            continue;
          }
          camera.link.camera = attempt->camera;
          const std::string why = configure(camera);
          if (!why.empty()) {
            camera.open = true;  // so that close_camera logs it
            close_camera(camera, HealthState::kNoDevice,
                         camera.role + " camera " + camera.Label() + ": " + why);
            continue;
          }
          camera.open = true;
          camera.opened_at = now;
          camera.state = HealthState::kStarting;
          camera.problem = camera.role + " camera " + camera.Label() + ": opened, no frame yet";
          log::Info("gige", camera.role, " camera ", camera.Label(), " open (",
                    options_.pixel_format, " ", options_.width_px, "x", options_.height_px, ", ",
                    Name(options_.trigger), ")");
        } else if (now >= camera.next_attempt) {
          camera.attempt = std::make_shared<OpenAttempt>();
          std::thread(RunOpenAttempt, camera.attempt, camera.selector, worker.wakeup).detach();
        }
        continue;
      }
      if (worker.wakeup->control_lost[camera.side]) {
        close_camera(
            camera, HealthState::kNoDevice,
            camera.role + " camera " + camera.Label() + ": control lost (gone from the network?)");
        continue;
      }
      drain(camera);
      const SteadyTime since = camera.framed ? camera.last_frame : camera.opened_at;
      if (now - since > frame_timeout) {
        const double silent_s = std::chrono::duration<double>(now - since).count();
        close_camera(camera, HealthState::kTimedOut,
                     camera.role + " camera " + camera.Label() + ": no frame for " +
                         FormatSeconds(silent_s));
        continue;
      }
    }
    pair_up();

    if (options_.trigger == GigeTrigger::kSoftware) {
      const double fps = controls().fps;
      if (fps != worker.scheduled_fps) {
        worker.schedule->Set(fps, now);
        worker.scheduled_fps = fps;
      }
    }
    if (now >= next_report) {
      report(now);
      next_report = now + 50ms;
    }

    // Sleep until a buffer, a lost camera or an opener wakes us, or the next report (which also
    // bounds how long Stop() waits).
    SteadyTime wake = next_report;
    std::unique_lock lock(worker.wakeup->mutex);
    worker.wakeup->condition.wait_until(
        lock, wake, [&] { return worker.wakeup->events != seen_events || stop_.requested(); });
    seen_events = worker.wakeup->events;
  }

  for (Worker::Camera& camera : worker.cameras) {
    if (camera.attempt) {
      std::lock_guard lock(camera.attempt->mutex);
      if (camera.attempt->done) {
        if (camera.attempt->camera) g_object_unref(camera.attempt->camera);
      } else {
        camera.attempt->abandoned = true;
      }
    }
    // A camera that sent a frame lately answers at once: stopped and released here, once its
    // command thread has let go of it, so that the camera's control is given back now (a
    // release left to a thread of its own could reach the next camera at that address). One
    // that went quiet, or whose command thread is stuck in a call, is left to a thread.
    if (camera.link.commands) camera.link.commands->Stop();
    if (camera.open && camera.framed &&
        Clock::now() - camera.last_frame < std::min(frame_timeout, 500ms) &&
        (!camera.link.commands || camera.link.commands->WaitExited(50ms))) {
      ErrorSlot ignored;
      if (camera.control_lost_handler)
        g_signal_handler_disconnect(arv_camera_get_device(camera.link.camera),
                                    camera.control_lost_handler);
      arv_camera_stop_acquisition(camera.link.camera, ignored.out());
      camera.link.ReleaseNow();
    }
    camera.link.ReleaseInBackground();
  }
}

}  // namespace rovdepth::sources
