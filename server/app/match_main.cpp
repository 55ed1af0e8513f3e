// rovdepth-match: runs one dense stereo matcher on a rectified pair and writes the left
// disparity map (PFM, optionally KITTI PNG16), with per-stage timing.

#include <algorithm>
#include <chrono>
#include <cstdio>
#include <iostream>
#include <memory>
#include <optional>
#include <sstream>
#include <string>
#include <vector>

#include <opencv2/core.hpp>

#include "app/command_line.h"
#include "stereo/disparity.h"
#include "stereo/elas_matcher.h"
#include "stereo/elas_params.h"
#include "stereo/matcher.h"
#include "stereo/sgbm_matcher.h"
#include "stereo/stereo_io.h"

namespace {

using rovdepth::stereo::Matcher;

constexpr int kExitBadInput = 2;

struct MatchOptions {
  std::string left_path, right_path, pfm_path, png16_path;
  std::string preset = "robotics";
  std::string matcher = "elas";
  int disp_max = 255;  // [px]; the search starts at 0
  bool subsample = false;
  bool subpixel = true;
  int threads = 2;
  int repeat = 0;  // 0 = match once without warm-up
};

// Parses the command line into `options`; nullopt: match, otherwise the exit status.
std::optional<int> ParseArguments(int argc, char** argv, MatchOptions& options) {
  using rovdepth::app::IntegerIn;
  using rovdepth::app::NotEmpty;
  using rovdepth::app::OneOf;
  rovdepth::app::CommandLine command_line(
      "rovdepth-match", "LEFT RIGHT OUT.pfm [options]",
      "Matches a rectified stereo pair (any image OpenCV reads; colour is converted to grey)\n"
      "and writes the left disparity map as PFM (Middlebury: little-endian, rows bottom to\n"
      "top, +inf = no disparity). Prints the time of each stage.",
      "Exit status: 0 success; 2 bad command line or unreadable/mismatched images; 1 when an\n"
      "output cannot be written.");
  CLI::App& app = command_line.app();
  app.add_option("LEFT", options.left_path, "left image")->required()->type_name("FILE");
  app.add_option("RIGHT", options.right_path, "right image")->required()->type_name("FILE");
  app.add_option("OUT.pfm", options.pfm_path, "the left disparity map to write (PFM)")
      ->required()
      ->type_name("FILE");
  app.add_option("--matcher", options.matcher, "matcher (default: elas)")
      ->type_name("elas|sgbm")
      ->check(OneOf({"elas", "sgbm"}));
  app.add_option("--preset", options.preset, "ELAS parameter preset (default: robotics)")
      ->type_name("robotics|middlebury")
      ->check(OneOf({"robotics", "middlebury"}));
  app.add_option("--disp-max", options.disp_max,
                 "largest disparity searched [px], 1 .. 1023 (default 255)")
      ->type_name("N")
      ->check(IntegerIn(1, 1023));
  app.add_flag("--subsample", options.subsample,
               "ELAS only: every second row and column (half-size output)");
  app.add_option("--threads", options.threads, "worker threads, 1 .. 64 (default 2)")
      ->type_name("N")
      ->check(IntegerIn(1, 64));
  bool whole_pixels = false;
  app.add_flag("--no-subpixel", whole_pixels, "whole-pixel disparities");
  app.add_option("--repeat", options.repeat,
                 "match N times (1 .. 100000) after one warm-up and print\n"
                 "'match_ms median=.. min=.. max=..' of the matching alone")
      ->type_name("N")
      ->check(IntegerIn(1, 100000));
  app.add_option("--png16", options.png16_path, "also write KITTI PNG16 (d * 256, 0 = invalid)")
      ->type_name("OUT.png")
      ->check(NotEmpty("a file name"));
  if (auto exit_code = command_line.Parse(argc, argv)) return exit_code;
  options.subpixel = !whole_pixels;
  if (options.subsample && options.matcher != "elas") {
    return command_line.Refuse("--subsample is an ELAS option (use --matcher elas)");
  }
  return std::nullopt;
}

// Builds the chosen matcher, or says why its parameters are unusable.
std::optional<std::string> MakeMatcher(const MatchOptions& options,
                                       std::unique_ptr<Matcher>& matcher) {
  if (options.matcher == "sgbm") {
    rovdepth::stereo::SgbmParams params;
    params.disp_max = options.disp_max;
    params.threads = options.threads;
    params.subpixel = options.subpixel;
    if (auto why = params.Check()) return why;
    matcher = std::make_unique<rovdepth::stereo::SgbmMatcher>(params);
    return std::nullopt;
  }
  rovdepth::stereo::ElasParams params = options.preset == "middlebury"
                                            ? rovdepth::stereo::ElasParams::Middlebury()
                                            : rovdepth::stereo::ElasParams::Robotics();
  params.disp_max = options.disp_max;
  params.threads = options.threads;
  params.subsampling = options.subsample;
  params.subpixel = options.subpixel;
  if (auto why = params.Check()) return why;
  matcher = std::make_unique<rovdepth::stereo::ElasMatcher>(params);
  return std::nullopt;
}

double Milliseconds(std::chrono::steady_clock::duration d) {
  return std::chrono::duration<double, std::milli>(d).count();
}

int Run(const MatchOptions& options) {
  using Clock = std::chrono::steady_clock;
  const auto start = Clock::now();
  cv::Mat left, right;
  if (auto why = rovdepth::stereo::ReadGrey8(options.left_path, left)) {
    std::cerr << "rovdepth-match: left image " << *why << "\n";
    return kExitBadInput;
  }
  if (auto why = rovdepth::stereo::ReadGrey8(options.right_path, right)) {
    std::cerr << "rovdepth-match: right image " << *why << "\n";
    return kExitBadInput;
  }
  if (left.size() != right.size()) {
    std::cerr << "rovdepth-match: the images differ in size: left '" << options.left_path << "' is "
              << left.cols << "x" << left.rows << ", right '" << options.right_path << "' is "
              << right.cols << "x" << right.rows << "\n";
    return kExitBadInput;
  }
  std::unique_ptr<Matcher> matcher;
  if (auto why = MakeMatcher(options, matcher)) {
    std::cerr << "rovdepth-match: " << *why << "\n";
    return kExitBadInput;
  }
  const auto loaded = Clock::now();
  std::cout << "matcher " << matcher->name() << ", " << left.cols << "x" << left.rows
            << ", disparities 0 .. " << options.disp_max << ", " << options.threads << " thread(s)"
            << (options.matcher == "elas" ? ", preset " + options.preset : "")
            << (options.subsample ? ", subsampled" : "")
            << (options.subpixel ? "" : ", whole pixels") << "\n";
  std::cout << "stage load_ms=" << Milliseconds(loaded - start) << "\n";

  cv::Mat disparity;
  const int runs = std::max(1, options.repeat);
  if (options.repeat > 0) matcher->Match(left, right, disparity);  // warm-up: caches, buffers
  std::vector<double> match_ms;
  match_ms.reserve(static_cast<size_t>(runs));
  for (int run = 0; run < runs; ++run) {
    const auto before = Clock::now();
    matcher->Match(left, right, disparity);
    match_ms.push_back(Milliseconds(Clock::now() - before));
  }
  // ELAS reports a frame it could not match (e.g. too few support points) instead of failing.
  if (const auto* elas = dynamic_cast<const rovdepth::stereo::ElasMatcher*>(matcher.get());
      elas != nullptr && !elas->last_ok()) {
    std::cerr << "rovdepth-match: ELAS found no disparities: " << elas->last_status() << "\n";
  }
  for (const auto& stage : matcher->stage_times()) {
    std::cout << "stage " << stage.stage << "_ms=" << stage.ms << "\n";
  }
  std::vector<double> sorted = match_ms;
  std::sort(sorted.begin(), sorted.end());
  const size_t n = sorted.size();
  const double median = n % 2 == 1 ? sorted[n / 2] : 0.5 * (sorted[n / 2 - 1] + sorted[n / 2]);
  std::cout << "match_ms median=" << median << " min=" << sorted.front() << " max=" << sorted.back()
            << " runs=" << n << "\n";

  const auto before_write = Clock::now();
  if (auto why = rovdepth::stereo::WritePfmDisparity(options.pfm_path, disparity)) {
    std::cerr << "rovdepth-match: " << *why << "\n";
    return 1;
  }
  if (!options.png16_path.empty()) {
    if (auto why = rovdepth::stereo::WritePng16Disparity(options.png16_path, disparity)) {
      std::cerr << "rovdepth-match: " << *why << "\n";
      return 1;
    }
  }
  const int valid = cv::countNonZero(disparity >= 0.0f);
  std::cout << "stage write_ms=" << Milliseconds(Clock::now() - before_write) << "\n";
  std::cout << "wrote " << options.pfm_path << " (" << disparity.cols << "x" << disparity.rows
            << ", " << (100.0 * valid / std::max(1, disparity.cols * disparity.rows))
            << " % with a disparity)"
            << (options.png16_path.empty() ? "" : " and " + options.png16_path) << "\n";
  return 0;
}

}  // namespace

int main(int argc, char** argv) {
  MatchOptions options;
  if (auto exit_code = ParseArguments(argc, argv, options)) return *exit_code;
  try {
    return Run(options);
  } catch (const std::exception& e) {
    // OpenCV reports some input problems (e.g. out of memory) as exceptions.
    std::cerr << "rovdepth-match: failed: " << e.what() << "\n";
    return 1;
  }
}
