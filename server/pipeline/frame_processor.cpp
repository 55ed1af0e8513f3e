#include "pipeline/frame_processor.h"

#include <cassert>
#include <chrono>
#include <sstream>
#include <utility>

#include <opencv2/imgproc.hpp>

#include "depth/overlay.h"
#include "depth/point_cloud.h"

namespace rovdepth::pipeline {
namespace {
using Clock = std::chrono::steady_clock;
double MsSince(Clock::time_point start) {
  return std::chrono::duration<double, std::milli>(Clock::now() - start).count();
}
}  // namespace

FrameProcessor::FrameProcessor(const camera::StereoRig& rig,
                               std::unique_ptr<stereo::Matcher> matcher,
                               const geometry::ArmModel& arm,
                               const geometry::RigidTransform& base_from_camera,
                               const camera::RectificationOptions& rectification,
                               const PipelineSettings& settings)
    : rig_(rig), arm_(arm), base_from_camera_(base_from_camera) {
  auto parts = std::make_shared<FrameParts>();
  parts->rectifier = std::make_shared<const camera::Rectifier>(rig, rectification);
  parts->matcher = std::move(matcher);
  parts->settings = settings;
  parts_ = std::move(parts);
}

std::shared_ptr<const FrameParts> FrameProcessor::parts() const {
  std::lock_guard lock(parts_mutex_);
  return parts_;
}

std::shared_ptr<const FrameParts> FrameProcessor::SetParts(
    std::shared_ptr<const FrameParts> parts) {
  assert(parts && parts->rectifier && parts->matcher);
  assert(parts->rectifier->rig().image_size == rig_.image_size);
  std::lock_guard lock(parts_mutex_);
  return std::exchange(parts_, std::move(parts));
}

std::optional<std::string> FrameProcessor::WhyUnusable(const sources::StereoFrame& frame) const {
  const cv::Size expected = rig_.image_size;
  std::ostringstream why;
  for (const auto& [name, image] :
       {std::pair{"left", &frame.left}, std::pair{"right", &frame.right}}) {
    if (image->size() != expected) {
      why << name << " image is " << image->cols << "x" << image->rows << ", expected "
          << expected.width << "x" << expected.height << " (the rig's calibration)";
      return why.str();
    }
    if (image->type() != CV_8UC1 && image->type() != CV_8UC3) {
      why << name << " image has OpenCV type " << image->type()
          << ", expected 8-bit grey (CV_8UC1) or 8-bit BGR (CV_8UC3)";
      return why.str();
    }
  }
  return std::nullopt;
}

void FrameProcessor::Rectify(const sources::StereoFrame& frame, RectifiedFrame& out) const {
  out.sequence = frame.sequence;
  out.capture_time = frame.capture_time;
  out.capture_unix_us = frame.capture_unix_us;
  if (!out.parts) out.parts = parts();
  const auto start = Clock::now();
  out.parts->rectifier->RectifyForMatching(frame.left, frame.right, out.left_bgr, out.left_grey,
                                           out.right_grey, out.right_grey_unrectified);
  out.stage_times.clear();
  out.stage_times.push_back({"rectify", MsSince(start)});
}

void FrameProcessor::Match(RectifiedFrame& in, MatchedFrame& out) {
  assert(in.parts);
  out.parts = in.parts;
  stereo::Matcher& matcher = *in.parts->matcher;
  out.sequence = in.sequence;
  out.capture_time = in.capture_time;
  out.capture_unix_us = in.capture_unix_us;
  std::swap(out.left_rectified_bgr, in.left_bgr);
  out.stage_times = in.stage_times;
  const auto start = Clock::now();
  matcher.Match(in.left_grey, in.right_grey, out.disparity);
  out.stage_times.push_back({"match", MsSince(start)});
  if (out.disparity.size() != in.left_grey.size()) {
    // A subsampling matcher (ELAS's `subsampling`) gives every second row and column, each with
    // a full-resolution disparity: each value stands for its 2x2 pixels, so that distances,
    // overlay and cloud keep the image's size. Nearest keeps the invalid marks invalid.
    const auto upsample_start = Clock::now();
    cv::resize(out.disparity, upsampled_, in.left_grey.size(), 0, 0, cv::INTER_NEAREST);
    std::swap(out.disparity, upsampled_);
    out.stage_times.push_back({"upsample", MsSince(upsample_start)});
  }
  std::swap(out.right_rectified_grey, in.right_grey);
  for (const auto& stage : matcher.stage_times())
    out.stage_times.push_back({"match." + stage.stage, stage.ms});
}

void FrameProcessor::RectifyAndMatch(const sources::StereoFrame& frame, MatchedFrame& out) {
  rectified_.parts = parts();
  Rectify(frame, rectified_);
  Match(rectified_, out);
}

void FrameProcessor::ComputeDepth(const MatchedFrame& matched, const depth::OverlayOptions& overlay,
                                  const depth::NearestSurfaceOptions& nearest, DepthFrame& out,
                                  bool render_overlay) {
  out.stage_times.clear();
  auto start = Clock::now();
  if (matched.joints) {
    out.base_from_tool = arm_.BaseFromTool(matched.joints->q_rad);
    out.joints_outside_limits = arm_.JointsOutsideLimits(matched.joints->q_rad);
    const geometry::RigidTransform tool_from_camera =
        out.base_from_tool.inverse() * base_from_camera_;
    assert(matched.parts);
    depth::ComputeDistanceMap(matched.disparity, matched.parts->rectifier->geometry(),
                              tool_from_camera, out.distances);
  } else {
    out.joints_outside_limits.clear();
    out.distances.distance_mm.create(matched.disparity.size(), CV_32FC1);
    out.distances.distance_mm.setTo(depth::kNoDistance);
    out.distances.depth_in_camera_mm.create(matched.disparity.size(), CV_32FC1);
    out.distances.depth_in_camera_mm.setTo(depth::kNoDistance);
    out.distances.valid_pixels = 0;
  }
  out.stage_times.push_back({"depth", MsSince(start)});
  start = Clock::now();
  out.nearest = nearest_estimator_.Compute(out.distances.distance_mm, nearest);
  out.nearest_point_in_camera_mm =
      out.nearest.pixel
          ? depth::PointInCameraAt(matched.disparity, matched.parts->rectifier->geometry(),
                                   *out.nearest.pixel)
          : std::nullopt;
  out.stage_times.push_back({"nearest", MsSince(start)});
  out.has_overlay = false;
  if (render_overlay) RenderOverlay(matched, overlay, out);
}

void FrameProcessor::RenderOverlay(const MatchedFrame& matched,
                                   const depth::OverlayOptions& overlay, DepthFrame& out) {
  const auto start = Clock::now();
  // A live change of the range or the map (issue 8) rebuilds the 1024-entry table: microseconds.
  if (!colormap_ || colormap_->min_distance_mm() != overlay.min_distance_mm ||
      colormap_->max_distance_mm() != overlay.max_distance_mm ||
      colormap_->kind() != overlay.colormap)
    colormap_.emplace(overlay.min_distance_mm, overlay.max_distance_mm, overlay.colormap);
  depth::RenderOverlay(matched.left_rectified_bgr, out.distances.distance_mm, *colormap_,
                       overlay.alpha, out.overlay_bgr);
  out.has_overlay = true;
  out.stage_times.push_back({"overlay", MsSince(start)});
}

}  // namespace rovdepth::pipeline
