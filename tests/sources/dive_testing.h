#pragma once
// The shipped synthetic dive (config/synthetic-dive.json and the arm file it names) for the
// sources tests and the preview tool: the tests check the configuration a newcomer actually
// gets. Read directly with nlohmann-json (the config module sits above sources).

#include <Eigen/Core>
#include <cmath>
#include <filesystem>
#include <fstream>
#include <limits>
#include <nlohmann/json.hpp>
#include <numbers>
#include <stdexcept>
#include <string>
#include <vector>

#include "camera/stereo_rig.h"
#include "geometry/arm_model.h"
#include "geometry/rigid_transform.h"
#include "sources/dive_scene.h"
#include "sources/dive_workspace.h"
#include "sources/synthetic_dive_options.h"

namespace rovdepth::sources::testing {

struct ShippedDive {
  camera::StereoRig rig;
  geometry::ArmParameters arm;
  geometry::RigidTransform base_from_housing, housing_from_camera;
  geometry::RigidTransform base_from_camera() const {
    return base_from_housing * housing_from_camera;
  }
};

inline nlohmann::json ReadJson(const std::filesystem::path& file) {
  std::ifstream in(file);
  if (!in) throw std::runtime_error("cannot read " + file.string());
  return nlohmann::json::parse(in);
}

inline double Radians(double degrees) { return degrees * std::numbers::pi / 180; }

inline geometry::RigidTransform TransformFromJson(const nlohmann::json& j) {
  Eigen::Matrix4d m = Eigen::Matrix4d::Identity();
  for (int r = 0; r < 3; ++r) {
    for (int c = 0; c < 3; ++c) m(r, c) = j.at("rotation").at(r).at(c).get<double>();
    m(r, 3) = j.at("translation_mm").at(r).get<double>();
  }
  return geometry::RigidTransform::FromMatrixOrthonormalized(m);
}

inline camera::CameraIntrinsics IntrinsicsFromJson(const nlohmann::json& j) {
  camera::CameraIntrinsics c;
  c.fx_px = j.at("fx_px");
  c.fy_px = j.at("fy_px");
  c.cx_px = j.at("cx_px");
  c.cy_px = j.at("cy_px");
  c.skew = j.value("skew", 0.0);
  c.k1 = j.at("k1");
  c.k2 = j.at("k2");
  c.p1 = j.at("p1");
  c.p2 = j.at("p2");
  c.k3 = j.at("k3");
  return c;
}

inline ShippedDive LoadShippedDive() {
  const std::filesystem::path root(ROVDEPTH_SOURCE_DIR);
  const std::filesystem::path file = root / "config" / "synthetic-dive.json";
  const nlohmann::json dive = ReadJson(file);
  const nlohmann::json arm = ReadJson(file.parent_path() / dive.at("arm").get<std::string>());
  ShippedDive shipped;
  const nlohmann::json& rig = dive.at("rig");
  shipped.rig.image_size = cv::Size(rig.at("image_width_px"), rig.at("image_height_px"));
  shipped.rig.left = IntrinsicsFromJson(rig.at("left"));
  shipped.rig.right = IntrinsicsFromJson(rig.at("right"));
  shipped.rig.right_from_left = TransformFromJson(rig.at("right_from_left"));
  shipped.housing_from_camera = TransformFromJson(dive.at("housing_from_camera"));
  shipped.base_from_housing = TransformFromJson(arm.at("base_from_housing"));
  for (int i = 0; i < 4; ++i) {
    const nlohmann::json& row = arm.at("dh").at(i);
    shipped.arm.dh[i] = {Radians(row.at("theta_offset_deg")), row.at("d_mm"), row.at("a_mm"),
                         Radians(row.at("alpha_deg"))};
  }
  const nlohmann::json& bar = arm.at("four_bar");
  shipped.arm.four_bar = {bar.at("b_mm"), Radians(bar.at("delta_deg")), bar.at("c_mm"),
                          Radians(bar.at("phi_deg"))};
  shipped.arm.tool = {arm.at("tool").at("d_e_mm"), arm.at("tool").at("a_e_mm")};
  for (int i = 0; i < geometry::kArmJointCount; ++i) {
    const nlohmann::json& limit = arm.at("joint_limits").at(i);
    shipped.arm.limits[i] = {Radians(limit.at("min_deg")), Radians(limit.at("max_deg"))};
  }
  return shipped;
}

// The workspace at the simulated arm's approach pose, as the app builds it.
inline DiveWorkspace ShippedWorkspace(const ShippedDive& shipped,
                                      const SimulatedArmOptions& arm_options = {}) {
  return DiveWorkspaceAtPose(geometry::ArmModel(shipped.arm), shipped.base_from_camera(),
                             arm_options.approach_q_rad);
}

// Unit vectors spread evenly over the sphere (Fibonacci lattice).
inline std::vector<Eigen::Vector3d> SphereDirections(int count) {
  std::vector<Eigen::Vector3d> directions;
  const double golden_angle = std::numbers::pi * (3 - std::sqrt(5.0));
  for (int i = 0; i < count; ++i) {
    const double z = 1 - (2 * i + 1.0) / count;
    const double r = std::sqrt(1 - z * z);
    directions.emplace_back(r * std::cos(golden_angle * i), r * std::sin(golden_angle * i), z);
  }
  return directions;
}

// Distance from `point` to the nearest surface of `object`, by casting rays in all directions
// (an overestimate by at most a fraction of a percent with 4000 rays).
inline double NearestSurfaceDistance(const DiveScene& scene, const Eigen::Vector3d& point,
                                     SceneObject object, int ray_count = 4000) {
  double nearest = std::numeric_limits<double>::infinity();
  for (const Eigen::Vector3d& direction : SphereDirections(ray_count)) {
    const SurfaceHit hit = scene.Intersect(point, direction);
    if (hit.object == object) nearest = std::min(nearest, hit.distance_mm);
  }
  return nearest;
}

// Whether a point in {C} projects into the left image, inside the lens model's useful field.
inline bool InLeftView(const camera::StereoRig& rig, const Eigen::Vector3d& point_in_camera) {
  if (point_in_camera.z() <= 0) return false;
  // Within 45 deg of the axis: well inside the image circle of any plausible lens.
  if (std::hypot(point_in_camera.x(), point_in_camera.y()) > point_in_camera.z()) return false;
  const cv::Point2d pixel = rig.left.Project(point_in_camera);
  return pixel.x >= 0 && pixel.y >= 0 && pixel.x <= rig.image_size.width - 1 &&
         pixel.y <= rig.image_size.height - 1;
}

}  // namespace rovdepth::sources::testing
