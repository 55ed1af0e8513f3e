// The calibration library on views with known answers (synthetic_views.h): both methods recover
// the rig they were projected through, refuse what cannot be calibrated, flag an outlier view,
// and write a rig a config loads.

#include "calibration/calibration.h"

#include <gmock/gmock.h>
#include <gtest/gtest.h>

#include <cstdlib>
#include <fstream>
#include <numbers>
#include <opencv2/imgproc.hpp>
#include <sstream>

#include "calibration/synthetic_views.h"
#include "config/rovdepth_config.h"

namespace rovdepth::calibration {
namespace {

using testing::DiveRig;
using ::testing::HasSubstr;
using testing::MakeViews;
using testing::PhotogrammetricRig;

Board NineBySix() { return Board{Board::Kind::kChessboard, 9, 6, 25}; }

Result Solved(const std::variant<Result, Refusal>& outcome) {
  if (const auto* refusal = std::get_if<Refusal>(&outcome)) {
    ADD_FAILURE() << "refused: " << refusal->reason;
    return {};
  }
  return std::get<Result>(outcome);
}

std::string RefusalOf(const std::variant<Result, Refusal>& outcome) {
  if (const auto* refusal = std::get_if<Refusal>(&outcome)) return refusal->reason;
  ADD_FAILURE() << "expected a refusal, got a calibration with rms "
                << std::get<Result>(outcome).rms_px;
  return {};
}

Options WithMethod(Method method) {
  Options options;
  options.method = method;
  return options;
}

TEST(CalibrationMethods, NamesParseBack) {
  for (Method method : {Method::kZhang, Method::kRahmanKrouglicof}) {
    EXPECT_EQ(ParseMethod(MethodName(method)), method);
  }
  EXPECT_EQ(ParseMethod("tsai"), std::nullopt);
}

TEST(CalibrationBoard, ObjectPointsRowByRowAtTheSpacing) {
  const std::vector<cv::Point3f> points = NineBySix().ObjectPoints();
  ASSERT_EQ(points.size(), 54u);
  EXPECT_EQ(points[1], cv::Point3f(25, 0, 0));
  EXPECT_EQ(points[9], cv::Point3f(0, 25, 0));
  EXPECT_EQ(points[53], cv::Point3f(200, 125, 0));
  EXPECT_THAT(Board({Board::Kind::kChessboard, 1, 6, 25}).Check().value_or(""), HasSubstr("1x6"));
  EXPECT_THAT(Board({Board::Kind::kChessboard, 9, 6, 0}).Check().value_or(""),
              HasSubstr("square_mm = 0"));
}

TEST(CalibrationZhang, RecoversTheDiveRigFromStereoViews) {
  const camera::StereoRig truth = DiveRig();
  const auto set = MakeViews(truth, NineBySix(), 12, true, 0.1);
  const Result result =
      Solved(Calibrate(set.views, NineBySix(), truth.image_size, true, WithMethod(Method::kZhang)));
  EXPECT_NEAR(result.rig.left.fx_px, truth.left.fx_px, 0.003 * truth.left.fx_px);
  EXPECT_NEAR(result.rig.right.fy_px, truth.right.fy_px, 0.003 * truth.right.fy_px);
  EXPECT_NEAR(result.rig.left.cx_px, truth.left.cx_px, 2);
  EXPECT_NEAR(result.rig.left.k1, truth.left.k1, 0.01);
  EXPECT_NEAR(result.rig.baseline_mm(), truth.baseline_mm(), 1);
  // stereoCalibrate holds each camera's own intrinsics (its default): their principal points'
  // errors (~1 px at 700 px) turn into the pair's rotation, hence a looser bound than the
  // joint Rahman–Krouglicof solve's.
  EXPECT_LT(result.rig.right_from_left.RotationAngleToRad(truth.right_from_left), 0.005);
  // Noise 0.1 px per coordinate: the RMS of a point's error is about 0.14 px.
  EXPECT_GT(result.rms_px, 0.08);
  EXPECT_LT(result.rms_px, 0.2);
  EXPECT_EQ(result.rms_ideal_px, std::nullopt);
  ASSERT_EQ(result.views.size(), 12u);
  for (size_t i = 0; i < result.views.size(); ++i) {
    const ViewResult& view = result.views[i];
    EXPECT_TRUE(view.used);
    EXPECT_FALSE(view.outlier);
    EXPECT_EQ(view.residuals_left.size(), 54u);
    EXPECT_EQ(view.residuals_right.size(), 54u);
    EXPECT_LT(view.camera_from_world.RotationAngleToRad(set.left_from_world[i]), 0.005);
    EXPECT_LT(
        (view.camera_from_world.translation_mm() - set.left_from_world[i].translation_mm()).norm(),
        3);
  }
  const double fx_sigma = result.standard_deviations["left"]["fx_px"].get<double>();
  EXPECT_GT(fx_sigma, 0);
  EXPECT_LT(fx_sigma, 2);
  ASSERT_TRUE(result.standard_deviations.contains("right_from_left"));
  EXPECT_GT(result.standard_deviations["right_from_left"]["translation_mm"][0].get<double>(), 0);
  EXPECT_LT(result.standard_deviations["right_from_left"]["translation_mm"][0].get<double>(), 1);
}

TEST(CalibrationRahmanKrouglicof, RecoversAPhotogrammetricRig) {
  const camera::StereoRig truth = PhotogrammetricRig();
  const auto set = MakeViews(truth, NineBySix(), 12, true, 0.1);
  const Result result = Solved(Calibrate(set.views, NineBySix(), truth.image_size, true,
                                         WithMethod(Method::kRahmanKrouglicof)));
  ASSERT_TRUE(result.rig.left.photogrammetric.has_value());
  ASSERT_TRUE(result.rig.right.photogrammetric.has_value());
  for (const bool left : {true, false}) {
    const camera::PhotogrammetricModel& got =
        *(left ? result.rig.left : result.rig.right).photogrammetric;
    const camera::PhotogrammetricModel& want = *(left ? truth.left : truth.right).photogrammetric;
    EXPECT_NEAR(got.principal_distance_px, want.principal_distance_px,
                0.002 * want.principal_distance_px);
    EXPECT_NEAR(got.x0_px, want.x0_px, 1.5);
    EXPECT_NEAR(got.y0_px, want.y0_px, 1.5);
    EXPECT_NEAR(got.k1, want.k1, 0.01);
    EXPECT_NEAR(got.b1, want.b1, 5e-4);
    EXPECT_NEAR(got.b2, want.b2, 5e-4);
    // The OpenCV fields hold the model's exact linear part.
    const camera::CameraIntrinsics& opencv = left ? result.rig.left : result.rig.right;
    EXPECT_DOUBLE_EQ(opencv.fy_px, got.principal_distance_px);
    EXPECT_DOUBLE_EQ(opencv.fx_px, got.principal_distance_px / (1 + got.b1));
    EXPECT_DOUBLE_EQ(opencv.skew, -got.b2);
  }
  EXPECT_NEAR(result.rig.baseline_mm(), truth.baseline_mm(), 1);
  EXPECT_LT(result.rig.right_from_left.RotationAngleToRad(truth.right_from_left), 0.001);
  EXPECT_GT(result.rms_px, 0.08);
  EXPECT_LT(result.rms_px, 0.2);
  ASSERT_TRUE(result.rms_ideal_px.has_value());
  EXPECT_NEAR(*result.rms_ideal_px, result.rms_px, 0.05);
  for (size_t i = 0; i < result.views.size(); ++i) {
    EXPECT_LT(result.views[i].camera_from_world.RotationAngleToRad(set.left_from_world[i]), 0.005);
  }
  for (const char* key : {"principal_distance_px", "x0_px", "k1", "b2"}) {
    ASSERT_TRUE(result.standard_deviations["left"].contains(key)) << key;
    EXPECT_GT(result.standard_deviations["left"][key].get<double>(), 0) << key;
  }
  EXPECT_LT(result.standard_deviations["left"]["principal_distance_px"].get<double>(), 2);
  ASSERT_TRUE(result.standard_deviations.contains("right_from_left"));
  for (int i = 0; i < 3; ++i) {
    EXPECT_GT(result.standard_deviations["right_from_left"]["rotation_deg"][i].get<double>(), 0);
    EXPECT_LT(result.standard_deviations["right_from_left"]["rotation_deg"][i].get<double>(), 0.1);
  }
}

TEST(CalibrationRahmanKrouglicof, FitsTheDiveLensModelledTheOtherWay) {
  // The dive's lens is OpenCV's model (ideal → distorted polynomial); the photogrammetric model
  // runs the other way, so it fits it only approximately: the residual stays near the noise.
  const camera::StereoRig truth = DiveRig();
  const auto set = MakeViews(truth, NineBySix(), 12, false, 0.1);
  const Result result = Solved(Calibrate(set.views, NineBySix(), truth.image_size, false,
                                         WithMethod(Method::kRahmanKrouglicof)));
  EXPECT_LT(result.rms_px, 0.25);
  ASSERT_TRUE(result.rig.left.photogrammetric.has_value());
  EXPECT_NEAR(result.rig.left.photogrammetric->principal_distance_px, truth.left.fx_px, 7);
  EXPECT_NEAR(result.rig.left.photogrammetric->x0_px, truth.left.cx_px, 3);
}

TEST(CalibrationZhang, MonoCalibratesTheLeftCameraOnly) {
  const camera::StereoRig truth = DiveRig();
  const auto set = MakeViews(truth, NineBySix(), 8, false, 0.05);
  const Result result = Solved(
      Calibrate(set.views, NineBySix(), truth.image_size, false, WithMethod(Method::kZhang)));
  EXPECT_FALSE(result.stereo);
  EXPECT_NEAR(result.rig.left.fx_px, truth.left.fx_px, 0.003 * truth.left.fx_px);
  EXPECT_EQ(result.rms_right_px, 0);
  EXPECT_TRUE(result.views[0].residuals_right.empty());
  const nlohmann::json json = ToJson(result);
  EXPECT_FALSE(json.contains("rig"));
  ASSERT_TRUE(json.contains("camera"));
  EXPECT_DOUBLE_EQ(json["camera"]["fx_px"].get<double>(), result.rig.left.fx_px);
  EXPECT_EQ(json["method"], "zhang");
}

TEST(CalibrationOutliers, AViewFarWorseThanTheMedianIsFlaggedAndLeftOut) {
  const camera::StereoRig truth = DiveRig();
  auto set = MakeViews(truth, NineBySix(), 12, true, 0.1);
  // View 5's corners misplaced by 2 px on average (a smeared or mis-detected view).
  std::mt19937 random(3);
  std::normal_distribution<double> smear(0, 2);
  for (cv::Point2f& corner : set.views[4].left) {
    corner += cv::Point2f(static_cast<float>(smear(random)), static_cast<float>(smear(random)));
  }
  for (Method method : {Method::kZhang, Method::kRahmanKrouglicof}) {
    const Result result =
        Solved(Calibrate(set.views, NineBySix(), truth.image_size, true, WithMethod(method)));
    ASSERT_EQ(result.views.size(), 12u) << MethodName(method);
    for (size_t i = 0; i < result.views.size(); ++i) {
      EXPECT_EQ(result.views[i].outlier, i == 4) << MethodName(method) << " view " << i + 1;
      EXPECT_EQ(result.views[i].used, i != 4) << MethodName(method) << " view " << i + 1;
    }
    EXPECT_GT(result.views[4].rms_left_px, 1.5) << MethodName(method);
    EXPECT_EQ(result.views[4].residuals_left.size(), 54u);
    EXPECT_LT(result.views[4].camera_from_world.RotationAngleToRad(set.left_from_world[4]), 0.02);
    // The solution without it is as good as one on clean views.
    EXPECT_LT(result.rms_px, 0.2) << MethodName(method);
  }
}

TEST(CalibrationRefusals, TooFewViews) {
  const auto set = MakeViews(DiveRig(), NineBySix(), 2, false, 0.1);
  EXPECT_THAT(RefusalOf(Calibrate(set.views, NineBySix(), {1280, 960}, false, {})),
              HasSubstr("too few views: 2 given, expected at least 3"));
}

TEST(CalibrationRefusals, AViewWithoutCornersIsNamed) {
  auto set = MakeViews(DiveRig(), NineBySix(), 5, true, 0.1);
  set.views[2].name = "left03.png";
  set.views[2].right.clear();
  EXPECT_THAT(RefusalOf(Calibrate(set.views, NineBySix(), {1280, 960}, true, {})),
              HasSubstr("no corners found in view 3 (left03.png) (right image)"));
}

TEST(CalibrationRefusals, AViewWithAnotherCornerCount) {
  auto set = MakeViews(DiveRig(), NineBySix(), 5, false, 0.1);
  set.views[1].left.resize(40);
  EXPECT_THAT(RefusalOf(Calibrate(set.views, NineBySix(), {1280, 960}, false, {})),
              HasSubstr("40 corners, expected 54 (a 9x6 board)"));
}

TEST(CalibrationRefusals, CornersOutsideTheImageSize) {
  const auto set = MakeViews(DiveRig(), NineBySix(), 5, false, 0.1);
  EXPECT_THAT(RefusalOf(Calibrate(set.views, NineBySix(), {640, 480}, false, {})),
              HasSubstr("is outside the 640x480 image"));
}

TEST(CalibrationRefusals, ParallelBoardsAreDegenerate) {
  const camera::StereoRig rig = DiveRig();
  const Board board = NineBySix();
  // The same orientation (fronto-parallel, then tilted 30° about one axis) at different places
  // and distances: no two views differ in orientation.
  for (const double tilt_deg : {0.0, 30.0}) {
    std::vector<View> views;
    const geometry::RigidTransform orientation =
        geometry::RigidTransform::RotationY(tilt_deg * std::numbers::pi / 180);
    for (int i = 0; i < 6; ++i) {
      const geometry::RigidTransform pose =
          geometry::RigidTransform::Translation({-150.0 + 40 * i, -80.0 + 25 * i, 450.0 + 50 * i}) *
          orientation;
      View view;
      view.name = "parallel" + std::to_string(i + 1) + ".png";
      for (const cv::Point3f& p : board.ObjectPoints()) {
        const cv::Point2d pixel = rig.left.Project(pose * Eigen::Vector3d(p.x, p.y, p.z));
        view.left.emplace_back(static_cast<float>(pixel.x), static_cast<float>(pixel.y));
      }
      ASSERT_TRUE(testing::AllInside(view.left, rig.image_size, 1)) << "view " << i + 1;
      views.push_back(view);
    }
    for (Method method : {Method::kZhang, Method::kRahmanKrouglicof}) {
      EXPECT_THAT(RefusalOf(Calibrate(views, board, rig.image_size, false, WithMethod(method))),
                  HasSubstr("degenerate poses"))
          << "tilt " << tilt_deg << "°, " << MethodName(method);
    }
  }
}

TEST(CalibrationRefusals, BadOptions) {
  const auto set = MakeViews(DiveRig(), NineBySix(), 5, false, 0.1);
  Options options;
  options.outlier_factor = 0.5;
  EXPECT_THAT(RefusalOf(Calibrate(set.views, NineBySix(), {1280, 960}, false, options)),
              HasSubstr("outlier_factor = 0.5: expected > 1"));
}

// A fronto-parallel chessboard of (cols+1)x(rows+1) squares drawn into a grey image, anti-aliased
// by drawing large and shrinking.
cv::Mat DrawnChessboard(int inner_cols, int inner_rows, int square_px, cv::Point2d* first_corner) {
  const int scale = 4, margin = 60;
  const int width = (inner_cols + 1) * square_px + 2 * margin;
  const int height = (inner_rows + 1) * square_px + 2 * margin;
  cv::Mat big(height * scale, width * scale, CV_8UC1, cv::Scalar(230));
  for (int r = 0; r <= inner_rows; ++r) {
    for (int c = 0; c <= inner_cols; ++c) {
      if ((r + c) % 2 != 0) continue;
      const cv::Point top_left((margin + c * square_px) * scale, (margin + r * square_px) * scale);
      cv::rectangle(big, cv::Rect(top_left, cv::Size(square_px * scale, square_px * scale)),
                    cv::Scalar(25), cv::FILLED);
    }
  }
  cv::Mat image;
  cv::resize(big, image, cv::Size(width, height), 0, 0, cv::INTER_AREA);
  // Pixel centres at integers: the big image's pixel block [4x, 4x+4) averages to pixel x.
  *first_corner = {margin + square_px - 0.5, margin + square_px - 0.5};
  return image;
}

TEST(CalibrationDetection, FindsTheCornersOfADrawnBoard) {
  cv::Point2d first;
  const cv::Mat image = DrawnChessboard(9, 6, 40, &first);
  const auto corners = DetectBoard(image, NineBySix());
  ASSERT_TRUE(corners.has_value());
  ASSERT_EQ(corners->size(), 54u);
  // Either corner order is a valid detection (the board is symmetric); compare as a set.
  const double square = 40;
  for (const cv::Point2f& corner : *corners) {
    const double col = (corner.x - first.x) / square, row = (corner.y - first.y) / square;
    EXPECT_NEAR(col, std::round(col), 0.1 / square) << corner;
    EXPECT_NEAR(row, std::round(row), 0.1 / square) << corner;
  }
}

TEST(CalibrationDetection, ABoardOfAnotherSizeIsAMismatch) {
  cv::Point2d first;
  const cv::Mat image = DrawnChessboard(9, 6, 40, &first);
  const auto outcome =
      DetectView(4, "left04.png", image, cv::Mat(), Board{Board::Kind::kChessboard, 8, 6, 25});
  ASSERT_TRUE(std::holds_alternative<Refusal>(outcome));
  EXPECT_THAT(std::get<Refusal>(outcome).reason, HasSubstr("board size mismatch"));
  EXPECT_THAT(std::get<Refusal>(outcome).reason, HasSubstr("view 4 (left04.png)"));
  EXPECT_THAT(std::get<Refusal>(outcome).reason, HasSubstr("expected --board 9x6?"));
}

TEST(CalibrationDetection, NoBoardIsNamedWithItsView) {
  cv::Point2d first;
  const cv::Mat board = DrawnChessboard(9, 6, 40, &first);
  const cv::Mat blank(board.size(), CV_8UC1, cv::Scalar(128));
  const auto outcome = DetectView(2, "pair02", board, blank, NineBySix());
  ASSERT_TRUE(std::holds_alternative<Refusal>(outcome));
  EXPECT_THAT(std::get<Refusal>(outcome).reason,
              HasSubstr("no corners found in view 2 (pair02) (right image)"));
  const auto both = DetectView(2, "pair02", board, board, NineBySix());
  ASSERT_TRUE(std::holds_alternative<View>(both));
  EXPECT_EQ(std::get<View>(both).right.size(), 54u);
}

TEST(CalibrationJson, TheRigPastesIntoAConfig) {
  const camera::StereoRig truth = DiveRig();
  const auto set = MakeViews(truth, NineBySix(), 8, true, 0.1);
  const Result result =
      Solved(Calibrate(set.views, NineBySix(), truth.image_size, true, WithMethod(Method::kZhang)));
  const nlohmann::json json = ToJson(result);
  EXPECT_EQ(json["method"], "zhang");
  EXPECT_DOUBLE_EQ(json["rms_px"].get<double>(), result.rms_px);
  EXPECT_DOUBLE_EQ(json["rms_left_px"].get<double>(), result.rms_left_px);
  EXPECT_DOUBLE_EQ(json["rms_right_px"].get<double>(), result.rms_right_px);
  ASSERT_EQ(json["views"].size(), 8u);
  EXPECT_EQ(json["views"][0]["file"], "synthetic1.png");
  EXPECT_EQ(json["views"][0]["used"], true);
  EXPECT_EQ(json["views"][0]["residuals_left_px"].size(), 54u);
  EXPECT_TRUE(json["standard_deviations"]["left"].contains("fx_px"));
  EXPECT_GE(json["seconds"].get<double>(), 0);

  const char* source_dir = std::getenv("ROVDEPTH_SOURCE_DIR");
  ASSERT_NE(source_dir, nullptr);
  const std::filesystem::path config_file =
      std::filesystem::path(source_dir) / "config" / "synthetic-dive.json";
  std::ifstream file(config_file);
  ASSERT_TRUE(file.good()) << config_file;
  nlohmann::json config_document = nlohmann::json::parse(file);
  config_document["rig"] = json["rig"];
  const config::LoadResult loaded = config::ConfigFromJson(config_document, config_file);
  ASSERT_TRUE(loaded.ok()) << loaded.error;
  EXPECT_DOUBLE_EQ(loaded.config->rig.left.fx_px, result.rig.left.fx_px);
  EXPECT_DOUBLE_EQ(loaded.config->rig.right.k1, result.rig.right.k1);
  EXPECT_TRUE(loaded.config->rig.right_from_left.IsApprox(result.rig.right_from_left, 1e-9, 1e-9));

  const camera::StereoRig back = config::RigFromJson(json["rig"], "calibration.json");
  EXPECT_DOUBLE_EQ(back.left.cy_px, result.rig.left.cy_px);
  nlohmann::json broken = json["rig"];
  broken["left"]["cx_px"] = 5000;
  try {
    config::RigFromJson(broken, "calibration.json");
    ADD_FAILURE() << "a principal point outside the image was taken";
  } catch (const std::invalid_argument& error) {
    EXPECT_THAT(error.what(), HasSubstr("calibration.json"));
    EXPECT_THAT(error.what(), HasSubstr("cx_px"));
  }
}

TEST(CalibrationJson, RahmanKrouglicofWritesTheModelBesideTheRig) {
  const camera::StereoRig truth = PhotogrammetricRig();
  const auto set = MakeViews(truth, NineBySix(), 6, true, 0.1);
  const Result result = Solved(Calibrate(set.views, NineBySix(), truth.image_size, true,
                                         WithMethod(Method::kRahmanKrouglicof)));
  const nlohmann::json json = ToJson(result);
  EXPECT_EQ(json["method"], "rahman-krouglicof");
  ASSERT_TRUE(json.contains("rms_ideal_px"));
  ASSERT_TRUE(json.contains("photogrammetric"));
  EXPECT_DOUBLE_EQ(json["photogrammetric"]["right"]["principal_distance_px"].get<double>(),
                   result.rig.right.photogrammetric->principal_distance_px);
  // Whatever form the config writes the cameras in, the rig reads back as a rig.
  const camera::StereoRig back = config::RigFromJson(json["rig"], "calibration.json");
  EXPECT_NEAR(back.baseline_mm(), result.rig.baseline_mm(), 1e-9);
}

TEST(CalibrationProgress, ReportsStagesInOrder) {
  const auto set = MakeViews(DiveRig(), NineBySix(), 6, true, 0.1);
  Options options = WithMethod(Method::kRahmanKrouglicof);
  std::vector<std::pair<double, std::string>> reports;
  options.progress = [&](double fraction, const std::string& what) {
    reports.emplace_back(fraction, what);
  };
  Solved(Calibrate(set.views, NineBySix(), {1280, 960}, true, options));
  ASSERT_GT(reports.size(), 5u);
  bool saw_iteration = false;
  for (size_t i = 0; i < reports.size(); ++i) {
    EXPECT_GE(reports[i].first, 0);
    EXPECT_LE(reports[i].first, 1);
    if (i > 0) {
      EXPECT_GE(reports[i].first, reports[i - 1].first - 1e-12) << reports[i].second;
    }
    saw_iteration = saw_iteration || reports[i].second.find("iteration") != std::string::npos;
  }
  EXPECT_TRUE(saw_iteration);
  EXPECT_EQ(reports.back().first, 1.0);
}

}  // namespace
}  // namespace rovdepth::calibration
