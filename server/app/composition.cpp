#include "app/composition.h"

#include <algorithm>

#include "base/log.h"
#include "sources/can_joint_sources.h"
#include "sources/dive_workspace.h"
#include "sources/file_stereo.h"
#include "sources/gige_stereo.h"
#include "sources/simulated_arm.h"
#include "stereo/elas_matcher.h"
#include "stereo/sgbm_matcher.h"

namespace rovdepth::app {

std::unique_ptr<stereo::Matcher> MakeMatcher(const config::RovdepthConfig& config) {
  switch (config.matcher_type) {
    case config::MatcherType::kElas:
      return std::make_unique<stereo::ElasMatcher>(config.elas);
    case config::MatcherType::kSgbm:
      break;
  }
  return std::make_unique<stereo::SgbmMatcher>(config.sgbm);
}

std::unique_ptr<sources::SyntheticDive> MakeSyntheticDive(
    const config::RovdepthConfig& config, std::string& error,
    const std::function<void(double)>& progress) {
  if (auto why = config.simulated_arm.CheckAgainst(config.arm.parameters)) {
    error = config.file.string() + ": " + *why;
    return nullptr;
  }
  const geometry::ArmModel arm(config.arm.parameters);
  const sources::DiveWorkspace workspace = sources::DiveWorkspaceAtPose(
      arm, config.base_from_camera(), config.simulated_arm.approach_q_rad);
  if (auto why = workspace.Check()) {
    error = config.file.string() +
            ": the arm's approach pose does not put the tool tip in front of the camera: " + *why;
    return nullptr;
  }
  return std::make_unique<sources::SyntheticDive>(config.rig, config.synthetic_dive, workspace,
                                                  progress);
}

namespace {

sources::SyntheticDiveControls ControlsOf(const sources::SyntheticDiveOptions& options) {
  return {options.fps, options.noise_sigma_dn, options.haze, options.marine_snow};
}

// Sources whose frames are what they are (files, a recording, a camera without controls here).
class NoControls final : public CameraControls {
 public:
  bool Differ(const config::RovdepthConfig&, const config::RovdepthConfig&) const override {
    return false;
  }
  uint64_t Apply(const config::RovdepthConfig&) override { return 0; }
  void Adopt(const config::RovdepthConfig&, config::RovdepthConfig&) const override {}
};

class SyntheticControls final : public CameraControls {
 public:
  explicit SyntheticControls(sources::SyntheticDive& dive) : dive_(dive) {}
  bool Differ(const config::RovdepthConfig& running,
              const config::RovdepthConfig& next) const override {
    return !(ControlsOf(running.synthetic_dive) == ControlsOf(next.synthetic_dive));
  }
  uint64_t Apply(const config::RovdepthConfig& next) override {
    return dive_.SetControls(ControlsOf(next.synthetic_dive));
  }
  void Adopt(const config::RovdepthConfig& next, config::RovdepthConfig& running) const override {
    running.synthetic_dive.fps = next.synthetic_dive.fps;
    running.synthetic_dive.noise_sigma_dn = next.synthetic_dive.noise_sigma_dn;
    running.synthetic_dive.haze = next.synthetic_dive.haze;
    running.synthetic_dive.marine_snow = next.synthetic_dive.marine_snow;
  }

 private:
  sources::SyntheticDive& dive_;
};

sources::GigeControls ControlsOf(const sources::GigeOptions& options) {
  return {options.exposure_us, options.gain, options.fps};
}

// The cameras' exposure, gain and frame rate, sent to both by the source's worker (applied within
// a frame or two; the cameras' frames carry no revision, so the next frame is promised).
class GigeControls final : public CameraControls {
 public:
  explicit GigeControls(sources::GigeStereoSource& cameras) : cameras_(cameras) {}
  bool Differ(const config::RovdepthConfig& running,
              const config::RovdepthConfig& next) const override {
    return !(ControlsOf(running.gige) == ControlsOf(next.gige));
  }
  uint64_t Apply(const config::RovdepthConfig& next) override {
    cameras_.SetControls(ControlsOf(next.gige));
    return 0;
  }
  void Adopt(const config::RovdepthConfig& next, config::RovdepthConfig& running) const override {
    running.gige.exposure_us = next.gige.exposure_us;
    running.gige.gain = next.gige.gain;
    running.gige.fps = next.gige.fps;
  }

 private:
  sources::GigeStereoSource& cameras_;
};

}  // namespace

StereoInput MakeStereoSource(const config::RovdepthConfig& config, std::string& error,
                             const std::function<void(double)>& progress) {
  StereoInput input;
  switch (config.source_type) {
    case config::SourceType::kSynthetic: {
      auto dive = MakeSyntheticDive(config, error, progress);
      if (!dive) return {};
      input.controls = std::make_unique<SyntheticControls>(*dive);
      input.source = std::move(dive);
      break;
    }
    case config::SourceType::kGige: {
      auto cameras = std::make_unique<sources::GigeStereoSource>(config.rig, config.gige);
      input.controls = std::make_unique<GigeControls>(*cameras);
      input.source = std::move(cameras);
      break;
    }
    case config::SourceType::kFiles:
      input.source = std::make_unique<sources::FileStereoSource>(config.rig, config.files.options);
      input.controls = std::make_unique<NoControls>();
      break;
    case config::SourceType::kV4l2:
      input.source = std::make_unique<sources::V4l2StereoSource>(config.rig, config.v4l2);
      input.controls = std::make_unique<NoControls>();
      break;
    case config::SourceType::kRecording: {
      auto recording = sources::Recording::Read(config.recording.folder, error);
      if (!recording) {
        error = config.file.string() + ": /source/folder: " + error;
        return {};
      }
      const auto size = recording->manifest.value("/config/rig/image_width_px"_json_pointer, 0);
      const auto height = recording->manifest.value("/config/rig/image_height_px"_json_pointer, 0);
      if (size != config.rig.image_size.width || height != config.rig.image_size.height) {
        error = config.file.string() + ": /source/folder: the recording's frames are " +
                std::to_string(size) + "x" + std::to_string(height) + " px, this rig's " +
                std::to_string(config.rig.image_size.width) + "x" +
                std::to_string(config.rig.image_size.height) +
                " px (replay it with the config it was recorded with: manifest.json's \"config\")";
        return {};
      }
      input.replay = sources::RecordingReplay::Make(std::move(*recording), config.recording.replay);
      input.source = input.replay->MakeStereoSource(config.rig);
      input.controls = std::make_unique<NoControls>();
      break;
    }
  }
  return input;
}

std::unique_ptr<sources::JointSource> MakeJointSource(const config::RovdepthConfig& config,
                                                      std::string& error,
                                                      const StereoInput* stereo) {
  switch (config.joints_type) {
    case config::JointsType::kRecording:
      if (stereo == nullptr || !stereo->replay) {
        error = config.file.string() +
                ": /joints/type = \"recording\" needs source.type \"recording\" beside it";
        return nullptr;
      }
      return stereo->replay->MakeJointSource();
    case config::JointsType::kSimulated:
      return std::make_unique<sources::SimulatedArm>(config.simulated_arm, config.arm.parameters);
    case config::JointsType::kCanopen:
      return std::make_unique<sources::CanopenJointSource>(config.canopen);
    case config::JointsType::kCandump: {
      auto log = sources::ReadCandumpLog(config.candump.file);
      if (auto* why = std::get_if<std::string>(&log)) {
        error = config.file.string() + ": /joints/file: " + *why;
        return nullptr;
      }
      return std::make_unique<sources::CandumpJointSource>(
          config.canopen, std::move(std::get<std::vector<sources::CandumpRecord>>(log)),
          config.candump.file.filename().string(), config.candump.speed, config.candump.loop);
    }
    case config::JointsType::kFixed:
      return std::make_unique<sources::FixedJoints>(config.fixed_joints.q_rad,
                                                    config.fixed_joints.rate_hz);
  }
  error = "unknown joints type";
  return nullptr;
}

std::unique_ptr<pipeline::FrameProcessor> MakeFrameProcessor(const config::RovdepthConfig& config) {
  return std::make_unique<pipeline::FrameProcessor>(
      config.rig, MakeMatcher(config), geometry::ArmModel(config.arm.parameters),
      config.base_from_camera(), config.rectification, SettingsOf(config));
}

pipeline::PipelineSettings SettingsOf(const config::RovdepthConfig& config) {
  return {config.overlay, config.nearest_surface, config.staleness, config.streams};
}

namespace {

// Whether the matcher `next` asks for differs from the running one.
bool MatcherChanged(const config::RovdepthConfig& running, const config::RovdepthConfig& next) {
  if (running.matcher_type != next.matcher_type) return true;
  switch (next.matcher_type) {
    case config::MatcherType::kElas:
      return running.elas_preset != next.elas_preset || !(running.elas == next.elas);
    case config::MatcherType::kSgbm:
      break;
  }
  return !(running.sgbm == next.sgbm);
}

}  // namespace

uint64_t Rig::Apply(const config::RovdepthConfig& next) {
  std::lock_guard lock(apply_mutex_);
  AppliedChanges changes;
  changes.live_settings = !(SettingsOf(config) == SettingsOf(next));
  changes.rectifier = !(config.rectification == next.rectification);
  changes.matcher = MatcherChanged(config, next);
  changes.camera_controls = camera_controls->Differ(config, next);

  uint64_t applies_from_frame = 0;
  if (changes.live_settings || changes.rectifier || changes.matcher) {
    std::shared_ptr<const camera::Rectifier> rectifier;
    if (changes.rectifier)
      rectifier = std::make_shared<const camera::Rectifier>(config.rig, next.rectification);
    std::shared_ptr<stereo::Matcher> matcher;
    if (changes.matcher) matcher = MakeMatcher(next);
    applies_from_frame =
        pipeline->Apply(SettingsOf(next), std::move(rectifier), std::move(matcher));
  }
  if (changes.camera_controls)
    applies_from_frame = std::max(applies_from_frame, camera_controls->Apply(next));

  // Only what Apply acts on is taken over: the rest keeps describing what runs.
  config.rectification = next.rectification;
  config.matcher_type = next.matcher_type;
  config.elas_preset = next.elas_preset;
  config.elas = next.elas;
  config.sgbm = next.sgbm;
  config.overlay = next.overlay;
  config.nearest_surface = next.nearest_surface;
  config.staleness = next.staleness;
  config.streams = next.streams;
  camera_controls->Adopt(next, config);
  changes.applies_from_frame = applies_from_frame;
  last_applied_ = changes;
  if (changes.any())
    log::Info("rig", "applied from frame ", applies_from_frame, ":",
              changes.live_settings ? " live settings" : "", changes.rectifier ? " rectifier" : "",
              changes.matcher ? " matcher" : "", changes.camera_controls ? " camera controls" : "");
  return applies_from_frame;
}

std::variant<uint64_t, std::string> Rig::ApplyCalibration(const camera::StereoRig& rig) {
  std::lock_guard lock(apply_mutex_);
  const cv::Size running = config.rig.image_size;
  if (rig.image_size != running)
    return "the calibration is of " + std::to_string(rig.image_size.width) + "x" +
           std::to_string(rig.image_size.height) + " px images, the running rig's are " +
           std::to_string(running.width) + "x" + std::to_string(running.height) +
           " px (a calibration of the cameras at another size cannot rectify these frames)";
  auto rectifier = std::make_shared<const camera::Rectifier>(rig, config.rectification);
  const uint64_t applies_from_frame = pipeline->Apply(SettingsOf(config), std::move(rectifier));
  config.rig = rig;
  AppliedChanges changes;
  changes.rectifier = true;
  changes.applies_from_frame = applies_from_frame;
  last_applied_ = changes;
  log::Info("rig", "calibration applied from frame ", applies_from_frame, ": baseline ",
            rig.baseline_mm(), " mm, left f ", rig.left.fx_px, " px");
  return applies_from_frame;
}

config::RovdepthConfig Rig::running_config() const {
  std::lock_guard lock(apply_mutex_);
  return config;
}

AppliedChanges Rig::last_applied() const {
  std::lock_guard lock(apply_mutex_);
  return last_applied_;
}

void Rig::Start() {
  stereo_source->Start();
  joint_source->Start();
  pipeline->Start();
}

void Rig::Stop() {
  pipeline->Stop();
  joint_source->Stop();
  stereo_source->Stop();
}

std::unique_ptr<Rig> BuildRig(const config::RovdepthConfig& config, std::string& error) {
  auto rig = std::make_unique<Rig>();
  rig->config = config;
  int last_percent = -1;
  StereoInput input = MakeStereoSource(config, error, [&](double fraction) {
    const int percent = static_cast<int>(fraction * 100);
    if (percent / 10 != last_percent / 10) {
      log::Info("dive", "rendering the synthetic dive ", percent, " %");
      last_percent = percent;
    }
  });
  if (!input.source) return nullptr;
  rig->joint_source = MakeJointSource(config, error, &input);
  rig->stereo_source = std::move(input.source);
  rig->camera_controls = std::move(input.controls);
  if (!rig->joint_source) return nullptr;
  rig->pipeline = std::make_unique<pipeline::Pipeline>(
      *rig->stereo_source, *rig->joint_source, MakeFrameProcessor(config), SettingsOf(config));
  return rig;
}

}  // namespace rovdepth::app
