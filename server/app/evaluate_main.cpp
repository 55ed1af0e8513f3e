// rovdepth-evaluate: the accuracy evaluation of the paper's §6.1 on the built-in synthetic dive
// (app/evaluation.h): depth and tool-distance RMSE by range against the dive's exact geometry.

#include <filesystem>
#include <iostream>
#include <optional>
#include <string>
#include <string_view>

#include "app/command_line.h"
#include "app/evaluation.h"
#include "app/rig_file.h"
#include "config/rovdepth_config.h"

namespace {

constexpr int kExitBadInput = 2;

struct Arguments {
  std::filesystem::path config =
      std::filesystem::path(ROVDEPTH_SOURCE_DIR) / "config/synthetic-dive.json";
  int frames = 5;
  std::filesystem::path out = "evaluation";
  std::optional<rovdepth::config::MatcherType> matcher;
  std::filesystem::path calibration;  // empty: the pipeline uses the config's rig
};

// Parses the command line into `args`; nullopt: evaluate, otherwise the exit status.
std::optional<int> ParseArguments(int argc, char** argv, Arguments& args) {
  using rovdepth::app::IntegerIn;
  using rovdepth::app::NotEmpty;
  using rovdepth::app::OneOf;
  rovdepth::app::CommandLine command_line(
      "rovdepth-evaluate",
      "[--config FILE] [--frames N] [--out DIR] [--matcher elas|sgbm] [--calibration FILE]",
      "Measures the depth accuracy of rovdepth on its synthetic dive, whose exact geometry is the\n"
      "ground truth (the paper's section 6.1 used a laser scanner): the dive is rendered once, N\n"
      "frames with fresh sensor noise go through the server's own rectify/match/depth chain, and\n"
      "the errors are binned by true camera-frame depth (0.5 .. 3.0 m, 0.25 m bins).\n"
      "\n"
      "Prints per bin: pixels with an estimate, density (share of the pixels with ground truth\n"
      "that got one), RMSE and bias of the camera-frame depth, the stereo-geometry prediction\n"
      "dZ = Z^2 dd / (f B) for dd = 0.25, 0.5 and 1 px, and the RMSE of the distance from the\n"
      "tool tip for three poses of the simulated arm (retracted, mid-way, approach); then the\n"
      "nearest-surface readout against its true value per pose.\n"
      "\n"
      "With --calibration FILE (any JSON with a \"rig\" in the config's shape, e.g. a\n"
      "rovdepth-calibrate output) the dive still renders with the config's true rig, and the\n"
      "pipeline rectifies and reprojects with FILE's: the cost of a calibration's errors.",
      "Progress goes to stderr. Exit status: 0 done; 2 bad command line, or a config that cannot\n"
      "be evaluated; 1 when the output files cannot be written.");
  CLI::App& app = command_line.app();
  rovdepth::app::AddRigConfigOption(app, args.config);
  app.add_option("--frames", args.frames, "frames to evaluate, 1 .. 1000 (default 5)")
      ->type_name("N")
      ->check(IntegerIn(1, 1000));
  app.add_option("--out", args.out,
                 "folder for evaluation.csv and rmse_vs_range.png (default: ./evaluation)")
      ->type_name("DIR")
      ->check(NotEmpty("a folder"));
  std::string matcher;
  CLI::Option* matcher_option =
      app.add_option("--matcher", matcher, "matcher (default: the config's matcher.type)")
          ->type_name("elas|sgbm")
          ->check(OneOf({"elas", "sgbm"}));
  app.add_option("--calibration", args.calibration,
                 "the rig the pipeline uses (default: the config's, which the dive renders with)")
      ->type_name("FILE")
      ->check(NotEmpty("a file"));
  if (auto exit_code = command_line.Parse(argc, argv)) return exit_code;
  if (matcher_option->count() > 0) args.matcher = rovdepth::config::MatcherTypeFromName(matcher);
  return std::nullopt;
}

}  // namespace

int main(int argc, char** argv) {
  using namespace rovdepth;
  Arguments args;
  if (auto exit_code = ParseArguments(argc, argv, args)) return *exit_code;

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
  if (!args.calibration.empty()) {
    std::string why;
    const auto calibrated = app::ConfigWithRigFromFile(args.calibration, config, why);
    if (!calibrated) {
      std::cerr << "rovdepth-evaluate: --calibration " << why << "\n";
      return kExitBadInput;
    }
    options.pipeline_rig = calibrated->rig;
    std::cerr << "rovdepth-evaluate: the pipeline uses the rig of " << args.calibration.string()
              << "\n";
  }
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
