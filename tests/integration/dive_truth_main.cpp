// The synthetic dive's exact nearest-surface distance at given arm poses, for the HTTP tests,
// which compare it with what the server reports for the same joint values.
//
//   integration_dive_truth CONFIG < poses
//
// Each line of stdin: five joint angles in degrees (as the status reports joints_deg). Each line
// of stdout, one per pose: {"truth_mm": …, "deepest_mm": …, "focal_px": …, "baseline_mm": …}.
// truth_mm is the server's own definition (depth::NearestSurfaceEstimator with the config's
// nearest_surface options) applied to the ground-truth distances of every rectified left pixel
// (app::DiveEvaluator: the dive's geometry ray cast through each pixel centre), null when too
// few pixels have one. deepest_mm = z of the tool tip in {C} + truth_mm bounds the camera depth
// of the pixels around that rank; focal_px and baseline_mm are the rectified rig's, so that the
// caller can turn a disparity error into a distance error there (Z^2 dd / (f B)).

#include <Eigen/Core>
#include <iostream>
#include <sstream>
#include <string>

#include <nlohmann/json.hpp>

#include "app/evaluation.h"
#include "config/rovdepth_config.h"
#include "depth/distance_map.h"
#include "depth/nearest_surface.h"
#include "geometry/arm_model.h"

int main(int argc, char** argv) {
  using namespace rovdepth;
  if (argc != 2) {
    std::cerr << "usage: integration_dive_truth CONFIG < poses\n";
    return 2;
  }
  const config::LoadResult loaded = config::LoadConfig(argv[1]);
  if (!loaded.ok()) {
    std::cerr << loaded.error << "\n";
    return 1;
  }
  config::RovdepthConfig config = *loaded.config;
  // The texture does not change the geometry (the ground truth); one sample per pixel renders
  // it faster.
  config.synthetic_dive.texture_samples_per_axis = 1;
  app::EvaluationOptions options;
  std::string error;
  const auto evaluator = app::DiveEvaluator::Create(config, options, error);
  if (!evaluator) {
    std::cerr << error << "\n";
    return 1;
  }
  const app::RectifiedGroundTruth& truth = evaluator->ground_truth();
  const geometry::ArmModel arm(config.arm.parameters);
  depth::NearestSurfaceEstimator estimator;
  std::string line;
  while (std::getline(std::cin, line)) {
    std::istringstream in(line);
    geometry::JointVector q{};
    for (double& value : q) {
      double degrees = 0;
      if (!(in >> degrees)) {
        std::cerr << "expected five joint angles in degrees: \"" << line << "\"\n";
        return 2;
      }
      value = degrees * EIGEN_PI / 180;
    }
    const geometry::RigidTransform tool_from_camera =
        arm.BaseFromTool(q).inverse() * config.base_from_camera();
    cv::Mat distance(truth.depth_in_camera_mm.size(), CV_32FC1);
    for (int v = 0; v < distance.rows; ++v) {
      const auto* point = truth.point_in_camera_mm.ptr<cv::Vec3f>(v);
      const float* z = truth.depth_in_camera_mm.ptr<float>(v);
      float* out = distance.ptr<float>(v);
      for (int u = 0; u < distance.cols; ++u) {
        out[u] = z[u] < 0
                     ? depth::kNoDistance
                     : static_cast<float>((tool_from_camera *
                                           Eigen::Vector3d(point[u][0], point[u][1], point[u][2]))
                                              .norm());
      }
    }
    const auto nearest = estimator.Compute(distance, config.nearest_surface).distance_mm;
    const double tip_z = tool_from_camera.inverse().translation_mm().z();
    nlohmann::json result = {
        {"truth_mm", nearest ? nlohmann::json(*nearest) : nlohmann::json()},
        {"deepest_mm", nearest ? nlohmann::json(tip_z + *nearest) : nlohmann::json()},
        {"focal_px", evaluator->rectified().focal_px},
        {"baseline_mm", evaluator->rectified().baseline_mm}};
    std::cout << result.dump() << std::endl;
  }
  return 0;
}
