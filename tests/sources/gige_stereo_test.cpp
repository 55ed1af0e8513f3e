// GigeStereoSource against the real Aravis stack and two arv-fake-gv-camera-0.8 (issue 9 §2).
// Runs as one CTest test inside a network namespace (tests/support/in_gige_namespace.sh): the
// fake cameras need 127.0.0.1 and 127.0.0.2 on loopback, which is only done there.

#include <gtest/gtest.h>

#include <chrono>
#include <cmath>
#include <memory>
#include <thread>

#include <opencv2/core.hpp>

#include "sources/gige_stereo.h"
#include "sources/gige_testing.h"

namespace rovdepth::sources {
namespace {

using namespace std::chrono_literals;
using Clock = std::chrono::steady_clock;
using test_support::FakeGigeCamera;

camera::StereoRig RigOf(int width, int height) {
  camera::StereoRig rig;
  rig.image_size = {width, height};
  return rig;
}

GigeOptions FakePair() {
  GigeOptions options;
  options.left_camera = "127.0.0.1";
  options.right_camera = "127.0.0.2";
  options.width_px = 1280;
  options.height_px = 960;
  options.fps = 30;
  options.trigger = GigeTrigger::kSoftware;
  options.pairing_tolerance_ms = 5;
  options.frame_timeout_ms = 500;
  options.reconnect_interval_ms = 200;
  return options;
}

// Two free-running fake cameras: they keep a constant phase (measured in phase within a
// millisecond), so half a period pairs every frame; their start is quicker than a software
// triggered one's.
GigeOptions FreeRunningPair() {
  GigeOptions options = FakePair();
  options.trigger = GigeTrigger::kFreeRun;
  options.pairing_tolerance_ms = 17;
  return options;
}

// Grabs for `duration`; the pairs' sequences and sizes go to `sequences`.
int GrabFor(GigeStereoSource& source, std::chrono::milliseconds duration,
            std::vector<uint64_t>* sequences = nullptr, StereoFrame* last = nullptr) {
  StereoFrame frame;
  int count = 0;
  const auto end = Clock::now() + duration;
  while (Clock::now() < end) {
    if (!source.Grab(frame, std::min(end, Clock::now() + 100ms))) continue;
    ++count;
    if (sequences) sequences->push_back(frame.sequence);
  }
  if (last) *last = frame;
  return count;
}

// Waits until `health` satisfies `ready`; the time it took, or nullopt at `timeout`.
template <class Ready>
std::optional<double> SecondsUntil(const GigeStereoSource& source, Ready ready,
                                   std::chrono::milliseconds timeout) {
  const auto start = Clock::now();
  while (Clock::now() - start < timeout) {
    if (ready(source.health())) return std::chrono::duration<double>(Clock::now() - start).count();
    std::this_thread::sleep_for(5ms);
  }
  return std::nullopt;
}

class GigeStereoTest : public ::testing::Test {
 protected:
  void SetUp() override {
    ASSERT_TRUE(test_support::HasSecondLoopbackAddress())
        << "run through tests/support/in_gige_namespace.sh (127.0.0.2 must be on lo)";
    std::string why;
    ASSERT_TRUE(left_.Start(why)) << why;
    ASSERT_TRUE(right_.Start(why)) << why;
  }
  FakeGigeCamera left_{"127.0.0.1", "ROVL"};
  FakeGigeCamera right_{"127.0.0.2", "ROVR"};
};

TEST_F(GigeStereoTest, DeliversPairedFullSizeFramesAtTheSetRate) {
  GigeOptions options = FakePair();
  options.trigger = GigeTrigger::kFreeRun;
  // Two free-running cameras keep a constant phase: half a period pairs every frame.
  options.pairing_tolerance_ms = 17;
  GigeStereoSource source(RigOf(1280, 960), options);
  source.Start();
  ASSERT_TRUE(SecondsUntil(
      source, [](const SourceHealth& h) { return h.state == HealthState::kOk; }, 10s))
      << source.health().reason;
  GrabFor(source, 300ms);  // past the first frames
  std::vector<uint64_t> sequences;
  StereoFrame last;
  const auto grab_time = 3s;
  const int pairs = GrabFor(source, grab_time, &sequences, &last);
  EXPECT_GE(pairs, 0.8 * 30 * 3) << "30 fps for 3 s";
  EXPECT_LE(pairs, 1.1 * 30 * 3);
  for (size_t i = 1; i < sequences.size(); ++i) EXPECT_GT(sequences[i], sequences[i - 1]);
  EXPECT_EQ(last.left.cols, 1280);
  EXPECT_EQ(last.left.rows, 960);
  EXPECT_EQ(last.left.type(), CV_8UC1);
  EXPECT_EQ(last.right.size(), last.left.size());
  EXPECT_LE(source.pairing_stats().last_skew_ms, options.pairing_tolerance_ms);
  EXPECT_LE(Clock::now() - last.capture_time, 500ms) << "the capture time is recent";
  EXPECT_GE(Clock::now() - last.capture_time, 0ms) << "and not in the future";
  const SourceHealth health = source.health();
  ASSERT_EQ(health.channels.size(), 2u);
  EXPECT_EQ(health.channels[0].name, "left");
  EXPECT_NE(health.channels[0].detail.find("127.0.0.1"), std::string::npos)
      << health.channels[0].detail;
  EXPECT_NE(health.channels[1].detail.find("frames/s"), std::string::npos)
      << health.channels[1].detail;
  EXPECT_GT(health.counters.at("left frames"), 80u);
  EXPECT_GT(health.counters.at("pairs"), 80u);
  EXPECT_GT(health.counters.at("bytes/s"), 20'000'000u) << "2 x 1280 x 960 x 30";
  const auto stop_start = Clock::now();
  source.Stop();
  EXPECT_LT(Clock::now() - stop_start, 100ms);
}

TEST_F(GigeStereoTest, BayerAndRgbFramesArriveAsBgr) {
  for (const char* format : {"BayerRG8", "BayerGB8", "RGB8"}) {
    SCOPED_TRACE(format);
    GigeOptions options = FreeRunningPair();
    options.pixel_format = format;
    options.fps = 10;  // RGB8 is three times the bytes of Mono8
    options.pairing_tolerance_ms = 50;
    GigeStereoSource source(RigOf(1280, 960), options);
    source.Start();
    ASSERT_TRUE(SecondsUntil(
        source, [](const SourceHealth& h) { return h.state == HealthState::kOk; }, 10s))
        << source.health().reason;
    StereoFrame last;
    EXPECT_GT(GrabFor(source, 1s, nullptr, &last), 3);
    EXPECT_EQ(last.left.type(), CV_8UC3);
    EXPECT_EQ(last.right.type(), CV_8UC3);
    EXPECT_EQ(last.left.cols, 1280);
    EXPECT_GT(cv::norm(last.left, cv::NORM_L1), 0) << "not a black image";
  }
}

// The fake camera looks for a software trigger on its own clock, so a trigger now and then waits
// for the next look (or two fall into one), and its first triggered frames may take a few seconds
// to come in step: the rate is looser than in free run, the skew within the 5 ms tolerance.
TEST_F(GigeStereoTest, SoftwareTriggeredCamerasPairWithinTheTolerance) {
  const GigeOptions options = FakePair();
  GigeStereoSource source(RigOf(1280, 960), options);
  source.Start();
  ASSERT_TRUE(SecondsUntil(
      source, [](const SourceHealth& h) { return h.state == HealthState::kOk; }, 10s))
      << source.health().reason;
  const auto flowing_by = Clock::now() + 8s;
  while (Clock::now() < flowing_by && GrabFor(source, 500ms) < 10) {
  }
  const SourceHealth before = source.health();
  const int pairs = GrabFor(source, 2s);
  const SourceHealth after = source.health();
  // The rate is the bench's to measure (29.8 pairs/s alone; far less on a loaded machine, where
  // the fake camera's own clock lags): here, that pairs come, no faster than triggered, and that
  // both cameras are triggered alike.
  EXPECT_GE(pairs, 10);
  EXPECT_LE(pairs, 1.1 * 30 * 2);
  EXPECT_LE(source.pairing_stats().last_skew_ms, options.pairing_tolerance_ms);
  const auto frames = [](const SourceHealth& h, const char* side) {
    return static_cast<double>(h.counters.at(std::string(side) + " frames"));
  };
  EXPECT_NEAR(frames(after, "left") - frames(before, "left"),
              frames(after, "right") - frames(before, "right"), 5);
}

TEST_F(GigeStereoTest, AKilledCameraIsNamedAndFramesReturnWhenItIsBack) {
  const GigeOptions options = FreeRunningPair();
  GigeStereoSource source(RigOf(1280, 960), options);
  source.Start();
  ASSERT_TRUE(SecondsUntil(
      source, [](const SourceHealth& h) { return h.state == HealthState::kOk; }, 10s))
      << source.health().reason;
  ASSERT_GT(GrabFor(source, 1s), 15);

  right_.Kill();
  const auto lost = SecondsUntil(
      source,
      [](const SourceHealth& h) {
        return (h.state == HealthState::kTimedOut || h.state == HealthState::kNoDevice) &&
               h.reason.find("right camera") != std::string::npos &&
               h.reason.find("127.0.0.2") != std::string::npos;
      },
      std::chrono::milliseconds(options.frame_timeout_ms) + 2s);
  ASSERT_TRUE(lost) << source.health().reason;
  EXPECT_LE(*lost, options.frame_timeout_ms / 1000.0 + 0.3) << source.health().reason;
  std::printf("gige: camera killed -> health %s after %.0f ms: %s\n",
              std::string(Name(source.health().state)).c_str(), *lost * 1000,
              source.health().reason.c_str());
  EXPECT_FALSE(source.health().channels.at(1).ok);
  EXPECT_TRUE(source.health().channels.at(0).ok);
  GrabFor(source, 100ms);  // a pair made just before the loss was seen
  EXPECT_EQ(GrabFor(source, 300ms), 0) << "no pairs with one camera";

  const auto back_start = Clock::now();
  std::string why;
  ASSERT_TRUE(right_.Start(why, 10s, /*wait_answering=*/false)) << why;
  StereoFrame frame;
  bool back = false;
  while (!back && Clock::now() - back_start < 10s) back = source.Grab(frame, Clock::now() + 100ms);
  ASSERT_TRUE(back) << source.health().reason;
  std::printf("gige: camera restarted -> pairs again %.0f ms after it was started\n",
              std::chrono::duration<double, std::milli>(Clock::now() - back_start).count());
  EXPECT_GT(GrabFor(source, 1s), 20);
  EXPECT_EQ(source.health().state, HealthState::kOk) << source.health().reason;
  EXPECT_GT(source.health().counters.at("unpaired"), 0u);
}

TEST_F(GigeStereoTest, ControlsChangeLiveAndAreReadBackFromTheCameras) {
  GigeOptions options = FakePair();
  options.trigger = GigeTrigger::kFreeRun;
  options.pairing_tolerance_ms = 34;  // half a period at the new 15 fps: the cameras' new phase
  GigeStereoSource source(RigOf(1280, 960), options);
  source.Start();
  ASSERT_TRUE(SecondsUntil(
      source, [](const SourceHealth& h) { return h.state == HealthState::kOk; }, 10s))
      << source.health().reason;
  EXPECT_DOUBLE_EQ(source.readback(0).exposure_us, options.exposure_us);
  const GigeControls wanted{20000, 5, 15};
  source.SetControls(wanted);
  const auto start = Clock::now();
  while (Clock::now() - start < 2s && !(std::abs(source.readback(0).fps - wanted.fps) < 0.01 &&
                                        std::abs(source.readback(1).fps - wanted.fps) < 0.01))
    std::this_thread::sleep_for(5ms);
  for (int side : {0, 1}) {
    const GigeReadback read = source.readback(side);
    ASSERT_TRUE(read.valid);
    EXPECT_DOUBLE_EQ(read.exposure_us, wanted.exposure_us) << side;
    EXPECT_DOUBLE_EQ(read.gain, wanted.gain) << side;
    EXPECT_NEAR(read.fps, wanted.fps, 0.01) << side;  // the fake camera keeps a period in us
  }
  GrabFor(source, 300ms);
  const int pairs = GrabFor(source, 2s);
  EXPECT_GE(pairs, 0.7 * 15 * 2);
  EXPECT_LE(pairs, 1.2 * 15 * 2) << "the new frame rate";
}

TEST_F(GigeStereoTest, ASelectorThatMatchesNothingIsNamed) {
  GigeOptions options = FakePair();
  options.right_camera = "NO-SUCH-CAMERA";
  GigeStereoSource source(RigOf(1280, 960), options);
  source.Start();
  const auto named = SecondsUntil(
      source,
      [](const SourceHealth& h) {
        return h.state == HealthState::kNoDevice &&
               h.reason.find("NO-SUCH-CAMERA: not found") != std::string::npos;
      },
      5s);
  ASSERT_TRUE(named) << source.health().reason;
  EXPECT_NE(source.health().channels.at(1).detail.find("NO-SUCH-CAMERA"), std::string::npos);
  EXPECT_EQ(GrabFor(source, 200ms), 0);
  // Stop while a discovery may be under way: it is left to finish on its own thread.
  const auto stop_start = Clock::now();
  source.Stop();
  EXPECT_LT(Clock::now() - stop_start, 100ms);
}

TEST_F(GigeStereoTest, AnAddressWhereNothingAnswersIsNamedAndStopIsPrompt) {
  GigeOptions options = FakePair();
  options.left_camera = "127.0.0.3";
  GigeStereoSource source(RigOf(1280, 960), options);
  source.Start();
  std::this_thread::sleep_for(200ms);  // the open is waiting for an answer
  const auto stop_start = Clock::now();
  source.Stop();
  EXPECT_LT(Clock::now() - stop_start, 100ms);
  source.Start();
  const auto named = SecondsUntil(
      source,
      [](const SourceHealth& h) {
        return h.state == HealthState::kNoDevice && h.reason.find("127.0.0.3") != std::string::npos;
      },
      6s);
  EXPECT_TRUE(named) << source.health().reason;
}

}  // namespace
}  // namespace rovdepth::sources
