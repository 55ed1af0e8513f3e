#include "sources/dive_scene.h"

#include <Eigen/Geometry>
#include <algorithm>
#include <cassert>
#include <cmath>
#include <numbers>

#include "sources/procedural_noise.h"

namespace rovdepth::sources {
namespace {

using Eigen::Vector2d;
using Eigen::Vector3d;

constexpr double kInf = std::numeric_limits<double>::infinity();
constexpr double kDegree = std::numbers::pi / 180;

// Marching: sphere steps of field / Lipschitz, never shorter than kMinStepMm; a sign change is
// refined by regula falsi (Illinois) to kRootToleranceMm, far below the 0.01 mm the ground truth
// promises.
constexpr int kMaxMarchSteps = 600;
constexpr double kMinStepMm = 0.02;
constexpr double kNearSurfaceMm = 3.0;
// Far from the seabed, a secant step may be this many times the safe sphere step. Safe for a
// heightfield of gentle relief (a ripple crest could only be clipped at grazing incidence), not
// for objects: there the distance to one part (a handle) says nothing about the next (the neck).
constexpr double kSeabedSecantGain = 3.0;
constexpr double kRootToleranceMm = 1e-6;

// Gradient-noise derivative bound used for the Lipschitz constants (|d noise / d x| per unit
// frequency); checked numerically by the tests for the seabed.
constexpr double kNoiseSlopeBound = 2.8;

// The amphora's profile (a Dressel 1-like wine amphora): radius of revolution at distance s
// from the toe, mm. The widest knot has zero slope (a local extremum of a monotone Hermite).
constexpr std::array<std::array<double, 2>, 17> kAmphoraProfile = {{{0, 16},
                                                                    {30, 21},
                                                                    {70, 19},
                                                                    {130, 55},
                                                                    {200, 100},
                                                                    {270, 128},
                                                                    {340, 140},
                                                                    {420, 134},
                                                                    {480, 118},
                                                                    {530, 88},
                                                                    {565, 58},
                                                                    {590, 46},
                                                                    {660, 42},
                                                                    {720, 44},
                                                                    {740, 50},
                                                                    {752, 57},
                                                                    {780, 57}}};
constexpr double kAmphoraCavityRadiusMm = 32;
constexpr double kAmphoraCavityBottomMm = 560;
// Handles: tubes along circular arcs in the plane of the axis and a side direction, in
// (radial, s) coordinates of that plane, from the shoulder up into the neck below the rim.
constexpr double kHandleArcCentreRadialMm = 50, kHandleArcCentreSMm = 600;
constexpr double kHandleArcRadiusMm = 75, kHandleTubeRadiusMm = 12;
constexpr double kHandleArcFromRad = -62 * kDegree, kHandleArcToRad = 90 * kDegree;

// The neck is raised a little off the seabed; the seabed rises away from the camera.
constexpr double kAmphoraTiltRad = 8 * kDegree;
constexpr double kSeabedSlopeRad = 15 * kDegree;
// The mean seabed plane is this fraction of the widest radius below the amphora's axis.
constexpr double kAmphoraBurial = 0.55;

// Seabed relief: broad mounds, smaller lumps, sand ripples (warped) and fine roughness.
constexpr double kMoundHeightMm = 45, kMoundWavelengthMm = 800;
constexpr double kLumpHeightMm = 15, kLumpWavelengthMm = 260;
constexpr double kRippleHeightMm = 5, kRippleWavelengthMm = 110, kRippleWarpRad = 2.2,
                 kRippleWarpWavelengthMm = 420, kRippleDirectionRad = 35 * kDegree;
constexpr double kRoughHeightMm = 2, kRoughWavelengthMm = 45;

double Sqr(double x) { return x * x; }

// Entry and exit distances of a ray through a sphere; empty (from > to) when it misses.
std::pair<double, double> SphereInterval(const Vector3d& origin, const Vector3d& direction,
                                         const Vector3d& centre, double radius) {
  const Vector3d offset = origin - centre;
  const double b = direction.dot(offset);
  const double c = offset.squaredNorm() - radius * radius;
  const double discriminant = b * b - c;
  if (discriminant < 0) return {kInf, -kInf};
  const double root = std::sqrt(discriminant);
  return {std::max(0.0, -b - root), -b + root};
}

// Illinois regula falsi on a bracket field(a) > 0 >= field(b).
template <class Field>
double RefineRoot(const Field& field, const Vector3d& origin, const Vector3d& direction, double a,
                  double fa, double b, double fb) {
  int side = 0;
  for (int i = 0; i < 80 && b - a > kRootToleranceMm; ++i) {
    double c = b - fb * (b - a) / (fb - fa);
    if (!(c > a && c < b)) c = 0.5 * (a + b);
    const double fc = field(origin + c * direction);
    if (std::abs(fc) < 0.1 * kRootToleranceMm) return c;  // the field is about a distance
    if (fc > 0) {
      a = c;
      fa = fc;
      if (side == 1) fb *= 0.5;
      side = 1;
    } else {
      b = c;
      fb = fc;
      if (side == -1) fa *= 0.5;
      side = -1;
    }
  }
  return 0.5 * (a + b);
}

// The first zero of `field` along the ray within [t_begin, t_end], or inf. `inverse_lipschitz`
// makes the sphere steps safe; a secant step (never shorter, at most max_secant_gain times
// longer) speeds up the approach, and near the surface deliberately overshoots so that the sign
// change brackets the root for regula falsi.
template <class Field>
double MarchToSurface(const Field& field, const Vector3d& origin, const Vector3d& direction,
                      double t_begin, double t_end, double inverse_lipschitz,
                      double max_secant_gain = 1.0) {
  if (!(t_begin <= t_end)) return kInf;
  double t = t_begin;
  double f = field(origin + t * direction);
  if (f <= 0) return t;
  double t_prev = t, f_prev = f;
  bool have_prev = false;
  for (int i = 0; i < kMaxMarchSteps; ++i) {
    const double sphere_step = f * inverse_lipschitz;
    double step = sphere_step;
    if (have_prev && f_prev > f) {
      // Where the root would be if the field were linear along the ray.
      const double secant = f * (t - t_prev) / (f_prev - f);
      if (f < kNearSurfaceMm) {
        step = std::max(step, std::min(1.02 * secant + 1e-4, 2 * kNearSurfaceMm));  // bracket it
      } else {
        step = std::max(step, std::min(0.9 * secant, max_secant_gain * sphere_step));
      }
    }
    step = std::max(step, kMinStepMm);
    t_prev = t;
    f_prev = f;
    have_prev = true;
    t += step;
    if (t >= t_end) {
      t = t_end;
      f = field(origin + t * direction);
      return f > 0 ? kInf : RefineRoot(field, origin, direction, t_prev, f_prev, t, f);
    }
    f = field(origin + t * direction);
    if (f <= 0) return RefineRoot(field, origin, direction, t_prev, f_prev, t, f);
  }
  return kInf;
}

Vector3d Mix(const Vector3d& a, const Vector3d& b, double t) { return a + t * (b - a); }

double Noise3(const Vector3d& p, double wavelength, int octaves, uint32_t seed) {
  return noise::Fractal3(p.x(), p.y(), p.z(), wavelength, octaves, seed);
}
double Value3(const Vector3d& p, double cell_mm, uint32_t seed) {
  return noise::Value3(p.x() / cell_mm, p.y() / cell_mm, p.z() / cell_mm, seed);
}

}  // namespace

double DiveScene::Profile::Radius(double s, double* derivative) const {
  const size_t n = s_mm.size();
  if (s <= s_mm.front() || s >= s_mm.back()) {
    *derivative = 0;
    return s <= s_mm.front() ? r_mm.front() : r_mm.back();
  }
  size_t k = 0;
  while (k + 2 < n && s > s_mm[k + 1]) ++k;
  const double h = s_mm[k + 1] - s_mm[k];
  const double t = (s - s_mm[k]) / h;
  const double t2 = t * t, t3 = t2 * t;
  const double h00 = 2 * t3 - 3 * t2 + 1, h10 = t3 - 2 * t2 + t, h01 = -2 * t3 + 3 * t2,
               h11 = t3 - t2;
  const double d00 = 6 * t2 - 6 * t, d10 = 3 * t2 - 4 * t + 1, d01 = -6 * t2 + 6 * t,
               d11 = 3 * t2 - 2 * t;
  *derivative =
      (d00 * r_mm[k] + d10 * h * slope[k] + d01 * r_mm[k + 1] + d11 * h * slope[k + 1]) / h;
  return h00 * r_mm[k] + h10 * h * slope[k] + h01 * r_mm[k + 1] + h11 * h * slope[k + 1];
}

DiveScene::DiveScene(const DiveWorkspace& workspace, double approach_clearance_mm,
                     double max_range_mm, uint32_t seed)
    : max_range_mm_(max_range_mm), seed_(seed) {
  assert(!workspace.Check());
  assert(approach_clearance_mm > 0 && max_range_mm > 0);
  const Vector3d& tool_axis = workspace.tool_axis_at_approach_in_camera;
  const Vector3d& up = workspace.up_in_camera;
  contact_point_ = workspace.tool_tip_at_approach_in_camera_mm + approach_clearance_mm * tool_axis;

  // Amphora profile: monotone cubic Hermite (harmonic-mean slopes, zero at extrema), so the
  // surface has no wiggles and the widest knot is exactly the widest section.
  Profile& profile = amphora_.profile;
  for (const auto& knot : kAmphoraProfile) {
    profile.s_mm.push_back(knot[0]);
    profile.r_mm.push_back(knot[1]);
  }
  const size_t knots = profile.s_mm.size();
  std::vector<double> secant(knots - 1);
  for (size_t k = 0; k + 1 < knots; ++k) {
    secant[k] = (profile.r_mm[k + 1] - profile.r_mm[k]) / (profile.s_mm[k + 1] - profile.s_mm[k]);
  }
  profile.slope.assign(knots, 0);
  profile.slope.front() = secant.front();
  profile.slope.back() = secant.back();
  for (size_t k = 1; k + 1 < knots; ++k) {
    if (secant[k - 1] * secant[k] > 0) {
      profile.slope[k] = 2 / (1 / secant[k - 1] + 1 / secant[k]);
    }
  }
  const auto widest = std::max_element(profile.r_mm.begin(), profile.r_mm.end());
  amphora_.widest_radius_mm = *widest;
  amphora_.s_widest_mm = profile.s_mm[widest - profile.r_mm.begin()];
  amphora_.length_mm = profile.s_mm.back();
  amphora_.cavity_radius_mm = kAmphoraCavityRadiusMm;
  amphora_.cavity_bottom_s_mm = kAmphoraCavityBottomMm;

  // The amphora lies across the tool (its axis perpendicular to the tool axis), level but for
  // a slight raise of the neck, neck towards the image's right. Its widest section faces the
  // tool: the surface normal at the contact point is minus the tool axis, so the tool tip's
  // nearest amphora point is the contact point, exactly approach_clearance_mm away.
  Vector3d level = tool_axis.cross(up).normalized();
  if (level.x() < 0) level = -level;
  Vector3d lift = tool_axis.cross(level);
  if (lift.dot(up) < 0) lift = -lift;
  amphora_.axis = (std::cos(kAmphoraTiltRad) * level + std::sin(kAmphoraTiltRad) * lift);
  amphora_.centre = contact_point_ + amphora_.widest_radius_mm * tool_axis;
  // Handles: one towards the upper side, one down into the sand, rolled so both show.
  const Vector3d up_across = (up - up.dot(amphora_.axis) * amphora_.axis).normalized();
  const Vector3d side = amphora_.axis.cross(up_across);
  const double roll = 35 * kDegree;
  amphora_.handle_sides[0] = std::cos(roll) * up_across + std::sin(roll) * side;
  amphora_.handle_sides[1] = -amphora_.handle_sides[0];
  amphora_.bound.centre =
      amphora_.centre + (0.5 * amphora_.length_mm - amphora_.s_widest_mm) * amphora_.axis;
  amphora_.bound.radius_mm = std::hypot(0.5 * amphora_.length_mm, amphora_.widest_radius_mm) + 5.0;

  // Seabed: mean plane under the amphora, rising away from the camera (so that it fills the
  // view up to a few metres instead of running off to the horizon).
  const Vector3d forward =
      (amphora_.centre - up.dot(amphora_.centre) * up).normalized();  // level, away from {C}
  seabed_.normal = (up - std::tan(kSeabedSlopeRad) * forward).normalized();
  seabed_.origin = amphora_.centre - kAmphoraBurial * amphora_.widest_radius_mm * seabed_.normal;
  seabed_.tangent_u = (level - level.dot(seabed_.normal) * seabed_.normal).normalized();
  seabed_.tangent_v = seabed_.normal.cross(seabed_.tangent_u);
  seabed_.seed = seed * 7919u + 11u;
  seabed_.relief_bound_mm =
      1.2 * (kMoundHeightMm + kLumpHeightMm + kRippleHeightMm + kRoughHeightMm);
  const double max_slope =
      kNoiseSlopeBound * (kMoundHeightMm / kMoundWavelengthMm + kLumpHeightMm / kLumpWavelengthMm +
                          kRoughHeightMm / kRoughWavelengthMm) +
      kRippleHeightMm * (2 * std::numbers::pi / kRippleWavelengthMm +
                         kRippleWarpRad * kNoiseSlopeBound / kRippleWarpWavelengthMm);
  seabed_.inverse_lipschitz = 1 / std::sqrt(1 + max_slope * max_slope);

  // Rocks and the block, in seabed coordinates from the amphora's foot (u to the right along
  // the amphora, v away from the camera), clear of the amphora and of the tool's path.
  PlaceRock({-640, -60}, {150, 115, 105}, 20 * kDegree, seed * 31u + 1u);
  PlaceRock({600, 330}, {210, 150, 125}, -35 * kDegree, seed * 31u + 2u);
  PlaceRock({-150, 780}, {270, 190, 160}, 60 * kDegree, seed * 31u + 3u);
  PlaceRock({330, -420}, {95, 75, 60}, 10 * kDegree, seed * 31u + 4u);
  PlaceRock({880, -250}, {120, 95, 80}, -70 * kDegree, seed * 31u + 5u);

  block_.half_extents_mm = {230, 140, 110};
  block_.edge_radius_mm = 9;
  block_.displacement_mm = 1.5;
  block_.seed = seed * 31u + 17u;
  const Vector2d block_position(-760, 470);
  const Vector3d block_foot = seabed_.origin + block_position.x() * seabed_.tangent_u +
                              block_position.y() * seabed_.tangent_v;
  const double yaw = 28 * kDegree, tilt = 6 * kDegree;
  const Eigen::Matrix3d camera_from_seabed =
      (Eigen::Matrix3d() << seabed_.tangent_u, seabed_.tangent_v, seabed_.normal).finished();
  const Eigen::Matrix3d camera_from_block =
      camera_from_seabed *
      (Eigen::AngleAxisd(yaw, Vector3d::UnitZ()) * Eigen::AngleAxisd(tilt, Vector3d::UnitX()))
          .toRotationMatrix();
  block_.block_from_camera = camera_from_block.transpose();
  block_.centre =
      block_foot + (SeabedHeight(block_foot) + 0.55 * block_.half_extents_mm.z()) * seabed_.normal;
  block_.bound.centre = block_.centre;
  block_.bound.radius_mm = block_.half_extents_mm.norm() + 3 * block_.displacement_mm + 1;
}

void DiveScene::PlaceRock(const Vector2d& position, const Vector3d& semi_axes, double yaw,
                          uint32_t seed) {
  Rock rock;
  rock.semi_axes_mm = semi_axes;
  rock.seed = seed;
  const double size = semi_axes.minCoeff();
  rock.lump_mm = 0.22 * size;
  rock.lump_wavelength_mm = 1.1 * size;
  rock.roughness_mm = 0.05 * size;
  rock.roughness_wavelength_mm = 0.3 * size;
  // Ellipsoid estimate (about 1.3 for these aspect ratios) plus the displacements' slopes.
  rock.inverse_lipschitz =
      1 / (1.3 + kNoiseSlopeBound * (rock.lump_mm / rock.lump_wavelength_mm +
                                     1.8 * rock.roughness_mm / rock.roughness_wavelength_mm));
  const Vector3d foot =
      seabed_.origin + position.x() * seabed_.tangent_u + position.y() * seabed_.tangent_v;
  const Vector3d x = std::cos(yaw) * seabed_.tangent_u + std::sin(yaw) * seabed_.tangent_v;
  const Vector3d y = seabed_.normal.cross(x);
  rock.rock_from_camera =
      (Eigen::Matrix3d() << x.transpose(), y.transpose(), seabed_.normal.transpose()).finished();
  rock.centre = foot + (SeabedHeight(foot) + 0.3 * semi_axes.z()) * seabed_.normal;
  rock.bound.centre = rock.centre;
  rock.bound.radius_mm = semi_axes.maxCoeff() + 1.2 * (rock.lump_mm + rock.roughness_mm) + 1;
  rocks_.push_back(rock);
}

double DiveScene::SeabedHeight(const Vector3d& point) const {
  const Vector3d offset = point - seabed_.origin;
  const double x = offset.dot(seabed_.tangent_u), y = offset.dot(seabed_.tangent_v);
  const uint32_t s = seabed_.seed;
  const double mounds =
      kMoundHeightMm * noise::Gradient2(x / kMoundWavelengthMm, y / kMoundWavelengthMm, s);
  const double lumps = kLumpHeightMm * noise::Gradient2(x / kLumpWavelengthMm + 5.3,
                                                        y / kLumpWavelengthMm - 2.1, s + 1);
  const double along = x * std::cos(kRippleDirectionRad) + y * std::sin(kRippleDirectionRad);
  const double warp = kRippleWarpRad * noise::Gradient2(x / kRippleWarpWavelengthMm,
                                                        y / kRippleWarpWavelengthMm, s + 2);
  const double ripples =
      kRippleHeightMm * noise::Wave(2 * std::numbers::pi * along / kRippleWavelengthMm + warp);
  const double rough =
      kRoughHeightMm * noise::Gradient2(x / kRoughWavelengthMm, y / kRoughWavelengthMm, s + 3);
  return mounds + lumps + ripples + rough;
}

double DiveScene::SeabedField(const Vector3d& point) const {
  return (point - seabed_.origin).dot(seabed_.normal) - SeabedHeight(point);
}

double DiveScene::AmphoraField(const Vector3d& point) const {
  const Amphora& a = amphora_;
  const Vector3d offset = point - a.centre;
  const double along = offset.dot(a.axis);
  const double s = along + a.s_widest_mm;
  const Vector3d radial = offset - along * a.axis;
  const double rho = radial.norm();
  double slope = 0;
  const double radius = a.profile.Radius(s, &slope);
  // Distance to the profile's tangent line in the meridian plane: exact near the surface.
  const double outer =
      std::max({(rho - radius) / std::sqrt(1 + slope * slope), -s, s - a.length_mm});
  const double cavity = std::max(rho - a.cavity_radius_mm, a.cavity_bottom_s_mm - s);
  double field = std::max(outer, -cavity);
  for (const Vector3d& side : a.handle_sides) {
    const double in_plane = radial.dot(side);
    const double out_of_plane = radial.dot(a.axis.cross(side));
    const double qx = in_plane - kHandleArcCentreRadialMm, qy = s - kHandleArcCentreSMm;
    double angle = std::atan2(qy, qx);
    if (angle < kHandleArcFromRad || angle > kHandleArcToRad) {
      // Nearest end of the arc: the one at the smaller angular distance.
      auto gap = [](double from, double to) {
        const double d = std::remainder(to - from, 2 * std::numbers::pi);
        return std::abs(d);
      };
      angle = gap(angle, kHandleArcFromRad) < gap(angle, kHandleArcToRad) ? kHandleArcFromRad
                                                                          : kHandleArcToRad;
    }
    const double ax = kHandleArcCentreRadialMm + kHandleArcRadiusMm * std::cos(angle);
    const double ay = kHandleArcCentreSMm + kHandleArcRadiusMm * std::sin(angle);
    const double tube =
        std::sqrt(Sqr(in_plane - ax) + Sqr(s - ay) + Sqr(out_of_plane)) - kHandleTubeRadiusMm;
    field = std::min(field, tube);
  }
  return field;
}

double DiveScene::RockField(const Vector3d& point, const Rock& rock) const {
  const Vector3d local = rock.rock_from_camera * (point - rock.centre);
  // Ellipsoid distance estimate k0 (k0 - 1) / k1 (a bound near the surface).
  const double k0 = local.cwiseQuotient(rock.semi_axes_mm).norm();
  const double k1 = local.cwiseQuotient(rock.semi_axes_mm.cwiseProduct(rock.semi_axes_mm)).norm();
  const double ellipsoid = k1 > 1e-12 ? k0 * (k0 - 1) / k1 : -rock.semi_axes_mm.minCoeff();
  return ellipsoid + rock.lump_mm * Noise3(point, rock.lump_wavelength_mm, 1, rock.seed) +
         rock.roughness_mm * Noise3(point, rock.roughness_wavelength_mm, 3, rock.seed + 1);
}

double DiveScene::BlockField(const Vector3d& point) const {
  const Vector3d local = block_.block_from_camera * (point - block_.centre);
  const Vector3d q =
      local.cwiseAbs() - block_.half_extents_mm + Vector3d::Constant(block_.edge_radius_mm);
  const double box = q.cwiseMax(0.0).norm() + std::min(q.maxCoeff(), 0.0) - block_.edge_radius_mm;
  return box + block_.displacement_mm * Noise3(point, 40, 2, block_.seed);
}

double DiveScene::ObjectField(const Vector3d& point, SceneObject object, int index) const {
  switch (object) {
    case SceneObject::kSeabed:
      return SeabedField(point);
    case SceneObject::kAmphora:
      return AmphoraField(point);
    case SceneObject::kRock:
      return RockField(point, rocks_.at(index));
    case SceneObject::kBlock:
      return BlockField(point);
    case SceneObject::kNone:
      break;
  }
  return kInf;
}

double DiveScene::SignedDistance(const Vector3d& point) const {
  // The seabed field overestimates the distance by at most its Lipschitz constant.
  double distance = SeabedField(point) * seabed_.inverse_lipschitz;
  distance = std::min(distance, AmphoraField(point));
  for (const Rock& rock : rocks_) distance = std::min(distance, RockField(point, rock));
  return std::min(distance, BlockField(point));
}

double DiveScene::ContactOcclusion(const Vector3d& point, SceneObject object, int index) const {
  constexpr double kReachMm = 80;
  double distance = kReachMm;
  auto near = [&](const BoundingSphere& bound) {
    return (point - bound.centre).norm() - bound.radius_mm < kReachMm;
  };
  if (object != SceneObject::kSeabed) {
    distance = std::min(distance, SeabedField(point) * seabed_.inverse_lipschitz);
  }
  if (object != SceneObject::kAmphora && near(amphora_.bound)) {
    distance = std::min(distance, AmphoraField(point));
  }
  for (size_t i = 0; i < rocks_.size(); ++i) {
    if ((object != SceneObject::kRock || static_cast<int>(i) != index) && near(rocks_[i].bound)) {
      distance = std::min(distance, RockField(point, rocks_[i]));
    }
  }
  if (object != SceneObject::kBlock && near(block_.bound)) {
    distance = std::min(distance, BlockField(point));
  }
  return 0.45 + 0.55 * noise::SmoothStep(0, kReachMm, distance);
}

Vector3d DiveScene::Normal(const Vector3d& point, SceneObject object, int index) const {
  // Tetrahedral central differences: four field evaluations.
  constexpr double h = 0.05;
  const Vector3d k0(1, -1, -1), k1(-1, -1, 1), k2(-1, 1, -1), k3(1, 1, 1);
  const Vector3d gradient = k0 * ObjectField(point + h * k0, object, index) +
                            k1 * ObjectField(point + h * k1, object, index) +
                            k2 * ObjectField(point + h * k2, object, index) +
                            k3 * ObjectField(point + h * k3, object, index);
  const double norm = gradient.norm();
  return norm > 0 ? Vector3d(gradient / norm) : seabed_.normal;
}

SurfaceHit DiveScene::Intersect(const Vector3d& origin, const Vector3d& direction) const {
  SurfaceHit best;
  double limit = max_range_mm_;
  auto consider = [&](double t, SceneObject object, int index) {
    if (t < limit) {
      limit = t;
      best.distance_mm = t;
      best.object = object;
      best.index = index;
    }
  };
  {
    const auto [from, to] =
        SphereInterval(origin, direction, amphora_.bound.centre, amphora_.bound.radius_mm);
    if (from < limit && from <= to) {
      consider(MarchToSurface([this](const Vector3d& p) { return AmphoraField(p); }, origin,
                              direction, from, std::min(to, limit), 0.75),
               SceneObject::kAmphora, 0);
    }
  }
  for (size_t i = 0; i < rocks_.size(); ++i) {
    const Rock& rock = rocks_[i];
    const auto [from, to] =
        SphereInterval(origin, direction, rock.bound.centre, rock.bound.radius_mm);
    if (from < limit && from <= to) {
      consider(MarchToSurface([this, &rock](const Vector3d& p) { return RockField(p, rock); },
                              origin, direction, from, std::min(to, limit), rock.inverse_lipschitz),
               SceneObject::kRock, static_cast<int>(i));
    }
  }
  {
    const auto [from, to] =
        SphereInterval(origin, direction, block_.bound.centre, block_.bound.radius_mm);
    if (from < limit && from <= to) {
      consider(MarchToSurface([this](const Vector3d& p) { return BlockField(p); }, origin,
                              direction, from, std::min(to, limit), 0.8),
               SceneObject::kBlock, 0);
    }
  }
  // Seabed: only inside the slab |height above the mean plane| <= relief bound.
  const double height0 = (origin - seabed_.origin).dot(seabed_.normal);
  const double rate = direction.dot(seabed_.normal);
  const double bound = seabed_.relief_bound_mm;
  double from = 0, to = limit;
  if (std::abs(rate) < 1e-12) {
    if (std::abs(height0) > bound) from = kInf;
  } else {
    const double t_top = (bound - height0) / rate, t_bottom = (-bound - height0) / rate;
    from = std::max(0.0, std::min(t_top, t_bottom));
    to = std::min(to, std::max(t_top, t_bottom));
  }
  if (height0 < -bound) {  // below the seabed: inside from the start
    from = 0;
    to = std::max(to, 0.0);
  }
  if (from < limit && from <= to) {
    consider(MarchToSurface([this](const Vector3d& p) { return SeabedField(p); }, origin, direction,
                            from, to, seabed_.inverse_lipschitz, kSeabedSecantGain),
             SceneObject::kSeabed, 0);
  }
  return best;
}

Vector3d DiveScene::BaseAlbedo(const Vector3d& p, SceneObject object, int index,
                               double footprint_mm) const {
  const uint32_t s =
      seed_ * 131u + static_cast<uint32_t>(object) * 17u + static_cast<uint32_t>(index) * 5u;
  // Sampled once per pixel, so small features fade out: sharp-edged blobs below about three
  // pixels, smooth noise below about two (its Nyquist limit).
  auto resolved = [&](double size_mm) {
    return noise::SmoothStep(3.0, 6.0, size_mm / footprint_mm);
  };
  auto resolved_smooth = [&](double wavelength_mm) {
    return noise::SmoothStep(2.0, 4.0, wavelength_mm / footprint_mm);
  };
  switch (object) {
    case SceneObject::kSeabed: {
      // Sand with patches of darker silt, small shell fragments and dark pebbles (round blobs:
      // peaks of gradient noise, which has no lattice-aligned edges).
      const double silt = noise::SmoothStep(-0.25, 0.35, Noise3(p, 350, 3, s));
      Vector3d colour = Mix({0.62, 0.55, 0.43}, {0.40, 0.38, 0.33}, silt);
      colour = Mix(colour, {0.86, 0.83, 0.75},
                   resolved(10) * noise::SmoothStep(0.42, 0.55, Noise3(p, 10, 1, s + 1)));
      colour = Mix(colour, {0.22, 0.21, 0.19},
                   0.8 * resolved(14) * noise::SmoothStep(0.45, 0.58, Noise3(p, 14, 1, s + 2)));
      return colour * (1 + 0.15 * Noise3(p, 48, 1, s + 3) +
                       0.20 * resolved_smooth(24) * Noise3(p, 24, 1, s + 4));
    }
    case SceneObject::kAmphora: {
      // Terracotta, partly encrusted (calcareous worm tubes) with dark sponge spots.
      Vector3d colour = Vector3d(0.60, 0.30, 0.16) * (1 + 0.18 * Noise3(p, 140, 3, s));
      colour = Mix(colour, {0.74, 0.72, 0.64},
                   0.85 * noise::SmoothStep(0.12, 0.35, Noise3(p, 70, 3, s + 1)));
      colour = Mix(colour, {0.24, 0.17, 0.11},
                   resolved(28) * noise::SmoothStep(0.40, 0.55, Noise3(p, 28, 2, s + 2)));
      return colour * (1 + 0.18 * resolved_smooth(24) * Noise3(p, 24, 1, s + 3));
    }
    case SceneObject::kRock: {
      // Grey stone under green-brown algae.
      const Vector3d stone = Vector3d(0.38, 0.36, 0.33) * (1 + 0.2 * Noise3(p, 200, 3, s));
      const Vector3d colour = Mix(stone, {0.22, 0.32, 0.12},
                                  0.9 * noise::SmoothStep(0.0, 0.3, Noise3(p, 90, 3, s + 1)));
      return colour * (1 + 0.22 * resolved_smooth(24) * Noise3(p, 24, 1, s + 2));
    }
    case SceneObject::kBlock: {
      // Limestone, stained, with pores.
      const Vector3d stone = Vector3d(0.70, 0.66, 0.56) * (1 + 0.15 * Noise3(p, 180, 3, s));
      const double pores = resolved(8) * noise::SmoothStep(0.45, 0.6, Noise3(p, 8, 1, s + 1));
      return stone * (1 - 0.55 * pores) *
             (1 + 0.18 * resolved_smooth(28) * Noise3(p, 28, 1, s + 2));
    }
    case SceneObject::kNone:
      break;
  }
  return Vector3d::Zero();
}

double DiveScene::AlbedoDetail(const Vector3d& p, SceneObject object, int index,
                               double footprint_mm) const {
  const uint32_t s =
      seed_ * 977u + static_cast<uint32_t>(object) * 29u + static_cast<uint32_t>(index) * 7u;
  // Fine texture at a few pixels' scale (about 1.4 mm per pixel at 1 m for the default rig):
  // gradient noise for grain, value noise for speckle. A component is faded out where it is
  // finer than about two pixels' footprints: there it would alias, differently in each view,
  // and only look like noise to a matcher.
  auto grain = [&](double amplitude, double wavelength_mm) {
    const double weight = noise::SmoothStep(2.0, 4.0, wavelength_mm / footprint_mm);
    const auto octave_seed = s + static_cast<uint32_t>(wavelength_mm * 16);
    return weight > 0 ? weight * amplitude * Noise3(p, wavelength_mm, 1, octave_seed) : 0.0;
  };
  auto speckle = [&](double amplitude, double cell_mm) {
    const double weight = noise::SmoothStep(1.5, 3.0, cell_mm / footprint_mm);
    return weight > 0 ? weight * amplitude * (Value3(p, cell_mm, s + 1) - 0.5) : 0.0;
  };
  // Octaves of about equal contrast from a few mm up, so that as the finest fade with range the
  // coarser ones still give a matcher something to hold on to (the base albedo continues them).
  switch (object) {
    case SceneObject::kSeabed:
      return 1 + speckle(0.32, 3.2) + grain(0.22, 6) + grain(0.22, 12);
    case SceneObject::kAmphora:
      return 1 + speckle(0.28, 3.0) + grain(0.20, 6) + grain(0.18, 12);
    case SceneObject::kRock:
      return 1 + speckle(0.32, 3.2) + grain(0.25, 6) + grain(0.22, 12);
    case SceneObject::kBlock:
      return 1 + speckle(0.28, 3.5) + grain(0.18, 7) + grain(0.18, 14);
    case SceneObject::kNone:
      break;
  }
  return 1;
}

}  // namespace rovdepth::sources
