// Exception barriers: a stage that throws (a camera's Grab, a matcher) is counted, shown on the
// video and in the snapshot, and the pipeline goes on; one that keeps failing is reported down
// and retried slowly, not in a hot loop; once it works again frames flow as before.

#include <chrono>
#include <thread>

#include <gtest/gtest.h>
#include <opencv2/imgcodecs.hpp>

#include "pipeline/pipeline.h"
#include "pipeline/pipeline_harness.h"

namespace rovdepth::pipeline {
namespace {
using namespace std::chrono_literals;
using testing::Harness;
using testing::HasRedBanner;

const StageHealth& Health(const PipelineSnapshot& s, Stage stage) {
  return s.stage_health[static_cast<int>(stage)];
}

cv::Mat LatestOverlay(const Pipeline& pipeline) {
  const auto jpeg = pipeline.LatestOverlayJpeg();
  return jpeg ? cv::imdecode(jpeg->bytes, cv::IMREAD_COLOR) : cv::Mat();
}

TEST(StageFailures, AThrowingMatcherIsCountedShownOnTheVideoAndRecoveredFrom) {
  Harness h;
  h.pipeline.SetOverlayViewers(1);
  h.pipeline.Start();
  PipelineSnapshot s = h.WaitFor([](const auto& s) { return s.frame_sequence >= 3; });
  ASSERT_GE(s.frame_sequence, 3u);
  EXPECT_EQ(Health(s, Stage::kMatch).errors, 0u);
  EXPECT_FALSE(HasRedBanner(LatestOverlay(h.pipeline))) << "a banner while all is well";

  h.matcher->fail = true;
  s = h.WaitFor([](const auto& s) { return Health(s, Stage::kMatch).consecutive >= 3; });
  const StageHealth& failing = Health(s, Stage::kMatch);
  ASSERT_GE(failing.consecutive, 3u);
  EXPECT_GE(failing.errors, failing.consecutive);
  EXPECT_EQ(failing.stage, "match");
  EXPECT_NE(failing.last_error.find("matcher broke (test)"), std::string::npos)
      << failing.last_error;
  EXPECT_GE(failing.last_error_age_ms, 0);
  EXPECT_EQ(Health(s, Stage::kCapture).errors, 0u) << "another stage blamed";

  // The picture the pilot sees says so (re-sent with a banner while no frame comes).
  const uint64_t frozen_at = s.frame_sequence;
  ASSERT_TRUE(h.WaitFor([&](const auto&) { return HasRedBanner(LatestOverlay(h.pipeline)); }, 3s)
                  .has_frame);
  EXPECT_TRUE(HasRedBanner(LatestOverlay(h.pipeline))) << "no banner on the video";
  EXPECT_LE(h.pipeline.Snapshot().frame_sequence, frozen_at + 1) << "frames while failing";

  h.matcher->fail = false;
  s = h.WaitFor([&](const auto& s) { return s.frame_sequence >= frozen_at + 5; });
  EXPECT_GE(s.frame_sequence, frozen_at + 5) << "no frames after the matcher recovered";
  EXPECT_EQ(Health(s, Stage::kMatch).consecutive, 0u);
  EXPECT_FALSE(Health(s, Stage::kMatch).down);
  EXPECT_GE(Health(s, Stage::kMatch).errors, failing.errors) << "the count is a history";
  h.pipeline.Stop();
}

TEST(StageFailures, AStageThatKeepsFailingIsDownAndRetriedOnceASecond) {
  Harness h;
  h.matcher->fail = true;  // from the first frame on: nothing was ever measured
  h.pipeline.SetOverlayViewers(1);
  h.pipeline.Start();
  PipelineSnapshot s = h.WaitFor([](const auto& s) { return Health(s, Stage::kMatch).down; });
  ASSERT_TRUE(Health(s, Stage::kMatch).down);
  EXPECT_GE(Health(s, Stage::kMatch).consecutive, kStageDownAfterFailures);
  EXPECT_FALSE(s.has_frame);

  // Viewers are not left with nothing: a dark picture that says why.
  const auto jpeg = h.pipeline.LatestOverlayJpeg();
  ASSERT_NE(jpeg, nullptr) << "nothing published for the viewers of a pipeline that failed";
  EXPECT_TRUE(jpeg->placeholder) << "a placeholder must not pass for a stereo frame";
  const cv::Mat picture = cv::imdecode(jpeg->bytes, cv::IMREAD_COLOR);
  EXPECT_EQ(picture.size(), cv::Size(320, 240));
  EXPECT_TRUE(HasRedBanner(picture));

  // Down: retried at about one a second (the camera runs at 50 fps; a hot loop would try ~50).
  const int calls_before = h.matcher->calls;
  std::this_thread::sleep_for(2500ms);
  const int retries = h.matcher->calls - calls_before;
  EXPECT_GE(retries, 1) << "a down stage must still be retried";
  EXPECT_LE(retries, 5) << "a down stage retried in a hot loop";

  h.matcher->fail = false;
  s = h.WaitFor([](const auto& s) { return s.has_frame && !Health(s, Stage::kMatch).down; });
  EXPECT_TRUE(s.has_frame) << "never recovered";
  EXPECT_FALSE(Health(s, Stage::kMatch).down);
  h.pipeline.Stop();
}

TEST(StageFailures, AThrowingCameraIsCountedAndTheCaptureThreadGoesOn) {
  Harness h;
  h.pipeline.Start();
  PipelineSnapshot s = h.WaitFor([](const auto& s) { return s.frame_sequence >= 2; });
  ASSERT_GE(s.frame_sequence, 2u);
  h.source.fail = true;
  s = h.WaitFor([](const auto& s) { return Health(s, Stage::kCapture).errors >= 3; });
  EXPECT_GE(Health(s, Stage::kCapture).errors, 3u);
  EXPECT_NE(Health(s, Stage::kCapture).last_error.find("camera unplugged"), std::string::npos);
  const uint64_t before = s.frame_sequence;
  h.source.fail = false;
  s = h.WaitFor([&](const auto& s) { return s.frame_sequence >= before + 3; });
  EXPECT_GE(s.frame_sequence, before + 3) << "the capture thread did not go on";
  EXPECT_EQ(Health(s, Stage::kCapture).consecutive, 0u);
  h.pipeline.Stop();
}

}  // namespace
}  // namespace rovdepth::pipeline
