#pragma once
// One frame's computation, without threads: rectify -> match -> distances from the tool ->
// nearest surface -> overlay. The live pipeline runs rectification, matching and the depth half
// on three threads (so rectifying the next frame overlaps with matching this one); the
// evaluation tool and tests call them in sequence.
//
// What a settings change rebuilds (the rectifier, the matcher) and the live settings are held
// together as FrameParts: immutable once made, stamped on a frame when it is captured and carried
// with it to the end, so that a frame's rectification, matching and depth (Q and R1) use one
// geometry and one set of values even while a change is swapped in (issue 8).

#include <memory>
#include <mutex>
#include <optional>
#include <string>
#include <vector>

#include <opencv2/core.hpp>

#include "camera/rectifier.h"
#include "depth/colormap.h"
#include "depth/depth_options.h"
#include "depth/distance_map.h"
#include "depth/nearest_surface.h"
#include "geometry/arm_model.h"
#include "pipeline/pipeline_options.h"
#include "sources/joint_source.h"
#include "sources/stereo_source.h"
#include "stereo/matcher.h"

namespace rovdepth::pipeline {

// One consistent set of the parts and settings a frame is processed with.
struct FrameParts {
  uint64_t settings_revision = 0;  // 0 for the parts built at start, +1 per change
  std::shared_ptr<const camera::Rectifier> rectifier;
  // Used by one thread at a time (the match thread, or the caller of RectifyAndMatch).
  std::shared_ptr<stereo::Matcher> matcher;
  PipelineSettings settings;
};

// What rectification hands to matching.
struct RectifiedFrame {
  std::shared_ptr<const FrameParts> parts;  // stamped when the frame was captured
  uint64_t sequence = 0;
  sources::SteadyTime capture_time;
  int64_t capture_unix_us = 0;
  cv::Mat left_bgr;                            // rectified, as captured (BGR or grey)
  cv::Mat left_grey, right_grey;               // rectified, for the matcher
  std::vector<stereo::StageTime> stage_times;  // capture (if known), rectify
  cv::Mat right_grey_unrectified;              // Rectify's scratch, reused
};

// What the matching half hands to the depth half.
struct MatchedFrame {
  std::shared_ptr<const FrameParts> parts;  // those of its rectification and matching
  uint64_t sequence = 0;
  sources::SteadyTime capture_time;
  int64_t capture_unix_us = 0;
  cv::Mat left_rectified_bgr;                  // for the overlay
  cv::Mat right_rectified_grey;                // as matched, for the right video
  cv::Mat disparity;                           // CV_32FC1 px, stereo::kInvalidDisparity where none
  std::vector<stereo::StageTime> stage_times;  // capture, rectify, wait.match, matcher stages
  std::optional<sources::JointSample> joints;  // nearest the capture time
  sources::SteadyTime queued_at{};             // when the match thread handed it on
};

struct DepthFrame {
  depth::DistanceMapOutputs distances;
  depth::NearestSurfaceReading nearest;
  std::optional<Eigen::Vector3d> nearest_point_in_camera_mm;  // of nearest.pixel, in {C}
  geometry::RigidTransform base_from_tool;
  std::vector<int> joints_outside_limits;
  cv::Mat overlay_bgr;
  bool has_overlay = false;  // overlay_bgr shows this frame (it is rendered only when wanted)
  std::vector<stereo::StageTime> stage_times;  // depth, nearest, overlay
};

class FrameProcessor {
 public:
  // The first parts: a Rectifier of `rig` with `rectification`, `matcher`, `settings`
  // (revision 0).
  FrameProcessor(const camera::StereoRig& rig, std::unique_ptr<stereo::Matcher> matcher,
                 const geometry::ArmModel& arm, const geometry::RigidTransform& base_from_camera,
                 const camera::RectificationOptions& rectification = {},
                 const PipelineSettings& settings = {});

  // The parts frames captured from now on are stamped with. Thread-safe (a short lock).
  std::shared_ptr<const FrameParts> parts() const;
  // Replaces them; returns the previous ones (for the caller to release off the frame threads:
  // destroying a matcher joins its threads). Precondition: `parts` is complete and its
  // rectifier is of this processor's rig. Thread-safe.
  std::shared_ptr<const FrameParts> SetParts(std::shared_ptr<const FrameParts> parts);

  // Of the current parts; a reference valid until the next SetParts.
  const camera::Rectifier& rectifier() const { return *parts()->rectifier; }
  const stereo::Matcher& matcher() const { return *parts()->matcher; }
  const camera::StereoRig& rig() const { return rig_; }
  const geometry::ArmModel& arm() const { return arm_; }
  const geometry::RigidTransform& base_from_camera() const { return base_from_camera_; }

  // Why `frame` cannot be processed with this rig (size or type), or nullopt.
  std::optional<std::string> WhyUnusable(const sources::StereoFrame& frame) const;

  // Rectify may run on any threads at once; Match and ComputeDepth each on one thread at a time
  // (they touch disjoint state, so the three may run in parallel).
  // Precondition: WhyUnusable(frame) is nullopt. Rectifies with out.parts (the caller stamps
  // them when the frame is captured; when null, with the current parts, which it stamps).
  // out.stage_times becomes {rectify}.
  void Rectify(const sources::StereoFrame& frame, RectifiedFrame& out) const;
  // With in.parts' matcher; out.parts = in.parts. Takes in.left_bgr into out.left_rectified_bgr
  // and in.right_grey into out.right_rectified_grey (their old buffers go back into `in` for
  // reuse).
  void Match(RectifiedFrame& in, MatchedFrame& out);
  // First half, Rectify then Match, with the current parts.
  void RectifyAndMatch(const sources::StereoFrame& frame, MatchedFrame& out);
  // Second half, with the geometry (Q, R1) of matched.parts' rectifier: needs matched.joints;
  // without a joint sample nothing can be measured and the overlay is the plain image.
  // render_overlay false: nobody watches, the overlay is left for RenderOverlay on demand.
  void ComputeDepth(const MatchedFrame& matched, const depth::OverlayOptions& overlay,
                    const depth::NearestSurfaceOptions& nearest, DepthFrame& out,
                    bool render_overlay = true);
  // The overlay of a frame ComputeDepth has measured; appends its stage time.
  void RenderOverlay(const MatchedFrame& matched, const depth::OverlayOptions& overlay,
                     DepthFrame& out);

 private:
  camera::StereoRig rig_;
  mutable std::mutex parts_mutex_;
  std::shared_ptr<const FrameParts> parts_;  // guarded by parts_mutex_
  geometry::ArmModel arm_;
  geometry::RigidTransform base_from_camera_;
  RectifiedFrame rectified_;  // RectifyAndMatch only
  cv::Mat upsampled_;         // Match: a subsampled disparity brought to the image's size
  depth::NearestSurfaceEstimator nearest_estimator_;
  std::optional<depth::DistanceColormap> colormap_;
};

}  // namespace rovdepth::pipeline
