#pragma once
// The built-in synthetic dive: what the rig's cameras would see of an amphora on the seabed,
// underwater, with exact ground truth. rovdepth's default source, so the product can be seen
// without a vehicle.
//
// The scene (sources/dive_scene.h) is ray cast ONCE at construction through the rig's own
// calibration (pinhole + Brown–Conrady distortion, right camera at right_from_left), into clean
// 8-bit BGR images and ground-truth depth. Grab() then paces at options.fps and returns the clean
// pair plus fresh Gaussian sensor noise and drifting marine snow.
//
// Camera controls while running (issue 8, SetControls): the frame rate and marine snow on/off are
// read by the next frame. The noise level needs a new noise table (milliseconds) and the haze a
// new render (the water's attenuation and backscatter are baked into the clean images, a second
// or more): both are made on the dive's own worker thread while frames keep coming with the old
// look, and swapped in whole at a frame boundary. Grab never waits for that work.

#include <Eigen/Core>
#include <atomic>
#include <condition_variable>
#include <cstdint>
#include <functional>
#include <memory>
#include <mutex>
#include <random>
#include <string>
#include <thread>
#include <vector>

#include <opencv2/core.hpp>

#include "camera/stereo_rig.h"
#include "sources/dive_scene.h"
#include "sources/dive_workspace.h"
#include "sources/stereo_source.h"
#include "sources/synthetic_dive_options.h"

namespace rovdepth::sources {

// The synthetic camera's controls that may change while it runs (the SyntheticDiveOptions fields
// of the same names and ranges).
struct SyntheticDiveControls {
  double fps = 10;
  double noise_sigma_dn = 2.0;
  double haze = 0.6;
  bool marine_snow = true;
  bool operator==(const SyntheticDiveControls&) const = default;
};

class SyntheticDive final : public StereoSource {
 public:
  // Called on the constructing thread with the fraction of rows rendered (0..1), about every
  // 50 ms and once with 1 at the end.
  using RenderProgress = std::function<void(double fraction_done)>;

  // Renders the scene (blocking: about a second on 2 cores at the defaults). Preconditions:
  // options.Check() and workspace.Check() passed; the rig has a positive image size and
  // focal lengths.
  SyntheticDive(const camera::StereoRig& rig, const SyntheticDiveOptions& options,
                const DiveWorkspace& workspace, const RenderProgress& progress = {});
  ~SyntheticDive() override;  // stops the worker (an unfinished render is abandoned)
  SyntheticDive(const SyntheticDive&) = delete;
  SyntheticDive& operator=(const SyntheticDive&) = delete;

  std::string name() const override { return "synthetic dive"; }
  std::string type() const override { return "synthetic"; }
  // The scene is rendered at construction: Start() and Stop() only mark the feed (frames come
  // whenever Grab() is called).
  void Start() override;
  void Stop() override;
  SourceHealth health() const override { return board_.Get(); }
  const camera::StereoRig& rig() const override { return rig_; }
  // Waits for the next frame time (1/fps after the previous frame; the first frame is
  // immediate; a late caller is not given a burst of frames to catch up), then fills `frame`
  // with the clean pair + fresh noise (+ marine snow): CV_8UC3 BGR, the rig's size. Returns false
  // without a frame when the next frame time is after `deadline` (having waited until then).
  // Call from one thread at a time. While the work of a SetControls is not done by the frame it
  // promised, frames are held back (false at `deadline`) rather than made with the old look.
  bool Grab(StereoFrame& frame, SteadyTime deadline) override;

  // Changes the controls (precondition: in the ranges of SyntheticDiveOptions::Check()) and
  // returns the first frame sequence made with all of them. fps and marine snow: the next frame.
  // A new noise_sigma_dn or haze: the worker makes the new noise table or render (on one
  // thread, so as not to crowd the matcher), and the returned sequence lies that work's
  // estimated time ahead (twice the measured cost, plus 0.2 s). A later call supersedes work
  // still in progress. Thread-safe; returns at once.
  uint64_t SetControls(const SyntheticDiveControls& controls);
  SyntheticDiveControls controls() const;  // the newest requested

  // The rendered images without noise or marine snow (CV_8UC3, BGR), of the look the last Grab
  // used (read them on Grab's thread, or while no controls change).
  const cv::Mat& CleanLeft() const { return clean_left_; }
  const cv::Mat& CleanRight() const { return clean_right_; }
  // Ground truth per raw (distorted) pixel, CV_32FC1: the z coordinate [mm] of the surface seen
  // through the pixel centre, in the left camera frame {C} (GroundTruthDepthLeft) or in the
  // right camera's own frame (GroundTruthDepthRight); 0 where the ray hits nothing within
  // options.max_range_mm or the pixel lies beyond the lens model's image circle.
  const cv::Mat& GroundTruthDepthLeft() const { return depth_left_; }
  const cv::Mat& GroundTruthDepthRight() const { return depth_right_; }

  // Distance [mm] along a ray (origin and unit direction in {C}) to the first scene surface, the
  // same geometry the images show; +inf when nothing is hit within options.max_range_mm, 0 when
  // the origin is inside an object. Thread-safe.
  double RayDistance(const Eigen::Vector3d& origin_in_camera,
                     const Eigen::Vector3d& unit_direction_in_camera) const;

  // Where the marine snow specks drawn into `frame` (as returned by Grab()) are, in {C} [mm];
  // empty when marine snow is off. For tests and evaluation: allocates.
  std::vector<Eigen::Vector3d> MarineSnowPositions(const StereoFrame& frame) const;

  const DiveScene& scene() const { return scene_; }
  const SyntheticDiveOptions& options() const { return options_; }
  double render_seconds() const { return render_seconds_; }

 private:
  HealthBoard board_;
  struct Speck {  // one particle of marine snow
    Eigen::Vector3d start_in_camera_mm, velocity_mm_per_s;
    double radius_mm = 0, brightness = 0;
  };
  struct ViewGeometry;
  // A look made by the worker for a SetControls, swapped into the members below at a frame
  // boundary: only what changed is set.
  struct Look {
    uint64_t generation = 0;
    double haze = 0;
    bool has_render = false, has_noise_table = false, has_specks = false;
    cv::Mat clean_left, clean_right;
    std::vector<int8_t> noise_table;
    std::vector<Speck> specks;
  };

  // Renders both views with `haze` on `threads` threads; false if `cancel` was set.
  bool Render(double haze, int threads, cv::Mat& left, cv::Mat& right, cv::Mat& depth_left,
              cv::Mat& depth_right, const RenderProgress& progress,
              const std::atomic<bool>* cancel) const;
  void RenderRows(const ViewGeometry& view, double haze, int first_row, int end_row, cv::Mat& image,
                  cv::Mat& depth) const;
  std::vector<int8_t> NoiseTable(double sigma_dn) const;
  std::vector<Speck> MakeSpecks(std::mt19937_64& random) const;
  void AddNoise(const cv::Mat& clean, cv::Mat& out);
  void DrawMarineSnow(double time_s, cv::Mat& left, cv::Mat& right);
  void WorkerLoop();
  // Grab's frame boundary: takes a finished look; true if frames must be held back.
  bool TakeLookOrHold();
  static Eigen::Vector3d SpeckPosition(const Speck& speck, double time_s);
  double SnowTime(const StereoFrame& frame) const;

  camera::StereoRig rig_;
  SyntheticDiveOptions options_;
  DiveScene scene_;
  cv::Mat clean_left_, clean_right_;
  cv::Mat depth_left_, depth_right_;
  // Image-circle radii of the lens models (normalised undistorted coordinates).
  double left_monotone_radius_ = 0, right_monotone_radius_ = 0;
  double render_seconds_ = 0;

  // Sensor noise: a table of quantised N(0, sigma) values much longer than a frame, read from a
  // random offset per image and frame (fresh noise at the cost of one pass over the image).
  std::vector<int8_t> noise_table_;
  size_t image_bytes_ = 0;
  std::mt19937_64 random_;
  std::vector<Speck> specks_;
  Eigen::Vector3d up_in_camera_;
  // The look Grab uses (Grab's thread only).
  double haze_ = 0;
  uint64_t applied_generation_ = 0;
  double noise_table_seconds_ = 0;  // what making the noise table took at construction

  std::atomic<double> fps_;
  std::atomic<bool> marine_snow_;
  // SetControls <-> worker <-> Grab.
  mutable std::mutex controls_mutex_;
  std::condition_variable work_wanted_;
  SyntheticDiveControls requested_;
  uint64_t requested_generation_ = 0;  // of the newest SetControls that needs the worker
  uint64_t hold_from_sequence_ = 0;    // its promise: frames from here on have its look
  std::unique_ptr<Look> finished_look_;
  std::atomic<bool> stop_worker_{false};
  // Worker thread only: what the newest look (finished or in use) was made with.
  double worker_haze_ = 0, worker_noise_sigma_dn_ = 0;
  bool worker_has_specks_ = false;
  std::mt19937_64 worker_random_;
  std::thread worker_;
  std::vector<double> snow_column_weights_;  // DrawMarineSnow's scratch, reused

  SteadyTime start_time_;
  SteadyTime next_frame_time_;
  bool first_frame_ = true;
  std::atomic<uint64_t> sequence_{0};  // of the next frame
};

}  // namespace rovdepth::sources
