// The synthetic camera's controls while it runs (issue 8, SyntheticDive::SetControls): a new
// noise level and haze are made off the capture thread and show from the returned frame on,
// measured from the frames; marine snow switches on and off; Grab keeps delivering meanwhile.

#include <chrono>
#include <cmath>
#include <cstdio>
#include <memory>

#include <gtest/gtest.h>
#include <opencv2/core.hpp>

#include "sources/dive_testing.h"
#include "sources/shared_dive.h"
#include "sources/synthetic_dive.h"

namespace rovdepth::sources {
namespace {
using namespace std::chrono_literals;
using Clock = std::chrono::steady_clock;

struct ControlledDive {
  testing::ShippedDive shipped = testing::LoadShippedDive();
  camera::StereoRig rig = testing::ScaledRig(shipped.rig, 4);
  SyntheticDiveOptions options;
  std::unique_ptr<SyntheticDive> dive;
  explicit ControlledDive(bool marine_snow) {
    options = testing::TestOptions();
    options.fps = 50;
    options.marine_snow = marine_snow;
    dive = std::make_unique<SyntheticDive>(rig, options, testing::ShippedWorkspace(shipped));
  }
  SyntheticDiveControls controls() const { return dive->controls(); }
  // Grabs until a frame with sequence >= `sequence`; counts the frames before it.
  StereoFrame GrabFrom(uint64_t sequence, int* frames_before = nullptr) {
    StereoFrame frame;
    const auto end = Clock::now() + 30s;
    while (Clock::now() < end) {
      if (!dive->Grab(frame, Clock::now() + 200ms)) continue;
      if (frame.sequence >= sequence) return frame;
      if (frames_before != nullptr) ++*frames_before;
    }
    ADD_FAILURE() << "no frame " << sequence << " within 30 s";
    return frame;
  }
};

// Standard deviation of frame - clean over pixels whose clean value keeps 4 sigma from 0 and 255.
double NoiseSigma(const cv::Mat& frame, const cv::Mat& clean, double sigma_guess) {
  double sum = 0, sum_sq = 0;
  size_t n = 0;
  const uint8_t* f = frame.ptr<uint8_t>();
  const uint8_t* c = clean.ptr<uint8_t>();
  for (size_t i = 0; i < frame.total() * frame.elemSize(); ++i) {
    if (c[i] < 4 * sigma_guess || c[i] > 255 - 4 * sigma_guess) continue;
    const double d = static_cast<double>(f[i]) - c[i];
    sum += d;
    sum_sq += d * d;
    ++n;
  }
  EXPECT_GT(n, 10000u);
  const double mean = sum / n;
  return std::sqrt(sum_sq / n - mean * mean);
}

TEST(SyntheticControls, NoiseSigmaShowsFromTheReturnedFrameOn) {
  ControlledDive d(/*marine_snow=*/false);
  StereoFrame frame = d.GrabFrom(0);
  EXPECT_NEAR(NoiseSigma(frame.left, d.dive->CleanLeft(), 2), 2.0, 0.15);
  SyntheticDiveControls controls = d.controls();
  controls.noise_sigma_dn = 8;
  const auto start = Clock::now();
  const uint64_t applies_from_frame = d.dive->SetControls(controls);
  // Returns at once, the worker doing the work. 5 ms was missed by 0.9 ms beside a parallel
  // test on CI's two cores: the bound is generous and the binary a "timing" one, run alone.
  EXPECT_LT(Clock::now() - start, 20ms) << "SetControls waited for the work";
  EXPECT_GT(applies_from_frame, frame.sequence);
  int frames_before = 0;
  for (uint64_t sequence = applies_from_frame; sequence < applies_from_frame + 3; ++sequence) {
    frame = d.GrabFrom(sequence, &frames_before);
    EXPECT_NEAR(NoiseSigma(frame.left, d.dive->CleanLeft(), 8), 8.0, 0.3) << frame.sequence;
    EXPECT_NEAR(NoiseSigma(frame.right, d.dive->CleanRight(), 8), 8.0, 0.3) << frame.sequence;
  }
  // Noise off: the clean images exactly.
  controls.noise_sigma_dn = 0;
  frame = d.GrabFrom(d.dive->SetControls(controls));
  EXPECT_EQ(cv::norm(frame.left, d.dive->CleanLeft(), cv::NORM_INF), 0);
}

// Haze is baked into the render: the worker re-renders while frames keep coming with the old
// look, and from the returned frame on they are the new render, the same as a dive built with
// that haze.
TEST(SyntheticControls, HazeRerendersOffTheCaptureThread) {
  ControlledDive d(/*marine_snow=*/false);
  StereoFrame frame = d.GrabFrom(0);
  const cv::Mat old_clean = d.dive->CleanLeft().clone();
  SyntheticDiveControls controls = d.controls();
  controls.haze = 0.05;
  const auto start = Clock::now();
  const uint64_t applies_from_frame = d.dive->SetControls(controls);
  EXPECT_LT(Clock::now() - start, 20ms) << "SetControls waited for the render";
  int frames_before = 0;
  frame = d.GrabFrom(applies_from_frame, &frames_before);
  EXPECT_GT(frames_before, 0) << "frames stopped while the dive re-rendered";
  std::printf(
      "[ figures ] haze re-render at %dx%d (construction render %.2f s): applies %llu "
      "frames ahead at %.0f fps\n",
      d.rig.image_size.width, d.rig.image_size.height, d.dive->render_seconds(),
      static_cast<unsigned long long>(applies_from_frame - frame.sequence + frames_before),
      d.options.fps);
  SyntheticDiveOptions clear = d.options;
  clear.haze = 0.05;
  const SyntheticDive reference(d.rig, clear, testing::ShippedWorkspace(d.shipped));
  EXPECT_EQ(cv::norm(d.dive->CleanLeft(), reference.CleanLeft(), cv::NORM_INF), 0);
  EXPECT_EQ(cv::norm(d.dive->CleanRight(), reference.CleanRight(), cv::NORM_INF), 0);
  EXPECT_GT(cv::norm(old_clean, reference.CleanLeft(), cv::NORM_L1) / old_clean.total(), 3)
      << "haze 0.6 and 0.05 look alike: the test would not see a missing re-render";
  EXPECT_NEAR(NoiseSigma(frame.left, d.dive->CleanLeft(), 2), 2.0, 0.15);
}

TEST(SyntheticControls, MarineSnowSwitchesOnAndOff) {
  ControlledDive d(/*marine_snow=*/false);
  StereoFrame frame = d.GrabFrom(0);
  EXPECT_TRUE(d.dive->MarineSnowPositions(frame).empty());
  SyntheticDiveControls controls = d.controls();
  controls.marine_snow = true;
  frame = d.GrabFrom(d.dive->SetControls(controls));
  EXPECT_EQ(d.dive->MarineSnowPositions(frame).size(),
            static_cast<size_t>(d.options.marine_snow_specks));
  // Specks add up to ~90 DN; the noise (sigma 2) stays within ~10.
  EXPECT_GT(cv::norm(frame.left, d.dive->CleanLeft(), cv::NORM_INF), 30);
  controls.marine_snow = false;
  frame = d.GrabFrom(d.dive->SetControls(controls));
  EXPECT_TRUE(d.dive->MarineSnowPositions(frame).empty());
  EXPECT_LT(cv::norm(frame.left, d.dive->CleanLeft(), cv::NORM_INF), 16);
}

}  // namespace
}  // namespace rovdepth::sources
