// Accuracy of ELAS (robotics and middlebury presets) and SGBM on every public scene with
// disparity ground truth (shared/data/stereo) plus opencv-doc's Aloe pair.
//
// One CTest case per scene asserts ELAS robotics against the libelas reference figures; the
// summary case prints the whole table, writes it as CSV and a bar chart under
// <build>/artifacts/stereo/, and checks the medians over the scenes. CTest runs every case in its
// own process, so each scene's figures are cached (keyed by this binary's modification time) and
// computed once per build whichever case comes first.

#include <unistd.h>

#include <algorithm>
#include <cctype>
#include <chrono>
#include <cmath>
#include <cstdio>
#include <filesystem>
#include <fstream>
#include <iomanip>
#include <iostream>
#include <iterator>
#include <map>
#include <optional>
#include <sstream>
#include <string>
#include <vector>

#include <gtest/gtest.h>

#include <opencv2/imgcodecs.hpp>
#include <opencv2/imgproc.hpp>

#include "stereo/accuracy_summary.h"
#include "stereo/disparity_metrics.h"
#include "stereo/stereo_io.h"
#include "stereo/stereo_test_support.h"

namespace rovdepth::stereo {
namespace {

namespace fs = std::filesystem;

constexpr const char* kOpencvDocAloe = "aloe_opencv_doc";

// libelas (Geiger et al. 2010), robotics preset, non-occluded GT: bad > 2 px [%] over the pixels
// it gave a disparity, and density [%] of the GT pixels.
struct Reference {
  const char* scene;
  double bad2_percent;
  double density_percent;
};
constexpr Reference kReferences[] = {
    {kOpencvDocAloe, 3.01, 80.1},
    {"eth3d_playground_1l", 2.13, 89.3},
    {"kitti2012_000070", 5.03, 89.7},
    {"mb2003_cones_Q", 2.41, 89.3},
    {"mb2005_art_T", 10.08, 66.4},
    {"mb2005_reindeer_H", 5.44, 77.1},
    {"mb2006_aloe_H", 2.32, 80.2},
    {"mb2006_bowling1_H", 10.92, 67.1},
    {"mb2006_cloth1_H", 0.14, 86.0},
    {"mb2006_cloth3_H", 1.36, 85.1},
    {"mb2006_flowerpots_H", 9.30, 82.0},
    {"mb2014_motorcycle_Q", 4.82, 92.4},
    {"sceneflow_ft3d_A-0032-0006", 10.12, 69.5},
};
constexpr double kMedianBad2LimitPercent = 4.9;
constexpr double kMedianMaeLimitPx = 0.70;

const Reference* FindReference(const std::string& scene) {
  for (const auto& ref : kReferences) {
    if (scene == ref.scene) return &ref;
  }
  return nullptr;
}

// Allowed bad > 2 px: the reference plus max(0.5 percentage points, 10 % of it).
double Bad2Limit(const Reference& ref) {
  return ref.bad2_percent + std::max(0.5, 0.1 * ref.bad2_percent);
}
double DensityFloor(const Reference& ref) { return ref.density_percent - 2.0; }

// elas_subsampled: robotics preset with subsampling, judged on the ground truth of the pixels it
// outputs (every second row and column).
const char* const kMatcherNames[] = {"elas_robotics", "elas_middlebury", "sgbm", "elas_subsampled"};
constexpr int kMatcherCount = static_cast<int>(std::size(kMatcherNames));

// Sanitizer builds (unoptimised, ~10x slower ELAS) skip the preset nothing asserts on, to keep
// the CI's sanitizer pass short; they still check ELAS robotics on every scene.
#if defined(__SANITIZE_ADDRESS__)
constexpr bool kSanitizedBuild = true;
#elif defined(__has_feature)
#if __has_feature(address_sanitizer)
constexpr bool kSanitizedBuild = true;
#else
constexpr bool kSanitizedBuild = false;
#endif
#else
constexpr bool kSanitizedBuild = false;
#endif

bool MatcherRuns(const std::string& name) {
  return !(kSanitizedBuild && (name == "elas_middlebury" || name == "elas_subsampled"));
}

struct Row {
  std::string scene, matcher;
  DisparityMetrics metrics;
  double match_ms = 0;
};

fs::path ArtifactDir() { return fs::path(ROVDEPTH_ARTIFACT_DIR) / "stereo"; }

// Scenes with ground truth: the referenced ones plus any other in the shared folder.
std::vector<std::string> SceneNames() {
  std::vector<std::string> names;
  for (const auto& ref : kReferences) names.push_back(ref.scene);
  std::error_code ec;
  const fs::path root = test_support::StereoDataDir();
  if (fs::is_directory(root, ec)) {
    std::vector<std::string> extra;
    for (const auto& entry : fs::directory_iterator(root, ec)) {
      std::ifstream manifest(entry.path() / "scene.txt");
      bool has_gt = false;
      for (std::string line; std::getline(manifest, line);) {
        if (line.rfind("gt_format", 0) == 0 && line.find("none") == std::string::npos) {
          has_gt = true;
        }
      }
      const std::string name = entry.path().filename().string();
      if (has_gt && !FindReference(name)) extra.push_back(name);
    }
    std::sort(extra.begin(), extra.end());
    names.insert(names.end(), extra.begin(), extra.end());
  }
  return names;
}

// Why the scene's files are not here (for GTEST_SKIP), or nullopt.
std::optional<std::string> WhyMissing(const std::string& scene) {
  if (scene == kOpencvDocAloe) {
    if (fs::exists(fs::path(kOpencvDocDataDir) / "aloeGT.png")) return std::nullopt;
    return std::string("opencv-doc's aloe pair is not installed in ") + kOpencvDocDataDir;
  }
  const fs::path folder = test_support::StereoDataDir() / scene;
  if (fs::exists(folder / "scene.txt")) return std::nullopt;
  return "shared stereo data not found: no " + folder.string() +
         " (expected ${ROVDEPTH_SOURCE_DIR}/../shared/data/stereo)";
}

std::optional<std::string> Load(const std::string& scene_name, StereoScene& scene) {
  if (scene_name == kOpencvDocAloe) return LoadOpencvDocAloe(kOpencvDocDataDir, scene);
  return LoadScene((test_support::StereoDataDir() / scene_name).string(), scene);
}

std::unique_ptr<Matcher> MakeMatcher(const std::string& name, int disp_max) {
  if (name == "sgbm") return test_support::MakeSgbmMatcher(disp_max, 2);
  ElasParams params = name == "elas_middlebury" ? ElasParams::Middlebury() : ElasParams::Robotics();
  params.disp_max = disp_max;
  params.threads = 2;
  params.subsampling = name == "elas_subsampled";
  return test_support::MakeElasMatcher(params);
}

long long ExecutableStamp() {
  std::error_code ec;
  const auto time = fs::last_write_time("/proc/self/exe", ec);
  return ec ? 0 : static_cast<long long>(time.time_since_epoch().count());
}

std::string CsvHeader() {
  return "scene,matcher,bad1_percent,bad2_percent,mae_px,density_percent,ground_truth_pixels,"
         "estimated_pixels,match_ms";
}

std::string CsvLine(const Row& row) {
  std::ostringstream line;
  line << row.scene << "," << row.matcher << "," << std::setprecision(10)
       << row.metrics.bad1_percent << "," << row.metrics.bad2_percent << "," << row.metrics.mae_px
       << "," << row.metrics.density_percent << "," << row.metrics.ground_truth_pixels << ","
       << row.metrics.estimated_pixels << "," << row.match_ms;
  return line.str();
}

std::optional<Row> ParseCsvLine(const std::string& line) {
  std::vector<std::string> fields;
  std::stringstream in(line);
  for (std::string field; std::getline(in, field, ',');) fields.push_back(field);
  if (fields.size() != 9) return std::nullopt;
  Row row;
  try {
    row.scene = fields[0];
    row.matcher = fields[1];
    row.metrics.bad1_percent = std::stod(fields[2]);
    row.metrics.bad2_percent = std::stod(fields[3]);
    row.metrics.mae_px = std::stod(fields[4]);
    row.metrics.density_percent = std::stod(fields[5]);
    row.metrics.ground_truth_pixels = std::stoll(fields[6]);
    row.metrics.estimated_pixels = std::stoll(fields[7]);
    row.match_ms = std::stod(fields[8]);
  } catch (const std::exception&) {
    return std::nullopt;
  }
  return row;
}

fs::path CachePath(const std::string& scene) { return ArtifactDir() / "cache" / (scene + ".csv"); }

// The cached rows of a scene when this very binary wrote them, else nullopt.
std::optional<std::vector<Row>> ReadCache(const std::string& scene) {
  std::ifstream in(CachePath(scene));
  std::string stamp;
  if (!std::getline(in, stamp) || stamp != "# binary " + std::to_string(ExecutableStamp())) {
    return std::nullopt;
  }
  std::vector<Row> rows;
  for (std::string line; std::getline(in, line);) {
    const auto row = ParseCsvLine(line);
    if (!row || row->scene != scene) return std::nullopt;
    rows.push_back(*row);
  }
  if (rows.empty()) return std::nullopt;
  return rows;
}

void WriteCache(const std::string& scene, const std::vector<Row>& rows) {
  std::error_code ec;
  fs::create_directories(CachePath(scene).parent_path(), ec);
  // Write then rename, so a case running in parallel never reads half a file.
  const fs::path temporary = CachePath(scene).string() + "." + std::to_string(getpid());
  {
    std::ofstream out(temporary);
    out << "# binary " << ExecutableStamp() << "\n";
    for (const auto& row : rows) out << CsvLine(row) << "\n";
  }
  fs::rename(temporary, CachePath(scene), ec);
}

// Pixels (2c, 2r) of `full` for c, r inside `size`.
cv::Mat EveryOther(const cv::Mat& full, cv::Size size) {
  cv::Mat out(size, full.type());
  for (int r = 0; r < size.height; ++r) {
    for (int c = 0; c < size.width; ++c) {
      if (full.type() == CV_32FC1) {
        out.at<float>(r, c) = full.at<float>(2 * r, 2 * c);
      } else {
        out.at<uint8_t>(r, c) = full.at<uint8_t>(2 * r, 2 * c);
      }
    }
  }
  return out;
}

// Runs every available matcher on one scene (or takes the figures from the cache).
std::vector<Row> EvaluateScene(const std::string& scene_name, std::string& error) {
  if (auto cached = ReadCache(scene_name)) return *cached;
  StereoScene scene;
  if (auto why = Load(scene_name, scene)) {
    error = *why;
    return {};
  }
  std::vector<Row> rows;
  for (const char* matcher_name : kMatcherNames) {
    if (!MatcherRuns(matcher_name)) continue;
    auto matcher = MakeMatcher(matcher_name, scene.disp_max);
    cv::Mat disparity;
    const auto start = std::chrono::steady_clock::now();
    matcher->Match(scene.left, scene.right, disparity);
    const auto stop = std::chrono::steady_clock::now();
    Row row;
    row.scene = scene_name;
    row.matcher = matcher_name;
    row.match_ms = std::chrono::duration<double, std::milli>(stop - start).count();
    cv::Mat gt = scene.gt, mask = scene.mask;
    if (disparity.size() != scene.gt.size()) {  // subsampled: output (c, r) is pixel (2c, 2r)
      gt = EveryOther(scene.gt, disparity.size());
      if (!scene.mask.empty()) mask = EveryOther(scene.mask, disparity.size());
    }
    if (auto why = EvaluateDisparity(disparity, gt, mask, row.metrics)) {
      error = std::string(matcher_name) + " on " + scene_name + ": " + *why;
      return {};
    }
    rows.push_back(row);
  }
  WriteCache(scene_name, rows);
  return rows;
}

std::string FormatRow(const Row& row) {
  const Reference* ref = row.matcher == "elas_robotics" ? FindReference(row.scene) : nullptr;
  std::ostringstream out;
  out << std::left << std::setw(28) << row.scene << std::setw(17) << row.matcher << std::right
      << std::fixed << std::setprecision(2) << std::setw(8) << row.metrics.bad1_percent
      << std::setw(8) << row.metrics.bad2_percent << std::setw(8) << row.metrics.mae_px
      << std::setw(9) << row.metrics.density_percent << std::setw(9) << std::setprecision(0)
      << row.match_ms;
  if (ref != nullptr) {
    out << std::setprecision(2) << "   ref " << ref->bad2_percent << " / " << ref->density_percent
        << "  limit <= " << Bad2Limit(*ref) << " / >= " << DensityFloor(*ref);
  }
  return out.str();
}

std::string TableHeader() {
  std::ostringstream out;
  out << std::left << std::setw(28) << "scene" << std::setw(17) << "matcher" << std::right
      << std::setw(8) << "bad>1%" << std::setw(8) << "bad>2%" << std::setw(8) << "MAE px"
      << std::setw(9) << "dens.%" << std::setw(9) << "ms"
      << "   (ELAS robotics: libelas ref "
      << "bad>2 / density)";
  return out.str();
}

double Median(std::vector<double> values) {
  if (values.empty()) return 0;
  std::sort(values.begin(), values.end());
  const size_t n = values.size();
  return n % 2 == 1 ? values[n / 2] : 0.5 * (values[n / 2 - 1] + values[n / 2]);
}

// Bar chart of bad > 2 px per scene, one bar per matcher, with the libelas reference as a black
// tick over each group.
cv::Mat DrawChart(const std::vector<std::string>& scenes, const std::vector<Row>& rows) {
  const int group_width = 22 * kMatcherCount + 18, left_margin = 70, top = 40, plot_height = 420,
            label_height = 250;
  const int width = left_margin + group_width * static_cast<int>(scenes.size()) + 180;
  const int height = top + plot_height + label_height;
  cv::Mat chart(height, width, CV_8UC3, cv::Scalar(255, 255, 255));
  double top_percent = 5;
  for (const auto& row : rows) top_percent = std::max(top_percent, row.metrics.bad2_percent);
  for (const auto& ref : kReferences) top_percent = std::max(top_percent, ref.bad2_percent);
  top_percent = std::ceil(top_percent / 5.0) * 5.0;
  const auto y_of = [&](double percent) {
    return top + plot_height - static_cast<int>(std::lround(percent / top_percent * plot_height));
  };
  const cv::Scalar grey(200, 200, 200), black(0, 0, 0);
  const auto font = cv::FONT_HERSHEY_SIMPLEX;
  for (double p = 0; p <= top_percent + 1e-9; p += 5) {
    cv::line(chart, {left_margin, y_of(p)}, {width - 170, y_of(p)}, grey, 1);
    cv::putText(chart, std::to_string(static_cast<int>(p)), {left_margin - 30, y_of(p) + 5}, font,
                0.45, black, 1, cv::LINE_AA);
  }
  cv::putText(chart, "bad > 2 px [%] per scene (black tick: libelas reference)", {left_margin, 25},
              font, 0.6, black, 1, cv::LINE_AA);
  const cv::Scalar colours[kMatcherCount] = {
      {200, 110, 30}, {60, 170, 60}, {40, 80, 220}, {180, 120, 200}};  // BGR
  for (size_t s = 0; s < scenes.size(); ++s) {
    const int x0 = left_margin + static_cast<int>(s) * group_width + 8;
    for (int m = 0; m < kMatcherCount; ++m) {
      for (const auto& row : rows) {
        if (row.scene != scenes[s] || row.matcher != kMatcherNames[m]) continue;
        const int x = x0 + m * 22;
        cv::rectangle(chart, cv::Point(x, y_of(row.metrics.bad2_percent)),
                      cv::Point(x + 18, y_of(0)), colours[m], cv::FILLED);
      }
    }
    if (const Reference* ref = FindReference(scenes[s])) {
      const int y = y_of(ref->bad2_percent);
      cv::line(chart, {x0 - 4, y}, {x0 + kMatcherCount * 22, y}, black, 2);
    }
    // Scene names run upwards under their group.
    cv::Mat label(24, label_height - 10, CV_8UC3, cv::Scalar(255, 255, 255));
    cv::putText(label, scenes[s], {2, 17}, font, 0.45, black, 1, cv::LINE_AA);
    cv::Mat rotated;
    cv::rotate(label, rotated, cv::ROTATE_90_COUNTERCLOCKWISE);
    const int lx = x0 + 20;
    if (lx + rotated.cols <= chart.cols) {
      rotated.copyTo(chart(cv::Rect(lx, top + plot_height + 5, rotated.cols, rotated.rows)));
    }
  }
  for (int m = 0; m < kMatcherCount; ++m) {
    const int y = top + 20 + 25 * m;
    cv::rectangle(chart, cv::Point(width - 160, y - 12), cv::Point(width - 145, y + 2), colours[m],
                  cv::FILLED);
    cv::putText(chart, kMatcherNames[m], {width - 140, y}, font, 0.45, black, 1, cv::LINE_AA);
  }
  return chart;
}

class SceneAccuracy : public ::testing::TestWithParam<std::string> {};

TEST_P(SceneAccuracy, ElasRoboticsWithinLibelasReference) {
  const std::string& scene = GetParam();
  if (auto why = WhyMissing(scene)) GTEST_SKIP() << *why;
  std::string error;
  const std::vector<Row> rows = EvaluateScene(scene, error);
  ASSERT_TRUE(error.empty()) << error;
  std::cout << TableHeader() << "\n";
  for (const auto& row : rows) std::cout << FormatRow(row) << "\n";
  const Reference* ref = FindReference(scene);
  if (ref == nullptr) GTEST_SKIP() << scene << " has no libelas reference: reported only";
  for (const auto& row : rows) {
    if (row.matcher != "elas_robotics") continue;
    EXPECT_LE(row.metrics.bad2_percent, Bad2Limit(*ref))
        << scene << ": ELAS robotics bad > 2 px " << row.metrics.bad2_percent
        << " %, libelas reference " << ref->bad2_percent << " %";
    EXPECT_GE(row.metrics.density_percent, DensityFloor(*ref))
        << scene << ": ELAS robotics density " << row.metrics.density_percent
        << " %, libelas reference " << ref->density_percent << " %";
    return;
  }
  FAIL() << "no ELAS robotics figures for " << scene;
}

INSTANTIATE_TEST_SUITE_P(Scenes, SceneAccuracy, ::testing::ValuesIn(SceneNames()),
                         [](const auto& info) {
                           std::string name = info.param;
                           for (char& c : name) {
                             if (!std::isalnum(static_cast<unsigned char>(c))) c = '_';
                           }
                           return name;
                         });

// A parameterised suite of one case, because GoogleTest lists those after the plain TESTs and in
// definition order: CTest then runs the summary after the scenes, and it reads their cache.
class AccuracySummary : public ::testing::TestWithParam<const char*> {};

TEST_P(AccuracySummary, TableChartAndMediansOverScenes) {
  testing::SceneCoverage coverage;
  std::vector<std::string>& scenes = coverage.checked;
  std::vector<Row> rows;
  for (const auto& scene : SceneNames()) {
    if (auto why = WhyMissing(scene)) {
      std::cout << "skipped " << scene << ": " << *why << "\n";
      coverage.missing.push_back(scene);
      continue;
    }
    std::string error;
    const auto scene_rows = EvaluateScene(scene, error);
    ASSERT_TRUE(error.empty()) << error;
    scenes.push_back(scene);
    rows.insert(rows.end(), scene_rows.begin(), scene_rows.end());
  }
  std::cout << coverage.Describe() << "\n";
  if (kSanitizedBuild)
    std::cout << "sanitizer build: elas_middlebury and elas_subsampled are not run\n";
  if (scenes.empty()) GTEST_SKIP() << "no stereo scene with ground truth is available";

  std::cout << "\n" << TableHeader() << "\n";
  for (const auto& row : rows) std::cout << FormatRow(row) << "\n";
  std::map<std::string, std::vector<double>> bad2, mae, density;
  for (const auto& row : rows) {
    bad2[row.matcher].push_back(row.metrics.bad2_percent);
    mae[row.matcher].push_back(row.metrics.mae_px);
    density[row.matcher].push_back(row.metrics.density_percent);
  }
  std::cout << "medians over " << scenes.size() << " scenes:\n";
  for (const auto& [matcher, values] : bad2) {
    std::cout << "  " << std::left << std::setw(17) << matcher << std::right << std::fixed
              << std::setprecision(2) << "bad>2 " << Median(values) << " %  MAE "
              << Median(mae[matcher]) << " px  density " << Median(density[matcher]) << " %\n";
  }

  std::error_code ec;
  fs::create_directories(ArtifactDir(), ec);
  const fs::path csv_path = ArtifactDir() / "accuracy.csv";
  {
    std::ofstream csv(csv_path);
    csv << CsvHeader() << ",ref_bad2_percent,ref_density_percent\n";
    for (const auto& row : rows) {
      const Reference* ref = FindReference(row.scene);
      csv << CsvLine(row) << ",";
      if (ref != nullptr && row.matcher == "elas_robotics") {
        csv << ref->bad2_percent << "," << ref->density_percent;
      } else {
        csv << ",";
      }
      csv << "\n";
    }
    ASSERT_TRUE(csv.good()) << "could not write " << csv_path;
  }
  const fs::path chart_path = ArtifactDir() / "accuracy_bad2.png";
  ASSERT_TRUE(cv::imwrite(chart_path.string(), DrawChart(scenes, rows)))
      << "could not write " << chart_path;
  std::cout << "wrote " << csv_path.string() << " and " << chart_path.string() << "\n";

  ASSERT_FALSE(bad2["elas_robotics"].empty());
  // The table and chart above are written for whatever is here; the medians are judged only
  // over the whole set (see accuracy_summary.h).
  if (!coverage.complete())
    GTEST_SKIP() << "medians are judged only over every listed scene: " << coverage.Describe();
  EXPECT_LE(Median(bad2["elas_robotics"]), kMedianBad2LimitPercent)
      << "median ELAS robotics bad > 2 px over " << scenes.size() << " scenes";
  EXPECT_LE(Median(mae["elas_robotics"]), kMedianMaeLimitPx)
      << "median ELAS robotics MAE (sub-pixel on) over " << scenes.size() << " scenes";
}

INSTANTIATE_TEST_SUITE_P(Summary, AccuracySummary, ::testing::Values("all_scenes"),
                         [](const auto& info) { return std::string(info.param); });

}  // namespace
}  // namespace rovdepth::stereo
