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
#include "stereo/sgbm_matcher.h"

namespace rovdepth::pipeline {
namespace {
using namespace std::chrono_literals;
using Clock = std::chrono::steady_clock;

camera::StereoRig SmallRig() {
  camera::StereoRig rig;
  rig.image_size = {320, 240};
  rig.left.fx_px = rig.left.fy_px = 300;
  rig.left.cx_px = 159.5;
  rig.left.cy_px = 119.5;
  rig.right = rig.left;
  rig.right_from_left = geometry::RigidTransform::Translation({-100, 0, 0});
  return rig;
}

// A textured fronto-parallel plane 1 m away, shifted by its disparity in the right view.
class PlaneSource final : public sources::StereoSource {
 public:
  explicit PlaneSource(const camera::StereoRig& rig) : rig_(rig) {
    cv::Mat wide(rig.image_size.height, rig.image_size.width + 64, CV_8UC1);
    cv::randu(wide, 0, 255);
    cv::GaussianBlur(wide, wide, {3, 3}, 0.8);
    const int disparity = 30;  // f * B / z = 300 * 100 / 1000
    // right(u - d) = left(u)
    left_ = wide(cv::Rect(0, 0, rig.image_size.width, rig.image_size.height)).clone();
    right_ = wide(cv::Rect(disparity, 0, rig.image_size.width, rig.image_size.height)).clone();
  }
  std::string name() const override { return "plane"; }
  const camera::StereoRig& rig() const override { return rig_; }
  bool Grab(sources::StereoFrame& frame, sources::SteadyTime deadline) override {
    const auto next = last_ + 20ms;
    if (next > deadline) {
      std::this_thread::sleep_until(deadline);
      return false;
    }
    std::this_thread::sleep_until(next);
    last_ = Clock::now();
    if (paused) return false;
    if (wrong_size) {
      frame.left = cv::Mat(100, 100, CV_8UC1, cv::Scalar(0));
      frame.right = frame.left;
    } else {
      left_.copyTo(frame.left);
      right_.copyTo(frame.right);
    }
    frame.sequence = ++sequence_;
    frame.capture_time = last_;
    frame.capture_unix_us = 1'700'000'000'000'000 + static_cast<int64_t>(sequence_);
    return true;
  }
  std::atomic<bool> paused{false}, wrong_size{false};

 private:
  camera::StereoRig rig_;
  cv::Mat left_, right_;
  uint64_t sequence_ = 0;
  sources::SteadyTime last_ = Clock::now();
};

// Joint samples at 50 Hz from a thread, which the test can stop (a silent CAN bus).
class TestArm final : public sources::JointSource {
 public:
  TestArm()
      : thread_([this] {
          uint64_t sequence = 0;
          while (!stop_) {
            if (!silent)
              history_.Push(
                  {geometry::JointVector{0, 0.5, 0.2, 1.0, 0.5}, Clock::now(), ++sequence});
            std::this_thread::sleep_for(20ms);
          }
        }) {}
  ~TestArm() override {
    stop_ = true;
    thread_.join();
  }
  std::string name() const override { return "test arm"; }
  const sources::JointHistory& history() const override { return history_; }
  std::atomic<bool> silent{false};

 private:
  sources::JointHistory history_;
  std::atomic<bool> stop_{false};
  std::thread thread_;
};

geometry::ArmParameters TestArmParameters() {
  geometry::ArmParameters p;
  const double pi = 3.14159265358979323846;
  p.dh = {{{0, 229, 0, pi / 2}, {0, 0, 450, pi}, {pi / 2, 0, 0, -pi / 2}, {0, 225, 0, 0}}};
  p.four_bar = {60, 0.35, 80, 0.17};
  p.tool = {150, 0};
  p.limits = {{{-pi / 2, 0.35}, {-0.17, 1.4}, {0, 0.79}, {0, pi}, {0, pi / 2}}};
  return p;
}

struct Harness {
  PlaneSource source{SmallRig()};
  TestArm arm;
  Pipeline pipeline;
  explicit Harness(const StalenessOptions& staleness = {})
      : pipeline(source, arm, MakeProcessor(), {depth::OverlayOptions{}, {200, 100}, staleness}) {}
  static std::unique_ptr<FrameProcessor> MakeProcessor() {
    stereo::SgbmParams sgbm;
    sgbm.disp_max = 63;
    return std::make_unique<FrameProcessor>(SmallRig(), std::make_unique<stereo::SgbmMatcher>(sgbm),
                                            geometry::ArmModel(TestArmParameters()),
                                            geometry::RigidTransform::Identity());
  }
  // Waits until `condition` holds for a snapshot, or the timeout.
  template <typename Condition>
  PipelineSnapshot WaitFor(Condition condition, std::chrono::seconds timeout = 20s) {
    const auto end = Clock::now() + timeout;
    PipelineSnapshot s = pipeline.Snapshot();
    while (!condition(s) && Clock::now() < end) {
      std::this_thread::sleep_for(20ms);
      s = pipeline.Snapshot();
    }
    return s;
  }
};

TEST(Pipeline, FramesFlowAndAreEncodedOnlyWhenWatched) {
  Harness h;
  h.pipeline.Start();
  PipelineSnapshot s = h.WaitFor([](const PipelineSnapshot& s) { return s.frame_sequence >= 5; });
  ASSERT_GE(s.frame_sequence, 5u);
  EXPECT_TRUE(s.stereo_fresh);
  EXPECT_TRUE(s.arm_fresh);
  ASSERT_TRUE(s.nearest_surface_mm.has_value());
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
  EXPECT_EQ(stages, (std::vector<std::string>{"capture", "rectify", "match", "depth", "nearest",
                                              "overlay", "encode"}));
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

TEST(Pipeline, StopsPromptly) {
  Harness h;
  h.pipeline.Start();
  h.WaitFor([](const PipelineSnapshot& s) { return s.has_frame; });
  const auto start = Clock::now();
  h.pipeline.Stop();
  EXPECT_LT(Clock::now() - start, 1s);
}

}  // namespace
}  // namespace rovdepth::pipeline
