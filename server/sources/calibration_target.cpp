#include "sources/calibration_target.h"

#include <algorithm>
#include <array>
#include <cassert>
#include <cmath>
#include <limits>
#include <sstream>

#include <opencv2/core/utility.hpp>
#include <opencv2/imgproc.hpp>

namespace rovdepth::sources {

namespace {

constexpr double kPi = 3.14159265358979323846;
constexpr double kDegToRad = kPi / 180;

std::string Number(double value) {
  std::ostringstream text;
  text << value;
  return text.str();
}

std::optional<std::string> OutOfRange(const char* field, double value, double lo, double hi) {
  if (value >= lo && value <= hi) return std::nullopt;
  return std::string(field) + " = " + Number(value) + ": expected " + Number(lo) + " .. " +
         Number(hi);
}

// Grey levels [DN]: the printed black and white, and a distant background behind the board.
constexpr double kBlackDn = 35, kWhiteDn = 215, kBackgroundDn = 100;

// Labels of the region a ray meets: a square of the board (margin squares included) numbered
// from 0, the background (the ray misses the board), or nothing (the pixel is beyond the lens's
// image circle).
constexpr int kBackground = -1, kNothing = -2;

struct BoardGeometry {
  int cols = 0, rows = 0;
  double square_mm = 0;
  // Squares ix in [-2, cols], iy in [-2, rows]: the checker [-1, cols - 1] x [-1, rows - 1]
  // and its one-square white margin.
  int Label(double x_mm, double y_mm) const {
    const double ix = std::floor(x_mm / square_mm), iy = std::floor(y_mm / square_mm);
    if (ix < -2 || ix > cols || iy < -2 || iy > rows) return kBackground;
    return (static_cast<int>(iy) + 2) * (cols + 3) + static_cast<int>(ix) + 2;
  }
  double Albedo(int label) const {
    const int ix = label % (cols + 3) - 2, iy = label / (cols + 3) - 2;
    const bool checker = ix >= -1 && ix <= cols - 1 && iy >= -1 && iy <= rows - 1;
    if (checker && (ix + iy) % 2 == 0) return kBlackDn;  // ix + iy is even at (-1, -1)
    return kWhiteDn;
  }
};

// Where a camera ray meets the board plane z = 0 of {W}.
struct PlaneHit {
  bool hit = false;
  double x_mm = 0, y_mm = 0;
};

struct ViewGeometry {
  Eigen::Matrix3d world_from_camera_rotation;
  Eigen::Vector3d camera_in_world_mm;
  PlaneHit Hit(double ideal_x, double ideal_y) const {
    const Eigen::Vector3d direction =
        world_from_camera_rotation * Eigen::Vector3d(ideal_x, ideal_y, 1);
    if (!(std::abs(direction.z()) > 1e-12)) return {};
    const double along = -camera_in_world_mm.z() / direction.z();
    if (!(along > 0)) return {};
    return {true, camera_in_world_mm.x() + along * direction.x(),
            camera_in_world_mm.y() + along * direction.y()};
  }
};

// A mild, smooth illumination: brighter towards one side of the board and falling off away
// from its centre, different in every view (as a lamp in a tank would light it).
struct Shading {
  double centre_x_mm = 0, centre_y_mm = 0, radius_mm = 1;
  double gradient_x = 0, gradient_y = 0;  // per radius
  double Factor(double x_mm, double y_mm) const {
    const double dx = (x_mm - centre_x_mm) / radius_mm, dy = (y_mm - centre_y_mm) / radius_mm;
    const double factor = 1 - 0.10 * (dx * dx + dy * dy) + gradient_x * dx + gradient_y * dy;
    return std::clamp(factor, 0.6, 1.15);
  }
};

}  // namespace

std::optional<std::string> CalibrationTargetOptions::Check() const {
  if (auto why = OutOfRange("cols", cols, 2, 40)) return why;
  if (auto why = OutOfRange("rows", rows, 2, 40)) return why;
  if (!(square_mm > 0 && square_mm <= 1000))
    return "square_mm = " + Number(square_mm) + ": expected > 0 and <= 1000";
  if (auto why = OutOfRange("views", views, 1, 200)) return why;
  if (auto why = OutOfRange("noise_sigma_dn", noise_sigma_dn, 0, 20)) return why;
  if (auto why = OutOfRange("samples_per_axis", samples_per_axis, 1, 16)) return why;
  if (auto why = OutOfRange("blur_sigma_px", blur_sigma_px, 0, 5)) return why;
  if (auto why = OutOfRange("margin_px", margin_px, 0, 200)) return why;
  return std::nullopt;
}

std::vector<Eigen::Vector3d> BoardCorners(const CalibrationTargetOptions& options) {
  std::vector<Eigen::Vector3d> corners;
  corners.reserve(static_cast<size_t>(options.cols) * options.rows);
  for (int row = 0; row < options.rows; ++row)
    for (int col = 0; col < options.cols; ++col)
      corners.emplace_back(col * options.square_mm, row * options.square_mm, 0);
  return corners;
}

std::optional<camera::StereoRig> WithRadialDistortionScaled(const camera::StereoRig& rig, double k1,
                                                            std::string& error) {
  camera::StereoRig scaled = rig;
  for (auto [camera, side] : {std::pair{&scaled.left, "left"}, std::pair{&scaled.right, "right"}}) {
    if (camera->photogrammetric) {
      error = std::string("the ") + side +
              " camera uses the photogrammetric model: only an OpenCV-model lens is rescaled";
      return std::nullopt;
    }
  }
  if (rig.left.k1 == 0) {
    if (k1 == 0 && rig.right.k1 == 0) return scaled;
    error = "the left camera has k1 = 0: nothing to scale k2, k3 from";
    return std::nullopt;
  }
  // One factor for both: the pair's own difference (the dive's right lens is a little weaker)
  // stays, and the left camera's k1 names the level, so --k1 at the rig's own value is the rig.
  const double factor = k1 / rig.left.k1;
  for (camera::CameraIntrinsics* camera : {&scaled.left, &scaled.right}) {
    camera->k1 *= factor;
    camera->k2 *= factor;
    camera->k3 *= factor;
  }
  scaled.left.k1 = k1;  // exactly, not through the factor's rounding
  return scaled;
}

CalibrationTargetRenderer::CalibrationTargetRenderer(const camera::StereoRig& rig,
                                                     const CalibrationTargetOptions& options)
    : rig_(rig), options_(options) {
  assert(!options.Check());
  assert(rig.image_size.width > 0 && rig.image_size.height > 0);
  left_grid_ = ComputeRayGrid(rig_.left);
  right_grid_ = ComputeRayGrid(rig_.right);
}

CalibrationTargetRenderer::RayGrid CalibrationTargetRenderer::ComputeRayGrid(
    const camera::CameraIntrinsics& camera) const {
  const cv::Size size = rig_.image_size;
  RayGrid grid;
  grid.ideal.create(size.height + 1, size.width + 1, CV_64FC2);
  const double nan = std::numeric_limits<double>::quiet_NaN();
  cv::parallel_for_(cv::Range(0, size.height + 1), [&](const cv::Range& rows) {
    for (int row = rows.start; row < rows.end; ++row) {
      auto* out = grid.ideal.ptr<cv::Vec2d>(row);
      std::optional<Eigen::Vector2d> previous;
      for (int col = 0; col <= size.width; ++col) {
        const auto ideal = camera.IdealFromPixel(col - 0.5, row - 0.5, previous);
        out[col] = ideal ? cv::Vec2d(ideal->x(), ideal->y()) : cv::Vec2d(nan, nan);
        previous = ideal;
      }
    }
  });
  return grid;
}

std::vector<cv::Point2d> CalibrationTargetRenderer::ProjectCorners(
    const geometry::RigidTransform& camera_from_world, bool right) const {
  const geometry::RigidTransform transform =
      right ? rig_.right_from_left * camera_from_world : camera_from_world;
  const camera::CameraIntrinsics& camera = right ? rig_.right : rig_.left;
  std::vector<cv::Point2d> pixels;
  for (const Eigen::Vector3d& corner : BoardCorners(options_))
    pixels.push_back(camera.Project(transform * corner));
  return pixels;
}

bool CalibrationTargetRenderer::CornersFit(
    const geometry::RigidTransform& camera_from_world) const {
  const double margin = options_.margin_px;
  const cv::Size size = rig_.image_size;
  for (const bool right : {false, true}) {
    const geometry::RigidTransform transform =
        right ? rig_.right_from_left * camera_from_world : camera_from_world;
    const camera::CameraIntrinsics& camera = right ? rig_.right : rig_.left;
    // The whole board with its margin in front of the camera, seen from its printed side.
    const double extent_x = (options_.cols + 1) * options_.square_mm;
    const double extent_y = (options_.rows + 1) * options_.square_mm;
    for (const double x : {-2 * options_.square_mm, extent_x})
      for (const double y : {-2 * options_.square_mm, extent_y})
        if (!((transform * Eigen::Vector3d(x, y, 0)).z() > 50)) return false;
    const Eigen::Vector3d normal_in_camera = transform.rotation().col(2);
    const Eigen::Vector3d board_origin = transform.translation_mm();
    if (!(normal_in_camera.dot(board_origin) > 0)) return false;
    // The white margin's outer edge inside the image too: a detector needs the margin around
    // the squares.
    constexpr int kEdgeSamples = 12;
    for (int i = 0; i <= kEdgeSamples; ++i) {
      const double f = static_cast<double>(i) / kEdgeSamples;
      const double x = -2 * options_.square_mm + f * (extent_x + 2 * options_.square_mm);
      const double y = -2 * options_.square_mm + f * (extent_y + 2 * options_.square_mm);
      for (const Eigen::Vector3d& edge :
           {Eigen::Vector3d(x, -2 * options_.square_mm, 0), Eigen::Vector3d(x, extent_y, 0),
            Eigen::Vector3d(-2 * options_.square_mm, y, 0), Eigen::Vector3d(extent_x, y, 0)}) {
        const cv::Point2d pixel = camera.Project(transform * edge);
        if (!(pixel.x >= 1 && pixel.y >= 1 && pixel.x <= size.width - 2 &&
              pixel.y <= size.height - 2))
          return false;
      }
    }
    for (const Eigen::Vector3d& corner : BoardCorners(options_)) {
      const Eigen::Vector3d point = transform * corner;
      const cv::Point2d pixel = camera.Project(point);
      if (!(pixel.x >= margin && pixel.y >= margin && pixel.x <= size.width - 1 - margin &&
            pixel.y <= size.height - 1 - margin))
        return false;
      // Inside the lens's image circle: the pixel's ray is the point's (no fold of the model).
      const auto ideal = camera.IdealFromPixel(pixel.x, pixel.y);
      if (!ideal || (*ideal - point.head<2>() / point.z()).norm() > 1e-6) return false;
    }
  }
  return true;
}

std::optional<std::vector<geometry::RigidTransform>> CalibrationTargetRenderer::ChoosePoses(
    std::string& error) const {
  // Where the board's centre is aimed, as fractions of the image: centre, corners, edges.
  static constexpr std::array<std::array<double, 2>, 9> kAims = {{{0.5, 0.5},
                                                                  {0.2, 0.2},
                                                                  {0.8, 0.8},
                                                                  {0.8, 0.2},
                                                                  {0.2, 0.8},
                                                                  {0.5, 0.2},
                                                                  {0.5, 0.8},
                                                                  {0.2, 0.5},
                                                                  {0.8, 0.5}}};
  constexpr int kTriesPerAim = 60;
  const cv::Size size = rig_.image_size;
  const double square = options_.square_mm;
  const Eigen::Vector3d centre_in_world((options_.cols - 1) * square / 2,
                                        (options_.rows - 1) * square / 2, 0);
  const double board_width_mm = (options_.cols + 1) * square;
  cv::RNG rng(options_.seed * 0x9E3779B97F4A7C15ull + 1);
  std::vector<geometry::RigidTransform> poses;
  for (int view = 0; view < options_.views; ++view) {
    const auto& aim = kAims[view % kAims.size()];
    bool found = false;
    // Tries at the aim, then nearer the image centre: a strong lens's corners may be beyond reach.
    for (double pull = 1.0; pull >= 0 && !found; pull -= 0.25) {
      const double aim_u = (0.5 + (aim[0] - 0.5) * pull) * (size.width - 1);
      const double aim_v = (0.5 + (aim[1] - 0.5) * pull) * (size.height - 1);
      const auto aim_ray = rig_.left.IdealFromPixel(aim_u, aim_v);
      if (!aim_ray) continue;
      for (int attempt = 0; attempt < kTriesPerAim && !found; ++attempt) {
        // Later attempts shrink the board in the image and soften the tilt.
        const double ease = 1.0 - 0.5 * attempt / kTriesPerAim;
        const double span = rng.uniform(0.35, 0.60) * ease;  // of the image width
        const double depth_mm = rig_.left.fx_px * board_width_mm / (span * size.width);
        // A tilt of 12 .. 35 deg about a random axis in the board's plane, and a turn in it.
        const double tilt_rad = rng.uniform(12.0, 35.0) * ease * kDegToRad;
        const double tilt_axis_rad = rng.uniform(0.0, 2 * kPi);
        const double turn_rad = rng.uniform(-20.0, 20.0) * kDegToRad;
        const Eigen::Vector3d centre_in_camera =
            depth_mm * Eigen::Vector3d(aim_ray->x(), aim_ray->y(), 1);
        const geometry::RigidTransform camera_from_world =
            geometry::RigidTransform::Translation(centre_in_camera) *
            geometry::RigidTransform::Rotation(
                Eigen::Vector3d(std::cos(tilt_axis_rad), std::sin(tilt_axis_rad), 0), tilt_rad) *
            geometry::RigidTransform::RotationZ(turn_rad) *
            geometry::RigidTransform::Translation(-centre_in_world);
        if (CornersFit(camera_from_world)) {
          poses.push_back(camera_from_world);
          found = true;
        }
      }
    }
    if (!found) {
      error = "no pose of the " + std::to_string(options_.cols) + "x" +
              std::to_string(options_.rows) + " board (" + Number(square) +
              " mm squares) keeps every inner corner inside both " + std::to_string(size.width) +
              "x" + std::to_string(size.height) + " images by " + Number(options_.margin_px) +
              " px (view " + std::to_string(view + 1) + "): expected a board the rig can see whole";
      return std::nullopt;
    }
  }
  return poses;
}

cv::Mat CalibrationTargetRenderer::RenderCamera(const camera::CameraIntrinsics& camera,
                                                const RayGrid& grid,
                                                const geometry::RigidTransform& camera_from_world,
                                                uint64_t noise_seed) const {
  const cv::Size size = rig_.image_size;
  const BoardGeometry board{options_.cols, options_.rows, options_.square_mm};
  const geometry::RigidTransform world_from_camera = camera_from_world.inverse();
  const ViewGeometry view{world_from_camera.rotation(), world_from_camera.translation_mm()};
  cv::RNG shading_rng(noise_seed * 31 + 17);
  const double square = options_.square_mm;
  const Shading shading{(options_.cols - 1) * square / 2, (options_.rows - 1) * square / 2,
                        (options_.cols + 3) * square / 2, shading_rng.uniform(-0.08, 0.08),
                        shading_rng.uniform(-0.08, 0.08)};
  // The background: a smooth gradient over the viewing directions, so it has no edges.
  const auto shade = [&](int label, double x_mm, double y_mm, double ideal_x, double ideal_y) {
    if (label == kNothing) return 0.0;
    if (label == kBackground)
      return kBackgroundDn * (1 + 0.12 * std::tanh(ideal_y - 0.3 * ideal_x));
    return board.Albedo(label) * shading.Factor(x_mm, y_mm);
  };

  // The region every pixel corner sees, and where.
  cv::Mat labels(size.height + 1, size.width + 1, CV_32SC1);
  cv::Mat hits(size.height + 1, size.width + 1, CV_64FC2);
  cv::parallel_for_(cv::Range(0, size.height + 1), [&](const cv::Range& rows) {
    for (int row = rows.start; row < rows.end; ++row) {
      const auto* ideal = grid.ideal.ptr<cv::Vec2d>(row);
      auto* label = labels.ptr<int>(row);
      auto* hit = hits.ptr<cv::Vec2d>(row);
      for (int col = 0; col <= size.width; ++col) {
        const PlaneHit plane =
            std::isnan(ideal[col][0]) ? PlaneHit{} : view.Hit(ideal[col][0], ideal[col][1]);
        label[col] = std::isnan(ideal[col][0]) ? kNothing
                     : plane.hit               ? board.Label(plane.x_mm, plane.y_mm)
                                               : kBackground;
        hit[col] = cv::Vec2d(plane.x_mm, plane.y_mm);
      }
    }
  });

  cv::Mat image(size, CV_32FC1);
  const int samples = options_.samples_per_axis;
  cv::parallel_for_(cv::Range(0, size.height), [&](const cv::Range& rows) {
    for (int v = rows.start; v < rows.end; ++v) {
      const int* label_top = labels.ptr<int>(v);
      const int* label_bottom = labels.ptr<int>(v + 1);
      const auto* hit_top = hits.ptr<cv::Vec2d>(v);
      const auto* hit_bottom = hits.ptr<cv::Vec2d>(v + 1);
      const auto* ideal_top = grid.ideal.ptr<cv::Vec2d>(v);
      const auto* ideal_bottom = grid.ideal.ptr<cv::Vec2d>(v + 1);
      float* out = image.ptr<float>(v);
      for (int u = 0; u < size.width; ++u) {
        const int label = label_top[u];
        if (label != kNothing && label == label_top[u + 1] && label == label_bottom[u] &&
            label == label_bottom[u + 1]) {
          const cv::Vec2d centre =
              (hit_top[u] + hit_top[u + 1] + hit_bottom[u] + hit_bottom[u + 1]) * 0.25;
          const cv::Vec2d ray =
              (ideal_top[u] + ideal_top[u + 1] + ideal_bottom[u] + ideal_bottom[u + 1]) * 0.25;
          out[u] = static_cast<float>(shade(label, centre[0], centre[1], ray[0], ray[1]));
          continue;
        }
        // An edge (or the image circle's rim) crosses the pixel: integrate exact sub-pixel rays.
        const bool corners_valid =
            !std::isnan(ideal_top[u][0]) && !std::isnan(ideal_top[u + 1][0]) &&
            !std::isnan(ideal_bottom[u][0]) && !std::isnan(ideal_bottom[u + 1][0]);
        double sum = 0;
        for (int sy = 0; sy < samples; ++sy) {
          const double fy = (sy + 0.5) / samples;
          for (int sx = 0; sx < samples; ++sx) {
            const double fx = (sx + 0.5) / samples;
            std::optional<Eigen::Vector2d> guess;
            if (corners_valid) {
              const cv::Vec2d top = ideal_top[u] * (1 - fx) + ideal_top[u + 1] * fx;
              const cv::Vec2d bottom = ideal_bottom[u] * (1 - fx) + ideal_bottom[u + 1] * fx;
              const cv::Vec2d blend = top * (1 - fy) + bottom * fy;
              guess = Eigen::Vector2d(blend[0], blend[1]);
            }
            const auto ideal = camera.IdealFromPixel(u - 0.5 + fx, v - 0.5 + fy, guess);
            if (!ideal) continue;  // beyond the image circle: black
            const PlaneHit plane = view.Hit(ideal->x(), ideal->y());
            const int sample_label = plane.hit ? board.Label(plane.x_mm, plane.y_mm) : kBackground;
            sum += shade(sample_label, plane.x_mm, plane.y_mm, ideal->x(), ideal->y());
          }
        }
        out[u] = static_cast<float>(sum / (samples * samples));
      }
    }
  });

  // The lens's blur (a Gaussian point spread, symmetric, so it moves no corner).
  if (options_.blur_sigma_px > 0)
    cv::GaussianBlur(image, image, cv::Size(0, 0), options_.blur_sigma_px, options_.blur_sigma_px,
                     cv::BORDER_REPLICATE);
  if (options_.noise_sigma_dn > 0) {
    cv::Mat noise(size, CV_32FC1);
    cv::RNG noise_rng(noise_seed);
    noise_rng.fill(noise, cv::RNG::NORMAL, 0.0, options_.noise_sigma_dn);
    image += noise;
  }
  cv::Mat grey;
  image.convertTo(grey, CV_8UC1);  // rounds and saturates
  return grey;
}

CalibrationView CalibrationTargetRenderer::Render(const geometry::RigidTransform& camera_from_world,
                                                  uint64_t noise_seed) const {
  CalibrationView view;
  view.camera_from_world = camera_from_world;
  view.left = RenderCamera(rig_.left, left_grid_, camera_from_world, noise_seed * 2);
  view.right = RenderCamera(rig_.right, right_grid_, rig_.right_from_left * camera_from_world,
                            noise_seed * 2 + 1);
  return view;
}

std::optional<std::vector<CalibrationView>> CalibrationTargetRenderer::RenderViews(
    std::string& error, const CalibrationRenderProgress& progress) const {
  const auto poses = ChoosePoses(error);
  if (!poses) return std::nullopt;
  std::vector<CalibrationView> views;
  for (size_t i = 0; i < poses->size(); ++i) {
    views.push_back(Render((*poses)[i], options_.seed * 1000003 + i));
    if (progress) progress(static_cast<int>(i + 1), static_cast<int>(poses->size()));
  }
  return views;
}

}  // namespace rovdepth::sources
