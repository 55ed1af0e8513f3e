#pragma once
// Builds the running parts of one rig from its configuration: stereo source, joint source,
// matcher, frame processor and pipeline. Shared by the server and the command-line tools so
// that they run exactly the same chain.

#include <functional>
#include <memory>
#include <mutex>
#include <string>
#include <variant>

#include "config/rovdepth_config.h"
#include "pipeline/frame_processor.h"
#include "pipeline/pipeline.h"
#include "sources/joint_source.h"
#include "sources/recording.h"
#include "sources/stereo_source.h"
#include "sources/synthetic_dive.h"
#include "stereo/matcher.h"

namespace rovdepth::app {

// The matcher `config` names, with its parameters. Cheap (measured: SGBM < 0.01 ms, ELAS about
// 0.3 ms with its pool's threads; their buffers come with the first frame), and it touches no
// process-wide state, so it may be built on any thread while another matcher runs.
std::unique_ptr<stereo::Matcher> MakeMatcher(const config::RovdepthConfig& config);

// The synthetic dive of `config` (renders once: a second or two). `progress` gets 0 .. 1.
// Returns nullptr and sets `error` when the config's arm/workspace cannot host the dive.
std::unique_ptr<sources::SyntheticDive> MakeSyntheticDive(
    const config::RovdepthConfig& config, std::string& error,
    const std::function<void(double)>& progress = {});

// The live controls of one source type (the registry's /source/... parameters of that type),
// bound to the source MakeStereoSource made. Rig::Apply uses them without knowing the type.
class CameraControls {
 public:
  virtual ~CameraControls() = default;
  // Whether `next` sets other controls than `running`.
  virtual bool Differ(const config::RovdepthConfig& running,
                      const config::RovdepthConfig& next) const = 0;
  // Sends next's controls to the source; returns the first frame sequence that has them all (0:
  // the next frame grabbed). Precondition: `next` passed validation.
  virtual uint64_t Apply(const config::RovdepthConfig& next) = 0;
  // Copies next's controls, and only those, into `running`.
  virtual void Adopt(const config::RovdepthConfig& next, config::RovdepthConfig& running) const = 0;
};

// A stereo source and its controls (not started).
struct StereoInput {
  std::unique_ptr<sources::StereoSource> source;
  std::unique_ptr<CameraControls> controls;
  // source.type recording: the replay, whose joint samples joints.type recording plays.
  std::shared_ptr<sources::RecordingReplay> replay;
};

// The stereo source `config.source_type` names. {} and `error` when it cannot be made (the
// dive cannot be hosted by the arm, a file that cannot be read), naming the config's field.
// The synthetic dive renders here (a second or two): `progress` gets 0 .. 1.
StereoInput MakeStereoSource(const config::RovdepthConfig& config, std::string& error,
                             const std::function<void(double)>& progress = {});

// The joint source `config.joints_type` names (not started). nullptr and `error` when it cannot
// be made (a candump log that cannot be read or parsed, naming the file and line).
// joints.type recording takes its samples from `stereo`'s replay (required then).
std::unique_ptr<sources::JointSource> MakeJointSource(const config::RovdepthConfig& config,
                                                      std::string& error,
                                                      const StereoInput* stereo = nullptr);

std::unique_ptr<pipeline::FrameProcessor> MakeFrameProcessor(const config::RovdepthConfig& config);

pipeline::PipelineSettings SettingsOf(const config::RovdepthConfig& config);

// What one Rig::Apply changed, by component (for the log and the tests).
struct AppliedChanges {
  bool live_settings = false;    // overlay, nearest surface, staleness, streams
  bool rectifier = false;        // rebuilt: rectification options
  bool matcher = false;          // rebuilt: matcher type, ELAS preset or parameters, SGBM ones
  bool camera_controls = false;  // the source's (synthetic: fps, noise, haze, marine snow)
  uint64_t applies_from_frame = 0;
  bool any() const { return live_settings || rectifier || matcher || camera_controls; }
};

struct Rig {
  config::RovdepthConfig config;  // what runs: the config built from, as changed by Apply
  std::unique_ptr<sources::StereoSource> stereo_source;
  std::unique_ptr<CameraControls> camera_controls;
  std::unique_ptr<sources::JointSource> joint_source;
  std::unique_ptr<pipeline::Pipeline> pipeline;

  void Start();
  void Stop();  // reverse order of Start

  // Brings the running rig to `next` and returns applies_from_frame: every frame with a sequence
  // >= it is captured, rectified, matched, measured and shown with all of `next`'s values
  // (earlier frames may or may not be); 0 when nothing changed. Compares `next` with the running
  // config field by field:
  // - live (read by the next frame): overlay (incl. colour map), nearest surface, staleness,
  //   streams; the synthetic camera's fps and marine snow;
  // - rebuilt here, on the calling thread, and swapped in at a frame boundary: the matcher
  //   (type, ELAS preset and parameters, SGBM parameters, threads; < 1 ms) and the rectifier
  //   (rectification alpha; about 20 ms of map building at 1280x960);
  // - made on the camera's own worker: the synthetic camera's noise table (noise_sigma_dn) and
  //   its re-render (haze), while frames keep coming with the old look (SyntheticDive::
  //   SetControls); applies_from_frame then lies far enough ahead for that work.
  // Never waits for a frame or a stage. Precondition: `next` passed validation (each Check())
  // and differs from the running config only in those parameters: image size, calibration,
  // arm, transforms, source and joint types, server endpoint and the synthetic scene's other
  // settings take a restart, and ControlService refuses them before calling this (Apply ignores
  // them). Thread-safe; calls are serialised.
  uint64_t Apply(const config::RovdepthConfig& next);
  // A new calibration for the running rig (issue 11 §4): the rectifier rebuilt from `rig` with the
  // running rectification options, on the calling thread (about 20 ms of map building at
  // 1280x960), and swapped in at a frame boundary like Apply's; frames keep coming meanwhile.
  // Returns applies_from_frame, or the reason it was refused (another image size than the
  // running rig's: that takes a restart with the new size in the config). The running config's
  // rig becomes `rig`, so a later rectification change and a recording's manifest use it.
  // Thread-safe; serialised with Apply.
  std::variant<uint64_t, std::string> ApplyCalibration(const camera::StereoRig& rig);
  AppliedChanges last_applied() const;
  // A copy of `config`, safe beside Apply on another thread.
  config::RovdepthConfig running_config() const;

 private:
  mutable std::mutex apply_mutex_;
  AppliedChanges last_applied_;
};

// Everything for the live server; nullptr and `error` when the config cannot be run.
std::unique_ptr<Rig> BuildRig(const config::RovdepthConfig& config, std::string& error);

}  // namespace rovdepth::app
