// Rahman & Krouglicof (2012) as calibration.h describes it: a closed-form start, then Ceres over
// the photogrammetric model, unit-quaternion poses and the pair's pose, with the residuals in the
// distortion-free image plane.
//
// The OpenCV fields of the result (LinearOpenCvEquivalent, bundle.cpp): with no distortion the
// model reads X/Z = (1+b1)(u−x0)/c + b2(v−y0)/c, Y/Z = (v−y0)/c. OpenCV's pinhole with skew s
// reads v = fy·Y/Z + cy and u = fx·(X/Z + s·Y/Z) + cx. Matching: fy = c, cy = y0, and
// (u−x0)/fx = X/Z + s·Y/Z = (1+b1)(u−x0)/c + (b2 + s)(v−y0)/c for every u, v, so fx = c/(1+b1),
// cx = x0 and s = −b2.

#include <Eigen/Geometry>
#include <cmath>
#include <cstdio>
#include <opencv2/calib3d.hpp>

#include "calibration/methods.h"

namespace rovdepth::calibration::internal {
namespace {

// The robust loss's scale [px]: quadratic for every ordinary corner (sub-pixel), linear beyond
// for a mis-detected one.
constexpr double kHuberPx = 1.0;

std::string CostText(const char* stage, int iteration, double cost) {
  char text[128];
  std::snprintf(text, sizeof text, "solving %s: iteration %d, cost %.6g", stage, iteration, cost);
  return text;
}

// One camera alone: closed-form start, then the two stages. `poses` receives its poses.
std::optional<std::string> SolveOne(const std::vector<cv::Point3f>& object,
                                    const std::vector<std::vector<cv::Point2f>>& corners,
                                    cv::Size image_size, const char* name,
                                    std::vector<double>& camera, std::vector<Pose>& poses,
                                    const ProgressSpan& progress) {
  // Zhang's closed form from the views' homographies (square pixels, principal point at the
  // image centre): a start only, refined below.
  const std::vector<std::vector<cv::Point3f>> objects(corners.size(), object);
  cv::Mat start;
  try {
    start = cv::initCameraMatrix2D(objects, corners, image_size, 1.0);
  } catch (const cv::Exception& error) {
    return std::string("no closed-form start for the ") + name + " camera: " + error.what();
  }
  const cv::Matx33d k = start;
  const double c = 0.5 * (k(0, 0) + k(1, 1));
  if (!(c > 0) || !std::isfinite(c)) {
    return std::string("no closed-form start for the ") + name + " camera (focal length " +
           std::to_string(c) + " px)";
  }
  camera = {c, k(0, 2), k(1, 2), 0, 0, 0, 0, 0, 0, 0};
  poses.clear();
  for (const auto& view : corners) {
    poses.push_back(InitialPose(CameraModel::kPhotogrammetric, camera, object, view));
  }
  Bundle bundle;
  bundle.model = CameraModel::kPhotogrammetric;
  bundle.left = camera;
  bundle.poses = poses;
  Observations observations{object, corners, {}};
  for (const bool hold_distortion : {true, false}) {
    BundleSettings settings;
    settings.hold_distortion = hold_distortion;
    settings.huber_px = kHuberPx;
    const std::string stage = std::string(name) + (hold_distortion ? " (pinhole)" : "");
    const double from = hold_distortion ? 0 : 0.3;
    settings.on_iteration = [&](int iteration, double cost) {
      progress.Report(from + 0.7 * (1 - 1.0 / (1 + iteration * 0.1)) * (hold_distortion ? 0.4 : 1),
                      CostText(stage.c_str(), iteration, cost));
    };
    const BundleReport report = SolveBundle(bundle, observations, settings);
    if (!report.usable) {
      return std::string("the ") + name + " camera's solve failed: " + report.message;
    }
  }
  camera = bundle.left;
  poses = bundle.poses;
  return std::nullopt;
}

}  // namespace

std::variant<Solution, Refusal> SolveRahmanKrouglicof(const Observations& observations,
                                                      cv::Size image_size, bool stereo,
                                                      const ProgressSpan& progress) {
  Solution solution;
  Bundle& bundle = solution.bundle;
  bundle.model = CameraModel::kPhotogrammetric;
  bundle.stereo = stereo;
  // Of this solve's span: each camera alone, then the final solve from 0.7.
  const double share = stereo ? 0.35 : 0.7;
  std::vector<Pose> left_poses, right_poses;
  if (auto why = SolveOne(observations.object, observations.left, image_size, "left", bundle.left,
                          left_poses,
                          {progress.options, progress.from,
                           progress.from + (progress.to - progress.from) * share})) {
    return Refusal{"rahman-krouglicof: " + *why};
  }
  bundle.poses = left_poses;
  if (stereo) {
    const double right_to = progress.from + (progress.to - progress.from) * 2 * share;
    if (auto why = SolveOne(
            observations.object, observations.right, image_size, "right", bundle.right, right_poses,
            {progress.options, progress.from + (progress.to - progress.from) * share, right_to})) {
      return Refusal{"rahman-krouglicof: " + *why};
    }
    bundle.right_from_left = MeanRightFromLeft(left_poses, right_poses);
  }
  // The final solve (for a pair: both cameras and the pair's pose together), with the
  // covariance.
  BundleSettings settings;
  settings.huber_px = kHuberPx;
  settings.covariance = true;
  const ProgressSpan last{progress.options, progress.from + (progress.to - progress.from) * 0.7,
                          progress.to};
  settings.on_iteration = [&](int iteration, double cost) {
    last.Report(1 - 1.0 / (1 + iteration * 0.1),
                CostText(stereo ? "pair" : "left", iteration, cost));
  };
  const BundleReport report = SolveBundle(bundle, observations, settings);
  if (!report.usable) return Refusal{"rahman-krouglicof: the solve failed: " + report.message};
  if (!report.left_sigma.empty()) {
    solution.standard_deviations["left"] = CameraSigmas(bundle.model, report.left_sigma);
  }
  if (!report.right_sigma.empty()) {
    solution.standard_deviations["right"] = CameraSigmas(bundle.model, report.right_sigma);
  }
  if (!report.right_from_left_sigma.empty()) {
    solution.standard_deviations["right_from_left"] = PairSigmas(report.right_from_left_sigma);
  }
  for (const std::vector<double>* camera : {&bundle.left, &bundle.right}) {
    if (camera->empty()) continue;
    if (auto why = camera::PhotogrammetricModel::FromArray(camera->data()).Check()) {
      return Refusal{"rahman-krouglicof: the solution is not a usable camera: " + *why};
    }
  }
  last.Report(1, "rahman-krouglicof: done");
  return solution;
}

nlohmann::json CameraSigmas(CameraModel model, const std::vector<double>& sigmas) {
  static const char* const kOpenCvKeys[] = {"fx_px", "fy_px", "cx_px", "cy_px", "k1",
                                            "k2",    "p1",    "p2",    "k3"};
  static const char* const kPhotogrammetricKeys[] = {
      "principal_distance_px", "x0_px", "y0_px", "k1", "k2", "k3", "p1", "p2", "b1", "b2"};
  nlohmann::json out = nlohmann::json::object();
  for (size_t i = 0; i < sigmas.size(); ++i) {
    out[model == CameraModel::kOpenCv ? kOpenCvKeys[i] : kPhotogrammetricKeys[i]] = sigmas[i];
  }
  return out;
}

nlohmann::json PairSigmas(const std::vector<double>& sigmas) {
  return {{"rotation_deg", {sigmas[0], sigmas[1], sigmas[2]}},
          {"translation_mm", {sigmas[3], sigmas[4], sigmas[5]}}};
}

Pose MeanRightFromLeft(const std::vector<Pose>& left, const std::vector<Pose>& right) {
  Eigen::Vector4d sum_q = Eigen::Vector4d::Zero();
  Eigen::Vector3d sum_t = Eigen::Vector3d::Zero();
  Eigen::Vector4d first;
  for (size_t view = 0; view < left.size(); ++view) {
    const geometry::RigidTransform right_from_left =
        TransformFromPose(right[view]) * TransformFromPose(left[view]).inverse();
    const Pose pose = PoseFromTransform(right_from_left);
    Eigen::Vector4d q(pose.q[0], pose.q[1], pose.q[2], pose.q[3]);
    // q and −q are the same rotation: take each on the first one's side before averaging.
    if (view == 0) first = q;
    if (q.dot(first) < 0) q = -q;
    sum_q += q;
    sum_t += right_from_left.translation_mm();
  }
  Pose mean;
  const Eigen::Vector4d q = sum_q.normalized();
  mean.q = {q[0], q[1], q[2], q[3]};
  const Eigen::Vector3d t = sum_t / static_cast<double>(left.size());
  mean.t = {t.x(), t.y(), t.z()};
  return mean;
}

}  // namespace rovdepth::calibration::internal
