#include "sources/simulated_arm.h"

#include <gmock/gmock.h>
#include <gtest/gtest.h>

#include <chrono>
#include <cmath>
#include <numbers>
#include <thread>
#include <vector>

#include "sources/dive_scene.h"
#include "sources/dive_testing.h"

namespace rovdepth::sources {
namespace {

namespace dt = rovdepth::sources::testing;
using ::testing::HasSubstr;
using Clock = std::chrono::steady_clock;

constexpr double kDeg = std::numbers::pi / 180;

double EncoderStep(const SimulatedArmOptions& options) {
  return 2 * std::numbers::pi / std::ldexp(1.0, options.encoder_bits);
}

TEST(SimulatedArmOptions, DefaultsAreValidForTheShippedArm) {
  const SimulatedArmOptions options;
  EXPECT_EQ(options.Check(), std::nullopt);
  EXPECT_EQ(options.CheckAgainst(dt::LoadShippedDive().arm), std::nullopt);
}

TEST(SimulatedArmOptions, CheckNamesTheBadField) {
  auto why = [](auto modify) {
    SimulatedArmOptions options;
    modify(options);
    return options.Check().value_or("(accepted)");
  };
  EXPECT_THAT(why([](auto& o) { o.rate_hz = 0; }), HasSubstr("rate_hz = 0"));
  EXPECT_THAT(why([](auto& o) { o.encoder_bits = 40; }), HasSubstr("encoder_bits = 40"));
  EXPECT_THAT(why([](auto& o) { o.period_s = -1; }), HasSubstr("period_s = -1"));
  EXPECT_THAT(why([](auto& o) { o.approach_q_rad[2] = 40; }),
              HasSubstr("approach_q_rad[2] = 40 rad"));
  EXPECT_THAT(why([](auto& o) { o.sway_amplitude_rad[0] = -0.1; }),
              HasSubstr("sway_amplitude_rad[0]"));
}

TEST(SimulatedArmOptions, CheckAgainstRefusesPosesOutsideTheJointLimits) {
  const geometry::ArmParameters arm = dt::LoadShippedDive().arm;
  SimulatedArmOptions options;
  options.approach_q_rad[2] = 50 * kDeg;  // q3 is limited to 0..45 deg
  EXPECT_THAT(options.CheckAgainst(arm).value_or(""), HasSubstr("approach_q_rad of joint q3"));
  options = {};
  options.retracted_q_rad[3] = 178 * kDeg;  // q4 0..180 deg, with a 5 deg sway
  EXPECT_THAT(options.CheckAgainst(arm).value_or(""),
              HasSubstr("retracted_q_rad + sway_amplitude_rad of joint q4"));
  options = {};
  options.encoder_bits = 3;  // 45 deg steps: rounding could leave the limits
  EXPECT_THAT(options.CheckAgainst(arm).value_or(""), HasSubstr("encoder step"));
}

TEST(SimulatedArm, TrajectoryStaysWithinTheJointLimitsOverAWholePeriod) {
  const geometry::ArmModel arm(dt::LoadShippedDive().arm);
  const SimulatedArmOptions options;
  for (double t = 0; t <= options.period_s; t += 0.005) {
    const geometry::JointVector q =
        QuantiseToEncoder(SimulatedArmPose(options, t), options.encoder_bits);
    ASSERT_THAT(arm.JointsOutsideLimits(q), ::testing::IsEmpty()) << "t = " << t << " s";
  }
}

TEST(SimulatedArm, SamplesAreQuantisedToTheEncoderStep) {
  const SimulatedArmOptions options;
  const double step = EncoderStep(options);
  EXPECT_NEAR(step, 2 * std::numbers::pi / 16384, 1e-15);
  for (double t = 0; t < options.period_s; t += 0.37) {
    const geometry::JointVector q =
        QuantiseToEncoder(SimulatedArmPose(options, t), options.encoder_bits);
    const geometry::JointVector exact = SimulatedArmPose(options, t);
    for (int i = 0; i < geometry::kArmJointCount; ++i) {
      EXPECT_NEAR(q[i] / step, std::round(q[i] / step), 1e-9);
      EXPECT_LE(std::abs(q[i] - exact[i]), 0.5 * step + 1e-12);
    }
  }
}

TEST(SimulatedArm, TrajectoryIsSmoothPeriodicAndReachesBothPoses) {
  const SimulatedArmOptions options;
  const double period = options.period_s;
  // Retracted (plus sway) at t = 0, exactly the approach pose at half a period, periodic.
  const geometry::JointVector start = SimulatedArmPose(options, 0);
  const geometry::JointVector middle = SimulatedArmPose(options, period / 2);
  const geometry::JointVector end = SimulatedArmPose(options, period);
  for (int i = 0; i < geometry::kArmJointCount; ++i) {
    EXPECT_NEAR(start[i],
                options.retracted_q_rad[i] + options.sway_amplitude_rad[i] * std::sin(1.3 * i),
                1e-12);
    EXPECT_NEAR(middle[i], options.approach_q_rad[i], 1e-12);
    EXPECT_NEAR(end[i], start[i], 1e-9);
  }
  // Bounded velocity and acceleration (finite differences), slow enough for a work-class arm.
  constexpr double dt_s = 0.01;
  double max_speed = 0, max_acceleration = 0;
  for (double t = dt_s; t < period; t += dt_s) {
    const auto a = SimulatedArmPose(options, t - dt_s), b = SimulatedArmPose(options, t),
               c = SimulatedArmPose(options, t + dt_s);
    for (int i = 0; i < geometry::kArmJointCount; ++i) {
      max_speed = std::max(max_speed, std::abs(c[i] - a[i]) / (2 * dt_s));
      max_acceleration =
          std::max(max_acceleration, std::abs(c[i] - 2 * b[i] + a[i]) / (dt_s * dt_s));
    }
  }
  EXPECT_LT(max_speed, 10 * kDeg);         // rad/s
  EXPECT_LT(max_acceleration, 10 * kDeg);  // rad/s^2
  EXPECT_GT(max_speed, 1 * kDeg);          // it does move
  // Quantised samples at 50 Hz never jump by more than the motion plus one step.
  const double step = EncoderStep(options);
  for (double t = 0; t < period; t += 1 / options.rate_hz) {
    const auto a = QuantiseToEncoder(SimulatedArmPose(options, t), options.encoder_bits);
    const auto b =
        QuantiseToEncoder(SimulatedArmPose(options, t + 1 / options.rate_hz), options.encoder_bits);
    for (int i = 0; i < geometry::kArmJointCount; ++i) {
      EXPECT_LE(std::abs(b[i] - a[i]), max_speed / options.rate_hz + step + 1e-12);
    }
  }
}

TEST(SimulatedArm, ToolApproachesTheAmphoraAndBacksOff) {
  const dt::ShippedDive shipped = dt::LoadShippedDive();
  const geometry::ArmModel arm(shipped.arm);
  const SimulatedArmOptions arm_options;
  const SyntheticDiveOptions dive_options;
  const DiveScene scene(dt::ShippedWorkspace(shipped, arm_options),
                        dive_options.approach_clearance_mm, dive_options.max_range_mm,
                        dive_options.seed);
  const geometry::RigidTransform camera_from_base = shipped.base_from_camera().inverse();
  auto tip_at = [&](double t) {
    return camera_from_base * arm.BaseFromTool(QuantiseToEncoder(SimulatedArmPose(arm_options, t),
                                                                 arm_options.encoder_bits))
                                  .translation_mm();
  };
  const double period = arm_options.period_s;
  const Eigen::Vector3d approach = tip_at(period / 2);
  const Eigen::Vector3d retracted = tip_at(0);
  const double at_approach = dt::NearestSurfaceDistance(scene, approach, SceneObject::kAmphora);
  const double at_retract = dt::NearestSurfaceDistance(scene, retracted, SceneObject::kAmphora);
  EXPECT_GE(at_approach, 20);
  EXPECT_LE(at_approach, 40);
  EXPECT_GE(at_retract, 300);
  RecordProperty("tip_to_amphora_at_approach_mm", std::to_string(at_approach));
  RecordProperty("tip_to_amphora_retracted_mm", std::to_string(at_retract));
  // All along: in view, 0.5-1.2 m ahead, never inside anything, never closer to the amphora
  // than at the approach (the field is a distance estimate: exact in sign, close near it).
  for (double t = 0; t < period; t += period / 200) {
    const Eigen::Vector3d tip = tip_at(t);
    EXPECT_TRUE(dt::InLeftView(shipped.rig, tip)) << "t = " << t << " s: " << tip.transpose();
    EXPECT_GT(tip.norm(), 500) << "t = " << t;
    EXPECT_LT(tip.norm(), 1200) << "t = " << t;
    EXPECT_GT(scene.SignedDistance(tip), 5) << "t = " << t;
    EXPECT_GT(scene.ObjectField(tip, SceneObject::kAmphora, 0), 0.9 * at_approach) << "t = " << t;
  }
}

TEST(JointHistory, NearestPicksTheClosestSampleAndTheLaterOnATie) {
  JointHistory history(4);
  EXPECT_FALSE(history.Nearest(Clock::now()).has_value());
  const SteadyTime t0 = Clock::now();
  const auto ms = [](int n) { return std::chrono::milliseconds(n); };
  for (uint64_t k = 0; k < 6; ++k) {  // capacity 4: samples 2..5 remain, at t0 + 20k ms
    JointSample sample;
    sample.sequence = k;
    sample.sample_time = t0 + ms(20 * static_cast<int>(k));
    history.Push(sample);
  }
  EXPECT_EQ(history.Latest()->sequence, 5u);
  EXPECT_EQ(history.Nearest(t0 + ms(61))->sequence, 3u);
  EXPECT_EQ(history.Nearest(t0 + ms(69))->sequence, 3u);
  EXPECT_EQ(history.Nearest(t0 + ms(71))->sequence, 4u);
  EXPECT_EQ(history.Nearest(t0 + ms(70))->sequence, 4u);  // tie: the later one
  EXPECT_EQ(history.Nearest(t0)->sequence, 2u);           // oldest kept
  EXPECT_EQ(history.Nearest(t0 + ms(1000))->sequence, 5u);
}

}  // namespace
}  // namespace rovdepth::sources
