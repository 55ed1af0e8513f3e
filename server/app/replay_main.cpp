// rovdepth-replay: measures a recording frame by frame — every pair, none dropped, no pacing —
// with the config's matcher and the recorded joint sample nearest each capture time, and writes
// one CSV line per frame. For evaluation: the same inputs the live run had, without its timing.

#include <algorithm>
#include <chrono>
#include <cmath>
#include <cstdio>
#include <fstream>
#include <iostream>
#include <numbers>
#include <string>

#include <opencv2/imgcodecs.hpp>

#include "app/command_line.h"
#include "app/composition.h"
#include "config/rovdepth_config.h"
#include "sources/recording.h"

namespace {

using namespace rovdepth;

// The recorded sample nearest `time_ns` (ties: the later), as JointHistory::Nearest chooses.
const sources::JointSample* NearestSample(const std::vector<sources::JointSample>& samples,
                                          int64_t time_ns) {
  const sources::JointSample* best = nullptr;
  int64_t best_gap = INT64_MAX;
  for (const sources::JointSample& sample : samples) {
    const int64_t gap = std::llabs(sample.sample_time.time_since_epoch().count() - time_ns);
    if (gap <= best_gap) {
      best_gap = gap;
      best = &sample;
    }
  }
  return best;
}

}  // namespace

int main(int argc, char** argv) {
  std::string config_path, out_path;
  app::CommandLine command_line(
      "rovdepth-replay", "--config FILE [--out FILE.csv]",
      "Measures every pair of the recording the config's source names (source.type\n"
      "\"recording\") in order, with the config's rectification, matcher and nearest-surface\n"
      "settings and the recorded joint sample nearest each frame, and writes\n"
      "sequence,time_s,nearest_mm,valid_fraction,q1_deg..q5_deg per frame (stdout, or --out).\n"
      "Progress on stderr every 10 %.",
      "Exit status: 0 done; 1 a pair unreadable or of the wrong size (named); 2 bad command line\n"
      "or config, or a config whose source is not a recording.");
  CLI::App& cli = command_line.app();
  cli.add_option("--config", config_path, "a config with source.type recording")
      ->required()
      ->type_name("FILE");
  cli.add_option("--out", out_path, "the CSV to write (default: stdout)")->type_name("FILE.csv");
  if (auto exit_code = command_line.Parse(argc, argv)) return *exit_code;

  config::LoadResult loaded = config::LoadConfig(config_path);
  if (!loaded.ok()) {
    std::cerr << "rovdepth-replay: " << loaded.error << "\n";
    return 2;
  }
  const config::RovdepthConfig& config = *loaded.config;
  if (config.source_type != config::SourceType::kRecording) {
    std::cerr << "rovdepth-replay: " << config_path << ": /source/type = \""
              << config::Name(config.source_type) << "\": expected \"recording\"\n";
    return 2;
  }
  std::string error;
  auto recording = sources::Recording::Read(config.recording.folder, error);
  if (!recording) {
    std::cerr << "rovdepth-replay: " << error << "\n";
    return 2;
  }
  std::ofstream file;
  if (!out_path.empty()) {
    file.open(out_path, std::ios::trunc);
    if (!file) {
      std::cerr << "rovdepth-replay: " << out_path << ": cannot be written\n";
      return 2;
    }
  }
  std::ostream& out = out_path.empty() ? std::cout : file;
  out << "sequence,time_s,nearest_mm,valid_fraction,q1_deg,q2_deg,q3_deg,q4_deg,q5_deg\n";

  auto processor = app::MakeFrameProcessor(config);
  sources::StereoFrame frame;
  pipeline::MatchedFrame matched;
  pipeline::DepthFrame depth;
  const size_t total = recording->pairs.size();
  size_t reported = 0;
  const auto start = std::chrono::steady_clock::now();
  for (size_t i = 0; i < total; ++i) {
    const sources::RecordedPair& pair = recording->pairs[i];
    frame.left = cv::imread(pair.left.string(), cv::IMREAD_UNCHANGED);
    frame.right = cv::imread(pair.right.string(), cv::IMREAD_UNCHANGED);
    frame.sequence = pair.sequence;
    frame.capture_time = sources::SteadyTime(std::chrono::nanoseconds(pair.time_ns));
    frame.capture_unix_us = pair.capture_unix_us;
    if (frame.left.empty() || frame.right.empty()) {
      std::cerr << "rovdepth-replay: " << (frame.left.empty() ? pair.left : pair.right).string()
                << ": cannot be read\n";
      return 1;
    }
    if (auto why = processor->WhyUnusable(frame)) {
      std::cerr << "rovdepth-replay: frame " << pair.sequence << ": " << *why << "\n";
      return 1;
    }
    processor->RectifyAndMatch(frame, matched);
    const sources::JointSample* sample = NearestSample(recording->joint_samples, pair.time_ns);
    matched.joints = sample ? std::optional(*sample) : std::nullopt;
    processor->ComputeDepth(matched, config.overlay, config.nearest_surface, depth, false);
    char line[256];
    const auto& q = matched.joints ? matched.joints->q_rad : geometry::JointVector{};
    const double deg = 180 / std::numbers::pi;
    std::snprintf(line, sizeof line, "%llu,%.6f,%s,%.4f,%.3f,%.3f,%.3f,%.3f,%.3f\n",
                  static_cast<unsigned long long>(pair.sequence), pair.time_ns / 1e9,
                  depth.nearest.distance_mm
                      ? std::to_string(std::round(*depth.nearest.distance_mm * 10) / 10).c_str()
                      : "",
                  depth.nearest.valid_fraction, q[0] * deg, q[1] * deg, q[2] * deg, q[3] * deg,
                  q[4] * deg);
    out << line;
    if ((i + 1) * 10 / total > reported) {
      reported = (i + 1) * 10 / total;
      const double seconds =
          std::chrono::duration<double>(std::chrono::steady_clock::now() - start).count();
      std::fprintf(stderr, "rovdepth-replay: %zu of %zu frames (%zu %%), %.1f frames/s\n", i + 1,
                   total, reported * 10, (i + 1) / seconds);
    }
  }
  return 0;
}
