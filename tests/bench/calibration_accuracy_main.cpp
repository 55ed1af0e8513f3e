// rovdepth-calibration-accuracy: both calibration methods against known truth (issue 11 §5):
// for lenses from none to stronger than the dive's (k1 = -0.28), chessboard views rendered
// through the true rig (sources/calibration_target.h, with sensor noise) are detected and
// calibrated (calibration/calibration.h, stereo), and the estimate is compared with the truth:
//   principal distance error [%]  max over both cameras and both axes of |f - f_true| / f_true
//                                 (the photogrammetric model: f_y = c, f_x = c / (1 + b1));
//   principal point error [px]    max over both cameras of |(x0, y0) - (cx, cy)_true|;
//   distortion-field error [px]   over a grid of pixels 8 px apart covering the whole image,
//                                 |ideal_true(p) - ideal_estimate(p)| * f_true: how far the
//                                 estimate's viewing ray is from the true one, in pixels at the
//                                 image (max and RMS over both cameras; pixels the true lens
//                                 maps, i.e. inside its image circle), and the same inside the
//                                 convex hull of the corners seen ("seen": outside it the
//                                 estimate is an extrapolation).
// The dive's own lens folds just inside the image corners (its polynomial r(1 + k1 r² + ...)
// peaks at 1.138 at r = 1.86; the corners are at a distorted radius of 1.146, beyond the lens's
// image circle): near the fold a small change of the coefficients moves the ray a lot, so the
// whole-image max measures extrapolation there more than calibration.
// Prints a table, writes calibration_accuracy.csv and calibration_accuracy.png (error against
// distortion level for both methods), and with --check exits 1 when a row misses the generous
// bounds below.

#include <algorithm>
#include <chrono>
#include <cmath>
#include <cstdio>
#include <filesystem>
#include <fstream>
#include <iostream>
#include <optional>
#include <sstream>
#include <string>
#include <variant>
#include <vector>

#include <opencv2/imgcodecs.hpp>
#include <opencv2/imgproc.hpp>

#include "app/command_line.h"
#include "app/evaluation.h"
#include "calibration/calibration.h"
#include "config/rovdepth_config.h"
#include "sources/calibration_target.h"

namespace {

using namespace rovdepth;

// --check's bounds, for a method on views rendered through its own model (Zhang: OpenCV's,
// Rahman-Krouglicof: the photogrammetric one): generous (five and four times the issue's
// targets of 0.1 % and 0.5 px), so that the test fails on a broken method, not on a seed. A
// method on the other model's views fits a model whose inverse no polynomial of its degree gives
// exactly (measured at the dive's lens: errors of 0.4-0.6 %, 1.3-2.2 px, fields of 1.4-2.7 px
// RMS where seen; README), and only has to stay below kCheckMismatchedFieldRmsPx there.
constexpr double kCheckPrincipalDistancePercent = 0.5;
constexpr double kCheckPrincipalPointPx = 2.0;
constexpr double kCheckFieldRmsPx = 1.0;
constexpr double kCheckMismatchedFieldRmsPx = 5.0;

struct Row {
  double k1 = 0;
  calibration::Method method = calibration::Method::kZhang;
  bool calibrated = false;
  std::string refusal;
  int views_used = 0;
  double rms_px = 0;
  double principal_distance_percent = 0;
  double principal_point_px = 0;
  double field_rms_px = 0, field_max_px = 0;
  // The same over the pixels inside the convex hull of the corners seen (the part of the image
  // the calibration had data for; outside it the polynomial is extrapolated).
  double seen_rms_px = 0, seen_max_px = 0;
  int field_undefined = 0;  // grid pixels the truth maps and the estimate does not
  double baseline_error_mm = 0;
  double rotation_error_deg = 0;  // of right_from_left
  double seconds = 0;
  std::optional<calibration::Result> result;  // when calibrated
};

struct CameraErrors {
  double principal_distance_percent = 0, principal_point_px = 0;
  double field_sum_sq = 0, field_max = 0;
  int field_points = 0, field_undefined = 0;
  double seen_sum_sq = 0, seen_max = 0;
  int seen_points = 0;
};

// Principal distances (x, y) and principal point of a camera under the model in force.
struct Pinhole {
  double fx = 0, fy = 0, cx = 0, cy = 0;
};
Pinhole PinholeOf(const camera::CameraIntrinsics& camera) {
  if (camera.photogrammetric) {
    const camera::PhotogrammetricModel& m = *camera.photogrammetric;
    return {m.principal_distance_px / (1 + m.b1), m.principal_distance_px, m.x0_px, m.y0_px};
  }
  return {camera.fx_px, camera.fy_px, camera.cx_px, camera.cy_px};
}

CameraErrors Compare(const camera::CameraIntrinsics& truth,
                     const camera::CameraIntrinsics& estimate, cv::Size size,
                     const std::vector<cv::Point2f>& seen_hull) {
  CameraErrors errors;
  const Pinhole t = PinholeOf(truth), e = PinholeOf(estimate);
  errors.principal_distance_percent =
      100 * std::max(std::abs(e.fx - t.fx) / t.fx, std::abs(e.fy - t.fy) / t.fy);
  errors.principal_point_px = std::hypot(e.cx - t.cx, e.cy - t.cy);
  constexpr int kStepPx = 8;
  for (int v = 0; v < size.height; v += kStepPx) {
    std::optional<Eigen::Vector2d> truth_guess, estimate_guess;
    for (int u = 0; u < size.width; u += kStepPx) {
      const auto ideal_truth = truth.IdealFromPixel(u, v, truth_guess);
      truth_guess = ideal_truth;
      const auto ideal_estimate = estimate.IdealFromPixel(u, v, estimate_guess);
      estimate_guess = ideal_estimate;
      if (!ideal_truth) continue;
      if (!ideal_estimate) {
        ++errors.field_undefined;
        continue;
      }
      const double error_px = (*ideal_truth - *ideal_estimate).norm() * t.fx;
      errors.field_sum_sq += error_px * error_px;
      errors.field_max = std::max(errors.field_max, error_px);
      ++errors.field_points;
      if (cv::pointPolygonTest(seen_hull, cv::Point2f(u, v), false) >= 0) {
        errors.seen_sum_sq += error_px * error_px;
        errors.seen_max = std::max(errors.seen_max, error_px);
        ++errors.seen_points;
      }
    }
  }
  return errors;
}

Row Evaluate(double k1, calibration::Method method, const camera::StereoRig& truth,
             const std::vector<calibration::View>& views, const calibration::Board& board) {
  Row row;
  row.k1 = k1;
  row.method = method;
  calibration::Options options;
  options.method = method;
  const auto start = std::chrono::steady_clock::now();
  auto outcome = calibration::Calibrate(views, board, truth.image_size, /*stereo=*/true, options);
  row.seconds = std::chrono::duration<double>(std::chrono::steady_clock::now() - start).count();
  if (const auto* refusal = std::get_if<calibration::Refusal>(&outcome)) {
    row.refusal = refusal->reason;
    return row;
  }
  const calibration::Result& result = std::get<calibration::Result>(outcome);
  row.result = result;
  row.calibrated = true;
  row.rms_px = result.rms_px;
  for (const calibration::ViewResult& view : result.views) row.views_used += view.used ? 1 : 0;
  double sum_sq = 0, seen_sum_sq = 0;
  int points = 0, seen_points = 0;
  for (const bool right : {false, true}) {
    std::vector<cv::Point2f> seen, hull;
    for (const calibration::View& view : views)
      seen.insert(seen.end(), (right ? view.right : view.left).begin(),
                  (right ? view.right : view.left).end());
    cv::convexHull(seen, hull);
    const CameraErrors errors =
        Compare(right ? truth.right : truth.left, right ? result.rig.right : result.rig.left,
                truth.image_size, hull);
    row.seen_max_px = std::max(row.seen_max_px, errors.seen_max);
    seen_sum_sq += errors.seen_sum_sq;
    seen_points += errors.seen_points;
    row.principal_distance_percent =
        std::max(row.principal_distance_percent, errors.principal_distance_percent);
    row.principal_point_px = std::max(row.principal_point_px, errors.principal_point_px);
    row.field_max_px = std::max(row.field_max_px, errors.field_max);
    row.field_undefined += errors.field_undefined;
    sum_sq += errors.field_sum_sq;
    points += errors.field_points;
  }
  row.field_rms_px = points > 0 ? std::sqrt(sum_sq / points) : 0;
  row.seen_rms_px = seen_points > 0 ? std::sqrt(seen_sum_sq / seen_points) : 0;
  row.baseline_error_mm = std::abs(result.rig.baseline_mm() - truth.baseline_mm());
  row.rotation_error_deg =
      result.rig.right_from_left.RotationAngleToRad(truth.right_from_left) * 180 / 3.14159265358979;
  return row;
}

// The rig's lenses written in the photogrammetric model at about the same strength, for truth
// that Rahman-Krouglicof's model fits exactly (and Zhang's does not): the first terms of the
// series inverse of OpenCV's r_d = r (1 + k1 r² + k2 r⁴): K1 = -k1, K2 = 3 k1² - k2, K3 = 0;
// decentring P1 = -p2, P2 = -p1 (Fraser's P1 goes with x as OpenCV's p2 does); c = fy and
// b1 = fy / fx - 1 (so that fx = c / (1 + b1)). The OpenCV fields keep the original lens.
camera::StereoRig PhotogrammetricTruth(const camera::StereoRig& rig) {
  camera::StereoRig truth = rig;
  for (camera::CameraIntrinsics* camera : {&truth.left, &truth.right}) {
    camera::PhotogrammetricModel model;
    model.principal_distance_px = camera->fy_px;
    model.x0_px = camera->cx_px;
    model.y0_px = camera->cy_px;
    model.k1 = -camera->k1;
    model.k2 = 3 * camera->k1 * camera->k1 - camera->k2;
    model.p1 = -camera->p2;
    model.p2 = -camera->p1;
    model.b1 = camera->fy_px / camera->fx_px - 1;
    camera->photogrammetric = model;
  }
  return truth;
}

std::string FormatRow(const Row& row) {
  char line[256];
  if (!row.calibrated) {
    std::snprintf(line, sizeof line, "%6.2f  %-17s  refused: %s\n", row.k1,
                  calibration::MethodName(row.method), row.refusal.c_str());
    return line;
  }
  std::snprintf(line, sizeof line,
                "%6.2f  %-17s  %5d  %7.3f  %9.4f  %8.3f  %9.3f  %9.3f  %8.3f  %8.3f  %9d  %8.3f  "
                "%8.4f  %7.2f\n",
                row.k1, calibration::MethodName(row.method), row.views_used, row.rms_px,
                row.principal_distance_percent, row.principal_point_px, row.field_rms_px,
                row.field_max_px, row.seen_rms_px, row.seen_max_px, row.field_undefined,
                row.baseline_error_mm, row.rotation_error_deg, row.seconds);
  return line;
}

const char* kTableHeader =
    "    k1  method             views   rms px    f err %     pp px  field rms  field max  "
    "seen rms  seen max  undefined  B err mm   R err °  solve s\n";

std::string Csv(const std::vector<Row>& rows) {
  std::ostringstream csv;
  csv << "k1,method,calibrated,views_used,rms_px,principal_distance_error_percent,"
         "principal_point_error_px,field_rms_px,field_max_px,seen_field_rms_px,seen_field_max_px,"
         "field_undefined_points,baseline_error_mm,rotation_error_deg,seconds\n";
  for (const Row& row : rows)
    csv << row.k1 << "," << calibration::MethodName(row.method) << "," << row.calibrated << ","
        << row.views_used << "," << row.rms_px << "," << row.principal_distance_percent << ","
        << row.principal_point_px << "," << row.field_rms_px << "," << row.field_max_px << ","
        << row.seen_rms_px << "," << row.seen_max_px << "," << row.field_undefined << ","
        << row.baseline_error_mm << "," << row.rotation_error_deg << "," << row.seconds << "\n";
  return csv.str();
}

// Three panels against |k1| (log scales): principal distance error, principal point error,
// distortion-field error (RMS solid, max dashed), Zhang in blue and Rahman-Krouglicof in red.
cv::Mat Plot(const std::vector<Row>& rows, const std::vector<double>& levels,
             const std::string& truth_model) {
  const cv::Size panel(520, 420);
  cv::Mat image(panel.height + 70, panel.width * 3, CV_8UC3, cv::Scalar(255, 255, 255));
  const cv::Scalar blue(200, 90, 20), red(40, 40, 210), black(0, 0, 0), grid(225, 225, 225);
  const int font = cv::FONT_HERSHEY_SIMPLEX;
  cv::putText(image,
              "Calibration against truth: error vs lens distortion (views rendered through " +
                  truth_model + "-model lenses)",
              {20, 30}, font, 0.7, black, 1, cv::LINE_AA);
  double max_level = 0;
  for (double level : levels) max_level = std::max(max_level, std::abs(level));
  if (max_level == 0) max_level = 1;
  struct Panel {
    const char* title;
    double Row::*value;
    double Row::*dashed;  // nullptr: none
    double target;        // the target, drawn as a grey line; 0: none
  };
  const Panel panels[3] = {
      {"principal distance error [%]", &Row::principal_distance_percent, nullptr, 0.1},
      {"principal point error [px]", &Row::principal_point_px, nullptr, 0.5},
      {"distortion field error [px]: RMS, max dashed", &Row::field_rms_px, &Row::field_max_px, 0}};
  for (int p = 0; p < 3; ++p) {
    const cv::Rect area(p * panel.width + 70, 80, panel.width - 100, panel.height - 90);
    double top = panels[p].target * 1.5;
    for (const Row& row : rows) {
      if (!row.calibrated) continue;
      top = std::max(top, row.*(panels[p].value));  // the largest value drawn
      if (panels[p].dashed) top = std::max(top, row.*(panels[p].dashed));
    }
    // A log scale from a tenth of the target (or 0.01) to the next decade above the largest
    // value: a method that fails outright must not flatten the others to the axis.
    const double bottom_value = panels[p].target > 0 ? panels[p].target / 10 : 0.01;
    const double log_bottom = std::log10(bottom_value);
    const double log_top = std::max(log_bottom + 1, std::ceil(std::log10(std::max(top, 1e-12))));
    const auto at = [&](double level, double value) {
      const double fraction =
          (std::log10(std::max(value, bottom_value)) - log_bottom) / (log_top - log_bottom);
      return cv::Point(area.x + cvRound(std::abs(level) / max_level * area.width),
                       area.y + area.height - cvRound(fraction * area.height));
    };
    for (double decade = log_bottom; decade <= log_top + 1e-9; decade += 1) {
      const double value = std::pow(10.0, decade);
      const cv::Point left = at(0, value);
      cv::line(image, left, {area.x + area.width, left.y}, grid, 1);
      char label[32];
      std::snprintf(label, sizeof label, "%g", value);
      cv::putText(image, label, {area.x - 60, left.y + 5}, font, 0.4, black, 1, cv::LINE_AA);
    }
    for (double level : levels) {
      const cv::Point bottom = at(level, 0);
      char label[32];
      std::snprintf(label, sizeof label, "%.2f", level);
      cv::putText(image, label, {bottom.x - 15, bottom.y + 18}, font, 0.4, black, 1, cv::LINE_AA);
    }
    cv::rectangle(image, area, black, 1);
    cv::putText(image, panels[p].title, {area.x, area.y - 12}, font, 0.45, black, 1, cv::LINE_AA);
    cv::putText(image, "k1", {area.x + area.width / 2, area.y + area.height + 38}, font, 0.45,
                black, 1, cv::LINE_AA);
    if (panels[p].target > 0) {
      const cv::Point a = at(0, panels[p].target), b = at(max_level, panels[p].target);
      cv::line(image, a, b, cv::Scalar(150, 150, 150), 1, cv::LINE_AA);
      cv::putText(image, "target", {b.x - 48, b.y - 5}, font, 0.4, cv::Scalar(120, 120, 120), 1,
                  cv::LINE_AA);
    }
    for (const auto method :
         {calibration::Method::kZhang, calibration::Method::kRahmanKrouglicof}) {
      const cv::Scalar colour = method == calibration::Method::kZhang ? blue : red;
      for (double Row::*member : {panels[p].value, panels[p].dashed}) {
        if (member == nullptr) continue;
        std::vector<cv::Point> points;
        for (const Row& row : rows)
          if (row.method == method && row.calibrated) points.push_back(at(row.k1, row.*member));
        const bool dashed = member == panels[p].dashed;
        for (size_t i = 0; i + 1 < points.size(); ++i) {
          if (!dashed) {
            cv::line(image, points[i], points[i + 1], colour, 2, cv::LINE_AA);
            continue;
          }
          const cv::Point2d a = points[i], b = points[i + 1];
          const double length = cv::norm(b - a);
          for (double s = 0; s < length; s += 12)
            cv::line(image, a + (b - a) * (s / length),
                     a + (b - a) * (std::min(s + 6, length) / length), colour, 2, cv::LINE_AA);
        }
        for (const cv::Point& point : points) cv::circle(image, point, 4, colour, -1, cv::LINE_AA);
      }
    }
  }
  const int legend_y = image.rows - 15;
  cv::line(image, {20, legend_y - 5}, {50, legend_y - 5}, blue, 2);
  cv::putText(image, "zhang", {56, legend_y}, font, 0.5, black, 1, cv::LINE_AA);
  cv::line(image, {140, legend_y - 5}, {170, legend_y - 5}, red, 2);
  cv::putText(image, "rahman-krouglicof", {176, legend_y}, font, 0.5, black, 1, cv::LINE_AA);
  return image;
}

// The synthetic dive run end to end with the true rig and with each calibrated one (issue 11
// §5): depth RMSE by range with ELAS, 2 frames, marine snow off (its specks drift with the wall
// clock, see tests/app/evaluation_accuracy_test.cpp). Returns false when a calibrated run's
// RMSE exceeds the true run's by more than 10 % in a bin of 0.5 .. 1.5 m with enough pixels.
// The first run is the reference (no pipeline_rig); the true rig given as a calibration checks
// the evaluation itself (the ground truth through raw pixels): its ratio must be 1.00.
constexpr double kDiveK1 = -0.28;  // the left lens of config/synthetic-dive.json

struct DiveRun {
  std::string name;
  std::optional<camera::StereoRig> pipeline_rig;  // nullopt: the dive's own
  bool judged = true;  // held to 10 %: a method whose model is the lens's
};

// The dive rendered with `true_rig` and processed with each run's rig.
bool CompareDiveRuns(const config::RovdepthConfig& dive_config, const camera::StereoRig& true_rig,
                     const std::vector<DiveRun>& runs, std::string& table) {
  config::RovdepthConfig config = dive_config;
  config.rig = true_rig;
  config.synthetic_dive.marine_snow = false;
  config.matcher_type = config::MatcherType::kElas;
  std::vector<std::pair<std::string, app::EvaluationReport>> reports;
  for (const auto& [name, rig, judged] : runs) {
    app::EvaluationOptions options;
    options.frames = 2;
    options.pipeline_rig = rig;
    std::string error;
    std::cerr << "rovdepth-calibration-accuracy: the dive with the " << name << " rig\n";
    auto evaluator = app::DiveEvaluator::Create(config, options, error);
    if (!evaluator) {
      std::cerr << "rovdepth-calibration-accuracy: " << error << "\n";
      return false;
    }
    reports.emplace_back(name, evaluator->Evaluate(config.matcher_type, options));
  }
  bool passed = true;
  std::ostringstream text;
  text << "\nsynthetic dive, ELAS, 2 frames: depth RMSE [mm] by true depth, true rig vs calibrated "
          "(ratio to the true rig's)\n";
  text << "range [m]      true";
  for (size_t r = 1; r < reports.size(); ++r) {
    char head[64];
    std::snprintf(head, sizeof head, "  %17s", reports[r].first.c_str());
    text << head;
  }
  text << "\n";
  const auto& truth_bins = reports.front().second.bins;
  for (size_t b = 0; b < truth_bins.size(); ++b) {
    const app::RangeBinStats& bin = truth_bins[b];
    char line[64];
    std::snprintf(line, sizeof line, "%4.2f-%4.2f  %7.2f", bin.min_depth_mm / 1000,
                  bin.max_depth_mm / 1000, bin.depth_rmse_mm);
    text << line;
    const bool judged =
        bin.max_depth_mm <= 1500 && bin.estimated_pixels >= 5000 * reports.front().second.frames;
    for (size_t r = 1; r < reports.size(); ++r) {
      const app::RangeBinStats& other = reports[r].second.bins[b];
      const double ratio = bin.depth_rmse_mm > 0 ? other.depth_rmse_mm / bin.depth_rmse_mm : 0;
      const bool ok = !judged || !runs[r].judged || ratio <= 1.10;
      passed = passed && ok;
      std::snprintf(line, sizeof line, "  %8.2f (%4.2f)%s", other.depth_rmse_mm, ratio,
                    ok ? "  " : " !");
      text << line;
    }
    text << (judged ? "" : "   (not judged)") << "\n";
  }
  for (const DiveRun& run : runs)
    if (!run.judged)
      text << run.name
           << ": not judged (its camera model is not the lens's; shown for comparison)\n";
  table += text.str();
  return passed;
}

}  // namespace

int main(int argc, char** argv) {
  int views_wanted = 15;
  double noise_sigma_dn = 2.0;
  uint64_t seed = 1;
  std::vector<double> levels = {0, -0.1, -0.2, -0.28, -0.4};
  std::filesystem::path out = std::filesystem::path(ROVDEPTH_CALIBRATION_ARTIFACT_DIR);
  bool quick = false, check = false, dive = false;
  std::string truth_model = "opencv";
  app::CommandLine command_line(
      "rovdepth-calibration-accuracy",
      "[--views N] [--k1 K,K,...] [--noise-sigma DN] [--seed S] [--out DIR] [--quick] [--check]",
      "Calibrates rendered stereo chessboard views (the dive's rig, its radial distortion\n"
      "rescaled to each k1, k2 and k3 by the same factor) with Zhang and Rahman-Krouglicof, and\n"
      "compares each estimate with the true rig: principal distance error (%, target 0.1),\n"
      "principal point error (px, target 0.5), and the distortion field's error over the whole\n"
      "image (the estimate's ideal ray against the true one on a grid 8 px apart, in px: RMS and\n"
      "max). Prints a table; writes calibration_accuracy.csv and calibration_accuracy.png.",
      "--quick: 10 views and k1 0, -0.28 only. --check: exit 1 when a calibration is refused, or\n"
      "a method on views of its own model (zhang: opencv, rahman-krouglicof: photogrammetric)\n"
      "misses principal distance 0.5 %, principal point 2 px or field RMS 1 px where the corners\n"
      "were seen, or on the other model's views a field RMS of 5 px.");
  CLI::App& app = command_line.app();
  app.add_option("--views", views_wanted, "stereo views per level, 4 .. 60 (default 15)")
      ->type_name("N")
      ->check(app::IntegerIn(4, 60));
  app.add_option("--k1", levels,
                 "distortion levels, the left lens's k1 (default 0,-0.1,-0.2,-0.28,-0.4;\n"
                 "-0.28 is the dive's rig itself)")
      ->type_name("K,K,...")
      ->delimiter(',')
      ->check(CLI::Range(-0.6, 0.6).description(""));
  app.add_option("--noise-sigma", noise_sigma_dn, "sensor noise, 0 .. 20 DN (default 2)")
      ->type_name("DN")
      ->check(CLI::Range(0.0, 20.0).description(""));
  app.add_option("--seed", seed, "poses and noise (default 1)")->type_name("S");
  app.add_option("--out", out, "folder for the CSV and the plot (default build/artifacts/...)")
      ->type_name("DIR")
      ->check(app::NotEmpty("a folder"));
  app.add_flag("--quick", quick, "a short run for the tests");
  app.add_option("--truth-model", truth_model,
                 "the true lenses' model: opencv (the dive's, default) or photogrammetric (the\n"
                 "same lens written in the Fraser model, which Rahman-Krouglicof fits exactly;\n"
                 "files named calibration_accuracy_photogrammetric.*)")
      ->type_name("opencv|photogrammetric")
      ->check(app::OneOf({"opencv", "photogrammetric"}));
  app.add_flag("--check", check, "exit 1 when a row misses the generous bounds");
  app.add_flag("--dive", dive,
               "also run the synthetic dive, rendered through the true lenses at k1 = -0.28 (the\n"
               "dive's rig, in --truth-model's form), with the rigs calibrated there against the\n"
               "true rig; --check then also needs the depth RMSE of the method whose model is\n"
               "the lens's within 10 %");
  if (auto exit_code = command_line.Parse(argc, argv)) return *exit_code;
  const bool photogrammetric_truth = truth_model == "photogrammetric";
  if (quick) {
    views_wanted = std::min(views_wanted, 10);
    levels = {0, -0.28};
  }

  const auto loaded =
      config::LoadConfig(std::filesystem::path(ROVDEPTH_SOURCE_DIR) / "config/synthetic-dive.json");
  if (!loaded.ok()) {
    std::cerr << "rovdepth-calibration-accuracy: " << loaded.error << "\n";
    return 2;
  }
  sources::CalibrationTargetOptions target;
  target.views = views_wanted;
  target.noise_sigma_dn = noise_sigma_dn;
  target.seed = seed;
  calibration::Board board;
  board.cols = target.cols;
  board.rows = target.rows;
  board.square_mm = target.square_mm;

  std::vector<Row> rows;
  std::optional<camera::StereoRig> dive_truth;  // the true lenses at kDiveK1
  std::string table = std::string("true lenses in the ") + truth_model + " model, " +
                      std::to_string(views_wanted) + " stereo views per level, noise " +
                      std::to_string(noise_sigma_dn).substr(0, 4) +
                      " DN, corners as calibration::DetectBoard gives them\n" + kTableHeader;
  for (const double k1 : levels) {
    std::string error;
    auto truth = sources::WithRadialDistortionScaled(loaded.config->rig, k1, error);
    if (truth && photogrammetric_truth) truth = PhotogrammetricTruth(*truth);
    if (truth && k1 == kDiveK1) dive_truth = truth;
    if (!truth) {
      std::cerr << "rovdepth-calibration-accuracy: k1 " << k1 << ": " << error << "\n";
      return 2;
    }
    const auto render_start = std::chrono::steady_clock::now();
    const sources::CalibrationTargetRenderer renderer(*truth, target);
    const auto rendered = renderer.RenderViews(error);
    if (!rendered) {
      std::cerr << "rovdepth-calibration-accuracy: k1 " << k1 << ": " << error << "\n";
      return 2;
    }
    std::vector<calibration::View> views;
    for (size_t i = 0; i < rendered->size(); ++i) {
      calibration::View view;
      view.name = "view " + std::to_string(i + 1);
      const auto left = calibration::DetectBoard((*rendered)[i].left, board);
      const auto right = calibration::DetectBoard((*rendered)[i].right, board);
      if (!left || !right) {
        std::cerr << "rovdepth-calibration-accuracy: k1 " << k1 << ": board not found in "
                  << view.name << (left ? " right" : " left") << "; left out\n";
        continue;
      }
      view.left = *left;
      view.right = *right;
      views.push_back(std::move(view));
    }
    std::cerr
        << "rovdepth-calibration-accuracy: k1 " << k1 << ": " << views.size() << "/"
        << rendered->size() << " views detected ("
        << std::chrono::duration<double>(std::chrono::steady_clock::now() - render_start).count()
        << " s to render and detect)\n";
    for (const auto method :
         {calibration::Method::kZhang, calibration::Method::kRahmanKrouglicof}) {
      rows.push_back(Evaluate(k1, method, *truth, views, board));
      std::cerr << "rovdepth-calibration-accuracy: " << FormatRow(rows.back());
      table += FormatRow(rows.back());
    }
  }
  bool dive_passed = true;
  if (dive) {
    const Row* zhang = nullptr;
    const Row* rk = nullptr;
    for (const Row& row : rows) {
      if (row.k1 != kDiveK1 || !row.calibrated) continue;
      (row.method == calibration::Method::kZhang ? zhang : rk) = &row;
    }
    if (!zhang || !rk) {
      std::cerr << "rovdepth-calibration-accuracy: --dive needs both methods calibrated at k1 "
                   "-0.28 (add it to --k1)\n";
      return 2;
    }
    std::error_code dive_ec;
    std::filesystem::create_directories(out, dive_ec);
    for (const Row* row : {zhang, rk})
      std::ofstream(
          out / (std::string("dive_calibration_") + calibration::MethodName(row->method) + ".json"))
          << calibration::ToJson(*row->result).dump(2) << "\n";
    // Each method is held to the target on the lens its model describes.
    dive_passed = CompareDiveRuns(*loaded.config, *dive_truth,
                                  {{"true", std::nullopt, true},
                                   {"true as given", *dive_truth, true},
                                   {"zhang", zhang->result->rig, !photogrammetric_truth},
                                   {"rahman-krouglicof", rk->result->rig, photogrammetric_truth}},
                                  table);
  }
  std::cout << table;

  std::error_code ec;
  std::filesystem::create_directories(out, ec);
  const std::string stem =
      photogrammetric_truth ? "calibration_accuracy_photogrammetric" : "calibration_accuracy";
  const std::filesystem::path csv_file = out / (stem + ".csv"), png_file = out / (stem + ".png");
  std::ofstream(csv_file) << Csv(rows);
  if (ec || !cv::imwrite(png_file.string(), Plot(rows, levels, truth_model))) {
    std::cerr << "rovdepth-calibration-accuracy: cannot write into " << out.string() << "\n";
    return 1;
  }
  std::cerr << "rovdepth-calibration-accuracy: wrote " << csv_file.string() << " and "
            << png_file.string() << "\n";
  if (!check) return 0;
  bool passed = dive_passed;
  if (!dive_passed) std::cerr << "rovdepth-calibration-accuracy: FAILED the dive comparison\n";
  for (const Row& row : rows) {
    const bool native = (row.method == calibration::Method::kZhang) != photogrammetric_truth;
    const bool ok = row.calibrated &&
                    (native ? row.principal_distance_percent <= kCheckPrincipalDistancePercent &&
                                  row.principal_point_px <= kCheckPrincipalPointPx &&
                                  row.seen_rms_px <= kCheckFieldRmsPx
                            : row.seen_rms_px <= kCheckMismatchedFieldRmsPx);
    if (!ok) {
      std::cerr << "rovdepth-calibration-accuracy: FAILED k1 " << row.k1 << " "
                << calibration::MethodName(row.method) << "\n";
      passed = false;
    }
  }
  return passed ? 0 : 1;
}
