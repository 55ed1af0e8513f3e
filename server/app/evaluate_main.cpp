// rovdepth-evaluate: the accuracy evaluation of the paper's §6.1 on the built-in synthetic dive
// (app/evaluation.h): depth and tool-distance RMSE by range against the dive's exact geometry.

#include <charconv>
#include <filesystem>
#include <iostream>
#include <optional>
#include <string>
#include <string_view>

#include "app/evaluation.h"
#include "config/rovdepth_config.h"

namespace {

constexpr int kExitBadInput = 2;

constexpr const char* kUsage =
    R"(usage: rovdepth-evaluate [--config FILE] [--frames N] [--out DIR] [--matcher elas|sgbm]

Measures the depth accuracy of rovdepth on its synthetic dive, whose exact geometry is the
ground truth (the paper's section 6.1 used a laser scanner): the dive is rendered once, N frames
with fresh sensor noise go through the server's own rectify/match/depth chain, and the errors are
binned by true camera-frame depth (0.5 .. 3.0 m, 0.25 m bins).

Prints per bin: pixels with an estimate, density (share of the pixels with ground truth that got
one), RMSE and bias of the camera-frame depth, the stereo-geometry prediction
dZ = Z^2 dd / (f B) for dd = 0.25, 0.5 and 1 px, and the RMSE of the distance from the tool tip
for three poses of the simulated arm (retracted, mid-way, approach); then the nearest-surface
readout against its true value per pose.

  --config FILE        rig configuration (JSON, see shared/config.schema.json); default: the
                       built-in synthetic dive, config/synthetic-dive.json
  --frames N           frames to evaluate, 1 .. 1000 (default 5)
  --out DIR            folder for evaluation.csv and rmse_vs_range.png (default: ./evaluation)
  --matcher elas|sgbm  matcher (default: the config's matcher.type)
  --help               this text

Progress goes to stderr. Exit status: 0 done, 2 bad arguments or a config that cannot be
evaluated, 1 when the output files cannot be written.
)";

struct Arguments {
  std::filesystem::path config =
      std::filesystem::path(ROVDEPTH_SOURCE_DIR) / "config/synthetic-dive.json";
  int frames = 5;
  std::filesystem::path out = "evaluation";
  std::optional<rovdepth::config::MatcherType> matcher;
  bool help = false;
};

// Why the command line is unusable, or nullopt.
std::optional<std::string> ParseArguments(int argc, char** argv, Arguments& args) {
  for (int i = 1; i < argc; ++i) {
    const std::string flag = argv[i];
    if (flag == "--help" || flag == "-h") {
      args.help = true;
      return std::nullopt;
    }
    if (flag != "--config" && flag != "--frames" && flag != "--out" && flag != "--matcher")
      return "unknown argument " + flag;
    if (i + 1 >= argc) return flag + " needs a value";
    const std::string value = argv[++i];
    if (flag == "--config") {
      args.config = value;
    } else if (flag == "--out") {
      if (value.empty()) return "--out needs a folder";
      args.out = value;
    } else if (flag == "--matcher") {
      args.matcher = rovdepth::config::MatcherTypeFromName(value);
      if (!args.matcher) return "--matcher " + value + ": expected elas or sgbm";
    } else {
      int frames = 0;
      const char* end = value.data() + value.size();
      const auto [ptr, ec] = std::from_chars(value.data(), end, frames);
      if (ec != std::errc() || ptr != end || frames < 1 || frames > 1000)
        return "--frames " + value + ": expected an integer in 1 .. 1000";
      args.frames = frames;
    }
  }
  return std::nullopt;
}

}  // namespace

int main(int argc, char** argv) {
  using namespace rovdepth;
  Arguments args;
  if (auto why = ParseArguments(argc, argv, args)) {
    std::cerr << "rovdepth-evaluate: " << *why << "\n" << kUsage;
    return kExitBadInput;
  }
  if (args.help) {
    std::cout << kUsage;
    return 0;
  }

  config::LoadResult loaded = config::LoadConfig(args.config);
  if (!loaded.ok()) {
    std::cerr << "rovdepth-evaluate: " << loaded.error << "\n";
    return kExitBadInput;
  }
  config::RovdepthConfig& config = *loaded.config;
  if (args.matcher) config.matcher_type = *args.matcher;
  std::cerr << "rovdepth-evaluate: config " << config.file.string() << " (" << config.name
            << "), matcher " << config::Name(config.matcher_type) << ", " << args.frames << " frame"
            << (args.frames == 1 ? "" : "s") << "\n";

  app::EvaluationOptions options;
  options.frames = args.frames;
  // One line per tenth of each stage: readable in a terminal and in a CI log alike.
  std::string last_stage;
  int last_tenth = -1;
  const app::EvaluationProgress progress = [&](std::string_view stage, double fraction) {
    const int tenth = static_cast<int>(fraction * 10);
    if (stage == last_stage && tenth == last_tenth) return;
    last_stage = stage;
    last_tenth = tenth;
    std::cerr << "rovdepth-evaluate: " << stage << " " << tenth * 10 << " %\n";
  };
  std::string error;
  const std::optional<app::EvaluationReport> report =
      app::EvaluateSyntheticDive(config, options, error, progress);
  if (!report) {
    std::cerr << "rovdepth-evaluate: " << error << "\n";
    return kExitBadInput;
  }
  std::cout << app::FormatEvaluationTable(*report);
  if (auto why = app::WriteEvaluationFiles(*report, args.out)) {
    std::cerr << "rovdepth-evaluate: " << *why << "\n";
    return 1;
  }
  std::cerr << "rovdepth-evaluate: wrote " << (args.out / "evaluation.csv").string() << " and "
            << (args.out / "rmse_vs_range.png").string() << "\n";
  return 0;
}
