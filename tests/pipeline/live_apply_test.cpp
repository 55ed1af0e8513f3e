// Changes while the pipeline runs (issue 8): Pipeline::Apply returns applies_from_frame, and every
// frame from it on is shown with the new values (overlay colour, staleness limit), measured with a
// new rectifier's geometry, and matched by a new matcher; a matcher swap never stops the video.

#include <algorithm>
#include <atomic>
#include <chrono>
#include <mutex>
#include <thread>
#include <vector>

#include <gtest/gtest.h>
#include <opencv2/calib3d.hpp>
#include <opencv2/imgcodecs.hpp>
#include <opencv2/imgproc.hpp>

#include "pipeline/pipeline.h"
#include "pipeline/pipeline_harness.h"
#include "stereo/elas_matcher.h"
#include "stereo/sgbm_matcher.h"

namespace rovdepth::pipeline {
namespace {
using namespace std::chrono_literals;
using testing::Clock;
using testing::Harness;

// The nearest-surface reading of the harness's plane (pipeline_test.cpp derives it).
constexpr double kNearestPlaneMm = 725.18;
constexpr double kNearestPlaneToleranceMm = 1.0;

// Every overlay JPEG the pipeline publishes, as a viewer would take it.
struct JpegLog {
  std::mutex mutex;
  std::vector<std::shared_ptr<const EncodedImage>> images;
  std::vector<Clock::time_point> times;
  Pipeline* attached = nullptr;
  // The pipeline's threads call back into this log: they must be gone before it is (a test's
  // log is declared after its harness, so it dies first).
  ~JpegLog() {
    if (attached) attached->Stop();
  }
  void Attach(Pipeline& pipeline) {
    attached = &pipeline;
    pipeline.SetPublishCallback([this, &pipeline] {
      auto jpeg = pipeline.LatestOverlayJpeg();
      std::lock_guard lock(mutex);
      if (jpeg && (images.empty() || images.back()->sequence != jpeg->sequence)) {
        images.push_back(std::move(jpeg));
        times.push_back(Clock::now());
      }
    });
  }
  // The images of frames >= `sequence`, once `count` of them have come (or the timeout).
  std::vector<std::shared_ptr<const EncodedImage>> From(uint64_t sequence, size_t count) {
    const auto end = Clock::now() + 20s;
    while (Clock::now() < end) {
      {
        std::lock_guard lock(mutex);
        std::vector<std::shared_ptr<const EncodedImage>> from;
        for (const auto& image : images)
          if (!image->placeholder && image->frame_sequence >= sequence) from.push_back(image);
        if (from.size() >= count) return from;
      }
      std::this_thread::sleep_for(10ms);
    }
    return {};
  }
};

cv::Vec3b CentreOf(const EncodedImage& jpeg) {
  const cv::Mat bgr = cv::imdecode(jpeg.bytes, cv::IMREAD_COLOR);
  return bgr.at<cv::Vec3b>(bgr.rows / 2, bgr.cols / 2);
}

bool Near(const cv::Vec3b& a, const cv::Vec3b& b, int tolerance) {
  for (int c = 0; c < 3; ++c)
    if (std::abs(a[c] - b[c]) > tolerance) return false;
  return true;
}

TEST(LiveApply, OverlayChangeShowsFromTheReturnedFrameOn) {
  Harness h;
  JpegLog log;
  log.Attach(h.pipeline);
  h.pipeline.SetOverlayViewers(1);
  h.pipeline.Start();
  ASSERT_FALSE(log.From(0, 3).empty());
  // The plane is 725..760 mm from the tool tip at the image centre: below a minimum of
  // 1000 mm it takes the map's nearest colour, drawn opaque.
  PipelineSettings next = h.pipeline.settings();
  next.overlay.min_distance_mm = 1000;
  next.overlay.max_distance_mm = 3000;
  next.overlay.alpha = 1;
  next.overlay.colormap = depth::ColormapKind::kColourBlindSafe;
  const uint64_t applies_from_frame = h.pipeline.Apply(next);
  const cv::Vec3b near_colour =
      depth::DistanceColormap(1000, 3000, depth::ColormapKind::kColourBlindSafe).BgrOf(0);
  const auto after = log.From(applies_from_frame, 10);
  ASSERT_EQ(after.size(), 10u) << "no frames after the change";
  for (const auto& jpeg : after) {
    EXPECT_TRUE(Near(CentreOf(*jpeg), near_colour, 12))
        << "frame " << jpeg->frame_sequence << " (applies from " << applies_from_frame << ") shows "
        << CentreOf(*jpeg) << ", expected " << near_colour;
    EXPECT_EQ(jpeg->settings_revision, 1u) << "frame " << jpeg->frame_sequence;
  }
  // The old look was not already this colour (so the test can fail).
  std::lock_guard lock(log.mutex);
  EXPECT_FALSE(Near(CentreOf(*log.images.front()), near_colour, 12));
  EXPECT_EQ(log.images.front()->settings_revision, 0u);
}

TEST(LiveApply, StalenessLimitChangeShowsFromTheReturnedFrameOn) {
  Harness h(StalenessOptions{1000, 60000});
  JpegLog log;
  log.Attach(h.pipeline);
  h.pipeline.SetOverlayViewers(1);
  h.pipeline.Start();
  h.WaitFor([](const PipelineSnapshot& s) { return s.frame_sequence >= 3; });
  h.arm.silent = true;  // the joint samples age; a 60 s limit still accepts them
  std::this_thread::sleep_for(400ms);
  const uint64_t quiet_from = h.pipeline.Snapshot().frame_sequence + 1;
  const auto before = log.From(quiet_from, 3);
  ASSERT_EQ(before.size(), 3u);
  for (const auto& jpeg : before)
    EXPECT_FALSE(testing::HasRedBanner(cv::imdecode(jpeg->bytes, cv::IMREAD_COLOR)));
  PipelineSettings next = h.pipeline.settings();
  next.staleness.arm_limit_ms = 200;
  const uint64_t applies_from_frame = h.pipeline.SetSettings(next);
  const auto after = log.From(applies_from_frame, 5);
  ASSERT_EQ(after.size(), 5u);
  for (const auto& jpeg : after)
    EXPECT_TRUE(testing::HasRedBanner(cv::imdecode(jpeg->bytes, cv::IMREAD_COLOR)))
        << "frame " << jpeg->frame_sequence << " from " << applies_from_frame;
  EXPECT_FALSE(h.WaitFor([](const PipelineSnapshot& s) { return !s.arm_fresh; }).arm_fresh);
}

stereo::ElasParams SmallElas() {
  stereo::ElasParams elas;
  elas.disp_max = 63;
  elas.threads = 2;
  return elas;
}
stereo::SgbmParams SmallSgbm() {
  stereo::SgbmParams sgbm;
  sgbm.disp_max = 63;
  return sgbm;
}

// ELAS <-> SGBM 20 times while a viewer takes every JPEG: the video never stops for more than a
// few frame intervals, no stage fails, and the status names the new matcher from
// applies_from_frame on.
TEST(LiveApply, MatcherSwappedTwentyTimesWhileAViewerWatches) {
  Harness h;
  JpegLog log;
  log.Attach(h.pipeline);
  h.pipeline.SetOverlayViewers(1);
  h.pipeline.Start();
  ASSERT_EQ(log.From(0, 5).size(), 5u);
  std::vector<double> frames_in_flight;
  double longest_apply_us = 0, longest_shown_after_ms = 0;
  for (int swap = 0; swap < 20; ++swap) {
    const bool elas = swap % 2 == 0;
    std::shared_ptr<stereo::Matcher> matcher;
    if (elas)
      matcher = std::make_shared<stereo::ElasMatcher>(SmallElas());
    else
      matcher = std::make_shared<stereo::SgbmMatcher>(SmallSgbm());
    const uint64_t newest_shown = h.pipeline.Snapshot().frame_sequence;
    const auto applied_at = Clock::now();
    const uint64_t applies_from_frame =
        h.pipeline.Apply(h.pipeline.settings(), nullptr, std::move(matcher));
    const auto apply_us =
        std::chrono::duration<double, std::micro>(Clock::now() - applied_at).count();
    PipelineSnapshot s = h.WaitFor(
        [&](const PipelineSnapshot& s) { return s.frame_sequence >= applies_from_frame; });
    const double shown_after_ms =
        std::chrono::duration<double, std::milli>(Clock::now() - applied_at).count();
    frames_in_flight.push_back(static_cast<double>(applies_from_frame - newest_shown));
    longest_apply_us = std::max(longest_apply_us, apply_us);
    longest_shown_after_ms = std::max(longest_shown_after_ms, shown_after_ms);
    ASSERT_GE(s.frame_sequence, applies_from_frame) << "swap " << swap;
    EXPECT_EQ(s.matcher_name, elas ? "elas" : "sgbm") << "swap " << swap;
    EXPECT_EQ(s.settings_revision, static_cast<uint64_t>(swap + 1));
    ASSERT_TRUE(s.nearest_surface_mm.has_value());
    EXPECT_NEAR(*s.nearest_surface_mm, kNearestPlaneMm, 5) << (elas ? "elas" : "sgbm");
    // Each matcher serves a few frames before the next swap.
    s = h.WaitFor(
        [&](const PipelineSnapshot& s) { return s.frame_sequence >= applies_from_frame + 2; });
    EXPECT_EQ(s.matcher_name, elas ? "elas" : "sgbm") << "swap " << swap;
  }
  const PipelineSnapshot s = h.pipeline.Snapshot();
  for (const StageHealth& health : s.stage_health) EXPECT_EQ(health.errors, 0u) << health.stage;
  h.pipeline.Stop();
  std::lock_guard lock(log.mutex);
  ASSERT_GT(log.times.size(), 40u);
  std::vector<double> gaps_ms;
  for (size_t i = 1; i < log.times.size(); ++i)
    gaps_ms.push_back(
        std::chrono::duration<double, std::milli>(log.times[i] - log.times[i - 1]).count());
  std::vector<double> sorted = gaps_ms;
  std::sort(sorted.begin(), sorted.end());
  const double median_ms = sorted[sorted.size() / 2];
  const double longest_ms = sorted.back();
  // A few frame intervals (the source gives one every 20 ms); on a shared 2-core machine the
  // first frame of a new ELAS also allocates its buffers.
  EXPECT_LT(longest_ms, std::max(8 * median_ms, 400.0))
      << "median gap " << median_ms << " ms, longest " << longest_ms << " ms";
  std::sort(frames_in_flight.begin(), frames_in_flight.end());
  std::printf(
      "[ figures ] %zu JPEGs over 20 swaps: median gap %.1f ms, longest %.1f ms; Apply took at "
      "most %.0f us; applies_from_frame - newest shown frame: median %.0f, max %.0f; the status "
      "showed the new matcher at most %.0f ms after Apply\n",
      log.times.size(), median_ms, longest_ms, longest_apply_us,
      frames_in_flight[frames_in_flight.size() / 2], frames_in_flight.back(),
      longest_shown_after_ms);
  EXPECT_LT(longest_apply_us, 50000) << "Apply must not wait for a frame";
}

// A rig whose lenses distort (so rectification's alpha changes the rectified focal length), and
// a source that images a textured plane 1 m away through it, exactly.
camera::StereoRig DistortedRig() {
  camera::StereoRig rig = testing::SmallRig();
  for (camera::CameraIntrinsics* c : {&rig.left, &rig.right}) {
    c->k1 = -0.12;
    c->k2 = 0.02;
  }
  return rig;
}

class DistortedPlaneSource final : public sources::StereoSource {
 public:
  explicit DistortedPlaneSource(const camera::StereoRig& rig) : rig_(rig) {
    // The plane's texture: 1 texel per mm over 1.6 x 1.2 m around the optical axis.
    texture_.create(1200, 1600, CV_8UC1);
    cv::randu(texture_, 0, 255);
    cv::GaussianBlur(texture_, texture_, {0, 0}, 2.5);
    cv::normalize(texture_, texture_, 0, 255, cv::NORM_MINMAX);
    const double left_centre_x_mm = 0, right_centre_x_mm = 100;  // right_from_left = -100 mm x
    Image(rig.left, left_centre_x_mm, left_);
    Image(rig.right, right_centre_x_mm, right_);
  }
  std::string name() const override { return "distorted plane"; }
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
    left_.copyTo(frame.left);
    right_.copyTo(frame.right);
    frame.sequence = ++sequence_;
    frame.capture_time = last_;
    return true;
  }

 private:
  // Each raw pixel sees the plane z = 1000 mm (in {C}) along its undistorted ray.
  void Image(const camera::CameraIntrinsics& c, double centre_x_mm, cv::Mat& image) {
    std::vector<cv::Point2f> pixels, rays;
    for (int v = 0; v < rig_.image_size.height; ++v)
      for (int u = 0; u < rig_.image_size.width; ++u) pixels.emplace_back(u, v);
    cv::undistortPoints(pixels, rays, c.CameraMatrix(), c.DistortionCoefficients());
    cv::Mat map_x(rig_.image_size, CV_32FC1), map_y(rig_.image_size, CV_32FC1);
    for (size_t i = 0; i < rays.size(); ++i) {
      const int u = static_cast<int>(i) % rig_.image_size.width;
      const int v = static_cast<int>(i) / rig_.image_size.width;
      map_x.at<float>(v, u) = static_cast<float>(centre_x_mm + 1000 * rays[i].x + 800);
      map_y.at<float>(v, u) = static_cast<float>(1000 * rays[i].y + 600);
    }
    cv::remap(texture_, image, map_x, map_y, cv::INTER_LINEAR);
  }
  camera::StereoRig rig_;
  cv::Mat texture_, left_, right_;
  uint64_t sequence_ = 0;
  sources::SteadyTime last_ = Clock::now();
};

// A new alpha gives a new rectified focal length; depth must use that rectifier's Q and R1 with
// that rectifier's images, or the plane moves: the disparity scales with f_new, so the old Q
// would put the plane at 1000 mm * f_old / f_new. Tolerance: the pair is resampled twice (lens
// model, then rectification), which costs SGBM's sub-pixel fit about 0.2 px at a disparity of
// ~30 px (measured 723.6 mm at alpha 0, 730.8 mm at alpha 1); 0.25 px is 9 mm at this range,
// and a wrong Q is more than four times that off (asserted).
constexpr double kResampledPlaneToleranceMm = 9;
TEST(LiveApply, RectificationAlphaChangeKeepsThePlaneWhereItIs) {
  const camera::StereoRig rig = DistortedRig();
  DistortedPlaneSource source(rig);
  testing::TestArm arm;
  PipelineSettings settings;
  settings.nearest_surface = {200, 100};
  Pipeline pipeline(
      source, arm,
      std::make_unique<FrameProcessor>(rig, std::make_unique<stereo::SgbmMatcher>(SmallSgbm()),
                                       geometry::ArmModel(testing::TestArmParameters()),
                                       geometry::RigidTransform::Identity(),
                                       camera::RectificationOptions{0}, settings),
      settings);
  pipeline.Start();
  const auto wait_for = [&](uint64_t sequence) {
    const auto end = Clock::now() + 20s;
    PipelineSnapshot s = pipeline.Snapshot();
    while (s.frame_sequence < sequence && Clock::now() < end) {
      std::this_thread::sleep_for(10ms);
      s = pipeline.Snapshot();
    }
    return s;
  };
  PipelineSnapshot s = wait_for(3);
  ASSERT_TRUE(s.nearest_surface_mm.has_value());
  EXPECT_NEAR(*s.nearest_surface_mm, kNearestPlaneMm, kResampledPlaneToleranceMm) << "alpha 0";
  const double focal_before_px = pipeline.parts()->rectifier->geometry().focal_px;

  auto wide = std::make_shared<const camera::Rectifier>(rig, camera::RectificationOptions{1});
  const double focal_after_px = wide->geometry().focal_px;
  // The change must matter for the test to mean anything: a wrong Q would move the plane by
  // 1000 mm * (f ratio - 1), far outside the tolerance.
  const double wrong_q_error_mm = 1000 * std::abs(focal_before_px / focal_after_px - 1);
  ASSERT_GT(wrong_q_error_mm, 4 * kResampledPlaneToleranceMm)
      << focal_before_px << " px -> " << focal_after_px << " px";
  std::printf(
      "[ figures ] rectified focal %.1f px (alpha 0) -> %.1f px (alpha 1): the old Q would "
      "be %.0f mm off\n",
      focal_before_px, focal_after_px, wrong_q_error_mm);
  const uint64_t applies_from_frame = pipeline.Apply(settings, std::move(wide));
  for (int i = 0; i < 5; ++i) {
    s = wait_for(applies_from_frame + static_cast<uint64_t>(i));
    ASSERT_GE(s.frame_sequence, applies_from_frame);
    EXPECT_EQ(s.settings_revision, 1u);
    ASSERT_TRUE(s.nearest_surface_mm.has_value());
    EXPECT_NEAR(*s.nearest_surface_mm, kNearestPlaneMm, kResampledPlaneToleranceMm)
        << "alpha 1, frame " << s.frame_sequence;
  }
  EXPECT_EQ(pipeline.parts()->rectifier->options().alpha, 1);
  pipeline.Stop();
}

}  // namespace
}  // namespace rovdepth::pipeline
