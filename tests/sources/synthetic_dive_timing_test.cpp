// Wall-clock and CPU-time bounds of the synthetic dive (label "timing": run alone, see
// rovdepth_test() in the top CMakeLists.txt).

#include <gtest/gtest.h>

#include <algorithm>
#include <chrono>
#include <vector>

#include <time.h>

#include "sources/shared_dive.h"
#include "sources/synthetic_dive.h"

namespace rovdepth::sources {
namespace {

namespace dt = rovdepth::sources::testing;
using Clock = std::chrono::steady_clock;
using dt::kFullSize;
using dt::kSanitized;
using dt::Shared;

TEST(SyntheticDive, GrabPacesAtTheFrameRateWithMonotonicTimestamps) {
  SyntheticDive& dive = *Shared(4).dive;
  StereoFrame frame;
  ASSERT_TRUE(dive.Grab(frame, SteadyTime::max()));  // wherever the schedule was
  std::vector<SteadyTime> times;
  std::vector<int64_t> unix_us;
  std::vector<uint64_t> sequences;
  for (int i = 0; i < 5; ++i) {
    ASSERT_TRUE(dive.Grab(frame, SteadyTime::max()));
    times.push_back(frame.capture_time);
    unix_us.push_back(frame.capture_unix_us);
    sequences.push_back(frame.sequence);
  }
  // Frames follow a fixed schedule (a late wake-up does not delay the ones after it), so the
  // span of 4 gaps is 4 periods to within one wake-up delay, whatever the machine's load.
  const double period_ms = 1000 / dive.options().fps;
  const double span_ms =
      std::chrono::duration<double, std::milli>(times.back() - times.front()).count();
  EXPECT_NEAR(span_ms, 4 * period_ms, 0.25 * period_ms);
  for (size_t i = 1; i < times.size(); ++i) {
    const double gap_ms =
        std::chrono::duration<double, std::milli>(times[i] - times[i - 1]).count();
    EXPECT_GT(gap_ms, 0.3 * period_ms) << "frame " << i;
    EXPECT_LT(gap_ms, 1.7 * period_ms) << "frame " << i;
    EXPECT_GT(unix_us[i], unix_us[i - 1]);
    EXPECT_EQ(sequences[i], sequences[i - 1] + 1);
  }
  const int64_t now_us = std::chrono::duration_cast<std::chrono::microseconds>(
                             std::chrono::system_clock::now().time_since_epoch())
                             .count();
  EXPECT_NEAR(static_cast<double>(now_us - unix_us.back()), 0, 1e6);
}

TEST(SyntheticDive, GrabHonoursTheDeadline) {
  SyntheticDive& dive = *Shared(4).dive;
  StereoFrame frame;
  ASSERT_TRUE(dive.Grab(frame, SteadyTime::max()));
  const uint64_t sequence = frame.sequence;
  // The next frame is a whole period away: a deadline before it gives no frame, on time.
  const auto start = Clock::now();
  EXPECT_FALSE(dive.Grab(frame, start + std::chrono::milliseconds(20)));
  const double waited_ms = std::chrono::duration<double, std::milli>(Clock::now() - start).count();
  EXPECT_GE(waited_ms, 19);
  EXPECT_LT(waited_ms, 80);  // well before the frame, 100 ms away
  EXPECT_EQ(frame.sequence, sequence);
  // A deadline in the past returns at once.
  const auto again = Clock::now();
  EXPECT_FALSE(dive.Grab(frame, again - std::chrono::milliseconds(1)));
  const double returned_ms =
      std::chrono::duration<double, std::milli>(Clock::now() - again).count();
  EXPECT_LT(returned_ms, 5);
  // A later deadline gets the frame.
  EXPECT_TRUE(dive.Grab(frame, Clock::now() + std::chrono::seconds(1)));
  EXPECT_EQ(frame.sequence, sequence + 1);
}

// CPU time of the calling thread: Grab's own work, whatever else the machine is doing.
double ThreadCpuMs() {
  timespec now{};
  clock_gettime(CLOCK_THREAD_CPUTIME_ID, &now);
  return 1e3 * static_cast<double>(now.tv_sec) + 1e-6 * static_cast<double>(now.tv_nsec);
}

// One full-size render serves both bounds (each case renders in its own process).
TEST(SyntheticDive, RenderAndGrabAreFast) {
  SyntheticDive& dive = *Shared(kFullSize).dive;  // the real cost
  // Generous: about 2-3 s on two idle cores; the bound only catches a broken renderer.
  EXPECT_LT(dive.render_seconds(), kSanitized ? 400 : 120);
  RecordProperty("render_seconds", std::to_string(dive.render_seconds()));

  StereoFrame frame;
  ASSERT_TRUE(dive.Grab(frame, SteadyTime::max()));
  std::vector<double> work_ms;
  for (int i = 0; i < 5; ++i) {
    const double start = ThreadCpuMs();  // sleeping until the frame is due costs no CPU
    ASSERT_TRUE(dive.Grab(frame, SteadyTime::max()));
    work_ms.push_back(ThreadCpuMs() - start);
  }
  std::sort(work_ms.begin(), work_ms.end());
  // About 5 ms (two 3.7 MB images with noise, plus marine snow).
  EXPECT_LT(work_ms[2], kSanitized ? 100 : 12);
  RecordProperty("grab_cpu_ms", std::to_string(work_ms[2]));
}

}  // namespace
}  // namespace rovdepth::sources
