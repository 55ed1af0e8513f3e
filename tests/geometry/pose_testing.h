#pragma once
// Test helpers for rigid transforms: a PoseNear matcher and reproducible pose samples (identity,
// near-identity, random), in the spirit of manif's common_tester.h. Include as
// "geometry/pose_testing.h" from any suite; link GTest::gmock.

#include <gmock/gmock.h>

#include <Eigen/Core>
#include <cmath>
#include <numbers>
#include <ostream>
#include <random>
#include <string>
#include <utility>
#include <vector>

#include "geometry/rigid_transform.h"

namespace rovdepth::geometry::testing {

// Matches a RigidTransform whose rotation entries differ from `expected`'s by at most
// `rotation_tol` and whose translation entries differ by at most `translation_tol_mm`. On a
// mismatch it says by how much, and prints both poses.
class PoseNearMatcher {
 public:
  using is_gtest_matcher = void;

  PoseNearMatcher(RigidTransform expected, double rotation_tol, double translation_tol_mm)
      : expected_(std::move(expected)),
        rotation_tol_(rotation_tol),
        translation_tol_mm_(translation_tol_mm) {}

  bool MatchAndExplain(const RigidTransform& actual, std::ostream* listener) const {
    const double rotation_error = (actual.rotation() - expected_.rotation()).cwiseAbs().maxCoeff();
    const double translation_error =
        (actual.translation_mm() - expected_.translation_mm()).cwiseAbs().maxCoeff();
    // Written so that NaN errors fail.
    const bool near = rotation_error <= rotation_tol_ && translation_error <= translation_tol_mm_;
    if (listener != nullptr) {
      *listener << "max rotation entry error " << rotation_error << ", max translation error "
                << translation_error << " mm; actual matrix\n"
                << actual.matrix();
    }
    return near;
  }
  void DescribeTo(std::ostream* os) const {
    *os << "is a pose within " << rotation_tol_ << " (rotation entries) and " << translation_tol_mm_
        << " mm of\n"
        << expected_.matrix();
  }
  void DescribeNegationTo(std::ostream* os) const {
    *os << "is not a pose within " << rotation_tol_ << " / " << translation_tol_mm_ << " mm of\n"
        << expected_.matrix();
  }

 private:
  RigidTransform expected_;
  double rotation_tol_;
  double translation_tol_mm_;
};

inline PoseNearMatcher PoseNear(const RigidTransform& expected, double rotation_tol = 1e-9,
                                double translation_tol_mm = 1e-9) {
  return PoseNearMatcher(expected, rotation_tol, translation_tol_mm);
}

// Max |entry| difference, for Eigen matrices and vectors.
template <typename A, typename B>
double MaxAbsDifference(const A& a, const B& b) {
  return (a - b).cwiseAbs().maxCoeff();
}

// Uniform random rotation (normalised Gaussian quaternion) and translation in
// [-translation_range_mm, translation_range_mm]^3.
inline RigidTransform RandomPose(std::mt19937_64& rng, double translation_range_mm = 1000) {
  std::normal_distribution<double> gaussian;
  std::uniform_real_distribution<double> uniform(-translation_range_mm, translation_range_mm);
  Eigen::Quaterniond q(gaussian(rng), gaussian(rng), gaussian(rng), gaussian(rng));
  q.normalize();
  const Eigen::Vector3d t(uniform(rng), uniform(rng), uniform(rng));
  return RigidTransform(q.toRotationMatrix(), t);
}

inline Eigen::Vector3d RandomPoint(std::mt19937_64& rng, double range_mm = 1000) {
  std::uniform_real_distribution<double> uniform(-range_mm, range_mm);
  return {uniform(rng), uniform(rng), uniform(rng)};
}

// A rotation of `angle_rad` about a random axis, with a translation of the same size in mm.
inline RigidTransform NearIdentityPose(std::mt19937_64& rng, double angle_rad) {
  std::normal_distribution<double> gaussian;
  const Eigen::Vector3d axis(gaussian(rng), gaussian(rng), gaussian(rng));
  const Eigen::Vector3d direction(gaussian(rng), gaussian(rng), gaussian(rng));
  return RigidTransform::Translation(direction.normalized() * angle_rad) *
         RigidTransform::Rotation(axis, angle_rad);
}

struct NamedPose {
  std::string name;
  RigidTransform pose;
};

// The sample every property suite runs over: identity, near-identity (1e-9 rad / 1e-9 mm), pure
// rotations by pi (the hardest case for angle extraction) and `random_count` random poses. The
// seed is fixed, so a failure names a pose that can be reproduced.
inline std::vector<NamedPose> PoseSample(int random_count = 32, uint64_t seed = 20240611) {
  std::mt19937_64 rng(seed);
  std::vector<NamedPose> sample;
  sample.push_back({"identity", RigidTransform::Identity()});
  for (int i = 0; i < 3; ++i) {
    sample.push_back({"near_identity_" + std::to_string(i), NearIdentityPose(rng, 1e-9)});
  }
  sample.push_back({"half_turn_x", RigidTransform::RotationX(std::numbers::pi)});
  sample.push_back({"half_turn_z_shifted", RigidTransform::Translation({10, -20, 30}) *
                                               RigidTransform::RotationZ(std::numbers::pi)});
  for (int i = 0; i < random_count; ++i) {
    sample.push_back({"random_" + std::to_string(i), RandomPose(rng)});
  }
  return sample;
}

}  // namespace rovdepth::geometry::testing
