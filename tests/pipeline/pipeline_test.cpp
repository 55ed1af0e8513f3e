// The live frame loop with sources the test controls: frames flow through the three threads,
// stale inputs are reported (never silently shown as current), and frames of the wrong size are
// refused with a reason instead of crashing the pipeline.

#include <atomic>
#include <chrono>
#include <thread>

#include <gtest/gtest.h>
#include <opencv2/imgcodecs.hpp>
#include <opencv2/imgproc.hpp>

#include "pipeline/pipeline.h"
#include "pipeline/pipeline_harness.h"

namespace rovdepth::pipeline {
namespace {
using namespace std::chrono_literals;
using testing::Clock;
using testing::Harness;

// The nearest-surface reading of the Harness, by hand. base_from_camera is the identity, so the
// plane is z = 1000 mm in the base frame. Tool tip of TestArmParameters() at the TestArm's
// q = (0, 0.5, 0.2, 1.0, 0.5) rad (standard DH as in geometry/arm_model.h), with s = q2 - q3:
//   x3 = (sin s, 0, -cos s), y3 = (0, -1, 0), z3 = z4 = (-cos s, 0, -sin s)
//   o4 = (450 cos q2 - 225 cos s, 0, 229 + 450 sin q2 - 225 sin s)
//   x4 = cos q4 x3 + sin q4 y3
//   tip in link 4 = (c/2 sin delta + d_E sin psi, 0, b + c/2 cos delta + d_E cos psi),
//     psi = q5 - phi = 0.33: (62.32, 0, 239.48)
//   tip z in base = 229 + 450 sin q2 - 225 sin s - 62.32 cos q4 cos s - 239.48 sin s = 275.31 mm
// (x, y = -38.87, -52.44 mm: its foot on the plane is pixel (148, 104), inside the image and
// clear of SGBM's invalid band of disp_max = 63 columns at the left). So the plane is
// h = 724.69 mm from the tip. The reading is the 200th-smallest distance: the pixels nearest
// the foot, 200 of them covering a disc of 200 * (1000 / 300)^2 mm^2, radius r = 26.6 mm, at
// sqrt(h^2 + r^2) = 725.18 mm.
// Tolerance: the pair is noise-free and the plane's disparity exactly 30 px, so SGBM's sub-pixel
// fit is all but exact (measured 725.175 mm); 1 mm allows for the disc approximation of the
// 200-pixel rank on the pixel grid and 0.03 px of disparity error (dZ = Z^2 dd / (f B) =
// 33 mm per px at 1 m). A distance from the camera instead of the tool reads 1000 mm; the
// plane one disparity step off, 33 mm away.
constexpr double kNearestPlaneMm = 725.18;
constexpr double kNearestPlaneToleranceMm = 1.0;

TEST(Pipeline, FramesFlowAndAreEncodedOnlyWhenWatched) {
  Harness h;
  h.pipeline.Start();
  PipelineSnapshot s = h.WaitFor([](const PipelineSnapshot& s) { return s.frame_sequence >= 5; });
  ASSERT_GE(s.frame_sequence, 5u);
  EXPECT_TRUE(s.stereo_fresh);
  EXPECT_TRUE(s.arm_fresh);
  ASSERT_TRUE(s.nearest_surface_mm.has_value());
  EXPECT_NEAR(*s.nearest_surface_mm, kNearestPlaneMm, kNearestPlaneToleranceMm);
  EXPECT_GT(s.valid_pixel_fraction, 0.5);
  EXPECT_GT(s.fps, 0);
  EXPECT_EQ(h.pipeline.LatestOverlayJpeg(), nullptr) << "encoded although nobody watches";
  ASSERT_NE(h.pipeline.LatestDistance(), nullptr);
  for (const auto& stage : s.stage_times) {
    EXPECT_NE(stage.stage, "overlay") << "overlay rendered although nobody watches";
  }

  h.pipeline.SetOverlayViewers(1);
  std::atomic<int> published{0};
  h.pipeline.SetPublishCallback([&] { ++published; });
  s = h.WaitFor([&](const PipelineSnapshot&) { return published >= 3; });
  EXPECT_GE(published.load(), 3);
  const auto jpeg = h.pipeline.LatestOverlayJpeg();
  ASSERT_NE(jpeg, nullptr);
  const cv::Mat decoded = cv::imdecode(jpeg->bytes, cv::IMREAD_COLOR);
  EXPECT_EQ(decoded.size(), cv::Size(320, 240));
  EXPECT_GT(s.latency_p50_ms, 0);
  h.pipeline.Stop();
}

// The streams' max_fps: an uneven feed below the limit keeps every frame; a faster one is held
// to the limit on average. (The pace it replaced dropped every frame that came early, and so
// sent a 22 fps feed at 11-12 fps under a 30 fps limit.)
TEST(PublicationPace, KeepsAnUnevenSlowerFeedAndHoldsAFasterOneToTheLimit) {
  const auto start = Clock::now();
  const auto at = [&](double ms) {
    return start + std::chrono::duration_cast<Clock::duration>(
                       std::chrono::duration<double, std::milli>(ms));
  };
  // 22 fps on average from a 30 fps camera: intervals of 33 and 66 ms, alternately 33, 33, 66...
  PublicationPace pace;
  int published = 0, frames = 0;
  double t = 0;
  for (int i = 0; i < 220; ++i, ++frames) {
    t += (i % 3 == 2) ? 66.7 : 33.3;
    if (pace.Due(at(t), 30)) {
      pace.Published(at(t), 30);
      ++published;
    }
  }
  EXPECT_EQ(published, frames);
  // 60 fps at a 30 fps limit, over 10 s: 30 per second (and half a slot of slack).
  PublicationPace fast;
  published = 0;
  for (int i = 1; i <= 600; ++i) {
    if (fast.Due(at(i * 1000.0 / 60), 30)) {
      fast.Published(at(i * 1000.0 / 60), 30);
      ++published;
    }
  }
  EXPECT_LE(published, 301);
  EXPECT_GE(published, 299);
  // After a pause the slot starts again from now: no burst of "owed" frames.
  PublicationPace paused;
  paused.Published(at(0), 10);
  EXPECT_FALSE(paused.Due(at(40), 10));
  EXPECT_TRUE(paused.Due(at(50), 10));
  paused.Published(at(5000), 10);
  EXPECT_FALSE(paused.Due(at(5040), 10));
}

// ELAS's `subsampling` (a registry parameter) gives a half-size disparity; the pipeline brings
// it to the image's size, so that the distances, the reading and the overlay stay whole.
TEST(Pipeline, AHalfSizeDisparityIsBroughtToTheImageSize) {
  Harness h;
  h.matcher->half_size = true;
  h.pipeline.SetOverlayViewers(1);
  h.pipeline.Start();
  PipelineSnapshot s = h.WaitFor([](const PipelineSnapshot& s) { return s.frame_sequence >= 5; });
  ASSERT_GE(s.frame_sequence, 5u);
  EXPECT_FALSE(s.stage_health[static_cast<int>(Stage::kDepth)].down)
      << s.stage_health[static_cast<int>(Stage::kDepth)].last_error;
  EXPECT_EQ(s.stage_health[static_cast<int>(Stage::kDepth)].errors, 0u)
      << s.stage_health[static_cast<int>(Stage::kDepth)].last_error;
  ASSERT_TRUE(s.nearest_surface_mm.has_value());
  // The reading's disc covers 200 pixels, now 50 values each standing for four: a little wider.
  EXPECT_NEAR(*s.nearest_surface_mm, kNearestPlaneMm, 3 * kNearestPlaneToleranceMm);
  EXPECT_GT(s.valid_pixel_fraction, 0.5);
  bool upsampled = false;
  for (const auto& stage : s.stage_times) upsampled = upsampled || stage.stage == "upsample";
  EXPECT_TRUE(upsampled);
  const auto distance = h.pipeline.LatestDistance();
  ASSERT_NE(distance, nullptr);
  h.WaitFor([&](const PipelineSnapshot&) { return h.pipeline.LatestOverlayJpeg() != nullptr; });
  const auto jpeg = h.pipeline.LatestOverlayJpeg();
  ASSERT_NE(jpeg, nullptr);
  EXPECT_EQ(cv::imdecode(jpeg->bytes, cv::IMREAD_COLOR).size(), cv::Size(320, 240));
  h.pipeline.Stop();
}

TEST(Pipeline, ReportsTheTimeOfEveryStageInOrder) {
  Harness h;
  h.pipeline.SetOverlayViewers(1);
  h.pipeline.Start();
  const PipelineSnapshot s = h.WaitFor([](const PipelineSnapshot& s) {
    return s.frame_sequence >= 3 && !s.stage_times.empty() &&
           s.stage_times.back().stage == "encode";
  });
  std::vector<std::string> stages;
  for (const auto& stage : s.stage_times) {
    EXPECT_GE(stage.ms, 0) << stage.stage;
    if (!stage.stage.starts_with("match.")) stages.push_back(stage.stage);  // matcher's own
  }
  // The waits between threads in time order: the rectification happens in the capture thread
  // before the frame waits for the matcher, or in the match thread after it.
  const std::vector<std::string> rectified_in_capture = {"capture", "rectify",    "wait.match",
                                                         "match",   "wait.depth", "depth",
                                                         "nearest", "overlay",    "encode"};
  const std::vector<std::string> rectified_in_match = {"capture", "wait.match", "rectify",
                                                       "match",   "wait.depth", "depth",
                                                       "nearest", "overlay",    "encode"};
  EXPECT_TRUE(stages == rectified_in_capture || stages == rectified_in_match)
      << ::testing::PrintToString(stages);
  h.pipeline.Stop();
}

TEST(WorthRectifyingNow, OnlyWhenTheMatcherWillTakeThisFrame) {
  const auto now = Clock::now();
  const RectifyDecision idle{now, std::nullopt, 100ms, 10ms};
  EXPECT_TRUE(WorthRectifyingNow(idle)) << "a waiting matcher takes it at once";
  // Free before the next frame could be ready: this one is what it will take.
  EXPECT_TRUE(WorthRectifyingNow({now, now + 60ms, 100ms, 10ms}));
  EXPECT_TRUE(WorthRectifyingNow({now, now + 110ms, 100ms, 10ms}));
  // Still busy when the next frame is rectified: that one supersedes this.
  EXPECT_FALSE(WorthRectifyingNow({now, now + 150ms, 100ms, 10ms}));
  // An overdue matcher (expected free in the past) takes the newest frame.
  EXPECT_TRUE(WorthRectifyingNow({now, now - 20ms, 100ms, 10ms}));
}

TEST(Pipeline, SilentArmMakesTheArmPoseStale) {
  Harness h(StalenessOptions{1000, 100});
  h.pipeline.Start();
  h.WaitFor([](const PipelineSnapshot& s) { return s.arm_fresh; });
  h.arm.silent = true;
  const PipelineSnapshot s = h.WaitFor([](const PipelineSnapshot& s) { return !s.arm_fresh; });
  EXPECT_FALSE(s.arm_fresh) << "frames paired with an old joint sample were reported fresh";
  EXPECT_GT(s.arm_offset_ms, 100);
  EXPECT_TRUE(s.stereo_fresh);
}

TEST(Pipeline, StoppedCameraMakesTheFrameStaleAndTheVideoSaysSo) {
  Harness h(StalenessOptions{300, 200});
  h.pipeline.SetOverlayViewers(1);
  h.pipeline.Start();
  h.WaitFor([](const PipelineSnapshot& s) { return s.stereo_fresh; });
  h.source.paused = true;
  const PipelineSnapshot s = h.WaitFor([](const PipelineSnapshot& s) { return !s.stereo_fresh; });
  EXPECT_FALSE(s.stereo_fresh);
  EXPECT_GT(s.stereo_age_ms, 300);
  // The video keeps coming, re-encoded with a banner, so a frozen picture is never mistaken for
  // a live one.
  const uint64_t before = h.pipeline.LatestOverlayJpeg()->sequence;
  std::this_thread::sleep_for(1500ms);
  const auto jpeg = h.pipeline.LatestOverlayJpeg();
  EXPECT_GT(jpeg->sequence, before);
  const cv::Mat decoded = cv::imdecode(jpeg->bytes, cv::IMREAD_COLOR);
  const cv::Vec3b banner = decoded.at<cv::Vec3b>(2, 2);
  EXPECT_GT(banner[2], 150) << "no red banner on the stale picture";
  EXPECT_LT(banner[0], 60);
}

TEST(Pipeline, WrongSizedFramesAreRefusedWithAReason) {
  Harness h;
  h.source.wrong_size = true;
  h.pipeline.Start();
  const PipelineSnapshot s =
      h.WaitFor([](const PipelineSnapshot& s) { return s.rejected_frames >= 2; });
  EXPECT_GE(s.rejected_frames, 2u);
  EXPECT_NE(s.rejected_frame_reason.find("100x100, expected 320x240"), std::string::npos)
      << s.rejected_frame_reason;
  EXPECT_FALSE(s.has_frame);
  h.source.wrong_size = false;
  EXPECT_TRUE(h.WaitFor([](const PipelineSnapshot& s) { return s.has_frame; }).has_frame);
}

}  // namespace
}  // namespace rovdepth::pipeline
