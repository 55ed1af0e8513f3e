#pragma once
// Pipeline parts whose failures a test switches on: a stereo source and a matcher that throw on
// demand (as a GigE camera's Grab or OpenCV inside a matcher can), and an arm that reports a
// fixed pose at 50 Hz. The scene is a textured fronto-parallel plane 1 m from a 320x240 rig
// (f = 300 px, B = 100 mm), so the disparity is 30 px everywhere.

#include <atomic>
#include <chrono>
#include <memory>
#include <stdexcept>
#include <thread>

#include <opencv2/core.hpp>
#include <opencv2/imgproc.hpp>

#include "pipeline/frame_processor.h"
#include "pipeline/pipeline.h"
#include "sources/joint_source.h"
#include "sources/stereo_source.h"
#include "stereo/sgbm_matcher.h"

namespace rovdepth::pipeline::testing {

inline camera::StereoRig PlaneRig() {
  camera::StereoRig rig;
  rig.image_size = {320, 240};
  rig.left.fx_px = rig.left.fy_px = 300;
  rig.left.cx_px = 159.5;
  rig.left.cy_px = 119.5;
  rig.right = rig.left;
  rig.right_from_left = geometry::RigidTransform::Translation({-100, 0, 0});
  return rig;
}

class FailableSource final : public sources::StereoSource {
 public:
  FailableSource() : rig_(PlaneRig()) {
    cv::Mat wide(rig_.image_size.height, rig_.image_size.width + 64, CV_8UC1);
    cv::randu(wide, 0, 255);
    cv::GaussianBlur(wide, wide, {3, 3}, 0.8);
    constexpr int kDisparity = 30;  // f * B / z = 300 * 100 / 1000
    left_ = wide(cv::Rect(0, 0, rig_.image_size.width, rig_.image_size.height)).clone();
    right_ = wide(cv::Rect(kDisparity, 0, rig_.image_size.width, rig_.image_size.height)).clone();
  }
  std::string name() const override { return "failable plane"; }
  const camera::StereoRig& rig() const override { return rig_; }
  bool Grab(sources::StereoFrame& frame, sources::SteadyTime deadline) override {
    using namespace std::chrono_literals;
    const auto next = last_ + 20ms;
    if (next > deadline) {
      std::this_thread::sleep_until(deadline);
      return false;
    }
    std::this_thread::sleep_until(next);
    last_ = std::chrono::steady_clock::now();
    ++grabs;
    if (fail) throw std::runtime_error("camera unplugged (test)");
    left_.copyTo(frame.left);
    right_.copyTo(frame.right);
    frame.sequence = ++sequence_;
    frame.capture_time = last_;
    frame.capture_unix_us = 1'700'000'000'000'000 + static_cast<int64_t>(sequence_);
    return true;
  }
  std::atomic<bool> fail{false};
  std::atomic<int> grabs{0};

 private:
  camera::StereoRig rig_;
  cv::Mat left_, right_;
  uint64_t sequence_ = 0;
  sources::SteadyTime last_ = std::chrono::steady_clock::now();
};

// SGBM, or an OpenCV exception while `fail` is set.
class FailableMatcher final : public stereo::Matcher {
 public:
  FailableMatcher() : sgbm_(Params()) {}
  std::string name() const override { return "failable sgbm"; }
  void Match(const cv::Mat& left, const cv::Mat& right, cv::Mat& disparity) override {
    ++calls;
    // The error OpenCV itself raises for a failed check, as a real matcher would meet it.
    if (fail) CV_Error(cv::Error::StsInternal, "matcher broke (test)");
    sgbm_.Match(left, right, disparity);
  }
  std::vector<stereo::StageTime> stage_times() const override { return sgbm_.stage_times(); }
  std::atomic<bool> fail{false};
  std::atomic<int> calls{0};

 private:
  static stereo::SgbmParams Params() {
    stereo::SgbmParams sgbm;
    sgbm.disp_max = 63;
    return sgbm;
  }
  stereo::SgbmMatcher sgbm_;
};

// Joint samples at 50 Hz from a thread.
class SteadyArm final : public sources::JointSource {
 public:
  SteadyArm()
      : thread_([this] {
          uint64_t sequence = 0;
          while (!stop_) {
            history_.Push({geometry::JointVector{0, 0.5, 0.2, 1.0, 0.5},
                           std::chrono::steady_clock::now(), ++sequence});
            std::this_thread::sleep_for(std::chrono::milliseconds(20));
          }
        }) {}
  ~SteadyArm() override {
    stop_ = true;
    thread_.join();
  }
  std::string name() const override { return "steady arm"; }
  const sources::JointHistory& history() const override { return history_; }

 private:
  sources::JointHistory history_;
  std::atomic<bool> stop_{false};
  std::thread thread_;
};

inline geometry::ArmParameters PlaneArmParameters() {
  geometry::ArmParameters p;
  const double pi = 3.14159265358979323846;
  p.dh = {{{0, 229, 0, pi / 2}, {0, 0, 450, pi}, {pi / 2, 0, 0, -pi / 2}, {0, 225, 0, 0}}};
  p.four_bar = {60, 0.35, 80, 0.17};
  p.tool = {150, 0};
  p.limits = {{{-pi / 2, 0.35}, {-0.17, 1.4}, {0, 0.79}, {0, pi}, {0, pi / 2}}};
  return p;
}

// The source, matcher, arm and a pipeline over them. `matcher` stays owned by the pipeline.
struct FailablePipeline {
  FailableSource source;
  SteadyArm arm;
  FailableMatcher* matcher = nullptr;
  std::unique_ptr<Pipeline> pipeline;

  FailablePipeline() {
    auto owned = std::make_unique<FailableMatcher>();
    matcher = owned.get();
    pipeline = std::make_unique<Pipeline>(
        source, arm,
        std::make_unique<FrameProcessor>(PlaneRig(), std::move(owned),
                                         geometry::ArmModel(PlaneArmParameters()),
                                         geometry::RigidTransform::Identity()),
        PipelineSettings{depth::OverlayOptions{}, {200, 100}, StalenessOptions{}});
  }
  // Polls the snapshot until `condition` holds or `timeout` passes; returns the last snapshot.
  template <typename Condition>
  PipelineSnapshot WaitFor(Condition condition,
                           std::chrono::milliseconds timeout = std::chrono::seconds(20)) {
    const auto end = std::chrono::steady_clock::now() + timeout;
    PipelineSnapshot s = pipeline->Snapshot();
    while (!condition(s) && std::chrono::steady_clock::now() < end) {
      std::this_thread::sleep_for(std::chrono::milliseconds(10));
      s = pipeline->Snapshot();
    }
    return s;
  }
};

// Whether the top band of a JPEG is the red warning banner (BGR, red > 150, blue < 60).
inline bool HasRedBanner(const cv::Mat& bgr) {
  if (bgr.empty()) return false;
  const cv::Vec3b corner = bgr.at<cv::Vec3b>(2, 2);
  return corner[2] > 150 && corner[0] < 60 && corner[1] < 60;
}

}  // namespace rovdepth::pipeline::testing
