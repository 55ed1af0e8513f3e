// Wall-clock bounds of the simulated arm's sampling thread (label "timing": run alone, see
// rovdepth_test() in the top CMakeLists.txt).

#include "sources/simulated_arm.h"

#include <gtest/gtest.h>

#include <chrono>
#include <thread>
#include <vector>

#include "sources/dive_testing.h"

namespace rovdepth::sources {
namespace {

namespace dt = rovdepth::sources::testing;
using Clock = std::chrono::steady_clock;

TEST(SimulatedArm, SamplesArriveAtTheRateAndStopIsPrompt) {
  const SimulatedArmOptions options;
  SimulatedArm arm(options, dt::LoadShippedDive().arm);
  EXPECT_FALSE(arm.history().Latest().has_value());
  arm.Start();
  EXPECT_TRUE(arm.running());
  std::this_thread::sleep_for(std::chrono::milliseconds(500));
  const auto stop_start = Clock::now();
  arm.Stop();
  const double stop_ms =
      std::chrono::duration<double, std::milli>(Clock::now() - stop_start).count();
  EXPECT_LT(stop_ms, 100);
  EXPECT_FALSE(arm.running());
  const auto latest = arm.history().Latest();
  ASSERT_TRUE(latest.has_value());
  // About 25 samples in 0.5 s at 50 Hz, numbered in order, each on the grid epoch + k / rate
  // (a stall of the thread skips grid times rather than bunching samples up).
  const uint64_t count = latest->sequence + 1;
  EXPECT_GE(count, 15u);
  EXPECT_LE(count, 27u);
  const auto period = std::chrono::duration_cast<SteadyTime::duration>(
      std::chrono::duration<double>(1 / options.rate_hz));
  EXPECT_EQ((latest->sample_time - arm.epoch()) % period, SteadyTime::duration::zero());
  std::vector<JointSample> found;  // newest first
  for (int n = 0; n < 100; ++n) {
    const SteadyTime grid_time = latest->sample_time - n * period;
    const auto sample = arm.history().Nearest(grid_time);
    ASSERT_TRUE(sample.has_value());
    if (sample->sample_time != grid_time) continue;  // a skipped grid time
    // Nearest() of a sample's own time is that sample; its q is the trajectory's, quantised.
    EXPECT_EQ(sample->q_rad, arm.SampleAt(grid_time).q_rad);
    found.push_back(*sample);
  }
  ASSERT_EQ(found.size(), count);  // every sample, once
  for (size_t i = 0; i < found.size(); ++i) EXPECT_EQ(found[i].sequence, count - 1 - i);
  const double span_periods = (found.front().sample_time - found.back().sample_time) / period;
  EXPECT_LE(span_periods + 1 - count, 0.2 * count) << "too many skipped sample times";
  // Stop and Start again: sampling resumes, numbering continues.
  arm.Start();
  std::this_thread::sleep_for(std::chrono::milliseconds(100));
  arm.Stop();
  EXPECT_GT(arm.history().Latest()->sequence, latest->sequence);
}

}  // namespace
}  // namespace rovdepth::sources
