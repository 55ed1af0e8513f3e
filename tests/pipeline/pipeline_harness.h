#pragma once
// The pipeline tests' sources and harness: a textured fronto-parallel plane 1 m in front of a
// small 320x240 rig, a joint source at 50 Hz that the test can silence, the pipeline with SGBM.
// The camera and the matcher throw on demand (as a GigE camera's Grab or OpenCV inside a matcher
// can), for the tests of the pipeline's exception barriers.

#include <atomic>
#include <chrono>
#include <memory>
#include <stdexcept>
#include <thread>

#include <opencv2/imgproc.hpp>

#include "pipeline/pipeline.h"
#include "stereo/sgbm_matcher.h"

namespace rovdepth::pipeline::testing {
using namespace std::chrono_literals;
using Clock = std::chrono::steady_clock;

inline camera::StereoRig SmallRig() {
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
  std::string type() const override { return "test"; }
  void Start() override {}
  void Stop() override {}
  sources::SourceHealth health() const override { return {}; }
  bool Grab(sources::StereoFrame& frame, sources::SteadyTime deadline) override {
    const auto next = last_ + 20ms;
    if (next > deadline) {
      std::this_thread::sleep_until(deadline);
      return false;
    }
    std::this_thread::sleep_until(next);
    last_ = Clock::now();
    if (fail) throw std::runtime_error("camera unplugged (test)");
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
  std::atomic<bool> paused{false}, wrong_size{false}, fail{false};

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
  std::string type() const override { return "test"; }
  const sources::JointHistory& history() const override { return history_; }
  void Start() override {}  // samples from construction
  void Stop() override {}
  sources::SourceHealth health() const override {
    sources::SourceHealth health;
    health.state = silent ? sources::HealthState::kTimedOut : sources::HealthState::kOk;
    if (silent) health.reason = "the test silenced it";
    return health;
  }
  std::atomic<bool> silent{false};

 private:
  sources::JointHistory history_;
  std::atomic<bool> stop_{false};
  std::thread thread_;
};

inline geometry::ArmParameters TestArmParameters() {
  geometry::ArmParameters p;
  const double pi = 3.14159265358979323846;
  p.dh = {{{0, 229, 0, pi / 2}, {0, 0, 450, pi}, {pi / 2, 0, 0, -pi / 2}, {0, 225, 0, 0}}};
  p.four_bar = {60, 0.35, 80, 0.17};
  p.tool = {150, 0};
  p.limits = {{{-pi / 2, 0.35}, {-0.17, 1.4}, {0, 0.79}, {0, pi}, {0, pi / 2}}};
  return p;
}

// SGBM (disparities 0..63), or an OpenCV exception while `fail` is set.
class FailableMatcher final : public stereo::Matcher {
 public:
  FailableMatcher() : sgbm_(Params()) {}
  std::string name() const override { return sgbm_.name(); }
  void Match(const cv::Mat& left, const cv::Mat& right, cv::Mat& disparity) override {
    ++calls;
    // The error OpenCV itself raises for a failed check, as a real matcher would meet it.
    if (fail) CV_Error(cv::Error::StsInternal, "matcher broke (test)");
    sgbm_.Match(left, right, disparity);
    if (half_size) {
      // As ELAS with `subsampling` gives it: every second row and column.
      cv::Mat half(disparity.rows / 2, disparity.cols / 2, CV_32FC1);
      for (int r = 0; r < half.rows; ++r)
        for (int c = 0; c < half.cols; ++c)
          half.at<float>(r, c) = disparity.at<float>(2 * r, 2 * c);
      disparity = half;
    }
  }
  std::vector<stereo::StageTime> stage_times() const override { return sgbm_.stage_times(); }
  std::atomic<bool> fail{false};
  std::atomic<bool> half_size{false};  // every second row and column, like a subsampling matcher
  std::atomic<int> calls{0};

 private:
  static stereo::SgbmParams Params() {
    stereo::SgbmParams sgbm;
    sgbm.disp_max = 63;
    return sgbm;
  }
  stereo::SgbmMatcher sgbm_;
};

// The plane source gives a frame every 20 ms: the harness's overlay stream takes every one
// (streams.overlay.max_fps would otherwise thin it to 30 fps).
inline StreamOptions EveryFrameStreams() {
  StreamOptions streams;
  streams.overlay.max_fps = 60;
  return streams;
}

struct Harness {
  PlaneSource source{SmallRig()};
  TestArm arm;
  FailableMatcher* matcher = nullptr;  // owned by the pipeline's frame processor
  Pipeline pipeline;
  explicit Harness(const StalenessOptions& staleness = {})
      : pipeline(source, arm, MakeProcessor(matcher),
                 {depth::OverlayOptions{}, {200, 100}, staleness, EveryFrameStreams()}) {}
  static std::unique_ptr<FrameProcessor> MakeProcessor(FailableMatcher*& matcher) {
    auto owned = std::make_unique<FailableMatcher>();
    matcher = owned.get();
    return std::make_unique<FrameProcessor>(SmallRig(), std::move(owned),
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

// Whether the top band of a decoded overlay is the red warning banner (BGR).
inline bool HasRedBanner(const cv::Mat& bgr) {
  if (bgr.empty()) return false;
  const cv::Vec3b corner = bgr.at<cv::Vec3b>(2, 2);
  return corner[2] > 150 && corner[0] < 60 && corner[1] < 60;
}

}  // namespace rovdepth::pipeline::testing
