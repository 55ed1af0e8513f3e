// rovdepth-record: records what a config's inputs deliver — stereo pairs (lossless) and joint
// samples with their times — to a folder that `source.type: recording` replays, without the
// matcher's load. Stops after --seconds, at Ctrl-C/SIGTERM, or by itself before the disk is full.

#include <pthread.h>

#include <chrono>
#include <csignal>
#include <cstdio>
#include <iostream>
#include <string>
#include <thread>

#include "app/command_line.h"
#include "app/composition.h"
#include "config/rovdepth_config.h"
#include "sources/recording.h"

namespace {

using namespace rovdepth;
using Clock = std::chrono::steady_clock;

struct RecordOptions {
  std::string config_path, out;
  double seconds = 0;  // 0: until stopped
  double min_free_mb = 512;
  bool uncompressed = false;
};

void PrintProgress(const sources::RecordingProgress& p) {
  std::cerr << "rovdepth-record: " << p.frames << " pairs (" << p.dropped_frames << " dropped), "
            << p.joint_samples << " joint samples, " << p.can_frames << " CAN frames, "
            << (p.bytes >> 20) << " MB, " << static_cast<int>(p.seconds) << " s\n";
}

}  // namespace

int main(int argc, char** argv) {
  RecordOptions options;
  app::CommandLine command_line(
      "rovdepth-record", "--config FILE --out DIR [--seconds S] [--min-free-mb MB]",
      "Records the stereo pairs (lossless PNG, with capture times) and the joint samples that\n"
      "the config's source and joints deliver, and the config itself, to DIR (which must not\n"
      "exist or be empty). Replay it with source.type \"recording\" (folder DIR) and joints.type\n"
      "\"recording\"; rovdepth-replay measures it frame by frame. Progress once a second.",
      "Exit status: 0 recorded (stopped by --seconds or a signal); 1 stopped by a fault (disk\n"
      "full, a write that failed: the recording is marked stopped and stays readable); 2 bad\n"
      "command line, config or folder.");
  CLI::App& cli = command_line.app();
  cli.add_option("--config", options.config_path, "the config whose inputs are recorded")
      ->required()
      ->type_name("FILE");
  cli.add_option("--out", options.out, "the recording's folder")->required()->type_name("DIR");
  cli.add_option("--seconds", options.seconds, "stop after this long (default: at Ctrl-C)")
      ->type_name("S")
      ->check(CLI::Range(0.0, 1e6));
  cli.add_option("--min-free-mb", options.min_free_mb,
                 "stop before the disk's free space falls below this (default 512)")
      ->type_name("MB")
      ->check(CLI::Range(0.0, 1e7));
  cli.add_flag("--uncompressed", options.uncompressed,
               "TIFF without compression: every pair kept on a busy machine, twice the disk");
  if (auto exit_code = command_line.Parse(argc, argv)) return *exit_code;

  // Signals are taken by a thread of ours, not delivered into the sources' threads.
  sigset_t stop_signals;
  sigemptyset(&stop_signals);
  sigaddset(&stop_signals, SIGINT);
  sigaddset(&stop_signals, SIGTERM);
  pthread_sigmask(SIG_BLOCK, &stop_signals, nullptr);

  config::LoadResult loaded = config::LoadConfig(options.config_path);
  if (!loaded.ok()) {
    std::cerr << "rovdepth-record: " << loaded.error << "\n";
    return 2;
  }
  const config::RovdepthConfig& config = *loaded.config;
  std::string error;
  app::StereoInput stereo = app::MakeStereoSource(config, error);
  if (!stereo.source) {
    std::cerr << "rovdepth-record: " << error << "\n";
    return 2;
  }
  auto joints = app::MakeJointSource(config, error, &stereo);
  if (!joints) {
    std::cerr << "rovdepth-record: " << error << "\n";
    return 2;
  }
  sources::RecordingWriterOptions writer_options;
  writer_options.folder = options.out;
  writer_options.min_free_bytes = static_cast<uint64_t>(options.min_free_mb * 1024 * 1024);
  writer_options.compress = !options.uncompressed;
  auto writer = sources::RecordingWriter::Create(writer_options, config::ToJson(config),
                                                 &joints->history(), error);
  if (!writer) {
    std::cerr << "rovdepth-record: " << error << "\n";
    return 2;
  }
  sources::RecordingWriter* raw_writer = writer.get();
  joints->SetCanFrameTap([raw_writer](const can_frame& frame, sources::SteadyTime received) {
    raw_writer->AddCanFrame(frame, received);
  });
  std::atomic<bool> stop{false};
  std::thread signal_thread([&] {
    int signal_number = 0;
    sigwait(&stop_signals, &signal_number);
    stop = true;
  });
  signal_thread.detach();

  stereo.source->Start();
  joints->Start();
  std::cerr << "rovdepth-record: recording " << stereo.source->name() << " and " << joints->name()
            << " to " << options.out << "\n";
  const auto start = Clock::now();
  auto next_progress = start + std::chrono::seconds(1);
  sources::StereoFrame frame;
  while (!stop && !writer->stopped()) {
    const auto now = Clock::now();
    if (options.seconds > 0 && now - start >= std::chrono::duration<double>(options.seconds)) break;
    if (stereo.source->Grab(frame, now + std::chrono::milliseconds(100))) writer->Add(frame);
    if (Clock::now() >= next_progress) {
      PrintProgress(writer->progress());
      const sources::SourceHealth health = stereo.source->health();
      if (health.state != sources::HealthState::kOk)
        std::cerr << "rovdepth-record: " << stereo.source->name() << ": "
                  << sources::Name(health.state) << " " << health.reason << "\n";
      next_progress += std::chrono::seconds(1);
    }
  }
  joints->Stop();
  joints->SetCanFrameTap({});
  stereo.source->Stop();
  const sources::RecordingProgress last = writer->Stop();
  PrintProgress(last);
  if (last.state != "complete") {
    std::cerr << "rovdepth-record: stopped: " << last.stop_reason << "\n";
    return 1;
  }
  std::cout << "rovdepth-record: " << last.frames << " pairs in " << options.out << "\n";
  return 0;
}
