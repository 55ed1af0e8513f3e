// rovdepth-match: runs one dense stereo matcher on a rectified pair and writes the left
// disparity map (PFM, optionally KITTI PNG16), with per-stage timing.

#include <algorithm>
#include <charconv>
#include <chrono>
#include <cstdio>
#include <iostream>
#include <memory>
#include <optional>
#include <sstream>
#include <string>
#include <vector>

#include <opencv2/core.hpp>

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

void PrintHelp() {
  std::cout
      << "usage: rovdepth-match LEFT RIGHT OUT.pfm [options]\n"
         "Matches a rectified stereo pair (any image OpenCV reads; colour is converted to grey)\n"
         "and writes the left disparity map as PFM (Middlebury: little-endian, rows bottom to\n"
         "top, +inf = no disparity). Prints the time of each stage.\n"
         "\n"
         "options:\n"
         "  --matcher elas|sgbm   matcher (default: elas)\n"
         "  --preset robotics|middlebury   ELAS parameter preset (default robotics)\n"
         "  --disp-max N          largest disparity searched [px], 1 .. 1023 (default 255)\n"
         "  --subsample           ELAS only: every second row and column (half-size output)\n"
         "  --threads N           worker threads, 1 .. 64 (default 2)\n"
         "  --no-subpixel         whole-pixel disparities\n"
         "  --repeat N            match N times after one warm-up and print\n"
         "                        'match_ms median=.. min=.. max=..' of the matching alone\n"
         "  --png16 OUT.png       also write KITTI PNG16 (d * 256, 0 = invalid)\n"
         "  --help                this text\n"
         "exit status: 0 success, 2 bad arguments or unreadable/mismatched images, 1 when an\n"
         "output cannot be written.\n";
}

std::optional<int> ParseInt(const std::string& text) {
  int value = 0;
  const char* end = text.data() + text.size();
  const auto [ptr, ec] = std::from_chars(text.data(), end, value);
  if (ec != std::errc() || ptr != end) return std::nullopt;
  return value;
}

// Returns why the command line is unusable, or nullopt. Sets `help` for --help.
std::optional<std::string> ParseArguments(int argc, char** argv, MatchOptions& options,
                                          bool& help) {
  std::vector<std::string> positional;
  for (int i = 1; i < argc; ++i) {
    const std::string arg = argv[i];
    const auto next = [&]() -> std::optional<std::string> {
      if (i + 1 >= argc) return std::nullopt;
      return std::string(argv[++i]);
    };
    const auto int_flag = [&](const char* flag, int lo, int hi,
                              int& field) -> std::optional<std::string> {
      const auto text = next();
      if (!text) return std::string(flag) + " needs a value";
      const auto value = ParseInt(*text);
      if (!value || *value < lo || *value > hi) {
        return std::string(flag) + " " + *text + ": expected an integer in " + std::to_string(lo) +
               " .. " + std::to_string(hi);
      }
      field = *value;
      return std::nullopt;
    };
    if (arg == "--help" || arg == "-h") {
      help = true;
      return std::nullopt;
    } else if (arg == "--preset") {
      const auto text = next();
      if (!text || (*text != "robotics" && *text != "middlebury")) {
        return "--preset expects robotics or middlebury";
      }
      options.preset = *text;
    } else if (arg == "--matcher") {
      const auto text = next();
      if (!text || (*text != "elas" && *text != "sgbm")) return "--matcher expects elas or sgbm";
      options.matcher = *text;
    } else if (arg == "--disp-max") {
      if (auto why = int_flag("--disp-max", 1, 1023, options.disp_max)) return why;
    } else if (arg == "--threads") {
      if (auto why = int_flag("--threads", 1, 64, options.threads)) return why;
    } else if (arg == "--repeat") {
      if (auto why = int_flag("--repeat", 1, 100000, options.repeat)) return why;
    } else if (arg == "--png16") {
      const auto text = next();
      if (!text) return "--png16 needs an output file name";
      options.png16_path = *text;
    } else if (arg == "--subsample") {
      options.subsample = true;
    } else if (arg == "--no-subpixel") {
      options.subpixel = false;
    } else if (arg.size() > 1 && arg[0] == '-') {
      return "unknown option '" + arg + "'";
    } else {
      positional.push_back(arg);
    }
  }
  if (positional.size() != 3) {
    return "expected LEFT RIGHT OUT.pfm, got " + std::to_string(positional.size()) +
           " file argument(s)";
  }
  options.left_path = positional[0];
  options.right_path = positional[1];
  options.pfm_path = positional[2];
  if (options.subsample && options.matcher != "elas") {
    return "--subsample is an ELAS option (use --matcher elas)";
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
  bool help = false;
  if (auto why = ParseArguments(argc, argv, options, help)) {
    std::cerr << "rovdepth-match: " << *why << " (see --help)\n";
    return kExitBadInput;
  }
  if (help) {
    PrintHelp();
    return 0;
  }
  try {
    return Run(options);
  } catch (const std::exception& e) {
    // OpenCV reports some input problems (e.g. out of memory) as exceptions.
    std::cerr << "rovdepth-match: failed: " << e.what() << "\n";
    return 1;
  }
}
