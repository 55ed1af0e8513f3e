#include "sources/synthetic_dive.h"

#include <Eigen/Dense>
#include <algorithm>
#include <atomic>
#include <cassert>
#include <cmath>
#include <memory>
#include <thread>

namespace rovdepth::sources {
namespace {

using Eigen::Matrix2d;
using Eigen::Matrix3d;
using Eigen::Vector2d;
using Eigen::Vector3d;

// Water and light, per metre of path and in linear RGB (the images are BGR). Red dies first:
// the attenuation coefficients are roughly those of coastal water (Jerlov type 1-3).
const Vector3d kAttenuationPerMm = Vector3d(0.55, 0.11, 0.075) / 1000;
const Vector3d kVeilingLight(0.012, 0.15, 0.19);  // backscatter colour at infinite range
// Daylight from above, already filtered by the water column: a wreck site in shallow water,
// so that surfaces beyond the lamps' reach still show their texture.
const Vector3d kAmbientLight(0.025, 0.12, 0.14);
// Two lamps on the vehicle either side of the rig, in {C} [mm], and their irradiance at 1 m.
const std::array<Vector3d, 2> kLampsInCamera = {Vector3d(-250, -180, 0), Vector3d(350, -180, 0)};
constexpr double kLampIrradianceAt1m = 0.6;
constexpr double kMaxLampGain = 4;  // 1/d^2 falloff capped (the lamps have a finite size)

// Marine snow lives in this box of {C} [mm].
const Vector3d kSnowBoxMin(-2600, -1900, 150), kSnowBoxSize(5200, 3800, 2850);

constexpr int kRowsPerJob = 8;
constexpr size_t kNoiseTableSlackBytes = size_t{1} << 20;

double Sqr(double x) { return x * x; }

// The image circle of a photogrammetric camera, in measured coordinates divided by c: where the
// radial correction ρ(1 + K1ρ² + K2ρ⁴ + K3ρ⁶) stops increasing (derivative 0.05, as
// MonotoneRadius below for OpenCV's model). Capped at 3. Its ideal radius is the camera's
// MonotoneRadius.
double MeasuredRadiusLimit(const camera::PhotogrammetricModel& m) {
  double rho = 0;
  for (; rho < 3.0; rho += 1e-3) {
    const double rho2 = rho * rho;
    if (1 + rho2 * (3 * m.k1 + rho2 * (5 * m.k2 + rho2 * 7 * m.k3)) <= 0.05) break;
  }
  return rho;
}

double IdealRadiusLimit(const camera::PhotogrammetricModel& m) {
  const double rho = MeasuredRadiusLimit(m), rho2 = rho * rho;
  return rho * (1 + rho2 * (m.k1 + rho2 * (m.k2 + rho2 * m.k3)));
}

// Normalised ideal coordinates seen by pixel (u, v) under a photogrammetric camera, in closed
// form, and d ideal / d pixel. False beyond its image circle (there the model folds over).
bool PhotogrammetricRay(const camera::PhotogrammetricModel& m, double measured_radius_limit,
                        double u, double v, Vector2d& xy, Matrix2d& xy_from_pixel) {
  const double x = (u - m.x0_px) / m.principal_distance_px;
  const double y = (v - m.y0_px) / m.principal_distance_px;
  if (x * x + y * y >= measured_radius_limit * measured_radius_limit) return false;
  xy = m.IdealFromPixel(u, v, xy_from_pixel);
  return xy_from_pixel.determinant() > 0;
}

// The radius of the lens model's image circle in normalised undistorted coordinates: where
// r * radial(r^2) stops increasing (a strongly distorting polynomial folds back beyond it;
// pixels there see nothing). Capped at 3 (72 deg off axis). A photogrammetric camera's from its
// own model.
double MonotoneRadius(const camera::CameraIntrinsics& c) {
  if (c.photogrammetric) return IdealRadiusLimit(*c.photogrammetric);
  double r = 0;
  for (; r < 3.0; r += 1e-3) {
    const double r2 = r * r;
    const double derivative = 1 + 3 * c.k1 * r2 + 5 * c.k2 * r2 * r2 + 7 * c.k3 * r2 * r2 * r2;
    if (derivative <= 0.05) break;
  }
  return r;
}

// Brown–Conrady distortion of CameraIntrinsics::Project, in normalised coordinates, and its
// Jacobian.
Vector2d Distort(const camera::CameraIntrinsics& c, const Vector2d& xy, Matrix2d* jacobian) {
  const double x = xy.x(), y = xy.y();
  const double r2 = x * x + y * y;
  const double radial = 1 + r2 * (c.k1 + r2 * (c.k2 + r2 * c.k3));
  const double d_radial = c.k1 + r2 * (2 * c.k2 + 3 * r2 * c.k3);  // d radial / d r2
  const double xd = x * radial + 2 * c.p1 * x * y + c.p2 * (r2 + 2 * x * x);
  const double yd = y * radial + c.p1 * (r2 + 2 * y * y) + 2 * c.p2 * x * y;
  if (jacobian != nullptr) {
    const double cross = 2 * x * y * d_radial + 2 * c.p1 * x + 2 * c.p2 * y;
    *jacobian << radial + 2 * x * x * d_radial + 2 * c.p1 * y + 6 * c.p2 * x, cross, cross,
        radial + 2 * y * y * d_radial + 6 * c.p1 * y + 2 * c.p2 * x;
  }
  return {xd, yd};
}

// Normalised undistorted coordinates seen by distorted pixel (u, v): Newton on the forward model
// from `xy` (a guess, e.g. the neighbouring pixel's answer). False beyond the image circle.
bool Undistort(const camera::CameraIntrinsics& c, double monotone_radius, double u, double v,
               Vector2d& xy, Matrix2d& distortion_jacobian) {
  const double yd = (v - c.cy_px) / c.fy_px;
  const Vector2d target((u - c.cx_px) / c.fx_px - c.skew * yd, yd);
  for (int i = 0; i < 30; ++i) {
    const Vector2d residual = Distort(c, xy, &distortion_jacobian) - target;
    if (residual.squaredNorm() < 1e-26) break;
    const double det = distortion_jacobian.determinant();
    if (!(std::abs(det) > 1e-9)) return false;
    Vector2d step = distortion_jacobian.inverse() * residual;
    const double step_norm = step.norm();
    if (step_norm > 0.25) step *= 0.25 / step_norm;  // damped: stay on the monotone branch
    xy -= step;
    if (!xy.allFinite() || xy.norm() > monotone_radius) return false;
  }
  const Vector2d residual = Distort(c, xy, &distortion_jacobian) - target;
  return residual.norm() < 1e-11 && distortion_jacobian.determinant() > 0 &&
         xy.norm() < monotone_radius;
}

// Linear radiance -> 8-bit display value through an sRGB-like gamma of 1/2.2, so the dark
// blue-green water keeps detail in 8 bits. A table: pow() per channel and pixel would cost more
// than the shading itself.
class DisplayGamma {
 public:
  DisplayGamma() {
    for (int i = 0; i < kEntries; ++i) {
      table_[i] = static_cast<uint8_t>(std::lround(255 * std::pow(i / (kEntries - 1.0), 1 / 2.2)));
    }
  }
  uint8_t operator()(double linear) const {
    const double index = std::clamp(linear, 0.0, 1.0) * (kEntries - 1);
    return table_[static_cast<size_t>(index + 0.5)];
  }

 private:
  static constexpr int kEntries = 65536;  // steps below 0.3 DN even in the darkest shades
  std::array<uint8_t, kEntries> table_;
};

}  // namespace

struct SyntheticDive::ViewGeometry {
  const camera::CameraIntrinsics* intrinsics = nullptr;
  double monotone_radius = 0;
  double measured_radius_limit = 0;              // a photogrammetric camera's (MeasuredRadiusLimit)
  Vector3d origin_in_camera = Vector3d::Zero();  // this camera's centre in {C}
  Matrix3d camera_from_view = Matrix3d::Identity();  // rotation: view frame -> {C}
  const DisplayGamma* gamma = nullptr;
};

SyntheticDive::SyntheticDive(const camera::StereoRig& rig, const SyntheticDiveOptions& options,
                             const DiveWorkspace& workspace, const RenderProgress& progress)
    : rig_(rig),
      options_(options),
      scene_(workspace, options.approach_clearance_mm, options.max_range_mm, options.seed),
      random_(options.seed * 0x9E3779B97F4A7C15ull + 1),
      fps_(options.fps),
      marine_snow_(options.marine_snow),
      worker_random_(options.seed * 0x9E3779B97F4A7C15ull + 2) {
  assert(!options.Check());
  assert(rig.image_size.width > 0 && rig.image_size.height > 0);
  assert(rig.left.fx_px > 0 && rig.left.fy_px > 0 && rig.right.fx_px > 0 && rig.right.fy_px > 0);
  const auto render_start = std::chrono::steady_clock::now();
  left_monotone_radius_ = MonotoneRadius(rig_.left);
  right_monotone_radius_ = MonotoneRadius(rig_.right);
  Render(options_.haze, options_.render_threads, clean_left_, clean_right_, depth_left_,
         depth_right_, progress, nullptr);
  render_seconds_ =
      std::chrono::duration<double>(std::chrono::steady_clock::now() - render_start).count();

  // Noise table: one draw of quantised N(0, sigma) values, offset randomly per image and frame.
  image_bytes_ = clean_left_.total() * clean_left_.elemSize();
  const auto noise_start = std::chrono::steady_clock::now();
  noise_table_ = NoiseTable(options_.noise_sigma_dn);
  noise_table_seconds_ =
      std::chrono::duration<double>(std::chrono::steady_clock::now() - noise_start).count();

  up_in_camera_ = workspace.up_in_camera;
  if (options_.marine_snow) specks_ = MakeSpecks(random_);
  haze_ = options_.haze;
  worker_haze_ = options_.haze;
  worker_noise_sigma_dn_ = options_.noise_sigma_dn;
  worker_has_specks_ = options_.marine_snow;
  requested_ = {options_.fps, options_.noise_sigma_dn, options_.haze, options_.marine_snow};
  worker_ = std::thread([this] { WorkerLoop(); });
  start_time_ = std::chrono::steady_clock::now();
}

SyntheticDive::~SyntheticDive() {
  {
    std::lock_guard lock(controls_mutex_);
    stop_worker_ = true;
  }
  work_wanted_.notify_all();
  worker_.join();
}

bool SyntheticDive::Render(double haze, int threads, cv::Mat& left, cv::Mat& right,
                           cv::Mat& depth_left, cv::Mat& depth_right,
                           const RenderProgress& progress, const std::atomic<bool>* cancel) const {
  const cv::Size size = rig_.image_size;
  left.create(size, CV_8UC3);
  right.create(size, CV_8UC3);
  depth_left.create(size, CV_32FC1);
  depth_right.create(size, CV_32FC1);

  const auto gamma = std::make_unique<DisplayGamma>();
  ViewGeometry left_view;
  left_view.gamma = gamma.get();
  left_view.intrinsics = &rig_.left;
  left_view.monotone_radius = left_monotone_radius_;
  if (rig_.left.photogrammetric) {
    left_view.measured_radius_limit = MeasuredRadiusLimit(*rig_.left.photogrammetric);
  }
  ViewGeometry right_view;
  right_view.gamma = gamma.get();
  right_view.intrinsics = &rig_.right;
  right_view.monotone_radius = right_monotone_radius_;
  if (rig_.right.photogrammetric) {
    right_view.measured_radius_limit = MeasuredRadiusLimit(*rig_.right.photogrammetric);
  }
  const geometry::RigidTransform left_from_right = rig_.right_from_left.inverse();
  right_view.origin_in_camera = left_from_right.translation_mm();
  right_view.camera_from_view = left_from_right.rotation();

  // Rows of both views are handed out in small jobs, so the threads finish together.
  const int jobs_per_view = (size.height + kRowsPerJob - 1) / kRowsPerJob;
  const int total_jobs = 2 * jobs_per_view;
  std::atomic<int> next_job{0}, jobs_done{0};
  auto worker = [&] {
    for (int job = next_job++; job < total_jobs; job = next_job++) {
      if (cancel != nullptr && cancel->load()) return;
      const bool is_right = job >= jobs_per_view;
      const int first_row = (job % jobs_per_view) * kRowsPerJob;
      const int end_row = std::min(size.height, first_row + kRowsPerJob);
      RenderRows(is_right ? right_view : left_view, haze, first_row, end_row,
                 is_right ? right : left, is_right ? depth_right : depth_left);
      ++jobs_done;
    }
  };
  std::vector<std::thread> pool;
  for (int i = 1; i < threads; ++i) pool.emplace_back(worker);
  if (progress) {
    pool.emplace_back(worker);
    while (jobs_done.load() < total_jobs) {
      progress(static_cast<double>(jobs_done.load()) / total_jobs);
      std::this_thread::sleep_for(std::chrono::milliseconds(50));
    }
  } else {
    worker();  // the calling thread is one of the threads
  }
  for (std::thread& thread : pool) thread.join();
  if (progress) progress(1.0);
  return jobs_done.load() == total_jobs;
}

std::vector<int8_t> SyntheticDive::NoiseTable(double sigma_dn) const {
  std::vector<int8_t> table;
  if (sigma_dn > 0) {
    table.resize(image_bytes_ + kNoiseTableSlackBytes);
    cv::Mat values(1, static_cast<int>(table.size()), CV_8SC1, table.data());
    cv::RNG rng(options_.seed * 2654435761ull + 7);
    rng.fill(values, cv::RNG::NORMAL, 0.0, sigma_dn);
  }
  return table;
}

std::vector<SyntheticDive::Speck> SyntheticDive::MakeSpecks(std::mt19937_64& random) const {
  std::vector<Speck> specks;
  std::uniform_real_distribution<double> unit(0.0, 1.0);
  const Vector3d down = -up_in_camera_;
  for (int i = 0; i < options_.marine_snow_specks; ++i) {
    Speck speck;
    speck.start_in_camera_mm =
        kSnowBoxMin + Vector3d(unit(random), unit(random), unit(random)).cwiseProduct(kSnowBoxSize);
    // Sinking 8..20 mm/s, drifting with the current up to 12 mm/s.
    speck.velocity_mm_per_s = (8 + 12 * unit(random)) * down +
                              Vector3d(24 * unit(random) - 12, 0, 24 * unit(random) - 12);
    speck.radius_mm = 0.5 + 1.5 * unit(random);
    speck.brightness = 0.35 + 0.65 * unit(random);
    specks.push_back(speck);
  }
  return specks;
}

SyntheticDiveControls SyntheticDive::controls() const {
  std::lock_guard lock(controls_mutex_);
  return requested_;
}

uint64_t SyntheticDive::SetControls(const SyntheticDiveControls& controls) {
  std::lock_guard lock(controls_mutex_);
  const SyntheticDiveControls previous = std::exchange(requested_, controls);
  fps_ = controls.fps;
  // The frame Grab may be making now has sequence_; the one after reads fps_ (stored above).
  const uint64_t next_frame = sequence_.load() + 1;
  const bool needs_render = controls.haze != previous.haze;
  const bool needs_noise = controls.noise_sigma_dn != previous.noise_sigma_dn;
  const bool needs_specks = controls.marine_snow && !previous.marine_snow;
  // Drawn only while specks exist: switched on, the snow shows once the worker has made them.
  marine_snow_ = controls.marine_snow;
  if (!needs_render && !needs_noise && !needs_specks) return next_frame;
  // Twice the measured cost (the worker renders on one thread, on a machine that is busy
  // matching), plus 0.2 s for scheduling; at the new frame rate.
  double work_s = 0.2;
  if (needs_render) work_s += 2 * render_seconds_ * options_.render_threads;
  if (needs_noise) work_s += 2 * noise_table_seconds_;
  const uint64_t frames_ahead = static_cast<uint64_t>(std::ceil(work_s * controls.fps));
  ++requested_generation_;
  hold_from_sequence_ = next_frame + frames_ahead;
  work_wanted_.notify_one();
  return hold_from_sequence_;
}

void SyntheticDive::WorkerLoop() {
  std::unique_lock lock(controls_mutex_);
  uint64_t built_generation = 0;
  while (true) {
    work_wanted_.wait(lock,
                      [&] { return stop_worker_ || requested_generation_ > built_generation; });
    if (stop_worker_) return;
    const SyntheticDiveControls wanted = requested_;
    const uint64_t generation = requested_generation_;
    lock.unlock();
    auto look = std::make_unique<Look>();
    look->generation = generation;
    look->haze = wanted.haze;
    if (wanted.haze != worker_haze_) {
      cv::Mat depth_left, depth_right;  // the geometry is unchanged
      if (!Render(wanted.haze, 1, look->clean_left, look->clean_right, depth_left, depth_right, {},
                  &stop_worker_))
        return;
      look->has_render = true;
      worker_haze_ = wanted.haze;
    }
    if (wanted.noise_sigma_dn != worker_noise_sigma_dn_) {
      look->noise_table = NoiseTable(wanted.noise_sigma_dn);
      look->has_noise_table = true;
      worker_noise_sigma_dn_ = wanted.noise_sigma_dn;
    }
    if (wanted.marine_snow && !worker_has_specks_) {
      look->specks = MakeSpecks(worker_random_);
      look->has_specks = true;
      worker_has_specks_ = true;
    }
    lock.lock();
    // A look Grab has not taken yet may hold a render or table this one does not repeat.
    if (finished_look_) {
      if (!look->has_render && finished_look_->has_render) {
        look->clean_left = std::move(finished_look_->clean_left);
        look->clean_right = std::move(finished_look_->clean_right);
        look->has_render = true;
      }
      if (!look->has_noise_table && finished_look_->has_noise_table) {
        look->noise_table = std::move(finished_look_->noise_table);
        look->has_noise_table = true;
      }
      if (!look->has_specks && finished_look_->has_specks) {
        look->specks = std::move(finished_look_->specks);
        look->has_specks = true;
      }
    }
    finished_look_ = std::move(look);
    built_generation = generation;
  }
}

bool SyntheticDive::TakeLookOrHold() {
  std::unique_ptr<Look> look;
  bool hold;
  {
    std::lock_guard lock(controls_mutex_);
    look = std::move(finished_look_);
    const uint64_t generation = look ? look->generation : applied_generation_;
    hold = generation < requested_generation_ && sequence_.load() >= hold_from_sequence_;
  }
  if (look) {
    if (look->has_render) {
      std::swap(clean_left_, look->clean_left);
      std::swap(clean_right_, look->clean_right);
    }
    if (look->has_noise_table) std::swap(noise_table_, look->noise_table);
    if (look->has_specks) std::swap(specks_, look->specks);
    haze_ = look->haze;
    applied_generation_ = look->generation;
  }
  return hold;  // `look` (the old buffers) is freed here, between frames
}

double SyntheticDive::RayDistance(const Vector3d& origin_in_camera,
                                  const Vector3d& unit_direction_in_camera) const {
  return scene_.Intersect(origin_in_camera, unit_direction_in_camera).distance_mm;
}

void SyntheticDive::RenderRows(const ViewGeometry& view, double haze, int first_row, int end_row,
                               cv::Mat& image, cv::Mat& depth) const {
  const camera::CameraIntrinsics& c = *view.intrinsics;
  const int width = image.cols;
  const int samples = options_.texture_samples_per_axis;
  const Vector3d& origin = view.origin_in_camera;
  const Vector3d up = scene_.seabed_normal();
  // Water optics from the turbidity setting.
  const Vector3d attenuation = kAttenuationPerMm * (0.6 + 0.8 * haze);
  const double backscatter_per_mm = (0.10 + 0.60 * haze) / 1000;
  const double half_diagonal_sq = 0.25 * (Sqr(image.cols) + Sqr(image.rows));
  // Pixel -> distorted normalised coordinates is affine: d(xd, yd) / d(u, v).
  Matrix2d pixel_to_distorted;
  pixel_to_distorted << 1 / c.fx_px, -c.skew / c.fy_px, 0, 1 / c.fy_px;
  const DisplayGamma& gamma = *view.gamma;

  for (int v = first_row; v < end_row; ++v) {
    auto* pixel = image.ptr<cv::Vec3b>(v);
    auto* z = depth.ptr<float>(v);
    Vector2d xy((0 - c.cx_px) / c.fx_px, (v - c.cy_px) / c.fy_px);  // warm start, row by row
    bool have_guess = false;
    for (int u = 0; u < width; ++u) {
      // The lens under the model in force: OpenCV's by Newton (jacobian = d distorted / d
      // ideal), the photogrammetric one in closed form (jacobian = d ideal / d pixel).
      Matrix2d jacobian;
      if (!have_guess) xy = Vector2d((u - c.cx_px) / c.fx_px, (v - c.cy_px) / c.fy_px);
      const bool seen = c.photogrammetric
                            ? PhotogrammetricRay(*c.photogrammetric, view.measured_radius_limit, u,
                                                 v, xy, jacobian)
                            : Undistort(c, view.monotone_radius, u, v, xy, jacobian);
      if (!seen) {
        pixel[u] = cv::Vec3b(0, 0, 0);  // outside the lens's image circle
        z[u] = 0;
        have_guess = false;
        continue;
      }
      have_guess = true;
      const Vector3d ray_in_view(xy.x(), xy.y(), 1);
      const double ray_norm = ray_in_view.norm();
      const Vector3d direction = view.camera_from_view * (ray_in_view / ray_norm);
      const SurfaceHit hit = scene_.Intersect(origin, direction);
      const double vignette =
          1 - options_.vignetting * (Sqr(u - c.cx_px) + Sqr(v - c.cy_px)) / half_diagonal_sq;
      Vector3d radiance;
      if (!hit.hit()) {
        z[u] = 0;
        // Open water: the veiling light, brighter looking up.
        radiance = kVeilingLight * (0.75 + 0.4 * std::max(0.0, direction.dot(up)));
      } else {
        const double range = hit.distance_mm;
        z[u] = static_cast<float>(range / ray_norm);
        const Vector3d point = origin + range * direction;
        Vector3d normal = scene_.Normal(point, hit.object, hit.index);
        if (normal.dot(direction) > 0) normal = -normal;
        // Texture: low frequencies once, fine detail averaged over samples x samples points
        // where the sub-pixel rays meet the surface's tangent plane. The pixel's footprint on
        // the surface: its angular size (lens Jacobian) times the range, stretched at oblique
        // incidence by 1/sqrt(cos) (the geometric mean of its two axes: fading texture by the
        // long axis would blank the far seabed, which is still well resolved across).
        const Matrix2d xy_from_pixel =
            c.photogrammetric ? jacobian : Matrix2d(jacobian.inverse() * pixel_to_distorted);
        const double pixel_angle_rad =
            std::sqrt(std::abs(xy_from_pixel.determinant())) / std::pow(ray_norm, 1.5);
        const double footprint_mm =
            range * pixel_angle_rad / std::sqrt(std::max(0.1, -normal.dot(direction)));
        double detail = 0;
        if (samples == 1) {
          detail = scene_.AlbedoDetail(point, hit.object, hit.index, footprint_mm);
        } else {
          const double plane = normal.dot(point - origin);
          for (int j = 0; j < samples; ++j) {
            for (int i = 0; i < samples; ++i) {
              const Vector2d offset((i + 0.5) / samples - 0.5, (j + 0.5) / samples - 0.5);
              const Vector2d sub_xy = xy + xy_from_pixel * offset;
              const Vector3d sub_direction =
                  view.camera_from_view * Vector3d(sub_xy.x(), sub_xy.y(), 1).normalized();
              const double facing = normal.dot(sub_direction);
              double t = facing < -1e-3 ? plane / facing : range;
              if (!(t > 0.5 * range && t < 2 * range)) t = range;
              detail += scene_.AlbedoDetail(origin + t * sub_direction, hit.object, hit.index,
                                            footprint_mm);
            }
          }
          detail /= samples * samples;
        }
        const Vector3d albedo = scene_.BaseAlbedo(point, hit.object, hit.index, footprint_mm) *
                                (detail * scene_.ContactOcclusion(point, hit.object, hit.index));
        Vector3d irradiance = kAmbientLight * (0.6 + 0.4 * std::clamp(normal.dot(up), -1.0, 1.0));
        for (const Vector3d& lamp : kLampsInCamera) {
          const Vector3d to_lamp = lamp - point;
          const double lamp_distance = to_lamp.norm();
          const double cosine = normal.dot(to_lamp) / lamp_distance;
          if (cosine <= 0) continue;
          const double gain = std::min(kMaxLampGain, Sqr(1000 / lamp_distance));
          irradiance += kLampIrradianceAt1m * gain * cosine *
                        (-attenuation * lamp_distance).array().exp().matrix();
        }
        const Vector3d transmission = (-attenuation * range).array().exp();
        radiance = albedo.cwiseProduct(irradiance).cwiseProduct(transmission) +
                   kVeilingLight * (1 - std::exp(-backscatter_per_mm * range));
      }
      radiance *= vignette;
      pixel[u] = cv::Vec3b(gamma(radiance.z()), gamma(radiance.y()), gamma(radiance.x()));
    }
  }
}

void SyntheticDive::AddNoise(const cv::Mat& clean, cv::Mat& out) {
  const uint8_t* in = clean.ptr<uint8_t>();
  uint8_t* result = out.ptr<uint8_t>();
  // A local count: through the byte pointers the compiler must assume that image_bytes_ may
  // change, and would not vectorise the loop.
  const size_t bytes = image_bytes_;
  if (noise_table_.empty()) {
    std::copy(in, in + bytes, result);
    return;
  }
  const size_t offset =
      std::uniform_int_distribution<size_t>(0, kNoiseTableSlackBytes - 1)(random_);
  const int8_t* noise = noise_table_.data() + offset;
  for (size_t i = 0; i < bytes; ++i) {
    const int value = in[i] + noise[i];
    result[i] = static_cast<uint8_t>(value < 0 ? 0 : (value > 255 ? 255 : value));
  }
}

Vector3d SyntheticDive::SpeckPosition(const Speck& speck, double time_s) {
  Vector3d position = speck.start_in_camera_mm + time_s * speck.velocity_mm_per_s;
  for (int k = 0; k < 3; ++k) {  // wrap into the box: the snow never runs out
    const double from = kSnowBoxMin[k], size = kSnowBoxSize[k];
    position[k] = from + std::fmod(std::fmod(position[k] - from, size) + size, size);
  }
  return position;
}

double SyntheticDive::SnowTime(const StereoFrame& frame) const {
  return std::chrono::duration<double>(frame.capture_time - start_time_).count();
}

std::vector<Vector3d> SyntheticDive::MarineSnowPositions(const StereoFrame& frame) const {
  std::vector<Vector3d> positions;
  if (!marine_snow_) return positions;
  for (const Speck& speck : specks_) positions.push_back(SpeckPosition(speck, SnowTime(frame)));
  return positions;
}

void SyntheticDive::DrawMarineSnow(double time_s, cv::Mat& left, cv::Mat& right) {
  const geometry::RigidTransform& right_from_left = rig_.right_from_left;
  const double backscatter_per_mm = (0.10 + 0.60 * haze_) / 1000;
  for (const Speck& speck : specks_) {
    const Vector3d position = SpeckPosition(speck, time_s);
    for (int view = 0; view < 2; ++view) {
      const camera::CameraIntrinsics& c = view == 0 ? rig_.left : rig_.right;
      const Vector3d in_view = view == 0 ? position : Vector3d(right_from_left * position);
      if (in_view.z() < 100) continue;
      // Only points inside the lens model's image circle project meaningfully.
      if (std::hypot(in_view.x() / in_view.z(), in_view.y() / in_view.z()) >
          0.98 * (view == 0 ? left_monotone_radius_ : right_monotone_radius_)) {
        continue;
      }
      const cv::Point2d centre = c.Project(in_view);
      cv::Mat& image = view == 0 ? left : right;
      const cv::Mat& depth = view == 0 ? depth_left_ : depth_right_;
      const int cu = static_cast<int>(std::lround(centre.x)),
                cv_ = static_cast<int>(std::lround(centre.y));
      if (cu < 0 || cv_ < 0 || cu >= image.cols || cv_ >= image.rows) continue;
      const float surface_z = depth.at<float>(cv_, cu);
      if (surface_z > 0 && surface_z < in_view.z()) continue;  // behind the scene
      const double sigma_px = std::max(0.5, c.fx_px * speck.radius_mm / in_view.z());
      const double lamp = std::min(kMaxLampGain, Sqr(1000 / in_view.z()));
      const double amplitude_dn = 90 * speck.brightness * std::min(1.5, 0.35 + lamp) *
                                  std::exp(-backscatter_per_mm * in_view.z());
      const int reach = static_cast<int>(std::ceil(2.5 * sigma_px));
      // The Gaussian is separable: one exp per column and per row of the speck's square instead
      // of one per pixel (near specks cover thousands of pixels).
      const double inverse_two_variance = 1 / (2 * Sqr(sigma_px));
      snow_column_weights_.resize(static_cast<size_t>(2 * reach + 1));
      for (int du = -reach; du <= reach; ++du) {
        snow_column_weights_[static_cast<size_t>(du + reach)] =
            std::exp(-Sqr(cu + du - centre.x) * inverse_two_variance);
      }
      const int first_col = std::max(0, cu - reach), end_col = std::min(image.cols, cu + reach + 1);
      for (int dv = -reach; dv <= reach; ++dv) {
        const int row = cv_ + dv;
        if (row < 0 || row >= image.rows) continue;
        const double row_amplitude =
            amplitude_dn * std::exp(-Sqr(row - centre.y) * inverse_two_variance);
        auto* line = image.ptr<cv::Vec3b>(row);
        for (int col = first_col; col < end_col; ++col) {
          const double add =
              row_amplitude * snow_column_weights_[static_cast<size_t>(col - cu + reach)];
          cv::Vec3b& p = line[col];
          p[0] = cv::saturate_cast<uint8_t>(p[0] + add);
          p[1] = cv::saturate_cast<uint8_t>(p[1] + add);
          p[2] = cv::saturate_cast<uint8_t>(p[2] + 0.7 * add);
        }
      }
    }
  }
}

void SyntheticDive::Start() {
  board_.Set(HealthState::kOk, "", std::chrono::steady_clock::now());
  board_.SetChannels({{"left", true, "rendered", -1}, {"right", true, "rendered", -1}});
}

void SyntheticDive::Stop() {
  board_.Set(HealthState::kStopped, "", std::chrono::steady_clock::now());
}

bool SyntheticDive::Grab(StereoFrame& frame, SteadyTime deadline) {
  if (TakeLookOrHold()) {
    std::this_thread::sleep_until(deadline);
    return false;
  }
  const auto period = std::chrono::duration_cast<SteadyTime::duration>(
      std::chrono::duration<double>(1.0 / fps_.load()));
  const SteadyTime now = std::chrono::steady_clock::now();
  if (first_frame_ || next_frame_time_ + period < now) next_frame_time_ = now;
  if (next_frame_time_ > deadline) {
    std::this_thread::sleep_until(deadline);
    return false;
  }
  std::this_thread::sleep_until(next_frame_time_);
  frame.capture_time = std::chrono::steady_clock::now();
  frame.capture_unix_us = std::chrono::duration_cast<std::chrono::microseconds>(
                              std::chrono::system_clock::now().time_since_epoch())
                              .count();
  for (cv::Mat* image : {&frame.left, &frame.right}) {
    image->create(rig_.image_size, CV_8UC3);  // a no-op when the caller's buffer fits
    if (!image->isContinuous()) *image = cv::Mat(rig_.image_size, CV_8UC3);
  }
  AddNoise(clean_left_, frame.left);
  AddNoise(clean_right_, frame.right);
  if (marine_snow_ && !specks_.empty()) {
    DrawMarineSnow(SnowTime(frame), frame.left, frame.right);
  }
  frame.sequence = sequence_++;
  board_.Count("frames");
  next_frame_time_ += period;
  first_frame_ = false;
  return true;
}

}  // namespace rovdepth::sources
