#include "geometry/camera_chain.h"

#include <gmock/gmock.h>
#include <gtest/gtest.h>

#include <cmath>
#include <limits>
#include <random>

#include "geometry/pose_testing.h"

namespace rovdepth::geometry {
namespace {

using ::rovdepth::geometry::testing::MaxAbsDifference;
using ::rovdepth::geometry::testing::PoseNear;
using ::rovdepth::geometry::testing::RandomPose;
using ::testing::ElementsAre;
using ::testing::HasSubstr;
using ::testing::IsEmpty;
using ::testing::SizeIs;
using ::testing::StartsWith;

// A synthetic survey with a known answer: the unknowns (the camera in its housing, the housing
// on the arm) and the tracker and target placements are drawn at random; the measurements are
// what each instrument would report.
struct SyntheticSurvey {
  RigidTransform true_base_from_housing;
  RigidTransform true_housing_from_camera;
  RigidTransform true_tracker_from_housing;
  RigidTransform true_tracker_from_world;
  CameraChainMeasurements measurements;
};

SyntheticSurvey MakeSurvey(std::mt19937_64& rng) {
  SyntheticSurvey survey;
  survey.true_base_from_housing = RandomPose(rng, 800);
  survey.true_housing_from_camera = RandomPose(rng, 100);  // the camera sits inside its housing
  survey.true_tracker_from_housing = RandomPose(rng, 3000);
  survey.true_tracker_from_world = RandomPose(rng, 3000);
  // camera_from_world = camera_from_housing * housing_from_tracker * tracker_from_world: what the
  // calibration's exterior orientation reports.
  const RigidTransform camera_from_world = survey.true_housing_from_camera.inverse() *
                                           survey.true_tracker_from_housing.inverse() *
                                           survey.true_tracker_from_world;
  survey.measurements.base_from_housing = survey.true_base_from_housing.matrix();
  survey.measurements.camera_from_world = camera_from_world.matrix();
  survey.measurements.tracker_from_housing = survey.true_tracker_from_housing.matrix();
  survey.measurements.tracker_from_world = survey.true_tracker_from_world.matrix();
  return survey;
}

TEST(CameraChain, RecoversHousingFromCameraFromSyntheticMeasurements) {
  std::mt19937_64 rng(42);
  for (int k = 0; k < 25; ++k) {
    SCOPED_TRACE("survey " + std::to_string(k));
    const SyntheticSurvey survey = MakeSurvey(rng);
    const CameraChainSolution solution = SolveCameraChain(survey.measurements);
    ASSERT_THAT(solution.errors, IsEmpty());
    EXPECT_THAT(solution.notes, IsEmpty());  // exactly rigid input is used as given
    ASSERT_TRUE(solution.housing_from_camera.has_value());
    ASSERT_TRUE(solution.base_from_camera.has_value());
    EXPECT_THAT(*solution.housing_from_camera,
                PoseNear(survey.true_housing_from_camera, 1e-9, 1e-9));
    EXPECT_THAT(
        *solution.base_from_camera,
        PoseNear(survey.true_base_from_housing * survey.true_housing_from_camera, 1e-9, 1e-9));
  }
}

TEST(CameraChain, BothRoutesToTheTrackerAgree) {
  // The defining identity of eq. (6)-(9): a target point seen through the camera and through the
  // tracker lands in the same place.
  std::mt19937_64 rng(43);
  const SyntheticSurvey survey = MakeSurvey(rng);
  const RigidTransform camera_from_world =
      RigidTransform::FromMatrix(survey.measurements.camera_from_world);
  const RigidTransform housing_from_camera = HousingFromCamera(
      camera_from_world, survey.true_tracker_from_housing, survey.true_tracker_from_world);
  const Eigen::Vector3d point_in_world(120, -40, 0);  // on the target plane
  const Eigen::Vector3d via_camera = survey.true_tracker_from_housing *
                                     (housing_from_camera * (camera_from_world * point_in_world));
  const Eigen::Vector3d via_tracker = survey.true_tracker_from_world * point_in_world;
  EXPECT_LE(MaxAbsDifference(via_camera, via_tracker), 1e-9);
}

TEST(CameraChain, BaseFromCameraIsEquation5) {
  std::mt19937_64 rng(44);
  const RigidTransform base_from_housing = RandomPose(rng);
  const RigidTransform housing_from_camera = RandomPose(rng);
  const Eigen::Vector3d point_in_camera(10, 20, 500);
  EXPECT_LE(
      MaxAbsDifference(BaseFromCamera(base_from_housing, housing_from_camera) * point_in_camera,
                       base_from_housing * (housing_from_camera * point_in_camera)),
      1e-9);
}

Eigen::Matrix4d RoundedRotation(const Eigen::Matrix4d& matrix, int decimals) {
  const double scale = std::pow(10.0, decimals);
  Eigen::Matrix4d rounded = matrix;
  for (int r = 0; r < 3; ++r) {
    for (int c = 0; c < 4; ++c) rounded(r, c) = std::round(matrix(r, c) * scale) / scale;
  }
  return rounded;
}

TEST(CameraChain, PrintedFourDecimalMeasurementsAreReorthonormalisedAndReported) {
  std::mt19937_64 rng(45);
  SyntheticSurvey survey = MakeSurvey(rng);
  CameraChainMeasurements& m = survey.measurements;
  m.base_from_housing = RoundedRotation(m.base_from_housing, 4);
  m.camera_from_world = RoundedRotation(m.camera_from_world, 4);
  m.tracker_from_housing = RoundedRotation(m.tracker_from_housing, 4);
  m.tracker_from_world = RoundedRotation(m.tracker_from_world, 4);
  const CameraChainSolution solution = SolveCameraChain(m);
  ASSERT_THAT(solution.errors, IsEmpty());
  ASSERT_THAT(solution.notes, SizeIs(4));
  EXPECT_THAT(solution.notes[0], StartsWith("base_from_housing was re-orthonormalised"));
  EXPECT_THAT(solution.notes[3], StartsWith("tracker_from_world was re-orthonormalised"));
  // Each rotation is off by up to 5e-5 per entry; through three rotations and lever arms of a
  // few metres that is about 1e-3 rad and a millimetre or so.
  ASSERT_TRUE(solution.housing_from_camera.has_value());
  EXPECT_LT(solution.housing_from_camera->RotationAngleToRad(survey.true_housing_from_camera),
            1e-3);
  EXPECT_LT((solution.housing_from_camera->translation_mm() -
             survey.true_housing_from_camera.translation_mm())
                .norm(),
            5.0);
}

TEST(CameraChain, RefusesEveryNonRigidMatrixByName) {
  std::mt19937_64 rng(46);
  SyntheticSurvey survey = MakeSurvey(rng);
  // A reflection in the tracker's view of the target, and a scaled calibration pose.
  survey.measurements.tracker_from_world.col(2).head<3>() *= -1;
  survey.measurements.camera_from_world.topLeftCorner<3, 3>() *= std::cbrt(1.03);
  const CameraChainSolution solution = SolveCameraChain(survey.measurements);
  EXPECT_FALSE(solution.housing_from_camera.has_value());
  EXPECT_FALSE(solution.base_from_camera.has_value());
  ASSERT_THAT(solution.errors, SizeIs(2));
  EXPECT_THAT(solution.errors[0], StartsWith("camera_from_world is not rigid: its rotation has "
                                             "determinant 1.03"));
  EXPECT_THAT(solution.errors[1], StartsWith("tracker_from_world is not rigid: its rotation has "
                                             "determinant -1"));
}

TEST(AcceptMeasuredTransform, ExactlyRigidIsUsedAsGiven) {
  std::mt19937_64 rng(47);
  const RigidTransform pose = RandomPose(rng);
  const MeasuredTransform measured = AcceptMeasuredTransform("pose", pose.matrix());
  EXPECT_EQ(measured.error, "");
  EXPECT_FALSE(measured.reorthonormalized);
  ASSERT_TRUE(measured.transform.has_value());
  EXPECT_THAT(*measured.transform, PoseNear(pose, 0, 0));
}

TEST(AcceptMeasuredTransform, PaperBaseFromHousingIsAcceptedAndReorthonormalised) {
  Eigen::Matrix4d printed;
  printed << -0.2249, -0.9744, 0.0000, 679.45,  //
      -0.5359, 0.1237, 0.8352, 38.47,           //
      -0.8138, 0.1878, -0.5500, 125.80,         //
      0, 0, 0, 1;
  const MeasuredTransform measured = AcceptMeasuredTransform("base_from_housing", printed);
  EXPECT_EQ(measured.error, "");
  EXPECT_TRUE(measured.reorthonormalized);
  EXPECT_GT(measured.max_rotation_change, 0);
  EXPECT_LE(measured.max_rotation_change, 1e-4);
  ASSERT_TRUE(measured.transform.has_value());
  EXPECT_LE(MaxAbsDifference(measured.transform->matrix(), printed), 1e-4);
}

TEST(AcceptMeasuredTransform, RefusesWithTheMatrixNameAndReason) {
  Eigen::Matrix4d nan_matrix = Eigen::Matrix4d::Identity();
  nan_matrix(1, 2) = std::numeric_limits<double>::quiet_NaN();
  const MeasuredTransform measured = AcceptMeasuredTransform("tracker_from_housing", nan_matrix);
  EXPECT_FALSE(measured.transform.has_value());
  EXPECT_THAT(measured.error, StartsWith("tracker_from_housing is not rigid: "));
  EXPECT_THAT(measured.error, HasSubstr("not finite"));
}

TEST(AcceptMeasuredTransform, ToleranceIsAnOption) {
  Eigen::Matrix4d shear = Eigen::Matrix4d::Identity();
  shear(0, 1) = 0.005;
  EXPECT_NE(AcceptMeasuredTransform("m", shear).error, "");
  const MeasuredTransform loose =
      AcceptMeasuredTransform("m", shear, MeasuredTransformOptions{.rigid_tolerance = 0.01});
  EXPECT_EQ(loose.error, "");
  EXPECT_TRUE(loose.reorthonormalized);
}

TEST(MeasuredTransformOptions, CheckNamesTheField) {
  EXPECT_EQ(MeasuredTransformOptions{}.Check(), std::nullopt);
  for (double bad : {0.0, -1e-3, 0.5, std::numeric_limits<double>::quiet_NaN()}) {
    const auto why = MeasuredTransformOptions{.rigid_tolerance = bad}.Check();
    ASSERT_TRUE(why.has_value()) << bad;
    EXPECT_THAT(*why, HasSubstr("rigid_tolerance"));
  }
}

}  // namespace
}  // namespace rovdepth::geometry
