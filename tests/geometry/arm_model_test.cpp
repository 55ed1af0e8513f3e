#include "geometry/arm_model.h"

#include <gmock/gmock.h>
#include <gtest/gtest.h>

#include <cmath>
#include <limits>
#include <numbers>
#include <random>
#include <sstream>

#include "geometry/pose_testing.h"

namespace rovdepth::geometry {
namespace {

using ::rovdepth::geometry::testing::MaxAbsDifference;
using ::rovdepth::geometry::testing::PoseNear;
using ::testing::ElementsAre;
using ::testing::HasSubstr;
using ::testing::IsEmpty;
using ::testing::Optional;

constexpr double kPi = std::numbers::pi;
constexpr double kSqrt3 = std::numbers::sqrt3;
constexpr double Deg(double degrees) { return degrees * kPi / 180; }

// Four-bar and tool values of our own choosing (the real ones come from config/comas-arm.json);
// picked so that the hand computation below stays in multiples of sqrt(3).
constexpr double kBMm = 40, kCMm = 60, kDelta = Deg(30), kPhi = Deg(30);
constexpr double kDeMm = 100, kAeMm = 20;

// The paper's Table 1 and joint limits.
ArmParameters TestArm() {
  ArmParameters arm;
  arm.dh[0] = {.theta_offset_rad = 0, .d_mm = 229, .a_mm = 0, .alpha_rad = Deg(90)};
  arm.dh[1] = {.theta_offset_rad = 0, .d_mm = 0, .a_mm = 450, .alpha_rad = Deg(180)};
  arm.dh[2] = {.theta_offset_rad = Deg(90), .d_mm = 0, .a_mm = 0, .alpha_rad = Deg(-90)};
  arm.dh[3] = {.theta_offset_rad = 0, .d_mm = 225, .a_mm = 0, .alpha_rad = 0};
  arm.four_bar = {.b_mm = kBMm, .delta_rad = kDelta, .c_mm = kCMm, .phi_rad = kPhi};
  arm.tool = {.d_e_mm = kDeMm, .a_e_mm = kAeMm};
  arm.limits = {JointLimit{Deg(-90), Deg(20)}, JointLimit{Deg(-10), Deg(80)},
                JointLimit{Deg(0), Deg(45)}, JointLimit{Deg(0), Deg(180)},
                JointLimit{Deg(0), Deg(90)}};
  return arm;
}

// ---- Zero configuration, by hand ----
//
// DH links at q = 0 (Rz(theta) Dz(d) Dx(a) Rx(alpha)):
//   link 1: origin (0, 0, 229); Rx(90): x1 = x0, y1 = z0, z1 = -y0
//   link 2: origin o1 + 450 x1 = (450, 0, 229); Rx(180): x2 = x0, y2 = -z0, z2 = y0
//   link 3: theta = 90, Rz(90) Rx(-90): x3 = y2 = -z0, y3 = -z2 = -y0, z3 = -x2 = -x0
//   link 4: origin o3 + 225 z3 = (225, 0, 229); axes as link 3
// Four-bar (eq. 2) at q5 = 0: translation (0,0,b) + Ry(delta)(0,0,c/2) = (c/2 sin d, 0,
//   b + c/2 cos d) = (15, 0, 40 + 15 sqrt3); rotation Ry(-phi).
// Tool (eq. 3): Ry(-phi)(a_E, 0, d_E) = (a_E cos phi - d_E sin phi, 0, a_E sin phi + d_E cos phi)
//   = (10 sqrt3 - 50, 0, 10 + 50 sqrt3); rotation Ry(-phi) Ry(90) = Ry(60 deg).
// Tool origin in link 4: (10 sqrt3 - 35, 0, 50 + 65 sqrt3). In base, with x4 = -z0, z4 = -x0:
//   x = 225 - (50 + 65 sqrt3) = 175 - 65 sqrt3 = 62.4167 mm
//   y = 0
//   z = 229 - (10 sqrt3 - 35) = 264 - 10 sqrt3 = 246.6795 mm
// Tool axes: Ry(60) columns (1/2, 0, -sqrt3/2), (0, 1, 0), (sqrt3/2, 0, 1/2) in link 4, i.e. in
//   base x_tool = (sqrt3/2, 0, -1/2), y_tool = (0, -1, 0), z_tool = (-1/2, 0, -sqrt3/2).
RigidTransform HandBaseFromToolAtZero() {
  Eigen::Matrix3d rotation;
  rotation.col(0) << kSqrt3 / 2, 0, -0.5;
  rotation.col(1) << 0, -1, 0;
  rotation.col(2) << -0.5, 0, -kSqrt3 / 2;
  return RigidTransform(rotation, {175 - 65 * kSqrt3, 0, 264 - 10 * kSqrt3});
}

TEST(ArmModelForwardKinematics, ZeroConfigurationMatchesHandComputation) {
  const ArmModel arm(TestArm());
  const JointVector zero{};
  EXPECT_THAT(arm.BaseFromTool(zero), PoseNear(HandBaseFromToolAtZero(), 1e-12, 1e-9));
  EXPECT_NEAR(arm.BaseFromTool(zero).translation_mm().x(), 62.4167, 1e-4);
  EXPECT_NEAR(arm.BaseFromTool(zero).translation_mm().z(), 246.6795, 1e-4);

  // Intermediate frames, also by hand (see above).
  Eigen::Matrix3d base_r_link4;
  base_r_link4.col(0) << 0, 0, -1;
  base_r_link4.col(1) << 0, -1, 0;
  base_r_link4.col(2) << -1, 0, 0;
  EXPECT_THAT(arm.BaseFromLink4(zero), PoseNear(RigidTransform(base_r_link4, {225, 0, 229})));
  EXPECT_THAT(arm.Link4FromLink5(0),
              PoseNear(RigidTransform::Translation({15, 0, 40 + 15 * kSqrt3}) *
                       RigidTransform::RotationY(-kPhi)));
  EXPECT_THAT(arm.Link5FromTool(), PoseNear(RigidTransform::Translation({20, 0, 100}) *
                                            RigidTransform::RotationY(kPi / 2)));
}

// ---- Independent check: product of exponentials with hand-derived screw axes ----
//
// Joint i turns everything distal to it about a fixed line in the base frame. At q = 0 (see the
// hand computation above) those lines are:
//   joint 1: axis z0 = (0, 0, 1) through (0, 0, 0)
//   joint 2: axis z1 = (0, -1, 0) through o1 = (0, 0, 229)
//   joint 3: axis z2 = (0, 1, 0) through o2 = (450, 0, 229)
//   joint 4: axis z3 = (-1, 0, 0) through o3 = (450, 0, 229)
//   joint 5: the four-bar's last Ry(q5) turns about y4 = (0, -1, 0) through the four-bar point,
//            o4 + (b + c/2 cos delta)(-x0) + (c/2 sin delta)(-z0) = (185 - 15 sqrt3, 0, 214).
// base_from_tool(q) = S1(q1) S2(q2) S3(q3) S4(q4) S5(q5) base_from_tool(0).
struct ScrewAxis {
  Eigen::Vector3d direction;
  Eigen::Vector3d point_mm;
};

RigidTransform RotationAboutLine(const ScrewAxis& axis, double angle_rad) {
  return RigidTransform::Translation(axis.point_mm) *
         RigidTransform::Rotation(axis.direction, angle_rad) *
         RigidTransform::Translation(-axis.point_mm);
}

RigidTransform ProductOfExponentials(const JointVector& q) {
  const std::array<ScrewAxis, kArmJointCount> axes = {{
      {{0, 0, 1}, {0, 0, 0}},
      {{0, -1, 0}, {0, 0, 229}},
      {{0, 1, 0}, {450, 0, 229}},
      {{-1, 0, 0}, {450, 0, 229}},
      {{0, -1, 0}, {185 - 15 * kSqrt3, 0, 214}},
  }};
  RigidTransform motion;
  for (int i = 0; i < kArmJointCount; ++i) motion = motion * RotationAboutLine(axes[i], q[i]);
  return motion * HandBaseFromToolAtZero();
}

TEST(ArmModelForwardKinematics, EachJointAtEachLimitMatchesScrewAxes) {
  const ArmParameters parameters = TestArm();
  const ArmModel arm(parameters);
  for (int joint = 0; joint < kArmJointCount; ++joint) {
    for (double limit : {parameters.limits[joint].min_rad, parameters.limits[joint].max_rad}) {
      JointVector q{};
      q[joint] = limit;
      // (A stream, not string operator+, which trips GCC 12's -Wrestrict false positive.)
      std::ostringstream trace;
      trace << "q" << joint + 1 << " = " << limit << " rad";
      SCOPED_TRACE(trace.str());
      EXPECT_THAT(arm.BaseFromTool(q), PoseNear(ProductOfExponentials(q), 1e-12, 1e-9));
      EXPECT_THAT(arm.JointsOutsideLimits(q), IsEmpty());
    }
  }
}

TEST(ArmModelForwardKinematics, SingleJointLimitsByHand) {
  const ArmModel arm(TestArm());
  // q1 = -90: the whole arm turns about base z, so (x, y) = (62.4167, 0) goes to (0, -62.4167).
  {
    JointVector q{};
    q[0] = Deg(-90);
    const Eigen::Vector3d expected(0, -(175 - 65 * kSqrt3), 264 - 10 * kSqrt3);
    EXPECT_LE(MaxAbsDifference(arm.BaseFromTool(q).translation_mm(), expected), 1e-9);
  }
  // q4 = 180: the tool origin in link 4, (10 sqrt3 - 35, 0, 50 + 65 sqrt3), becomes
  // (35 - 10 sqrt3, 0, 50 + 65 sqrt3); base z = 229 - (35 - 10 sqrt3) = 194 + 10 sqrt3.
  {
    JointVector q{};
    q[3] = Deg(180);
    const Eigen::Vector3d expected(175 - 65 * kSqrt3, 0, 194 + 10 * kSqrt3);
    EXPECT_LE(MaxAbsDifference(arm.BaseFromTool(q).translation_mm(), expected), 1e-9);
  }
  // q5 = 90: Ry(-phi + 90) = Ry(60) takes (a_E, 0, d_E) = (20, 0, 100) to (10 + 50 sqrt3, 0,
  // 50 - 10 sqrt3); plus the four-bar (15, 0, 40 + 15 sqrt3) gives (25 + 50 sqrt3, 0,
  // 90 + 5 sqrt3) in link 4, so base x = 225 - 90 - 5 sqrt3, z = 229 - 25 - 50 sqrt3.
  {
    JointVector q{};
    q[4] = Deg(90);
    const Eigen::Vector3d expected(135 - 5 * kSqrt3, 0, 204 - 50 * kSqrt3);
    EXPECT_LE(MaxAbsDifference(arm.BaseFromTool(q).translation_mm(), expected), 1e-9);
    EXPECT_NEAR(expected.x(), 126.3397, 1e-4);
    EXPECT_NEAR(expected.z(), 117.3975, 1e-4);
  }
}

TEST(ArmModelForwardKinematics, AllJointsAtLimitsAndRandomConfigurationsMatchScrewAxes) {
  const ArmParameters parameters = TestArm();
  const ArmModel arm(parameters);
  JointVector all_min, all_max;
  for (int i = 0; i < kArmJointCount; ++i) {
    all_min[i] = parameters.limits[i].min_rad;
    all_max[i] = parameters.limits[i].max_rad;
  }
  EXPECT_THAT(arm.BaseFromTool(all_min), PoseNear(ProductOfExponentials(all_min), 1e-12, 1e-9));
  EXPECT_THAT(arm.BaseFromTool(all_max), PoseNear(ProductOfExponentials(all_max), 1e-12, 1e-9));

  std::mt19937_64 rng(5);
  for (int k = 0; k < 50; ++k) {
    JointVector q;
    for (int i = 0; i < kArmJointCount; ++i) {
      q[i] = std::uniform_real_distribution<double>(parameters.limits[i].min_rad,
                                                    parameters.limits[i].max_rad)(rng);
    }
    EXPECT_THAT(arm.BaseFromTool(q), PoseNear(ProductOfExponentials(q), 1e-12, 1e-9));
  }
}

TEST(ArmModelForwardKinematics, FourBarRotatesByQ5MinusPhiAboutY) {
  const ArmModel arm(TestArm());
  for (double q5 : {0.0, 0.2, Deg(90)}) {
    const RigidTransform link4_from_link5 = arm.Link4FromLink5(q5);
    EXPECT_THAT(link4_from_link5,
                PoseNear(RigidTransform::Translation(link4_from_link5.translation_mm()) *
                             RigidTransform::RotationY(q5 - kPhi),
                         1e-15, 0));
    // The translation does not depend on q5.
    EXPECT_LE(MaxAbsDifference(link4_from_link5.translation_mm(),
                               Eigen::Vector3d(15, 0, 40 + 15 * kSqrt3)),
              1e-12);
  }
}

// ---- The chain's frames (telemetry "arm") ----

TEST(ArmModelChainFrames, NamedBaseToToolAndTheLastIsBaseFromTool) {
  const ArmParameters parameters = TestArm();
  const ArmModel arm(parameters);
  std::mt19937_64 rng(11);
  for (int k = 0; k < 20; ++k) {
    JointVector q;
    for (int i = 0; i < kArmJointCount; ++i)
      q[i] = std::uniform_real_distribution<double>(parameters.limits[i].min_rad,
                                                    parameters.limits[i].max_rad)(rng);
    const ArmChain chain = arm.BaseFromChainFrames(q);
    const char* names[] = {"base",   "link1",  "link2", "link3", "link4",
                           "tilt_b", "tilt_c", "link5", "tool"};
    for (int i = 0; i < kArmChainFrameCount; ++i) EXPECT_STREQ(chain[i].name, names[i]) << i;
    EXPECT_THAT(chain[0].base_from_frame, PoseNear(RigidTransform::Identity(), 0, 0));
    // Each link is the one before times its DH row (eq. 1).
    for (int i = 1; i <= 4; ++i)
      EXPECT_THAT(chain[i - 1].base_from_frame.inverse() * chain[i].base_from_frame,
                  PoseNear(parameters.dh[i - 1].Transform(q[i - 1]), 1e-12, 1e-9))
          << "link" << i;
    EXPECT_THAT(chain[4].base_from_frame, PoseNear(arm.BaseFromLink4(q), 1e-12, 1e-9));
    EXPECT_THAT(chain[7].base_from_frame.inverse() * chain[8].base_from_frame,
                PoseNear(arm.Link5FromTool(), 1e-12, 1e-9));
    EXPECT_THAT(chain[8].base_from_frame, PoseNear(arm.BaseFromTool(q), 1e-12, 1e-9));
  }
}

// The tilt frames split eq. (2) where its factors say: tilt_b = link4 Dz(b) Ry(delta), tilt_c =
// tilt_b Dz(c/2) Ry(-delta), link5 = tilt_c Ry(-phi) Ry(q5).
TEST(ArmModelChainFrames, TiltFramesFollowTheFourBarOfEquation2) {
  const ArmModel arm(TestArm());
  for (double q5 : {0.0, 0.3, Deg(90)}) {
    const JointVector q = {Deg(-20), Deg(30), Deg(10), Deg(45), q5};
    const ArmChain chain = arm.BaseFromChainFrames(q);
    const RigidTransform& link4 = chain[4].base_from_frame;
    const RigidTransform& tilt_b = chain[5].base_from_frame;
    const RigidTransform& tilt_c = chain[6].base_from_frame;
    const RigidTransform& link5 = chain[7].base_from_frame;
    EXPECT_THAT(link4.inverse() * tilt_b, PoseNear(RigidTransform::Translation({0, 0, kBMm}) *
                                                       RigidTransform::RotationY(kDelta),
                                                   1e-12, 1e-9));
    EXPECT_THAT(tilt_b.inverse() * tilt_c, PoseNear(RigidTransform::Translation({0, 0, kCMm / 2}) *
                                                        RigidTransform::RotationY(-kDelta),
                                                    1e-12, 1e-9));
    EXPECT_THAT(tilt_c.inverse() * link5,
                PoseNear(RigidTransform::RotationY(q5 - kPhi), 1e-12, 1e-9));
    EXPECT_THAT(link4.inverse() * link5, PoseNear(arm.Link4FromLink5(q5), 1e-12, 1e-9));
  }
}

// At q = 0, by hand (see HandBaseFromToolAtZero: in base a point (x, y, z) of link 4 is
// (225 - z, -y, 229 - x)): tilt_b at (0, 0, b) -> (185, 0, 229); tilt_c and link5 at
// (c/2 sin delta, 0, b + c/2 cos delta) = (15, 0, 40 + 15 sqrt3) -> (185 - 15 sqrt3, 0, 214).
TEST(ArmModelChainFrames, TiltOriginsAtZeroByHand) {
  const ArmChain chain = ArmModel(TestArm()).BaseFromChainFrames({0, 0, 0, 0, 0});
  EXPECT_LE(
      MaxAbsDifference(chain[5].base_from_frame.translation_mm(), Eigen::Vector3d(185, 0, 229)),
      1e-9);
  for (int i : {6, 7})
    EXPECT_LE(MaxAbsDifference(chain[i].base_from_frame.translation_mm(),
                               Eigen::Vector3d(185 - 15 * kSqrt3, 0, 214)),
              1e-9)
        << chain[i].name;
  EXPECT_THAT(chain[8].base_from_frame, PoseNear(HandBaseFromToolAtZero(), 1e-12, 1e-9));
}

TEST(DhLink, RotationsAreOrthonormal) {
  const ArmParameters parameters = TestArm();
  std::mt19937_64 rng(9);
  std::uniform_real_distribution<double> angle(-2 * kPi, 2 * kPi);
  for (int k = 0; k < 100; ++k) {
    for (const DhLink& link : parameters.dh) {
      const Eigen::Matrix3d r = link.Transform(angle(rng)).rotation();
      EXPECT_LE(MaxAbsDifference(r.transpose() * r, Eigen::Matrix3d::Identity()), 1e-15);
      EXPECT_NEAR(r.determinant(), 1, 1e-15);
    }
  }
}

TEST(DhLink, IsRzDzDxRxInThatOrder) {
  // theta = 90 deg, d = 10, a = 20, alpha = 90 deg: the origin moves up 10 then 20 along the
  // rotated x (which is y0); the new z is Rz(90) Rx(90) z = Rz(90)(0, -1, 0) = (1, 0, 0).
  const DhLink link{.theta_offset_rad = Deg(60), .d_mm = 10, .a_mm = 20, .alpha_rad = Deg(90)};
  const RigidTransform t = link.Transform(Deg(30));
  EXPECT_LE(MaxAbsDifference(t.translation_mm(), Eigen::Vector3d(0, 20, 10)), 1e-12);
  EXPECT_LE(MaxAbsDifference(t.rotation().col(2), Eigen::Vector3d(1, 0, 0)), 1e-15);
}

// ---- Limits ----

TEST(ArmModelLimits, ReportsJointsOutsideLimitsWithoutClamping) {
  const ArmModel arm(TestArm());
  EXPECT_THAT(arm.JointsOutsideLimits(JointVector{}), IsEmpty());
  EXPECT_THAT(arm.JointsOutsideLimits({Deg(-91), 0, 0, 0, 0}), ElementsAre(0));
  EXPECT_THAT(arm.JointsOutsideLimits({0, Deg(81), Deg(-1), 0, Deg(90.5)}), ElementsAre(1, 2, 4));
  EXPECT_THAT(arm.JointsOutsideLimits({0, 0, 0, Deg(180) + 1e-9, 0}), ElementsAre(3));
  const double nan = std::numeric_limits<double>::quiet_NaN();
  EXPECT_THAT(arm.JointsOutsideLimits({nan, 0, 0, 0, 0}), ElementsAre(0));
  // Forward kinematics is still evaluated outside the limits (reported, never clamped).
  const JointVector beyond{0, Deg(100), 0, 0, 0};
  EXPECT_THAT(arm.BaseFromTool(beyond), PoseNear(ProductOfExponentials(beyond), 1e-12, 1e-9));
}

TEST(ArmModelLimits, ExactLimitsAreInside) {
  const ArmParameters parameters = TestArm();
  for (const JointLimit& limit : parameters.limits) {
    EXPECT_TRUE(limit.Contains(limit.min_rad));
    EXPECT_TRUE(limit.Contains(limit.max_rad));
  }
}

// ---- ArmParameters::Check ----

TEST(ArmParametersCheck, AcceptsTable1) { EXPECT_EQ(TestArm().Check(), std::nullopt); }

TEST(ArmParametersCheck, NamesTheBadField) {
  {
    ArmParameters arm = TestArm();
    arm.limits[2] = {Deg(45), Deg(0)};
    EXPECT_THAT(arm.Check(), Optional(HasSubstr("limits[2].min_rad")));
  }
  {
    ArmParameters arm = TestArm();
    arm.dh[1].a_mm = std::numeric_limits<double>::quiet_NaN();
    EXPECT_THAT(arm.Check(), Optional(HasSubstr("dh[1].a_mm")));
  }
  {
    ArmParameters arm = TestArm();
    arm.dh[0].alpha_rad = 90;  // degrees typed where radians belong
    EXPECT_THAT(arm.Check(), Optional(HasSubstr("dh[0].alpha_rad = 90")));
  }
  {
    ArmParameters arm = TestArm();
    arm.four_bar.phi_rad = std::numeric_limits<double>::infinity();
    EXPECT_THAT(arm.Check(), Optional(HasSubstr("four_bar.phi_rad")));
  }
  {
    ArmParameters arm = TestArm();
    arm.tool.d_e_mm = -std::numeric_limits<double>::infinity();
    EXPECT_THAT(arm.Check(), Optional(HasSubstr("tool.d_e_mm")));
  }
  {
    ArmParameters arm = TestArm();
    arm.limits[4].max_rad = std::numeric_limits<double>::quiet_NaN();
    EXPECT_THAT(arm.Check(), Optional(HasSubstr("limits[4].max_rad")));
  }
}

}  // namespace
}  // namespace rovdepth::geometry
