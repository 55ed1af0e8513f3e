#include "geometry/rigid_transform.h"

#include <gmock/gmock.h>
#include <gtest/gtest.h>

#include <cmath>
#include <limits>
#include <numbers>

#include "geometry/pose_testing.h"

namespace rovdepth::geometry {
namespace {

using ::rovdepth::geometry::testing::MaxAbsDifference;
using ::rovdepth::geometry::testing::NamedPose;
using ::rovdepth::geometry::testing::PoseNear;
using ::rovdepth::geometry::testing::PoseSample;
using ::rovdepth::geometry::testing::RandomPoint;
using ::testing::HasSubstr;
using ::testing::Not;
using ::testing::Optional;

// Random poses have translations up to 1000 mm, so composed translations carry rounding of
// about 1e-13 mm; rotation entries are O(1).
constexpr double kRotationTol = 1e-12;
constexpr double kTranslationTolMm = 1e-9;

TEST(RigidTransformProperties, InverseTimesPoseIsIdentity) {
  for (const NamedPose& sample : PoseSample()) {
    SCOPED_TRACE(sample.name);
    EXPECT_THAT(sample.pose.inverse() * sample.pose,
                PoseNear(RigidTransform::Identity(), kRotationTol, kTranslationTolMm));
    EXPECT_THAT(sample.pose * sample.pose.inverse(),
                PoseNear(RigidTransform::Identity(), kRotationTol, kTranslationTolMm));
  }
}

TEST(RigidTransformProperties, InverseAgreesWithMatrixInverse) {
  for (const NamedPose& sample : PoseSample()) {
    SCOPED_TRACE(sample.name);
    EXPECT_LE(MaxAbsDifference(sample.pose.inverse().matrix(), sample.pose.matrix().inverse()),
              kTranslationTolMm);
    EXPECT_THAT(sample.pose.inverse().inverse(),
                PoseNear(sample.pose, kRotationTol, kTranslationTolMm));
  }
}

TEST(RigidTransformProperties, IdentityIsNeutral) {
  for (const NamedPose& sample : PoseSample()) {
    SCOPED_TRACE(sample.name);
    EXPECT_THAT(RigidTransform::Identity() * sample.pose, PoseNear(sample.pose, 0, 0));
    EXPECT_THAT(sample.pose * RigidTransform::Identity(), PoseNear(sample.pose, 0, 0));
  }
}

TEST(RigidTransformProperties, CompositionIsAssociative) {
  const auto sample = PoseSample();
  for (size_t i = 0; i + 2 < sample.size(); ++i) {
    SCOPED_TRACE(sample[i].name + " * " + sample[i + 1].name + " * " + sample[i + 2].name);
    const RigidTransform& a = sample[i].pose;
    const RigidTransform& b = sample[i + 1].pose;
    const RigidTransform& c = sample[i + 2].pose;
    EXPECT_THAT((a * b) * c, PoseNear(a * (b * c), kRotationTol, kTranslationTolMm));
  }
}

TEST(RigidTransformProperties, CompositionAgreesWithMatrixProduct) {
  const auto sample = PoseSample();
  for (size_t i = 0; i + 1 < sample.size(); ++i) {
    SCOPED_TRACE(sample[i].name + " * " + sample[i + 1].name);
    const Eigen::Matrix4d product = sample[i].pose.matrix() * sample[i + 1].pose.matrix();
    EXPECT_LE(MaxAbsDifference((sample[i].pose * sample[i + 1].pose).matrix(), product),
              kTranslationTolMm);
  }
}

TEST(RigidTransformProperties, TransformingPointsAgreesWithMatrix) {
  std::mt19937_64 rng(7);
  for (const NamedPose& sample : PoseSample()) {
    SCOPED_TRACE(sample.name);
    for (int k = 0; k < 8; ++k) {
      const Eigen::Vector3d point_in_source = RandomPoint(rng);
      const Eigen::Vector4d by_matrix = sample.pose.matrix() * point_in_source.homogeneous();
      EXPECT_LE(MaxAbsDifference(sample.pose * point_in_source, by_matrix.head<3>()),
                kTranslationTolMm);
      // Mapping there and back returns the point.
      EXPECT_LE(MaxAbsDifference(sample.pose.inverse() * (sample.pose * point_in_source),
                                 point_in_source),
                kTranslationTolMm);
    }
  }
}

TEST(RigidTransformProperties, TransformsPreserveDistances) {
  std::mt19937_64 rng(11);
  for (const NamedPose& sample : PoseSample()) {
    SCOPED_TRACE(sample.name);
    const Eigen::Vector3d p = RandomPoint(rng);
    const Eigen::Vector3d q = RandomPoint(rng);
    EXPECT_NEAR((sample.pose * p - sample.pose * q).norm(), (p - q).norm(), kTranslationTolMm);
  }
}

TEST(RigidTransformProperties, SampledPosesAreRigidAndRoundTripThroughMatrices) {
  for (const NamedPose& sample : PoseSample()) {
    SCOPED_TRACE(sample.name);
    EXPECT_EQ(RigidTransform::WhyNotRigid(sample.pose.matrix(), 1e-12), std::nullopt);
    EXPECT_THAT(RigidTransform::FromMatrix(sample.pose.matrix()), PoseNear(sample.pose, 0, 0));
    // An already rigid matrix is a fixed point of re-orthonormalisation.
    EXPECT_THAT(RigidTransform::FromMatrixOrthonormalized(sample.pose.matrix()),
                PoseNear(sample.pose, 1e-14, 0));
  }
}

TEST(RigidTransformProperties, RotationAngleIsAccurateFromTinyToHalfTurn) {
  const Eigen::Vector3d axis(1, -2, 0.5);
  for (double angle_rad : {0.0, 1e-12, 1e-9, 1e-4, 0.3, 2.0, std::numbers::pi - 1e-6}) {
    SCOPED_TRACE(angle_rad);
    const RigidTransform a = RigidTransform::RotationZ(0.7);
    const RigidTransform b = a * RigidTransform::Rotation(axis, angle_rad);
    EXPECT_NEAR(a.RotationAngleToRad(b), angle_rad, 1e-15 + 1e-12 * angle_rad);
    EXPECT_NEAR(b.RotationAngleToRad(a), angle_rad, 1e-15 + 1e-12 * angle_rad);
  }
}

TEST(RigidTransformElementary, AxisRotationsAreRightHanded) {
  const double quarter = std::numbers::pi / 2;
  EXPECT_LE(MaxAbsDifference(RigidTransform::RotationX(quarter) * Eigen::Vector3d::UnitY(),
                             Eigen::Vector3d::UnitZ()),
            1e-15);
  EXPECT_LE(MaxAbsDifference(RigidTransform::RotationY(quarter) * Eigen::Vector3d::UnitZ(),
                             Eigen::Vector3d::UnitX()),
            1e-15);
  EXPECT_LE(MaxAbsDifference(RigidTransform::RotationZ(quarter) * Eigen::Vector3d::UnitX(),
                             Eigen::Vector3d::UnitY()),
            1e-15);
  EXPECT_THAT(RigidTransform::Rotation({0, 0, 5}, 0.4),
              PoseNear(RigidTransform::RotationZ(0.4), 1e-15, 0));
}

TEST(RigidTransformElementary, TranslationMovesPoints) {
  const RigidTransform shift = RigidTransform::Translation({1, 2, 3});
  EXPECT_EQ(shift * Eigen::Vector3d(10, 20, 30), Eigen::Vector3d(11, 22, 33));
}

// ---- WhyNotRigid ----

Eigen::Matrix4d WithRotation(const Eigen::Matrix3d& rotation) {
  Eigen::Matrix4d m = Eigen::Matrix4d::Identity();
  m.topLeftCorner<3, 3>() = rotation;
  m.topRightCorner<3, 1>() = Eigen::Vector3d(100, -50, 20);
  return m;
}

TEST(WhyNotRigid, RefusesAReflection) {
  // Mirror of a proper rotation: orthonormal, det -1.
  Eigen::Matrix3d reflection = RigidTransform::RotationZ(0.3).rotation();
  reflection.col(2) *= -1;
  ASSERT_NEAR(reflection.determinant(), -1, 1e-15);
  EXPECT_THAT(RigidTransform::WhyNotRigid(WithRotation(reflection), 1e-3),
              Optional(HasSubstr("determinant -1")));
}

TEST(WhyNotRigid, RefusesDeterminant103) {
  // A rotation scaled so that det = 1.03, like the paper's printed camera-to-housing matrix.
  const Eigen::Matrix3d scaled = std::cbrt(1.03) * RigidTransform::RotationX(0.5).rotation();
  ASSERT_NEAR(scaled.determinant(), 1.03, 1e-12);
  EXPECT_THAT(RigidTransform::WhyNotRigid(WithRotation(scaled), 1e-3),
              Optional(HasSubstr("determinant 1.03")));
}

TEST(WhyNotRigid, RefusesNonOrthonormalWithUnitDeterminant) {
  // A shear has det exactly 1 but is not a rotation.
  Eigen::Matrix3d shear = Eigen::Matrix3d::Identity();
  shear(0, 1) = 0.01;
  ASSERT_DOUBLE_EQ(shear.determinant(), 1);
  EXPECT_THAT(RigidTransform::WhyNotRigid(WithRotation(shear), 1e-3),
              Optional(HasSubstr("not orthonormal")));
  // Within a looser tolerance the same shear is accepted: the tolerance is what decides.
  EXPECT_EQ(RigidTransform::WhyNotRigid(WithRotation(shear), 0.02), std::nullopt);
}

TEST(WhyNotRigid, RefusesABadLastRow) {
  Eigen::Matrix4d m = WithRotation(Eigen::Matrix3d::Identity());
  m(3, 0) = 0.5;
  EXPECT_THAT(RigidTransform::WhyNotRigid(m, 1e-3), Optional(HasSubstr("last row")));
  m(3, 0) = 0;
  m(3, 3) = 2;  // a homogeneous scale is not rigid either
  EXPECT_THAT(RigidTransform::WhyNotRigid(m, 1e-3), Optional(HasSubstr("last row")));
}

TEST(WhyNotRigid, RefusesNonFiniteEntries) {
  for (double bad :
       {std::numeric_limits<double>::quiet_NaN(), std::numeric_limits<double>::infinity()}) {
    for (auto [row, col] : {std::pair{0, 0}, std::pair{1, 3}, std::pair{3, 3}}) {
      Eigen::Matrix4d m = WithRotation(Eigen::Matrix3d::Identity());
      m(row, col) = bad;
      EXPECT_THAT(RigidTransform::WhyNotRigid(m, 1e-3), Optional(HasSubstr("not finite")))
          << "bad entry at " << row << "," << col;
    }
  }
}

TEST(WhyNotRigid, MessageCanBePrefixedWithTheMatrixName) {
  Eigen::Matrix4d m = WithRotation(Eigen::Matrix3d::Identity());
  m(0, 0) = -1;
  const auto why = RigidTransform::WhyNotRigid(m, 1e-3);
  ASSERT_TRUE(why.has_value());
  EXPECT_EQ(why->rfind("its ", 0), 0u) << *why;
}

// ---- The paper's printed base_from_housing (section 5) ----

Eigen::Matrix4d PaperBaseFromHousing() {
  Eigen::Matrix4d m;
  m << -0.2249, -0.9744, 0.0000, 679.45,  //
      -0.5359, 0.1237, 0.8352, 38.47,     //
      -0.8138, 0.1878, -0.5500, 125.80,   //
      0, 0, 0, 1;
  return m;
}

TEST(PaperBaseFromHousing, IsAcceptedAtPrintedTolerance) {
  const Eigen::Matrix4d printed = PaperBaseFromHousing();
  const Eigen::Matrix3d printed_rotation = printed.topLeftCorner<3, 3>();
  EXPECT_NEAR(printed_rotation.determinant(), 1.00006, 1e-5);
  EXPECT_EQ(RigidTransform::WhyNotRigid(printed, 1e-3), std::nullopt);
  // ...but it is not rigid to machine precision, so it must be re-orthonormalised before use.
  EXPECT_NE(RigidTransform::WhyNotRigid(printed, 1e-6), std::nullopt);
}

TEST(PaperBaseFromHousing, ReorthonormalisesWithinPrintedPrecision) {
  const Eigen::Matrix4d printed = PaperBaseFromHousing();
  const RigidTransform fixed = RigidTransform::FromMatrixOrthonormalized(printed);
  EXPECT_EQ(RigidTransform::WhyNotRigid(fixed.matrix(), 1e-12), std::nullopt);
  EXPECT_NEAR(fixed.rotation().determinant(), 1, 1e-12);
  // Printed to 4 decimals, so the nearest rotation must agree to within 1e-4 everywhere.
  EXPECT_LE(MaxAbsDifference(fixed.rotation(), printed.topLeftCorner<3, 3>()), 1e-4);
  EXPECT_EQ(fixed.translation_mm(), Eigen::Vector3d(679.45, 38.47, 125.80));
}

}  // namespace
}  // namespace rovdepth::geometry
