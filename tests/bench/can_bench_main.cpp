// rovdepth-can-bench: how many CAN frames a second the CANopen joint reader handles, and how long
// a complete set of positions takes to become a joint sample (issue 9 §3 figures).
//   decode only     CanopenJointTracker::Accept on frames in memory (one core, no I/O)
//   through a bus   CanopenJointSource reading a SOCK_SEQPACKET socketpair a writer fills as fast
//                   as the socket takes it (the reader's thread, syscalls and kernel timestamps)
//   frame -> pose   five positions written at 100 Hz; time from the last write until the sample
//                   is in the joint history (polled every 20 us)

#include <sys/socket.h>
#include <unistd.h>

#include <algorithm>
#include <atomic>
#include <chrono>
#include <cstdio>
#include <thread>
#include <vector>

#include "app/command_line.h"
#include "sources/can_joint_sources.h"
#include "sources/can_testing.h"

namespace {

using namespace std::chrono_literals;
using Clock = std::chrono::steady_clock;
using rovdepth::sources::CanChannel;
using rovdepth::sources::CanopenJointSource;
using rovdepth::sources::CanopenJointTracker;
using rovdepth::sources::CanopenOptions;
using rovdepth::sources::testing::Position;

CanopenOptions FiveEncoders() {
  CanopenOptions options;
  options.interface = "bench bus";
  options.heartbeat_timeout_ms = 0;
  options.position_timeout_ms = 1000;
  for (size_t i = 0; i < options.joints.size(); ++i) {
    options.joints[i].node_id = static_cast<int>(i) + 1;
    options.joints[i].counts_per_revolution = 16384;
    options.joints[i].read_resolution_by_sdo = false;
  }
  return options;
}

// Opens `fd` once (the bench's bus does not come back).
CanopenJointSource::Opener OnceOnly(int fd) {
  return [fd, opened = false]() mutable -> std::variant<std::unique_ptr<CanChannel>, std::string> {
    if (opened) return std::string("bench bus: once only");
    opened = true;
    return CanChannel::FromDescriptor(fd, "bench bus");
  };
}

double Percentile(std::vector<double> values, double p) {
  if (values.empty()) return 0;
  std::sort(values.begin(), values.end());
  return values[static_cast<size_t>(p * static_cast<double>(values.size() - 1) + 0.5)];
}

}  // namespace

int main(int argc, char** argv) {
  rovdepth::app::CommandLine command_line(
      "rovdepth-can-bench", "[--seconds S]",
      "Frames per second of the CANopen joint reader and its frame-to-pose latency");
  double seconds = 2;
  command_line.app()
      .add_option("--seconds", seconds, "duration of the through-a-bus run (default 2)")
      ->check(CLI::Range(0.2, 60.0));
  if (auto exit_status = command_line.Parse(argc, argv)) return *exit_status;

  // Decode only.
  {
    std::vector<can_frame> frames;
    for (uint32_t k = 0; k < 200000; ++k)
      for (int node = 1; node <= 5; ++node) frames.push_back(Position(node, k));
    CanopenJointTracker tracker(FiveEncoders(), false, Clock::now());
    const auto start = Clock::now();
    size_t samples = 0;
    for (const can_frame& frame : frames)
      if (tracker.Accept(frame, start)) ++samples;
    const double s = std::chrono::duration<double>(Clock::now() - start).count();
    std::printf("decode only:   %10.0f frames/s  (%zu frames, %zu samples, %.3f s)\n",
                static_cast<double>(frames.size()) / s, frames.size(), samples, s);
  }

  // Through a bus.
  {
    int fds[2];
    if (socketpair(AF_UNIX, SOCK_SEQPACKET | SOCK_CLOEXEC, 0, fds) != 0) return 1;
    const int far_end = fds[1];
    CanopenJointSource source(FiveEncoders(), OnceOnly(fds[0]));
    source.Start();
    std::atomic<bool> writing{true};
    std::atomic<uint64_t> written{0};
    std::thread writer([&] {
      for (uint32_t k = 0; writing; ++k)
        for (int node = 1; node <= 5; ++node) {
          const can_frame frame = Position(node, k);
          if (write(far_end, &frame, sizeof frame) == sizeof frame) ++written;
        }
    });
    std::this_thread::sleep_for(std::chrono::duration<double>(seconds));
    writing = false;
    writer.join();
    std::this_thread::sleep_for(200ms);  // the reader drains what is queued
    const auto health = source.health();
    const auto frames = health.counters.count("frames") ? health.counters.at("frames") : 0;
    std::printf("through a bus: %10.0f frames/s  (%llu of %llu written frames read in %.1f s; "
                "the writer is the limit when they are equal)\n",
                static_cast<double>(frames) / seconds, static_cast<unsigned long long>(frames),
                static_cast<unsigned long long>(written.load()), seconds);
    source.Stop();
    close(far_end);
  }

  // Frame -> pose.
  {
    int fds[2];
    if (socketpair(AF_UNIX, SOCK_SEQPACKET | SOCK_CLOEXEC, 0, fds) != 0) return 1;
    CanopenJointSource source(FiveEncoders(), OnceOnly(fds[0]));
    source.Start();
    std::vector<double> latencies_us;
    uint64_t last_sequence = UINT64_MAX;
    for (uint32_t k = 0; k < 300; ++k) {
      Clock::time_point written;
      for (int node = 1; node <= 5; ++node) {
        const can_frame frame = Position(node, k);
        (void)!write(fds[1], &frame, sizeof frame);
        written = Clock::now();
      }
      const auto deadline = written + 100ms;
      while (Clock::now() < deadline) {
        const auto latest = source.history().Latest();
        if (latest && latest->sequence != last_sequence) {
          last_sequence = latest->sequence;
          latencies_us.push_back(std::chrono::duration<double, std::micro>(Clock::now() - written).count());
          break;
        }
        std::this_thread::sleep_for(20us);
      }
      std::this_thread::sleep_until(written + 10ms);
    }
    std::printf("frame -> pose: p50 %.0f us, p95 %.0f us, max %.0f us  (%zu of 300 sets at 100 Hz)\n",
                Percentile(latencies_us, 0.5), Percentile(latencies_us, 0.95),
                Percentile(latencies_us, 1.0), latencies_us.size());
    source.Stop();
    close(fds[1]);
  }
  return 0;
}
