#pragma once
// Two GigE Vision cameras through Aravis (libaravis 0.8) as one stereo source: the vehicle's pair
// of DFK 23G445, or two arv-fake-gv-camera-0.8 for tests. Aravis stays inside gige_stereo.cpp.
//
// One worker thread owns both cameras. It finds each by its selector (the search, which can
// wait seconds on the network, on a thread of its own), configures it (pixel format, region,
// exposure, gain, frame rate, trigger), streams with the packet socket disabled (as root,
// Aravis's packet-socket path receives nothing from a camera on loopback) and automatic socket
// buffers, converts each frame to OpenCV, pairs left and right by timestamp, and on any loss (no
// frame for frame_timeout_ms, the camera's control lost) closes that camera and looks for it
// again every reconnect_interval_ms. A camera that comes back delivers again with no restart of
// rovdepth. Once configured, each camera's later commands (controls, software triggers) go
// through a thread of that camera's, so a camera that is gone holds up neither the frames nor
// the other camera.

#include <atomic>
#include <condition_variable>
#include <cstdint>
#include <memory>
#include <mutex>
#include <optional>
#include <string>
#include <thread>

#include "camera/stereo_rig.h"
#include "sources/stereo_source.h"
#include "sources/stop_signal.h"

namespace rovdepth::sources {

namespace gige_detail {
struct ControlBoard;  // the controls wanted and read back, shared with the cameras' threads
}

enum class GigeTrigger {
  kFreeRun,   // each camera at its own frame rate (pairs within a frame period of each other)
  kSoftware,  // the worker triggers both cameras at fps (TriggerSoftware, one after the other)
  kLine,      // an external pulse on trigger_line reaches both cameras (fps is the pulse's)
};
std::string_view Name(GigeTrigger trigger);  // "free_run", "software", "line"
std::optional<GigeTrigger> GigeTriggerFromName(std::string_view name);

struct GigeOptions {
  // Which camera is which: its Aravis device id ("Aravis-Fake-ROVL", "The Imaging Source
  // Europe GmbH-12345678"), its serial number ("12345678") or its IPv4 address ("192.168.2.11").
  std::string left_camera;
  std::string right_camera;
  // Mono8, BayerRG8, BayerGR8, BayerGB8, BayerBG8 (debayered to BGR) or RGB8 (to BGR).
  std::string pixel_format = "Mono8";
  int width_px = 1280;  // region of interest; must equal the rig's image size
  int height_px = 960;
  int offset_x_px = 0;
  int offset_y_px = 0;
  double exposure_us = 10000;  // exposure time [µs]
  // Analog gain in the camera's own unit: dB where the camera has the SFNC feature Gain (the
  // DFK 23G445), raw counts where it has only GainRaw (the fake camera: 0..10).
  double gain = 0;
  double fps = 30;  // free run: the cameras' AcquisitionFrameRate; software: the trigger rate
  GigeTrigger trigger = GigeTrigger::kFreeRun;
  std::string trigger_line = "Line1";  // the camera's TriggerSource with trigger kLine
  // Left and right frames whose mapped capture times differ by at most this are a pair [ms].
  double pairing_tolerance_ms = 5;
  int frame_timeout_ms = 1000;       // a camera with no frame for this long is lost
  int reconnect_interval_ms = 1000;  // a lost or missing camera is looked for this often

  // Why these settings are unusable, naming the field, its value and what is allowed, or nullopt.
  // The ranges are shared/config.schema.json's (/$defs/source_gige).
  std::optional<std::string> Check() const;
  bool operator==(const GigeOptions&) const = default;
};

// The controls that change while the cameras run.
struct GigeControls {
  double exposure_us = 10000;
  double gain = 0;
  double fps = 30;
  bool operator==(const GigeControls&) const = default;
};

// What a camera reports for its controls, read back from its features after they were set.
struct GigeReadback {
  bool valid = false;  // false until the camera was open and read
  double exposure_us = 0, gain = 0, fps = 0;
};

// Latency/skew figures for tests and the bench.
struct GigePairingStats {
  uint64_t pairs = 0;
  double last_skew_ms = 0;  // |left - right| of the newest pair's mapped capture times
};

class GigeStereoSource final : public StereoSource {
 public:
  // Preconditions: options.Check() passed; options' width/height equal the rig's image size.
  GigeStereoSource(const camera::StereoRig& rig, GigeOptions options);
  ~GigeStereoSource() override;
  GigeStereoSource(const GigeStereoSource&) = delete;
  GigeStereoSource& operator=(const GigeStereoSource&) = delete;

  std::string name() const override;  // "GigE Aravis-Fake-ROVL + Aravis-Fake-ROVR"
  std::string type() const override { return "gige"; }
  const camera::StereoRig& rig() const override { return rig_; }
  // Returns at once; the worker opens the cameras.
  void Start() override;
  // Joins the worker promptly: a discovery or an open that is still waiting on the network is
  // left to finish on its own thread, which then closes what it opened.
  void Stop() override;
  SourceHealth health() const override { return board_.Get(); }
  // The next pair after the one returned last, or false at `deadline`. Frames: CV_8UC1 (Mono8)
  // or CV_8UC3 BGR, the options' size; capture_time is the mean of the pair's mapped times.
  bool Grab(StereoFrame& frame, SteadyTime deadline) override;

  // Sent to each open camera by its command thread within ~20 ms (and again whenever a camera
  // reopens). Thread-safe; returns at once. Precondition: in GigeOptions::Check()'s ranges.
  void SetControls(const GigeControls& controls);
  GigeControls controls() const;
  // What the camera (0 = left, 1 = right) reported after the newest controls were set.
  GigeReadback readback(int side) const;
  GigePairingStats pairing_stats() const;

  // The pairing rule on its own, for tests: which of two frames (by mapped capture time [s])
  // to drop, given the tolerance [s]: -1 the left, +1 the right, 0 none (they pair).
  static int PairDecision(double left_s, double right_s, double tolerance_s);

 private:
  struct Worker;  // Aravis state, the worker thread's only
  void Run();

  camera::StereoRig rig_;
  GigeOptions options_;
  HealthBoard board_;
  StopSignal stop_;
  std::thread thread_;

  std::shared_ptr<gige_detail::ControlBoard> controls_;
  mutable std::mutex stats_mutex_;
  GigePairingStats pairing_stats_;

  // Worker -> Grab: the newest pair (swapped, not copied, into the caller's frame).
  std::mutex pair_mutex_;
  std::condition_variable pair_ready_;
  StereoFrame pair_;
  uint64_t pair_sequence_ = 0;  // of the newest pair; 0 = none yet
  uint64_t grabbed_sequence_ = 0;
};

}  // namespace rovdepth::sources
