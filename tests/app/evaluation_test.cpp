// The evaluation library (app/evaluation.h): its options, formulas and outputs on hand-made
// reports, fast enough for every build including the sanitizer one.

#include "app/evaluation.h"

#include <cmath>
#include <filesystem>
#include <fstream>
#include <sstream>
#include <string>

#include <gtest/gtest.h>
#include <unistd.h>

#include <opencv2/imgcodecs.hpp>

namespace rovdepth::app {
namespace {

TEST(EvaluationOptions, DefaultsAreUsable) {
  const EvaluationOptions options;
  EXPECT_EQ(options.Check(), std::nullopt);
  EXPECT_EQ(options.bin_edges_mm.front(), 500);
  EXPECT_EQ(options.bin_edges_mm.back(), 3000);
  EXPECT_EQ(options.bin_edges_mm.size(), 11u);  // 0.25 m bins
  ASSERT_EQ(options.poses.size(), 3u);
  EXPECT_EQ(options.poses[2].trajectory_fraction, 0.5);  // the approach pose
}

TEST(EvaluationOptions, CheckNamesTheFieldAndValue) {
  const auto why = [](auto change) {
    EvaluationOptions options;
    change(options);
    return options.Check().value_or("");
  };
  EXPECT_NE(why([](EvaluationOptions& o) { o.frames = 0; }).find("frames = 0"), std::string::npos);
  EXPECT_NE(why([](EvaluationOptions& o) { o.bin_edges_mm = {500}; }).find("bin_edges_mm"),
            std::string::npos);
  EXPECT_NE(why([](EvaluationOptions& o) {
              o.bin_edges_mm = {500, 500};
            }).find("bin_edges_mm[1] = 500"),
            std::string::npos);
  EXPECT_NE(why([](EvaluationOptions& o) {
              o.bin_edges_mm = {0, 500};
            }).find("bin_edges_mm[0]"),
            std::string::npos);
  EXPECT_NE(why([](EvaluationOptions& o) {
              o.bin_edges_mm = {500, NAN};
            }).find("bin_edges_mm[1]"),
            std::string::npos);
  EXPECT_NE(why([](EvaluationOptions& o) { o.poses.clear(); }).find("poses has 0"),
            std::string::npos);
  EXPECT_NE(why([](EvaluationOptions& o) {
              o.poses[1].name = "retracted";
            }).find("poses[1].name = \"retracted\""),
            std::string::npos);
  EXPECT_NE(why([](EvaluationOptions& o) {
              o.poses[0].trajectory_fraction = 1.5;
            }).find("poses[0].trajectory_fraction = 1.5"),
            std::string::npos);
  EXPECT_NE(why([](EvaluationOptions& o) {
              o.theory_disparity_errors_px = {0.5, -1};
            }).find("theory_disparity_errors_px[1] = -1"),
            std::string::npos);
  EXPECT_NE(why([](EvaluationOptions& o) {
              o.ground_truth_threads = 0;
            }).find("ground_truth_threads = 0"),
            std::string::npos);
}

// A report as Evaluate would fill it, with round numbers.
EvaluationReport HandMadeReport() {
  EvaluationReport report;
  report.matcher_name = "sgbm";
  report.frames = 2;
  report.image_size = {1280, 960};
  report.focal_px = 500;
  report.baseline_mm = 100;
  report.theory_disparity_errors_px = {0.25, 0.5, 1.0};
  for (const char* name : {"retracted", "approach"}) {
    PoseResult pose;
    pose.name = name;
    pose.ground_truth_nearest_mm = 210;
    pose.nearest_mm = {200.0, std::nullopt, 230.0};
    report.poses.push_back(pose);
  }
  for (int b = 0; b < 3; ++b) {
    RangeBinStats bin;
    bin.min_depth_mm = 500 + 500 * b;
    bin.max_depth_mm = 1000 + 500 * b;
    bin.ground_truth_pixels = 1000;
    bin.estimated_pixels = b == 2 ? 0 : 800;  // the far bin got nothing
    bin.gross_error_pixels = b == 2 ? 0 : 8;
    bin.mean_ground_truth_depth_mm = 0.5 * (bin.min_depth_mm + bin.max_depth_mm);
    bin.depth_rmse_mm = b == 2 ? 0 : 4.0 * (b + 1);
    bin.depth_bias_mm = -0.5;
    bin.depth_median_abs_error_mm = b == 2 ? 0 : 1.5 * (b + 1);
    bin.tool_distance_rmse_mm = {5.0 * (b + 1), 6.0 * (b + 1)};
    bin.tool_distance_bias_mm = {0.25, -0.25};
    report.bins.push_back(bin);
  }
  report.all_bins = report.bins[0];
  report.all_bins.max_depth_mm = 2000;
  return report;
}

TEST(EvaluationReport, TheoryIsStereoGeometry) {
  const EvaluationReport report = HandMadeReport();
  // dZ = Z^2 dd / (f B): 1 m, 1 px, f = 500 px, B = 100 mm -> 20 mm; quadratic in Z, linear in dd.
  EXPECT_DOUBLE_EQ(report.TheoreticalDepthErrorMm(1000, 1.0), 20.0);
  EXPECT_DOUBLE_EQ(report.TheoreticalDepthErrorMm(2000, 1.0), 80.0);
  EXPECT_DOUBLE_EQ(report.TheoreticalDepthErrorMm(1000, 0.25), 5.0);
}

TEST(EvaluationReport, DensityAndMeanNearest) {
  const EvaluationReport report = HandMadeReport();
  EXPECT_DOUBLE_EQ(report.bins[0].density(), 0.8);
  EXPECT_DOUBLE_EQ(report.bins[0].gross_error_share(), 0.01);
  EXPECT_DOUBLE_EQ(RangeBinStats().density(), 0.0);  // empty bin, no division by zero
  EXPECT_DOUBLE_EQ(RangeBinStats().gross_error_share(), 0.0);
  EXPECT_DOUBLE_EQ(report.poses[0].MeanNearestMm().value(), 215.0);  // frames without a reading
  EXPECT_EQ(PoseResult().MeanNearestMm(), std::nullopt);             // are left out
}

TEST(EvaluationReport, CsvHasOneLinePerBinPlusAll) {
  const std::string csv = EvaluationCsv(HandMadeReport());
  std::istringstream lines(csv);
  std::string header, line;
  std::getline(lines, header);
  EXPECT_EQ(header,
            "matcher,frames,min_depth_mm,max_depth_mm,mean_true_depth_mm,ground_truth_pixels,"
            "estimated_pixels,density,depth_rmse_mm,depth_bias_mm,depth_median_abs_error_mm,"
            "gross_error_share,theory_0.25px_mm,"
            "theory_0.5px_mm,theory_1px_mm,tool_rmse_retracted_mm,tool_bias_retracted_mm,"
            "tool_rmse_approach_mm,tool_bias_approach_mm");
  std::getline(lines, line);
  // Bin 0.5-1.0 m: theory at its centre, 0.75 m: 2.8125 / 5.625 / 11.25 mm.
  EXPECT_EQ(
      line,
      "sgbm,2,500.0,1000.0,750.0,1000,800,0.8000,4.000,-0.500,1.500,0.01000,2.812,5.625,11.250,"
      "5.000,"
      "0.250,"
      "6.000,-0.250");
  int rows = 1;
  while (std::getline(lines, line)) {
    ++rows;
    EXPECT_EQ(std::count(line.begin(), line.end(), ','),
              std::count(header.begin(), header.end(), ','))
        << line;
  }
  EXPECT_EQ(rows, 4);  // three bins and "all"
}

TEST(EvaluationReport, TableShowsEveryBinAndPose) {
  const std::string table = FormatEvaluationTable(HandMadeReport());
  EXPECT_NE(table.find("SGBM, 2 frames"), std::string::npos) << table;
  EXPECT_NE(table.find("0.50-1.00"), std::string::npos) << table;
  EXPECT_NE(table.find("1.50-2.00"), std::string::npos) << table;
  EXPECT_NE(table.find("tool appro"), std::string::npos) << table;
  EXPECT_NE(table.find("true   210.0 mm  measured   215.0 mm  error   +5.0 mm"), std::string::npos)
      << table;
}

TEST(EvaluationReport, PlotIsDrawnAndWritten) {
  const EvaluationReport report = HandMadeReport();
  const cv::Mat plot = RenderRmsePlot(report, {900, 600});
  ASSERT_EQ(plot.size(), cv::Size(900, 600));
  ASSERT_EQ(plot.type(), CV_8UC3);
  // Something besides the white background: axes, curves, markers, text.
  cv::Mat grey;
  cv::extractChannel(plot, grey, 1);
  EXPECT_GT(cv::countNonZero(grey < 128), 2000);
  // The pose colours are used (orange of the second pose: B 14, G 127, R 255).
  cv::Mat orange;
  cv::inRange(plot, cv::Scalar(0, 110, 230), cv::Scalar(40, 145, 255), orange);
  EXPECT_GT(cv::countNonZero(orange), 20);

  const std::filesystem::path folder = std::filesystem::temp_directory_path() /
                                       ("rovdepth-evaluation-test-" + std::to_string(getpid()));
  ASSERT_EQ(WriteEvaluationFiles(report, folder / "nested"), std::nullopt);
  EXPECT_EQ(cv::imread((folder / "nested" / "rmse_vs_range.png").string()).size(),
            cv::Size(1200, 800));
  std::ifstream csv(folder / "nested" / "evaluation.csv");
  std::stringstream text;
  text << csv.rdbuf();
  EXPECT_EQ(text.str(), EvaluationCsv(report));
  // A folder that cannot be made: a file is in the way.
  EXPECT_NE(WriteEvaluationFiles(report, folder / "nested" / "evaluation.csv" / "x"), std::nullopt);
  std::filesystem::remove_all(folder);
}

}  // namespace
}  // namespace rovdepth::app

namespace rovdepth::app {
namespace {

// A calibration for the pipeline of another image size than the dive's is refused (before the
// dive is rendered).
TEST(DiveEvaluator, RefusesAPipelineRigOfAnotherSize) {
  const config::LoadResult loaded =
      config::LoadConfig(std::filesystem::path(ROVDEPTH_SOURCE_DIR) / "config/synthetic-dive.json");
  ASSERT_TRUE(loaded.ok()) << loaded.error;
  EvaluationOptions options;
  options.pipeline_rig = loaded.config->rig;
  options.pipeline_rig->image_size = {640, 480};
  std::string error;
  EXPECT_EQ(DiveEvaluator::Create(*loaded.config, options, error), nullptr);
  EXPECT_EQ(error, "evaluation options: pipeline_rig is 640x480: expected the dive's 1280x960");
}

}  // namespace
}  // namespace rovdepth::app
