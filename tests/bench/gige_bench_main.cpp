// rovdepth-gige-bench: the GigE source against two arv-fake-gv-camera-0.8 at 1280x960, 30 fps
// (issue 9 §2 figures). Run inside tests/support/in_gige_namespace.sh (the bench target does).
//   rate and CPU    pairs per second delivered by Grab, and this process's CPU time (the source's
//                   worker, Aravis's stream threads, conversion) per pair
//   skew            |left - right| of each pair's mapped capture times, p50/p95, software
//                   trigger and free run
//   loss, return    a camera killed -> health not ok; restarted -> pairs again

#include <time.h>

#include <algorithm>
#include <chrono>
#include <cstdio>
#include <string>
#include <thread>
#include <vector>

#include "app/command_line.h"
#include "sources/gige_stereo.h"
#include "sources/gige_testing.h"

namespace {

using namespace std::chrono_literals;
using Clock = std::chrono::steady_clock;
using rovdepth::sources::GigeOptions;
using rovdepth::sources::GigeStereoSource;
using rovdepth::sources::GigeTrigger;
using rovdepth::sources::HealthState;
using rovdepth::sources::StereoFrame;
using rovdepth::test_support::FakeGigeCamera;

double Percentile(std::vector<double> values, double p) {
  if (values.empty()) return 0;
  std::sort(values.begin(), values.end());
  return values[static_cast<size_t>(p * static_cast<double>(values.size() - 1) + 0.5)];
}

double ProcessCpuSeconds() {
  timespec time{};
  clock_gettime(CLOCK_PROCESS_CPUTIME_ID, &time);
  return static_cast<double>(time.tv_sec) + static_cast<double>(time.tv_nsec) * 1e-9;
}

GigeOptions Options(GigeTrigger trigger) {
  GigeOptions options;
  options.left_camera = "127.0.0.1";
  options.right_camera = "127.0.0.2";
  options.fps = 30;
  options.trigger = trigger;
  options.pairing_tolerance_ms = 17;  // half a period: free-running cameras keep their phase
  options.frame_timeout_ms = 500;
  options.reconnect_interval_ms = 200;
  return options;
}

rovdepth::camera::StereoRig Rig() {
  rovdepth::camera::StereoRig rig;
  rig.image_size = {1280, 960};
  return rig;
}

bool WaitOk(const GigeStereoSource& source, std::chrono::seconds timeout) {
  const auto end = Clock::now() + timeout;
  while (Clock::now() < end) {
    if (source.health().state == HealthState::kOk) return true;
    std::this_thread::sleep_for(10ms);
  }
  return false;
}

// Grabs for `seconds`: prints the rate, CPU per pair and skew.
bool Measure(GigeTrigger trigger, double seconds) {
  GigeStereoSource source(Rig(), Options(trigger));
  source.Start();
  if (!WaitOk(source, 10s)) {
    std::printf("gige bench: cameras not ok: %s\n", source.health().reason.c_str());
    return false;
  }
  StereoFrame frame;
  for (const auto warm = Clock::now() + 500ms; Clock::now() < warm;)
    source.Grab(frame, Clock::now() + 100ms);
  std::vector<double> skews;
  const double cpu_start = ProcessCpuSeconds();
  const auto start = Clock::now();
  const auto end = start + std::chrono::duration<double>(seconds);
  while (Clock::now() < end) {
    if (source.Grab(frame, Clock::now() + 100ms))
      skews.push_back(source.pairing_stats().last_skew_ms);
  }
  const double wall = std::chrono::duration<double>(Clock::now() - start).count();
  const double cpu = ProcessCpuSeconds() - cpu_start;
  const auto health = source.health();
  std::printf(
      "gige %-9s 1280x960 Mono8 at 30 fps: %.1f pairs/s, CPU %.2f ms per pair (%.0f%% of a core), "
      "skew p50 %.2f ms p95 %.2f ms; unpaired %llu, failed buffers %llu+%llu, missing packets "
      "%llu+%llu, %.1f MB/s\n",
      std::string(rovdepth::sources::Name(trigger)).c_str(), skews.size() / wall,
      skews.empty() ? 0 : cpu * 1000 / skews.size(), cpu / wall * 100, Percentile(skews, 0.5),
      Percentile(skews, 0.95), static_cast<unsigned long long>(health.counters.at("unpaired")),
      static_cast<unsigned long long>(health.counters.at("left failed buffers")),
      static_cast<unsigned long long>(health.counters.at("right failed buffers")),
      static_cast<unsigned long long>(health.counters.at("left missing packets")),
      static_cast<unsigned long long>(health.counters.at("right missing packets")),
      health.counters.at("bytes/s") / 1e6);
  return true;
}

}  // namespace

int main(int argc, char** argv) {
  rovdepth::app::CommandLine command_line(
      "rovdepth-gige-bench", "[--seconds S]",
      "Rate, CPU per pair, pairing skew and loss/return times of the GigE source on two fake "
      "cameras (run inside tests/support/in_gige_namespace.sh)");
  double seconds = 5;
  command_line.app()
      .add_option("--seconds", seconds, "duration of each rate run (default 5)")
      ->check(CLI::Range(0.5, 120.0));
  if (auto exit_status = command_line.Parse(argc, argv)) return *exit_status;
  if (!rovdepth::test_support::HasSecondLoopbackAddress()) {
    std::printf("gige bench: skipped (127.0.0.2 is not on lo: run through in_gige_namespace.sh)\n");
    return 0;
  }
  FakeGigeCamera left("127.0.0.1", "ROVL"), right("127.0.0.2", "ROVR");
  std::string why;
  if (!left.Start(why) || !right.Start(why)) {
    std::printf("gige bench: skipped (%s)\n", why.c_str());
    return 0;
  }
  if (!Measure(GigeTrigger::kSoftware, seconds) || !Measure(GigeTrigger::kFreeRun, seconds))
    return 1;

  // Loss and return, three times.
  GigeOptions options = Options(GigeTrigger::kSoftware);
  GigeStereoSource source(Rig(), options);
  source.Start();
  if (!WaitOk(source, 10s)) return 1;
  std::vector<double> lost_ms, back_ms;
  StereoFrame frame;
  for (int round = 0; round < 3; ++round) {
    std::this_thread::sleep_for(500ms);
    const auto killed = Clock::now();
    right.Kill();
    while (source.health().state == HealthState::kOk && Clock::now() - killed < 10s)
      std::this_thread::sleep_for(1ms);
    lost_ms.push_back(std::chrono::duration<double, std::milli>(Clock::now() - killed).count());
    while (source.Grab(frame, Clock::now() + 10ms)) {
    }
    const auto restarted = Clock::now();
    if (!right.Start(why, 10s, /*wait_answering=*/false)) {
      std::printf("gige bench: %s\n", why.c_str());
      return 1;
    }
    bool back = false;
    while (!back && Clock::now() - restarted < 20s) back = source.Grab(frame, Clock::now() + 50ms);
    if (!back) return 1;
    back_ms.push_back(std::chrono::duration<double, std::milli>(Clock::now() - restarted).count());
  }
  std::printf(
      "gige loss/return (frame_timeout_ms %d, reconnect_interval_ms %d, 3 rounds): killed -> "
      "health "
      "not ok %.0f/%.0f/%.0f ms; restarted -> pairs again %.0f/%.0f/%.0f ms (from the fake "
      "camera's start)\n",
      options.frame_timeout_ms, options.reconnect_interval_ms, lost_ms[0], lost_ms[1], lost_ms[2],
      back_ms[0], back_ms[1], back_ms[2]);
  return 0;
}
