// Rig::Apply (issue 8): compares the running config with the next one field by field and acts by
// component (live settings, rebuilt rectifier, rebuilt matcher, camera controls, nothing for
// restart-only fields); the status shows each change from applies_from_frame on. And
// Rig::ApplyCalibration (issue 11 §4): a new rig's rectifier swapped in while frames keep coming.

#include <chrono>
#include <thread>

#include <gtest/gtest.h>
#include <nlohmann/json.hpp>
#include <opencv2/core/utility.hpp>

#include "app/composition.h"
#include "app/pipeline_backend.h"
#include "stereo/elas_matcher.h"

namespace rovdepth::app {
namespace {
using namespace std::chrono_literals;
using Clock = std::chrono::steady_clock;

// The shipped synthetic dive at a quarter of its size (a quick render and quick frames).
config::RovdepthConfig SmallDiveConfig() {
  config::LoadResult loaded =
      config::LoadConfig(std::filesystem::path(ROVDEPTH_SOURCE_DIR) / "config/synthetic-dive.json");
  EXPECT_TRUE(loaded.ok()) << loaded.error;
  config::RovdepthConfig config = *loaded.config;
  config.rig.image_size = {config.rig.image_size.width / 4, config.rig.image_size.height / 4};
  for (camera::CameraIntrinsics* c : {&config.rig.left, &config.rig.right}) {
    c->fx_px /= 4;
    c->fy_px /= 4;
    c->cx_px = (c->cx_px + 0.5) / 4 - 0.5;
    c->cy_px = (c->cy_px + 0.5) / 4 - 0.5;
  }
  config.synthetic_dive.texture_samples_per_axis = 1;
  config.synthetic_dive.fps = 20;
  config.matcher_type = config::MatcherType::kElas;
  config.elas.disp_max = 63;
  config.sgbm.disp_max = 63;
  return config;
}

// The status once a frame >= `sequence` has been processed.
nlohmann::json StatusFrom(Rig& rig, uint64_t sequence) {
  const auto end = Clock::now() + 30s;
  pipeline::PipelineSnapshot s = rig.pipeline->Snapshot();
  while ((!s.has_frame || s.frame_sequence < sequence) && Clock::now() < end) {
    std::this_thread::sleep_for(10ms);
    s = rig.pipeline->Snapshot();
  }
  EXPECT_GE(s.frame_sequence, sequence);
  const nlohmann::json status = StatusJson(s, 1.0);
  // The fields issue 8 adds, as shared/status.schema.json describes them (the integration test
  // validates whole documents against it; this validator lacks some of its keywords).
  EXPECT_TRUE(status["settings"].is_object());
  for (const char* key : {"revision", "applied_revision", "applies_from_frame"})
    EXPECT_TRUE(status["settings"][key].is_number_unsigned()) << key;
  EXPECT_TRUE(status["overlay"]["colormap"] == "rainbow" ||
              status["overlay"]["colormap"] == "colour-blind-safe");
  return status;
}

TEST(RigApply, ActsByComponentAndTheStatusShowsItFromTheReturnedFrame) {
  cv::setNumThreads(1);  // as main does
  config::RovdepthConfig config = SmallDiveConfig();
  std::string error;
  std::unique_ptr<Rig> rig = BuildRig(config, error);
  ASSERT_NE(rig, nullptr) << error;
  rig->Start();
  nlohmann::json status = StatusFrom(*rig, 1);
  EXPECT_EQ(status["matcher"], "elas");
  EXPECT_EQ(status["settings"]["revision"], 0);

  // Nothing changed: nothing done.
  EXPECT_EQ(rig->Apply(config), 0u);
  EXPECT_FALSE(rig->last_applied().any());

  // Live: overlay.
  config.overlay.alpha = 0.3;
  config.overlay.colormap = depth::ColormapKind::kColourBlindSafe;
  uint64_t from = rig->Apply(config);
  AppliedChanges done = rig->last_applied();
  EXPECT_TRUE(done.live_settings);
  EXPECT_FALSE(done.rectifier || done.matcher || done.camera_controls);
  status = StatusFrom(*rig, from);
  EXPECT_EQ(status["overlay"]["colormap"], "colour-blind-safe");
  EXPECT_EQ(status["overlay"]["alpha"], 0.3);
  EXPECT_EQ(status["settings"]["applied_revision"], 1);
  EXPECT_EQ(status["settings"]["applies_from_frame"], from);
  EXPECT_EQ(status["settings"]["revision"], 1);

  // Rebuild: the matcher type.
  config.matcher_type = config::MatcherType::kSgbm;
  from = rig->Apply(config);
  done = rig->last_applied();
  EXPECT_TRUE(done.matcher);
  EXPECT_FALSE(done.live_settings || done.rectifier || done.camera_controls);
  status = StatusFrom(*rig, from);
  EXPECT_EQ(status["matcher"], "sgbm");
  EXPECT_EQ(status["settings"]["revision"], 2);

  // Parameters of the matcher not in use change nothing that runs; those of the one in use
  // rebuild it (threads included).
  config.elas.speckle_size = 50;
  rig->Apply(config);
  EXPECT_FALSE(rig->last_applied().any());
  config.sgbm.threads = 1;
  rig->Apply(config);
  EXPECT_TRUE(rig->last_applied().matcher);
  EXPECT_EQ(cv::getNumThreads(), 1) << "a matcher changed OpenCV's process-wide thread count";

  // Back to ELAS with the speckle size set meanwhile.
  config.matcher_type = config::MatcherType::kElas;
  from = rig->Apply(config);
  status = StatusFrom(*rig, from);
  EXPECT_EQ(status["matcher"], "elas");
  const auto* elas =
      dynamic_cast<const stereo::ElasMatcher*>(rig->pipeline->parts()->matcher.get());
  ASSERT_NE(elas, nullptr);
  EXPECT_EQ(elas->params().speckle_size, 50);

  // Rebuild: rectification.
  config.rectification.alpha = 0.5;
  from = rig->Apply(config);
  done = rig->last_applied();
  EXPECT_TRUE(done.rectifier);
  EXPECT_FALSE(done.live_settings || done.matcher || done.camera_controls);
  EXPECT_EQ(rig->pipeline->parts()->rectifier->options().alpha, 0.5);
  StatusFrom(*rig, from);

  // The camera's controls.
  config.synthetic_dive.noise_sigma_dn = 5;
  from = rig->Apply(config);
  done = rig->last_applied();
  EXPECT_TRUE(done.camera_controls);
  EXPECT_FALSE(done.live_settings || done.matcher || done.rectifier);
  EXPECT_EQ(dynamic_cast<sources::SyntheticDive&>(*rig->stereo_source).controls().noise_sigma_dn,
            5);
  StatusFrom(*rig, from);

  // Restart-only fields are not Apply's: ignored, and the running config keeps its values.
  config::RovdepthConfig restart_only = config;
  restart_only.server.port = 1234;
  restart_only.synthetic_dive.seed = 99;
  EXPECT_EQ(rig->Apply(restart_only), 0u);
  EXPECT_FALSE(rig->last_applied().any());
  EXPECT_EQ(rig->config.server.port, config.server.port);
  EXPECT_EQ(rig->config.synthetic_dive.seed, config.synthetic_dive.seed);

  const pipeline::PipelineSnapshot s = rig->pipeline->Snapshot();
  for (const auto& health : s.stage_health) EXPECT_EQ(health.errors, 0u) << health.stage;
  rig->Stop();
}

TEST(RigApply, ACalibrationOfTheSameSizeRectifiesFromTheReturnedFrameAnotherSizeIsRefused) {
  cv::setNumThreads(1);
  config::RovdepthConfig config = SmallDiveConfig();
  std::string error;
  std::unique_ptr<Rig> rig = BuildRig(config, error);
  ASSERT_NE(rig, nullptr) << error;
  rig->Start();
  StatusFrom(*rig, 1);
  const double focal_before = rig->pipeline->parts()->rectifier->geometry().focal_px;

  camera::StereoRig other_size = config.rig;
  other_size.image_size = {config.rig.image_size.width * 2, config.rig.image_size.height * 2};
  const auto refused = rig->ApplyCalibration(other_size);
  ASSERT_TRUE(std::holds_alternative<std::string>(refused));
  EXPECT_NE(std::get<std::string>(refused).find("the running rig's are 320x240 px"),
            std::string::npos)
      << std::get<std::string>(refused);
  EXPECT_EQ(rig->running_config().rig.image_size, config.rig.image_size);

  camera::StereoRig calibrated = config.rig;
  calibrated.left.fx_px *= 1.1;
  calibrated.left.fy_px *= 1.1;
  calibrated.right.fx_px *= 1.1;
  calibrated.right.fy_px *= 1.1;
  const auto applied = rig->ApplyCalibration(calibrated);
  ASSERT_TRUE(std::holds_alternative<uint64_t>(applied));
  const uint64_t from = std::get<uint64_t>(applied);
  EXPECT_TRUE(rig->last_applied().rectifier);
  EXPECT_EQ(rig->running_config().rig.left.fx_px, calibrated.left.fx_px);
  const auto parts = rig->pipeline->parts();
  EXPECT_EQ(parts->rectifier->rig().left.fx_px, calibrated.left.fx_px);
  EXPECT_GT(parts->rectifier->geometry().focal_px, focal_before * 1.05);
  // Frames keep coming, rectified with the new calibration.
  StatusFrom(*rig, from + 2);
  EXPECT_EQ(rig->pipeline->Snapshot().rectified->focal_px, parts->rectifier->geometry().focal_px);
  // A later rectification change keeps the calibration.
  config.rectification.alpha = 0.5;
  rig->Apply(config);
  EXPECT_EQ(rig->pipeline->parts()->rectifier->rig().left.fx_px, calibrated.left.fx_px);
  rig->Stop();
}

}  // namespace
}  // namespace rovdepth::app
