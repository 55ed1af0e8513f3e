#include "calibration/bundle.h"
#include "camera/model_conversion.h"

#include <ceres/ceres.h>
#include <ceres/rotation.h>

#include <Eigen/Core>
#include <cassert>
#include <cmath>
#include <memory>
#include <numbers>
#include <opencv2/calib3d.hpp>

namespace rovdepth::calibration::internal {
namespace {

// OpenCV's pinhole with k1 k2 p1 p2 k3 (no skew), `k` as kOpenCvParameterCount.
template <typename T>
void OpenCvPixel(const T* k, const T* point, T* pixel) {
  const T x = point[0] / point[2];
  const T y = point[1] / point[2];
  const T r2 = x * x + y * y;
  const T radial = T(1) + r2 * (k[4] + r2 * (k[5] + r2 * k[8]));
  const T& p1 = k[6];
  const T& p2 = k[7];
  const T xd = x * radial + T(2) * p1 * x * y + p2 * (r2 + T(2) * x * x);
  const T yd = y * radial + p1 * (r2 + T(2) * y * y) + T(2) * p2 * x * y;
  pixel[0] = k[0] * xd + k[2];
  pixel[1] = k[1] * yd + k[3];
}

template <CameraModel kModel, typename T>
void CornerResidual(const T* camera, const T* point_in_camera, double u, double v, T* residual) {
  if constexpr (kModel == CameraModel::kOpenCv) {
    T pixel[2];
    OpenCvPixel(camera, point_in_camera, pixel);
    residual[0] = T(u) - pixel[0];
    residual[1] = T(v) - pixel[1];
  } else {
    // The paper's distortion-free space: the measured corner goes to the ideal plane by the
    // model's exact (closed-form) direction; times c so that the residual reads in pixels.
    T ideal[2];
    camera::PhotogrammetricIdealFromPixel(camera, T(u), T(v), ideal);
    residual[0] = camera[0] * (ideal[0] - point_in_camera[0] / point_in_camera[2]);
    residual[1] = camera[0] * (ideal[1] - point_in_camera[1] / point_in_camera[2]);
  }
}

template <CameraModel kModel>
struct LeftCorner {
  double u, v;
  double board[3];
  template <typename T>
  bool operator()(const T* camera, const T* q, const T* t, T* residual) const {
    const T point[3] = {T(board[0]), T(board[1]), T(board[2])};
    T in_camera[3];
    ceres::QuaternionRotatePoint(q, point, in_camera);
    for (int i = 0; i < 3; ++i) in_camera[i] += t[i];
    CornerResidual<kModel>(camera, in_camera, u, v, residual);
    return true;
  }
};

template <CameraModel kModel>
struct RightCorner {
  double u, v;
  double board[3];
  template <typename T>
  bool operator()(const T* camera, const T* q, const T* t, const T* q_rl, const T* t_rl,
                  T* residual) const {
    const T point[3] = {T(board[0]), T(board[1]), T(board[2])};
    T in_left[3], in_right[3];
    ceres::QuaternionRotatePoint(q, point, in_left);
    for (int i = 0; i < 3; ++i) in_left[i] += t[i];
    ceres::QuaternionRotatePoint(q_rl, in_left, in_right);
    for (int i = 0; i < 3; ++i) in_right[i] += t_rl[i];
    CornerResidual<kModel>(camera, in_right, u, v, residual);
    return true;
  }
};

class IterationReporter : public ceres::IterationCallback {
 public:
  explicit IterationReporter(std::function<void(int, double)> report)
      : report_(std::move(report)) {}
  ceres::CallbackReturnType operator()(const ceres::IterationSummary& summary) override {
    report_(summary.iteration, summary.cost);
    return ceres::SOLVER_CONTINUE;
  }

 private:
  std::function<void(int, double)> report_;
};

template <CameraModel kModel>
void AddResiduals(ceres::Problem& problem, Bundle& bundle, const Observations& observations,
                  ceres::LossFunction* loss) {
  constexpr int kCount = kModel == CameraModel::kOpenCv
                             ? kOpenCvParameterCount
                             : camera::PhotogrammetricModel::kParameterCount;
  for (size_t view = 0; view < bundle.poses.size(); ++view) {
    Pose& pose = bundle.poses[view];
    for (size_t i = 0; i < observations.object.size(); ++i) {
      const cv::Point3f& p = observations.object[i];
      const cv::Point2f& left = observations.left[view][i];
      problem.AddResidualBlock(new ceres::AutoDiffCostFunction<LeftCorner<kModel>, 2, kCount, 4, 3>(
                                   new LeftCorner<kModel>{left.x, left.y, {p.x, p.y, p.z}}),
                               loss, bundle.left.data(), pose.q.data(), pose.t.data());
      if (!bundle.stereo) continue;
      const cv::Point2f& right = observations.right[view][i];
      problem.AddResidualBlock(
          new ceres::AutoDiffCostFunction<RightCorner<kModel>, 2, kCount, 4, 3, 4, 3>(
              new RightCorner<kModel>{right.x, right.y, {p.x, p.y, p.z}}),
          loss, bundle.right.data(), pose.q.data(), pose.t.data(), bundle.right_from_left.q.data(),
          bundle.right_from_left.t.data());
    }
  }
}

// Square roots of the diagonal of a block's covariance, scaled by the residual variance.
std::vector<double> Sigmas(const std::vector<double>& covariance, int size, double variance) {
  std::vector<double> sigmas(size);
  for (int i = 0; i < size; ++i)
    sigmas[i] = std::sqrt(std::max(0.0, covariance[i * size + i] * variance));
  return sigmas;
}

}  // namespace

int ParameterCount(CameraModel model) {
  return model == CameraModel::kOpenCv ? kOpenCvParameterCount
                                       : camera::PhotogrammetricModel::kParameterCount;
}

Pose PoseFromTransform(const geometry::RigidTransform& transform) {
  Pose pose;
  double rotation[9];  // column-major for ceres::RotationMatrixToQuaternion's default
  for (int r = 0; r < 3; ++r)
    for (int c = 0; c < 3; ++c) rotation[c * 3 + r] = transform.rotation()(r, c);
  ceres::RotationMatrixToQuaternion(rotation, pose.q.data());
  for (int i = 0; i < 3; ++i) pose.t[i] = transform.translation_mm()[i];
  return pose;
}

geometry::RigidTransform TransformFromPose(const Pose& pose) {
  const double norm = std::sqrt(pose.q[0] * pose.q[0] + pose.q[1] * pose.q[1] +
                                pose.q[2] * pose.q[2] + pose.q[3] * pose.q[3]);
  const double q[4] = {pose.q[0] / norm, pose.q[1] / norm, pose.q[2] / norm, pose.q[3] / norm};
  double rotation[9];
  ceres::QuaternionToRotation(q, rotation);  // row-major
  Eigen::Matrix3d matrix;
  for (int r = 0; r < 3; ++r)
    for (int c = 0; c < 3; ++c) matrix(r, c) = rotation[r * 3 + c];
  return geometry::RigidTransform::FromMatrixOrthonormalized(
      (Eigen::Matrix4d() << matrix, Eigen::Vector3d(pose.t[0], pose.t[1], pose.t[2]), 0, 0, 0, 1)
          .finished());
}

Pose PoseFromRodrigues(const cv::Vec3d& rvec, const cv::Vec3d& tvec_mm) {
  Pose pose;
  const double angle_axis[3] = {rvec[0], rvec[1], rvec[2]};
  ceres::AngleAxisToQuaternion(angle_axis, pose.q.data());
  for (int i = 0; i < 3; ++i) pose.t[i] = tvec_mm[i];
  return pose;
}

BundleReport SolveBundle(Bundle& bundle, const Observations& observations,
                         const BundleSettings& settings) {
  assert(bundle.poses.size() == observations.left.size());
  const int count = ParameterCount(bundle.model);
  assert(static_cast<int>(bundle.left.size()) == count);
  assert(!bundle.stereo || static_cast<int>(bundle.right.size()) == count);

  ceres::Problem::Options problem_options;
  // One loss object for every residual: the problem must not delete it once per block.
  problem_options.loss_function_ownership = ceres::DO_NOT_TAKE_OWNERSHIP;
  ceres::Problem problem(problem_options);
  std::unique_ptr<ceres::LossFunction> loss;
  if (settings.huber_px > 0) loss = std::make_unique<ceres::HuberLoss>(settings.huber_px);
  if (bundle.model == CameraModel::kOpenCv) {
    AddResiduals<CameraModel::kOpenCv>(problem, bundle, observations, loss.get());
  } else {
    AddResiduals<CameraModel::kPhotogrammetric>(problem, bundle, observations, loss.get());
  }

  for (Pose& pose : bundle.poses) problem.SetManifold(pose.q.data(), new ceres::QuaternionManifold);
  std::vector<double*> cameras = {bundle.left.data()};
  if (bundle.stereo) {
    cameras.push_back(bundle.right.data());
    problem.SetManifold(bundle.right_from_left.q.data(), new ceres::QuaternionManifold);
    if (settings.hold_right_from_left) {
      problem.SetParameterBlockConstant(bundle.right_from_left.q.data());
      problem.SetParameterBlockConstant(bundle.right_from_left.t.data());
    }
  }
  for (double* camera : cameras) {
    if (settings.hold_cameras) {
      problem.SetParameterBlockConstant(camera);
    } else if (settings.hold_distortion) {
      // The first three (c x0 y0) or four (fx fy cx cy) stay free.
      const int linear = bundle.model == CameraModel::kOpenCv ? 4 : 3;
      std::vector<int> held;
      for (int i = linear; i < count; ++i) held.push_back(i);
      problem.SetManifold(camera, new ceres::SubsetManifold(count, held));
    }
  }

  ceres::Solver::Options options;
  options.linear_solver_type = ceres::DENSE_SCHUR;
  options.max_num_iterations = settings.max_iterations;
  options.function_tolerance = 1e-12;
  options.gradient_tolerance = 1e-12;
  options.parameter_tolerance = 1e-12;
  options.num_threads = 1;  // a calibration is short; the machine's cores serve the video
  std::unique_ptr<IterationReporter> reporter;
  if (settings.on_iteration) {
    reporter = std::make_unique<IterationReporter>(settings.on_iteration);
    options.callbacks.push_back(reporter.get());
  }
  ceres::Solver::Summary summary;
  ceres::Solve(options, &problem, &summary);

  BundleReport report;
  report.usable = summary.IsSolutionUsable();
  report.message = summary.message;
  report.iterations = static_cast<int>(summary.iterations.size());
  ceres::Problem::EvaluateOptions plain;
  plain.apply_loss_function = false;
  std::vector<double> residuals;
  problem.Evaluate(plain, nullptr, &residuals, nullptr, nullptr);
  for (double r : residuals) report.sum_squares += r * r;
  report.residual_count = static_cast<int>(residuals.size());
  if (!report.usable || !settings.covariance) return report;

  // Free parameters, for the residual variance: each camera's free ones, 6 per view, 6 for the
  // pair.
  int free_parameters = static_cast<int>(bundle.poses.size()) * 6;
  if (!settings.hold_cameras) free_parameters += count * static_cast<int>(cameras.size());
  if (bundle.stereo && !settings.hold_right_from_left) free_parameters += 6;
  const int dof = report.residual_count - free_parameters;
  if (dof <= 0) return report;
  const double variance = report.sum_squares / dof;

  ceres::Covariance::Options covariance_options;
  covariance_options.algorithm_type = ceres::DENSE_SVD;
  covariance_options.num_threads = 1;
  ceres::Covariance covariance(covariance_options);
  std::vector<std::pair<const double*, const double*>> blocks;
  if (!settings.hold_cameras) {
    for (double* camera : cameras) blocks.emplace_back(camera, camera);
  }
  const bool pair_free = bundle.stereo && !settings.hold_right_from_left;
  if (pair_free) {
    blocks.emplace_back(bundle.right_from_left.q.data(), bundle.right_from_left.q.data());
    blocks.emplace_back(bundle.right_from_left.t.data(), bundle.right_from_left.t.data());
  }
  if (blocks.empty() || !covariance.Compute(blocks, &problem)) return report;
  std::vector<double> block(count * count);
  if (!settings.hold_cameras) {
    covariance.GetCovarianceBlock(bundle.left.data(), bundle.left.data(), block.data());
    report.left_sigma = Sigmas(block, count, variance);
    if (bundle.stereo) {
      covariance.GetCovarianceBlock(bundle.right.data(), bundle.right.data(), block.data());
      report.right_sigma = Sigmas(block, count, variance);
    }
  }
  if (pair_free) {
    // Ceres' quaternion tangent δ rotates by 2|δ| (q ⊕ δ = [cos|δ|, sin|δ| δ/|δ|] ⊗ q), so the
    // rotation vector's deviations are twice the tangent's.
    std::vector<double> tangent(9), translation(9);
    covariance.GetCovarianceBlockInTangentSpace(bundle.right_from_left.q.data(),
                                                bundle.right_from_left.q.data(), tangent.data());
    covariance.GetCovarianceBlock(bundle.right_from_left.t.data(), bundle.right_from_left.t.data(),
                                  translation.data());
    for (double sigma : Sigmas(tangent, 3, variance)) {
      report.right_from_left_sigma.push_back(2 * sigma * 180 / std::numbers::pi);
    }
    for (double sigma : Sigmas(translation, 3, variance))
      report.right_from_left_sigma.push_back(sigma);
  }
  return report;
}

camera::CameraIntrinsics IntrinsicsFromParameters(CameraModel model,
                                                  const std::vector<double>& parameters,
                                                  cv::Size image_size) {
  if (model == CameraModel::kPhotogrammetric) {
    const auto photogrammetric = camera::PhotogrammetricModel::FromArray(parameters.data());
    camera::CameraIntrinsics intrinsics =
        camera::OpenCvFromPhotogrammetric(photogrammetric, image_size);
    intrinsics.photogrammetric = photogrammetric;
    return intrinsics;
  }
  camera::CameraIntrinsics intrinsics;
  intrinsics.fx_px = parameters[0];
  intrinsics.fy_px = parameters[1];
  intrinsics.cx_px = parameters[2];
  intrinsics.cy_px = parameters[3];
  intrinsics.k1 = parameters[4];
  intrinsics.k2 = parameters[5];
  intrinsics.p1 = parameters[6];
  intrinsics.p2 = parameters[7];
  intrinsics.k3 = parameters[8];
  return intrinsics;
}

CornerResiduals ResidualsOf(CameraModel model, const std::vector<double>& parameters,
                            const geometry::RigidTransform& camera_from_world,
                            const std::vector<cv::Point3f>& object,
                            const std::vector<cv::Point2f>& corners) {
  CornerResiduals out;
  out.image.reserve(object.size());
  const camera::PhotogrammetricModel photogrammetric =
      model == CameraModel::kPhotogrammetric
          ? camera::PhotogrammetricModel::FromArray(parameters.data())
          : camera::PhotogrammetricModel{};
  for (size_t i = 0; i < object.size(); ++i) {
    const Eigen::Vector3d point =
        camera_from_world * Eigen::Vector3d(object[i].x, object[i].y, object[i].z);
    const Eigen::Vector2d detected(corners[i].x, corners[i].y);
    Eigen::Vector2d projected;
    if (model == CameraModel::kOpenCv) {
      double pixel[2];
      OpenCvPixel(parameters.data(), point.data(), pixel);
      projected = {pixel[0], pixel[1]};
    } else {
      const Eigen::Vector2d ideal(point.x() / point.z(), point.y() / point.z());
      const Eigen::Vector2d ideal_detected =
          photogrammetric.IdealFromPixel(detected.x(), detected.y());
      out.ideal_sum_squares +=
          (photogrammetric.principal_distance_px * (ideal_detected - ideal)).squaredNorm();
      // Newton from the detected corner, which is within a pixel of the answer.
      const auto pixel = photogrammetric.PixelFromIdeal(ideal, detected);
      projected =
          pixel ? *pixel
                : Eigen::Vector2d(
                      photogrammetric.x0_px + photogrammetric.principal_distance_px * ideal.x(),
                      photogrammetric.y0_px + photogrammetric.principal_distance_px * ideal.y());
    }
    const Eigen::Vector2d residual = detected - projected;
    out.image.emplace_back(static_cast<float>(residual.x()), static_cast<float>(residual.y()));
    out.image_sum_squares += residual.squaredNorm();
  }
  return out;
}

Pose InitialPose(CameraModel model, const std::vector<double>& parameters,
                 const std::vector<cv::Point3f>& object, const std::vector<cv::Point2f>& corners) {
  cv::Vec3d rvec, tvec;
  if (model == CameraModel::kOpenCv) {
    const camera::CameraIntrinsics intrinsics = IntrinsicsFromParameters(model, parameters, {});
    cv::solvePnP(object, corners, intrinsics.CameraMatrix(), intrinsics.DistortionCoefficients(),
                 rvec, tvec, false, cv::SOLVEPNP_IPPE);
    cv::solvePnP(object, corners, intrinsics.CameraMatrix(), intrinsics.DistortionCoefficients(),
                 rvec, tvec, true, cv::SOLVEPNP_ITERATIVE);
  } else {
    // In the ideal plane the camera is an identity pinhole.
    const auto photogrammetric = camera::PhotogrammetricModel::FromArray(parameters.data());
    std::vector<cv::Point2f> ideal;
    for (const cv::Point2f& corner : corners) {
      const Eigen::Vector2d xy = photogrammetric.IdealFromPixel(corner.x, corner.y);
      ideal.emplace_back(static_cast<float>(xy.x()), static_cast<float>(xy.y()));
    }
    const cv::Matx33d identity = cv::Matx33d::eye();
    cv::solvePnP(object, ideal, identity, cv::noArray(), rvec, tvec, false, cv::SOLVEPNP_IPPE);
    cv::solvePnP(object, ideal, identity, cv::noArray(), rvec, tvec, true, cv::SOLVEPNP_ITERATIVE);
  }
  return PoseFromRodrigues(rvec, tvec);
}

}  // namespace rovdepth::calibration::internal
