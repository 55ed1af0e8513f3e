// Calibrate(): the checks before a solve, the two methods (zhang.cpp, rahman_krouglicof.cpp),
// outlier views, residuals and the Result; ToJson.

#include "calibration/calibration.h"

#include <algorithm>
#include <chrono>
#include <cmath>
#include <numbers>
#include <opencv2/calib3d.hpp>
#include <sstream>

#include "calibration/methods.h"
#include "config/rovdepth_config.h"

namespace rovdepth::calibration {
namespace {

using internal::Bundle;
using internal::CameraModel;
using internal::Observations;
using internal::Pose;
using internal::Solution;

constexpr int kMinViews = 3;
// Views whose boards are all within this angle of parallel leave the focal length undetermined
// (Zhang 1999, §3.3: parallel planes add no constraint).
constexpr double kMinOrientationSpreadDeg = 5;

std::string Number(double value, int precision = 3) {
  std::ostringstream text;
  text.precision(precision);
  text << value;
  return text.str();
}

std::string ViewName(const std::vector<View>& views, size_t index) {
  return "view " + std::to_string(index + 1) + " (" + views[index].name + ")";
}

std::optional<std::string> WhyCornersUnusable(const std::vector<View>& views, size_t index,
                                              const Board& board, cv::Size image_size,
                                              bool stereo) {
  const size_t expected = static_cast<size_t>(board.cols) * board.rows;
  for (const bool is_left : {true, false}) {
    if (!is_left && !stereo) break;
    const auto& corners = is_left ? views[index].left : views[index].right;
    const std::string where =
        ViewName(views, index) + (stereo ? (is_left ? " (left image)" : " (right image)") : "");
    if (corners.empty()) return "no corners found in " + where;
    if (corners.size() != expected) {
      return where + ": " + std::to_string(corners.size()) + " corners, expected " +
             std::to_string(expected) + " (a " + std::to_string(board.cols) + "x" +
             std::to_string(board.rows) + " board)";
    }
    for (const cv::Point2f& corner : corners) {
      if (!(corner.x >= -0.5f && corner.y >= -0.5f && corner.x <= image_size.width - 0.5f &&
            corner.y <= image_size.height - 0.5f)) {
        return where + ": a corner at (" + Number(corner.x, 6) + ", " + Number(corner.y, 6) +
               ") is outside the " + std::to_string(image_size.width) + "x" +
               std::to_string(image_size.height) + " image: expected the views' image size";
      }
    }
  }
  return std::nullopt;
}

// The largest angle between two views' board normals [deg].
double OrientationSpreadDeg(const std::vector<cv::Vec3d>& normals) {
  double spread_deg = 0;
  for (size_t i = 0; i < normals.size(); ++i) {
    for (size_t j = i + 1; j < normals.size(); ++j) {
      const double cosine = std::clamp(normals[i].dot(normals[j]), -1.0, 1.0);
      spread_deg = std::max(spread_deg, std::acos(std::abs(cosine)) * 180 / std::numbers::pi);
    }
  }
  return spread_deg;
}

std::optional<std::string> WhyDegenerate(double spread_deg) {
  if (spread_deg >= kMinOrientationSpreadDeg) return std::nullopt;
  return "degenerate poses: the board's orientation differs by at most " + Number(spread_deg, 2) +
         "° between views, expected at least " + Number(kMinOrientationSpreadDeg) +
         "°: with the boards (nearly) parallel the focal length cannot be told from the "
         "distance; tilt the board 20–45° in different directions between views";
}

// Before a solve, from an approximate pinhole without distortion: boards that are exactly
// parallel give the same normal under any pinhole (they share a vanishing line), so this catches
// them before a solver meets a singular problem. The solved poses are checked again after the
// first solve (distortion bends the normals seen here).
std::optional<std::string> WhyDegenerateBeforeSolve(
    const std::vector<std::vector<cv::Point2f>>& corners, const std::vector<cv::Point3f>& object,
    cv::Size image_size) {
  const double side = std::max(image_size.width, image_size.height);
  double f = side;
  try {
    const std::vector<std::vector<cv::Point3f>> objects(corners.size(), object);
    const cv::Matx33d k = cv::initCameraMatrix2D(objects, corners, image_size, 1.0);
    if (std::isfinite(k(0, 0)) && k(0, 0) > 0.05 * side && k(0, 0) < 50 * side) f = k(0, 0);
  } catch (const cv::Exception&) {
    // No closed form for these views: keep the guess.
  }
  const cv::Matx33d k(f, 0, 0.5 * (image_size.width - 1), 0, f, 0.5 * (image_size.height - 1), 0, 0,
                      1);
  std::vector<cv::Vec3d> normals;
  for (const auto& view : corners) {
    cv::Vec3d rvec, tvec;
    cv::solvePnP(object, view, k, cv::noArray(), rvec, tvec, false, cv::SOLVEPNP_IPPE);
    cv::Matx33d rotation;
    cv::Rodrigues(rvec, rotation);
    normals.emplace_back(rotation(0, 2), rotation(1, 2), rotation(2, 2));
  }
  return WhyDegenerate(OrientationSpreadDeg(normals));
}

std::optional<std::string> WhyDegenerateSolved(const std::vector<Pose>& poses) {
  std::vector<cv::Vec3d> normals;
  for (const Pose& pose : poses) {
    const Eigen::Vector3d normal = internal::TransformFromPose(pose).rotation().col(2);
    normals.emplace_back(normal.x(), normal.y(), normal.z());
  }
  return WhyDegenerate(OrientationSpreadDeg(normals));
}

Observations ObservationsOf(const std::vector<View>& views, const std::vector<size_t>& which,
                            const Board& board, bool stereo) {
  Observations observations;
  observations.object = board.ObjectPoints();
  for (size_t index : which) {
    observations.left.push_back(views[index].left);
    if (stereo) observations.right.push_back(views[index].right);
  }
  return observations;
}

std::variant<Solution, Refusal> Solve(const Observations& observations, cv::Size image_size,
                                      bool stereo, const Options& options, double from, double to) {
  const internal::ProgressSpan progress{&options, from, to};
  if (options.method == Method::kZhang) {
    return internal::SolveZhang(observations, image_size, stereo, progress);
  }
  return internal::SolveRahmanKrouglicof(observations, image_size, stereo, progress);
}

// The left pose of a view left out of the solve, with the solution's cameras (and pair) held.
Pose FitLeftOutView(const Solution& solution, const View& view, const Board& board) {
  Bundle one = solution.bundle;
  const std::vector<cv::Point3f> object = board.ObjectPoints();
  one.poses = {internal::InitialPose(one.model, one.left, object, view.left)};
  Observations observations{object, {view.left}, {}};
  if (one.stereo) observations.right = {view.right};
  internal::BundleSettings settings;
  settings.hold_cameras = true;
  settings.hold_right_from_left = true;
  internal::SolveBundle(one, observations, settings);
  return one.poses[0];
}

double Rms(double sum_squares, size_t points) {
  return points == 0 ? 0 : std::sqrt(sum_squares / static_cast<double>(points));
}

struct ViewErrors {
  ViewResult result;
  double left_sum = 0, right_sum = 0, ideal_sum = 0;
};

ViewErrors Evaluate(const Bundle& bundle, const View& view, const Pose& pose, const Board& board) {
  ViewErrors errors;
  errors.result.name = view.name;
  const std::vector<cv::Point3f> object = board.ObjectPoints();
  const geometry::RigidTransform left_from_world = internal::TransformFromPose(pose);
  errors.result.camera_from_world = left_from_world;
  const internal::CornerResiduals left =
      internal::ResidualsOf(bundle.model, bundle.left, left_from_world, object, view.left);
  errors.result.residuals_left = left.image;
  errors.left_sum = left.image_sum_squares;
  errors.ideal_sum = left.ideal_sum_squares;
  errors.result.rms_left_px = Rms(left.image_sum_squares, object.size());
  if (bundle.stereo) {
    const internal::CornerResiduals right = internal::ResidualsOf(
        bundle.model, bundle.right,
        internal::TransformFromPose(bundle.right_from_left) * left_from_world, object, view.right);
    errors.result.residuals_right = right.image;
    errors.right_sum = right.image_sum_squares;
    errors.ideal_sum += right.ideal_sum_squares;
    errors.result.rms_right_px = Rms(right.image_sum_squares, object.size());
  }
  return errors;
}

double CombinedRms(const ViewErrors& errors, size_t points, bool stereo) {
  return Rms(errors.left_sum + errors.right_sum, points * (stereo ? 2 : 1));
}

}  // namespace

const char* MethodName(Method method) {
  return method == Method::kZhang ? "zhang" : "rahman-krouglicof";
}

std::optional<Method> ParseMethod(const std::string& name) {
  for (Method method : {Method::kZhang, Method::kRahmanKrouglicof}) {
    if (name == MethodName(method)) return method;
  }
  return std::nullopt;
}

std::optional<std::string> Options::Check() const {
  if (!(outlier_factor > 1) || !std::isfinite(outlier_factor)) {
    return "outlier_factor = " + Number(outlier_factor) +
           ": expected > 1 (a multiple of the median view's RMS)";
  }
  return std::nullopt;
}

std::variant<Result, Refusal> Calibrate(const std::vector<View>& views, const Board& board,
                                        cv::Size image_size, bool stereo, const Options& options) {
  const auto started = std::chrono::steady_clock::now();
  if (auto why = board.Check()) return Refusal{*why};
  if (auto why = options.Check()) return Refusal{*why};
  if (image_size.width < 16 || image_size.height < 16) {
    return Refusal{"image size " + std::to_string(image_size.width) + "x" +
                   std::to_string(image_size.height) + ": expected at least 16x16 px"};
  }
  if (views.size() < static_cast<size_t>(kMinViews)) {
    return Refusal{"too few views: " + std::to_string(views.size()) + " given, expected at least " +
                   std::to_string(kMinViews) + " (10 to 20 is usual)"};
  }
  for (size_t i = 0; i < views.size(); ++i) {
    if (auto why = WhyCornersUnusable(views, i, board, image_size, stereo)) return Refusal{*why};
  }
  std::vector<size_t> used(views.size());
  for (size_t i = 0; i < views.size(); ++i) used[i] = i;
  const Observations all = ObservationsOf(views, used, board, stereo);
  if (auto why = WhyDegenerateBeforeSolve(all.left, all.object, image_size)) return Refusal{*why};
  if (stereo) {
    if (auto why = WhyDegenerateBeforeSolve(all.right, all.object, image_size)) {
      return Refusal{*why + " (right camera)"};
    }
  }

  const size_t points = board.ObjectPoints().size();
  auto solved = Solve(all, image_size, stereo, options, 0, 0.6);
  if (auto* refusal = std::get_if<Refusal>(&solved)) return *refusal;
  Solution solution = std::get<Solution>(std::move(solved));
  if (auto why = WhyDegenerateSolved(solution.bundle.poses)) return Refusal{*why};

  // Outlier views: against the median view's RMS, then solved again without them.
  std::vector<double> rms(views.size());
  for (size_t i = 0; i < views.size(); ++i) {
    rms[i] = CombinedRms(Evaluate(solution.bundle, views[i], solution.bundle.poses[i], board),
                         points, stereo);
  }
  std::vector<double> sorted = rms;
  std::nth_element(sorted.begin(), sorted.begin() + sorted.size() / 2, sorted.end());
  const double median = sorted[sorted.size() / 2];
  std::vector<bool> outlier(views.size(), false);
  std::vector<size_t> kept;
  for (size_t i = 0; i < views.size(); ++i) {
    outlier[i] = rms[i] > options.outlier_factor * median;
    if (!outlier[i]) kept.push_back(i);
  }
  const bool resolve = kept.size() < views.size() && kept.size() >= static_cast<size_t>(kMinViews);
  std::vector<Pose> poses = solution.bundle.poses;
  if (resolve) {
    if (options.progress) options.progress(0.6, "solving again without the outlier views");
    auto again =
        Solve(ObservationsOf(views, kept, board, stereo), image_size, stereo, options, 0.6, 1.0);
    if (auto* refusal = std::get_if<Refusal>(&again)) return *refusal;
    solution = std::get<Solution>(std::move(again));
    for (size_t k = 0; k < kept.size(); ++k) poses[kept[k]] = solution.bundle.poses[k];
    for (size_t i = 0; i < views.size(); ++i) {
      if (outlier[i]) poses[i] = FitLeftOutView(solution, views[i], board);
    }
  }

  Result result;
  result.method = options.method;
  result.stereo = stereo;
  result.image_size = image_size;
  result.rig.image_size = image_size;
  result.rig.left =
      internal::IntrinsicsFromParameters(solution.bundle.model, solution.bundle.left, image_size);
  if (stereo) {
    result.rig.right = internal::IntrinsicsFromParameters(solution.bundle.model,
                                                          solution.bundle.right, image_size);
    result.rig.right_from_left = internal::TransformFromPose(solution.bundle.right_from_left);
  }
  double left_sum = 0, right_sum = 0, ideal_sum = 0;
  size_t used_views = 0;
  for (size_t i = 0; i < views.size(); ++i) {
    ViewErrors errors = Evaluate(solution.bundle, views[i], poses[i], board);
    errors.result.outlier = outlier[i];
    errors.result.used = !outlier[i] || !resolve;
    if (errors.result.used) {
      left_sum += errors.left_sum;
      right_sum += errors.right_sum;
      ideal_sum += errors.ideal_sum;
      ++used_views;
    }
    result.views.push_back(std::move(errors.result));
  }
  const size_t used_points = used_views * points;
  result.rms_left_px = Rms(left_sum, used_points);
  result.rms_right_px = stereo ? Rms(right_sum, used_points) : 0;
  result.rms_px = Rms(left_sum + right_sum, used_points * (stereo ? 2 : 1));
  if (solution.bundle.model == CameraModel::kPhotogrammetric) {
    result.rms_ideal_px = Rms(ideal_sum, used_points * (stereo ? 2 : 1));
  }
  result.standard_deviations = solution.standard_deviations;
  result.seconds =
      std::chrono::duration<double>(std::chrono::steady_clock::now() - started).count();
  if (options.progress) options.progress(1.0, "done");
  return result;
}

namespace {

nlohmann::json TransformJson(const geometry::RigidTransform& transform) {
  nlohmann::json rotation = nlohmann::json::array();
  for (int r = 0; r < 3; ++r) {
    rotation.push_back(
        {transform.rotation()(r, 0), transform.rotation()(r, 1), transform.rotation()(r, 2)});
  }
  const Eigen::Vector3d& t = transform.translation_mm();
  return {{"rotation", rotation}, {"translation_mm", {t.x(), t.y(), t.z()}}};
}

nlohmann::json ResidualsJson(const std::vector<cv::Point2f>& residuals) {
  nlohmann::json out = nlohmann::json::array();
  for (const cv::Point2f& r : residuals) out.push_back({r.x, r.y});
  return out;
}

}  // namespace

nlohmann::json ToJson(const Result& result) {
  nlohmann::json out;
  out["method"] = MethodName(result.method);
  out["stereo"] = result.stereo;
  out["rms_px"] = result.rms_px;
  out["rms_left_px"] = result.rms_left_px;
  if (result.stereo) out["rms_right_px"] = result.rms_right_px;
  if (result.rms_ideal_px) out["rms_ideal_px"] = *result.rms_ideal_px;
  const nlohmann::json rig = config::RigToJson(result.rig);
  if (result.stereo) {
    out["rig"] = rig;
  } else {
    out["image_width_px"] = result.image_size.width;
    out["image_height_px"] = result.image_size.height;
    out["camera"] = rig.at("left");
  }
  nlohmann::json views = nlohmann::json::array();
  for (const ViewResult& view : result.views) {
    nlohmann::json entry = {{"file", view.name},
                            {"rms_left_px", view.rms_left_px},
                            {"used", view.used},
                            {"outlier", view.outlier},
                            {"camera_from_world", TransformJson(view.camera_from_world)},
                            {"residuals_left_px", ResidualsJson(view.residuals_left)}};
    if (result.stereo) {
      entry["rms_right_px"] = view.rms_right_px;
      entry["rms_px"] = std::sqrt(
          0.5 * (view.rms_left_px * view.rms_left_px + view.rms_right_px * view.rms_right_px));
      entry["residuals_right_px"] = ResidualsJson(view.residuals_right);
    } else {
      entry["rms_px"] = view.rms_left_px;
    }
    views.push_back(entry);
  }
  out["views"] = views;
  out["standard_deviations"] = result.standard_deviations;
  out["seconds"] = result.seconds;
  return out;
}

}  // namespace rovdepth::calibration
