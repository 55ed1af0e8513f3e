#pragma once
// The geometry and materials of the synthetic dive, in the left camera frame {C} (mm): a seabed
// with relief, an amphora lying on it just beyond the arm's approach pose, rocks and a squared
// stone block. Every surface is the zero set of an implicit function (a distance estimate), found
// along a ray by sphere tracing and refined by regula falsi, so the images and the ground truth
// come from one and the same geometry.

#include <Eigen/Core>
#include <array>
#include <cstdint>
#include <limits>
#include <vector>

#include "sources/dive_workspace.h"

namespace rovdepth::sources {

enum class SceneObject : uint8_t { kNone, kSeabed, kAmphora, kRock, kBlock };

struct SurfaceHit {
  double distance_mm = std::numeric_limits<double>::infinity();  // along the ray; inf = miss
  SceneObject object = SceneObject::kNone;
  int index = 0;  // which rock
  bool hit() const { return object != SceneObject::kNone; }
};

class DiveScene {
 public:
  // Builds the layout around `workspace`: the amphora's widest section lies across the tool
  // axis, its surface `approach_clearance_mm` beyond the tool tip along that axis (so the tip is
  // exactly that far from the amphora at the approach pose); the seabed, rocks and block are
  // placed relative to it. Rays end at `max_range_mm`. `seed` varies the relief, rock shapes and
  // textures. Preconditions: workspace.Check() passed, clearance > 0, range > 0.
  DiveScene(const DiveWorkspace& workspace, double approach_clearance_mm, double max_range_mm,
            uint32_t seed);

  // The first surface along the ray from `origin` (any point, mm) in direction `unit_direction`
  // (|d| = 1), within max_range_mm of the origin. An origin inside an object gives distance 0.
  // Thread-safe.
  SurfaceHit Intersect(const Eigen::Vector3d& origin, const Eigen::Vector3d& unit_direction) const;

  // Signed distance estimate to the nearest surface (negative inside): exact in sign, a
  // distance to within a factor of about 2 in magnitude.
  double SignedDistance(const Eigen::Vector3d& point) const;
  // The same for one object only.
  double ObjectField(const Eigen::Vector3d& point, SceneObject object, int index) const;
  // Unit outward normal of `object` at a point on (or near) its surface.
  Eigen::Vector3d Normal(const Eigen::Vector3d& point, SceneObject object, int index) const;

  // How much light reaches a point on `object` past the other objects close to it (0.45..1): a
  // cheap contact shadow where the seabed meets the rocks, the block and the amphora.
  double ContactOcclusion(const Eigen::Vector3d& point, SceneObject object, int index) const;

  // Reflectance (linear RGB, 0..1) of the object's surface material at `point`, split into the
  // low-frequency colour and a high-frequency luminance detail (around 1) that a renderer may
  // average over several samples per pixel. `footprint_mm` is the size of one pixel on the
  // surface: detail finer than two (detail) or three (base, sampled once) pixels is left out
  // rather than aliased.
  Eigen::Vector3d BaseAlbedo(const Eigen::Vector3d& point, SceneObject object, int index,
                             double footprint_mm) const;
  double AlbedoDetail(const Eigen::Vector3d& point, SceneObject object, int index,
                      double footprint_mm) const;

  double max_range_mm() const { return max_range_mm_; }
  int rock_count() const { return static_cast<int>(rocks_.size()); }
  // Where the tool axis meets the amphora at the approach pose.
  const Eigen::Vector3d& amphora_contact_point() const { return contact_point_; }
  const Eigen::Vector3d& amphora_axis() const { return amphora_.axis; }
  // Centre of the amphora's widest section.
  const Eigen::Vector3d& amphora_centre() const { return amphora_.centre; }
  const Eigen::Vector3d& seabed_normal() const { return seabed_.normal; }

 private:
  struct BoundingSphere {
    Eigen::Vector3d centre = Eigen::Vector3d::Zero();
    double radius_mm = 0;
  };
  struct Profile {  // radius of revolution r(s), monotone cubic Hermite through knots
    std::vector<double> s_mm, r_mm, slope;
    double Radius(double s_mm, double* derivative) const;
  };
  struct Amphora {
    Eigen::Vector3d centre, axis;                 // widest section; unit axis towards the mouth
    std::array<Eigen::Vector3d, 2> handle_sides;  // unit, perpendicular to the axis
    double s_widest_mm = 0, length_mm = 0, widest_radius_mm = 0;
    double cavity_radius_mm = 0, cavity_bottom_s_mm = 0;
    Profile profile;
    BoundingSphere bound;
  };
  struct Seabed {
    Eigen::Vector3d origin, normal, tangent_u, tangent_v;  // mean plane
    double relief_bound_mm = 0;                            // |height| never exceeds this
    double inverse_lipschitz = 1;
    uint32_t seed = 0;
  };
  struct Rock {
    Eigen::Vector3d centre;
    Eigen::Matrix3d rock_from_camera;  // rotation
    Eigen::Vector3d semi_axes_mm;
    double lump_mm = 0, lump_wavelength_mm = 0;            // one octave: irregular outline
    double roughness_mm = 0, roughness_wavelength_mm = 0;  // three octaves: craggy surface
    double inverse_lipschitz = 1;
    uint32_t seed = 0;
    BoundingSphere bound;
  };
  struct Block {
    Eigen::Vector3d centre;
    Eigen::Matrix3d block_from_camera;  // rotation
    Eigen::Vector3d half_extents_mm;
    double edge_radius_mm = 0, displacement_mm = 0;
    uint32_t seed = 0;
    BoundingSphere bound;
  };

  double SeabedHeight(const Eigen::Vector3d& point) const;
  double SeabedField(const Eigen::Vector3d& point) const;
  double AmphoraField(const Eigen::Vector3d& point) const;
  double RockField(const Eigen::Vector3d& point, const Rock& rock) const;
  double BlockField(const Eigen::Vector3d& point) const;
  void PlaceRock(const Eigen::Vector2d& position_on_seabed_mm, const Eigen::Vector3d& semi_axes_mm,
                 double yaw_rad, uint32_t seed);

  double max_range_mm_;
  uint32_t seed_;
  Eigen::Vector3d contact_point_;
  Amphora amphora_;
  Seabed seabed_;
  std::vector<Rock> rocks_;
  Block block_;
};

}  // namespace rovdepth::sources
