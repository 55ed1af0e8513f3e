// rovdepth-bench: matching speed at the CoMAS camera's 1280x960 in one run: ELAS (robotics,
// 1 and 2 threads, subsampled) against OpenCV's StereoSGBM (MODE_SGBM_3WAY, block 5, 0..255,
// 2 threads), median/min/max of repeated runs after a warm-up, plus peak memory of this process
// and of one rovdepth-match run. Prints a table and writes CSV; targets are reported as
// PASS/MISS, never asserted (timings depend on the machine).

#include <sys/resource.h>
#include <sys/wait.h>
#include <unistd.h>

#include <algorithm>
#include <chrono>
#include <cstdio>
#include <filesystem>
#include <fstream>
#include <iomanip>
#include <iostream>
#include <memory>
#include <optional>
#include <sstream>
#include <string>
#include <utility>
#include <vector>

#include <opencv2/calib3d.hpp>
#include <opencv2/core.hpp>
#include <opencv2/imgcodecs.hpp>
#include <opencv2/imgproc.hpp>

#include "app/command_line.h"
#include "stereo/elas_params.h"
#include "stereo/matcher.h"
#include "stereo/stereo_io.h"
#include "stereo/stereo_test_support.h"

#include "bench/dive_frame.h"
#include "bench/matcher_timing.h"

namespace {

namespace fs = std::filesystem;

constexpr double kFullResTargetRatio = 0.5;      // ELAS full-res time / SGBM time
constexpr double kSubsampledTargetRatio = 0.25;  // ELAS subsampled time / SGBM time
constexpr double kMatchToolRssTargetMb = 200;
constexpr int kSgbmDispMax = 255;

struct BenchOptions {
  bool quick = false;  // small images, few runs: a smoke test of this program
  int runs = 11;
  cv::Size size{1280, 960};
  std::string out_dir = ROVDEPTH_BENCH_ARTIFACT_DIR;
  std::string match_tool = ROVDEPTH_BENCH_MATCH_TOOL;  // empty: not built
  std::string aloe_dir = rovdepth::stereo::kOpencvDocDataDir;
};

struct Input {
  std::string name;
  cv::Mat left, right;  // CV_8UC1, options.size
};

struct Timing {
  std::string input, matcher;
  cv::Size size;
  std::vector<double> ms;
  double median = 0, min = 0, max = 0;
  double ratio = 0;   // to SGBM on the same input, 0 for SGBM itself
  double target = 0;  // 0 = no target
};

// Parses the command line into `options`; nullopt: run, otherwise the exit status.
std::optional<int> ParseArguments(int argc, char** argv, BenchOptions& options) {
  rovdepth::app::CommandLine command_line(
      "rovdepth-bench", "[--quick] [--runs N] [--out DIR] [--match-tool PATH] [--aloe-dir DIR]",
      "Times ELAS (robotics 1 and 2 threads, subsampled) and OpenCV StereoSGBM at 1280x960 on\n"
      "opencv-doc's aloe pair (resized) and a synthetic-dive frame, and measures the peak RSS of\n"
      "this process and of rovdepth-match. Writes bench.csv and bench_rss.csv to --out.",
      "Exit status: 0 done (targets are reported as PASS/MISS, not enforced); 1 the output\n"
      "folder cannot be created or rovdepth-match failed; 2 bad command line.");
  CLI::App& app = command_line.app();
  app.add_flag("--quick", options.quick, "640x480 and at most 2 runs: a smoke test");
  app.add_option("--runs", options.runs, "timed runs per matcher, 1 .. 1000 (default 11)")
      ->type_name("N")
      ->check(rovdepth::app::IntegerIn(1, 1000));
  app.add_option("--out", options.out_dir,
                 "folder for the CSV files and the pairs\n(default: " + options.out_dir + ")")
      ->type_name("DIR")
      ->check(rovdepth::app::NotEmpty("a folder"));
  app.add_option("--match-tool", options.match_tool,
                 "the rovdepth-match whose peak RSS is measured\n(default: the one built with "
                 "this bench)")
      ->type_name("PATH");
  app.add_option("--aloe-dir", options.aloe_dir,
                 "folder of opencv-doc's aloe pair\n(default: " + options.aloe_dir + ")")
      ->type_name("DIR");
  if (auto exit_code = command_line.Parse(argc, argv)) return exit_code;
  if (options.quick) {
    options.size = cv::Size(640, 480);
    options.runs = std::min(options.runs, 2);
  }
  return std::nullopt;
}

template <typename MatchOnce>
Timing TimeRuns(const std::string& input, const std::string& matcher, cv::Size size, int runs,
                MatchOnce&& match_once) {
  const rovdepth::bench::RunTimes times = rovdepth::bench::TimeRuns(runs, match_once);
  return Timing{input, matcher, size, times.ms, times.median_ms, times.min_ms, times.max_ms, 0, 0};
}

// Random dots with a constant shift: only used when neither real input is there, so that the
// smoke test still exercises every matcher.
Input RandomDots(cv::Size size) {
  Input input{"random_dots", cv::Mat(size, CV_8UC1), cv::Mat(size, CV_8UC1)};
  cv::Mat wide(size.height, size.width + 32, CV_8UC1);
  cv::RNG rng(3);
  rng.fill(wide, cv::RNG::UNIFORM, 0, 256);
  wide(cv::Rect(16, 0, size.width, size.height)).copyTo(input.left);
  wide(cv::Rect(0, 0, size.width, size.height)).copyTo(input.right);  // disparity 16
  return input;
}

std::vector<Input> LoadInputs(const BenchOptions& options) {
  std::vector<Input> inputs;
  rovdepth::stereo::StereoScene aloe;
  if (auto why = rovdepth::stereo::LoadOpencvDocAloe(options.aloe_dir, aloe)) {
    std::cout << "skipping the aloe input: " << *why << "\n";
  } else {
    Input input{"aloe_opencv_doc", {}, {}};
    // INTER_AREA when shrinking (1282x1110 -> 1280x960 squeezes rows): no aliasing.
    cv::resize(aloe.left, input.left, options.size, 0, 0, cv::INTER_AREA);
    cv::resize(aloe.right, input.right, options.size, 0, 0, cv::INTER_AREA);
    inputs.push_back(std::move(input));
  }
  Input dive{"synthetic_dive", {}, {}};
  if (auto why = rovdepth::bench::RenderDiveFrame(options.size, dive.left, dive.right)) {
    std::cout << "skipping the synthetic-dive input: " << *why << "\n";
  } else {
    inputs.push_back(std::move(dive));
  }
  if (inputs.empty()) inputs.push_back(RandomDots(options.size));
  return inputs;
}

std::vector<Timing> TimeInput(const Input& input, const BenchOptions& options) {
  std::vector<Timing> timings;
  const cv::Size size = input.left.size();
  // OpenCV's own StereoSGBM, exactly as the target is stated: no conversion to float.
  {
    auto sgbm = rovdepth::bench::MakeOpencvSgbm3Way(kSgbmDispMax);
    cv::Mat fixed_point;
    const rovdepth::bench::OpencvThreads threads(2);
    timings.push_back(TimeRuns(input.name, "sgbm_3way_2t", size, options.runs,
                               [&] { sgbm->compute(input.left, input.right, fixed_point); }));
  }
  struct ElasCase {
    const char* name;
    int threads;
    bool subsampling;
  };
  for (const ElasCase& c :
       {ElasCase{"elas_robotics_1t", 1, false}, ElasCase{"elas_robotics_2t", 2, false},
        ElasCase{"elas_subsampled_2t", 2, true}}) {
    auto params = rovdepth::stereo::ElasParams::Robotics();
    params.disp_max = kSgbmDispMax;
    params.threads = c.threads;
    params.subsampling = c.subsampling;
    auto matcher = rovdepth::test_support::MakeElasMatcher(params);
    cv::Mat disparity;
    Timing t = TimeRuns(input.name, c.name, size, options.runs,
                        [&] { matcher->Match(input.left, input.right, disparity); });
    t.ratio = t.median / timings.front().median;
    // The targets are stated for 2 threads (as SGBM gets); 1 thread is shown for comparison.
    if (c.threads == 2) t.target = c.subsampling ? kSubsampledTargetRatio : kFullResTargetRatio;
    timings.push_back(t);
  }
  return timings;
}

double PeakRssMb(const rusage& usage) { return usage.ru_maxrss / 1024.0; }  // Linux: KiB

struct ChildRss {
  std::string matcher;
  int exit_code = -1;
  double peak_rss_mb = 0;
};

bool WriteAll(int fd, const void* data, size_t size) {
  const char* bytes = static_cast<const char*>(data);
  while (size > 0) {
    const ssize_t n = write(fd, bytes, size);
    if (n <= 0) return false;
    bytes += n;
    size -= static_cast<size_t>(n);
  }
  return true;
}

bool ReadAll(int fd, void* data, size_t size) {
  char* bytes = static_cast<char*>(data);
  while (size > 0) {
    const ssize_t n = read(fd, bytes, size);
    if (n <= 0) return false;
    bytes += n;
    size -= static_cast<size_t>(n);
  }
  return true;
}

// Starts programs for us from a helper process forked at start-up, while this process is still
// small. A child forked later straight from the bench would count the bench's own resident set
// (shared copy-on-write at fork, kept as the peak across exec) as its peak RSS.
class Spawner {
 public:
  Spawner() {
    int to_helper[2], from_helper[2];
    if (pipe(to_helper) != 0) return;
    if (pipe(from_helper) != 0) {
      close(to_helper[0]);
      close(to_helper[1]);
      return;
    }
    helper_ = fork();
    if (helper_ == 0) {
      close(to_helper[1]);
      close(from_helper[0]);
      Serve(to_helper[0], from_helper[1]);
      _exit(0);
    }
    close(to_helper[0]);
    close(from_helper[1]);
    to_helper_ = to_helper[1];
    from_helper_ = from_helper[0];
    if (helper_ < 0) Stop();
  }
  ~Spawner() { Stop(); }
  Spawner(const Spawner&) = delete;
  Spawner& operator=(const Spawner&) = delete;

  // Runs `args` (args[0] = program path) with its standard output discarded; returns its exit
  // code (-1 if it could not run) and peak RSS from wait4.
  std::pair<int, double> Run(const std::vector<std::string>& args) {
    if (helper_ <= 0) return {-1, 0};
    const uint32_t count = static_cast<uint32_t>(args.size());
    bool sent = WriteAll(to_helper_, &count, sizeof count);
    for (const auto& a : args) {
      const uint32_t length = static_cast<uint32_t>(a.size());
      sent = sent && WriteAll(to_helper_, &length, sizeof length) &&
             WriteAll(to_helper_, a.data(), a.size());
    }
    int32_t exit_code = -1;
    int64_t max_rss_kib = 0;
    if (!sent || !ReadAll(from_helper_, &exit_code, sizeof exit_code) ||
        !ReadAll(from_helper_, &max_rss_kib, sizeof max_rss_kib)) {
      return {-1, 0};
    }
    return {exit_code, max_rss_kib / 1024.0};
  }

 private:
  static void Serve(int requests, int replies) {
    for (;;) {
      uint32_t count = 0;
      if (!ReadAll(requests, &count, sizeof count) || count == 0 || count > 64) return;
      std::vector<std::string> args(count);
      for (auto& a : args) {
        uint32_t length = 0;
        if (!ReadAll(requests, &length, sizeof length) || length > 4096) return;
        a.resize(length);
        if (!ReadAll(requests, a.data(), length)) return;
      }
      std::vector<char*> argv;
      for (auto& a : args) argv.push_back(a.data());
      argv.push_back(nullptr);
      int32_t exit_code = -1;
      int64_t max_rss_kib = 0;
      const pid_t pid = fork();
      if (pid == 0) {
        if (std::freopen("/dev/null", "w", stdout) == nullptr) _exit(127);
        execv(argv[0], argv.data());
        _exit(127);
      }
      int status = 0;
      rusage usage{};
      if (pid > 0 && wait4(pid, &status, 0, &usage) == pid) {
        exit_code = WIFEXITED(status) ? WEXITSTATUS(status) : -1;
        max_rss_kib = usage.ru_maxrss;  // Linux: KiB
      }
      if (!WriteAll(replies, &exit_code, sizeof exit_code) ||
          !WriteAll(replies, &max_rss_kib, sizeof max_rss_kib)) {
        return;
      }
    }
  }

  void Stop() {
    if (to_helper_ >= 0) close(to_helper_);
    if (from_helper_ >= 0) close(from_helper_);
    to_helper_ = from_helper_ = -1;
    if (helper_ > 0) waitpid(helper_, nullptr, 0);
    helper_ = -1;
  }

  pid_t helper_ = -1;
  int to_helper_ = -1, from_helper_ = -1;
};

// Runs rovdepth-match once on the pair and reads its own peak RSS.
ChildRss MeasureMatchTool(Spawner& spawner, const std::string& tool, const std::string& left,
                          const std::string& right, const std::string& out,
                          const std::string& matcher) {
  ChildRss result;
  result.matcher = matcher;
  std::cout.flush();
  const auto [exit_code, peak_rss_mb] = spawner.Run(
      {tool, left, right, out, "--matcher", matcher, "--disp-max", std::to_string(kSgbmDispMax)});
  result.exit_code = exit_code;
  result.peak_rss_mb = peak_rss_mb;
  return result;
}

const char* Verdict(bool pass) { return pass ? "PASS" : "MISS"; }

}  // namespace

int main(int argc, char** argv) {
  // First, while this process holds nothing but its libraries (see Spawner).
  Spawner spawner;
  BenchOptions options;
  if (auto exit_code = ParseArguments(argc, argv, options)) return *exit_code;
  std::error_code ec;
  fs::create_directories(options.out_dir, ec);
  if (ec) {
    std::cerr << "rovdepth-bench: cannot create " << options.out_dir << ": " << ec.message()
              << "\n";
    return 1;
  }
  std::cout << "rovdepth-bench: " << options.size.width << "x" << options.size.height << ", "
            << options.runs << " runs after one warm-up, median/min/max ms\n";
  const std::vector<Input> inputs = LoadInputs(options);

  std::vector<Timing> timings;
  for (const auto& input : inputs) {
    const auto t = TimeInput(input, options);
    timings.insert(timings.end(), t.begin(), t.end());
  }

  std::cout << "\n"
            << std::left << std::setw(18) << "input" << std::setw(20) << "matcher" << std::right
            << std::setw(10) << "median" << std::setw(10) << "min" << std::setw(10) << "max"
            << std::setw(8) << "fps" << std::setw(12) << "ELAS/SGBM" << std::setw(8) << "target"
            << "\n";
  const fs::path csv_path = fs::path(options.out_dir) / "bench.csv";
  std::ofstream csv(csv_path);
  csv << "input,matcher,width,height,runs,median_ms,min_ms,max_ms,fps,ratio_to_sgbm,"
         "target_ratio,verdict\n";
  for (const auto& t : timings) {
    const double fps = 1000.0 / t.median;
    std::cout << std::left << std::setw(18) << t.input << std::setw(20) << t.matcher << std::right
              << std::fixed << std::setprecision(1) << std::setw(10) << t.median << std::setw(10)
              << t.min << std::setw(10) << t.max << std::setw(8) << std::setprecision(2) << fps;
    csv << t.input << "," << t.matcher << "," << t.size.width << "," << t.size.height << ","
        << t.ms.size() << "," << t.median << "," << t.min << "," << t.max << "," << fps << ",";
    if (t.target > 0) {
      const bool pass = t.ratio <= t.target;
      std::cout << std::setw(12) << t.ratio << "  <=" << std::setprecision(2) << t.target << " "
                << Verdict(pass);
      csv << t.ratio << "," << t.target << "," << Verdict(pass);
    } else {
      if (t.ratio > 0) {
        std::cout << std::setw(12) << t.ratio << "  (no target)";
        csv << t.ratio;
      }
      csv << ",,";
    }
    std::cout << "\n";
    csv << "\n";
  }

  rusage self{};
  getrusage(RUSAGE_SELF, &self);
  const double self_rss_mb = PeakRssMb(self);
  std::cout << "\npeak RSS of this process (all inputs, all matchers): " << std::setprecision(1)
            << self_rss_mb << " MB\n";
  std::ofstream rss_csv(fs::path(options.out_dir) / "bench_rss.csv");
  rss_csv << "what,width,height,exit_code,peak_rss_mb,target_mb,verdict\n";
  rss_csv << "bench_process," << options.size.width << "," << options.size.height << ",0,"
          << self_rss_mb << ",,\n";

  int exit_code = 0;
  if (options.match_tool.empty() || !fs::exists(options.match_tool)) {
    std::cout << "rovdepth-match not built: its peak RSS is not measured\n";
  } else {
    const std::string left = (fs::path(options.out_dir) / "pair_left.png").string();
    const std::string right = (fs::path(options.out_dir) / "pair_right.png").string();
    const std::string out = (fs::path(options.out_dir) / "pair_disparity.pfm").string();
    cv::imwrite(left, inputs.front().left);
    cv::imwrite(right, inputs.front().right);
    // Every input as a pair, so that rovdepth-match can be run on the same frames by hand.
    for (const auto& input : inputs) {
      cv::imwrite((fs::path(options.out_dir) / (input.name + "_left.png")).string(), input.left);
      cv::imwrite((fs::path(options.out_dir) / (input.name + "_right.png")).string(), input.right);
    }
    for (const char* matcher : {"elas", "sgbm"}) {
      const ChildRss child =
          MeasureMatchTool(spawner, options.match_tool, left, right, out, matcher);
      const bool pass = child.exit_code == 0 && child.peak_rss_mb <= kMatchToolRssTargetMb;
      std::cout << "peak RSS of rovdepth-match --matcher " << matcher << " on "
                << inputs.front().name << " " << options.size.width << "x" << options.size.height
                << ": " << child.peak_rss_mb << " MB (target <= " << kMatchToolRssTargetMb
                << " MB) " << Verdict(pass) << (child.exit_code == 0 ? "" : " (tool failed)")
                << "\n";
      rss_csv << "rovdepth-match --matcher " << matcher << "," << options.size.width << ","
              << options.size.height << "," << child.exit_code << "," << child.peak_rss_mb << ","
              << kMatchToolRssTargetMb << "," << Verdict(pass) << "\n";
      if (child.exit_code != 0) exit_code = 1;  // a broken tool is a failure, a slow one is not
    }
  }
  std::cout << "wrote " << csv_path.string() << " and bench_rss.csv\n";
  return exit_code;
}
