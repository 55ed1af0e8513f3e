#pragma once
// Builds the running parts of one rig from its configuration: stereo source, joint source,
// matcher, frame processor and pipeline. Shared by the server and the command-line tools so
// that they run exactly the same chain.

#include <functional>
#include <memory>
#include <string>

#include "config/rovdepth_config.h"
#include "pipeline/frame_processor.h"
#include "pipeline/pipeline.h"
#include "sources/simulated_arm.h"
#include "sources/synthetic_dive.h"
#include "stereo/matcher.h"

namespace rovdepth::app {

std::unique_ptr<stereo::Matcher> MakeMatcher(const config::RovdepthConfig& config);

// The synthetic dive of `config` (renders once: a second or two). `progress` gets 0 .. 1.
// Returns nullptr and sets `error` when the config's arm/workspace cannot host the dive.
std::unique_ptr<sources::SyntheticDive> MakeSyntheticDive(
    const config::RovdepthConfig& config, std::string& error,
    const std::function<void(double)>& progress = {});

std::unique_ptr<pipeline::FrameProcessor> MakeFrameProcessor(const config::RovdepthConfig& config);

pipeline::PipelineSettings SettingsOf(const config::RovdepthConfig& config);

struct Rig {
  std::unique_ptr<sources::SyntheticDive> stereo_source;
  std::unique_ptr<sources::SimulatedArm> joint_source;
  std::unique_ptr<pipeline::Pipeline> pipeline;

  void Start();
  void Stop();  // reverse order of Start
};

// Everything for the live server; nullptr and `error` when the config cannot be run.
std::unique_ptr<Rig> BuildRig(const config::RovdepthConfig& config, std::string& error);

}  // namespace rovdepth::app
