#include "bench/dive_frame.h"

#include <chrono>

#include <opencv2/imgproc.hpp>

#include "camera/stereo_rig.h"
#include "geometry/rigid_transform.h"
#include "sources/synthetic_dive.h"

namespace rovdepth::bench {

std::optional<std::string> RenderDiveFrame(cv::Size size, cv::Mat& left, cv::Mat& right) {
  // An ideal rig (no distortion, parallel cameras, 100 mm baseline, the 85 deg field of view of
  // the synthetic-dive config): the rendered pair is rectified as it comes, so the bench times
  // matching alone.
  camera::StereoRig rig;
  rig.image_size = size;
  const double focal_px = 700.0 * size.width / 1280.0;
  for (camera::CameraIntrinsics* camera : {&rig.left, &rig.right}) {
    camera->fx_px = camera->fy_px = focal_px;
    camera->cx_px = (size.width - 1) / 2.0;
    camera->cy_px = (size.height - 1) / 2.0;
  }
  rig.right_from_left = geometry::RigidTransform::Translation(Eigen::Vector3d(-100, 0, 0));
  const sources::SyntheticDiveOptions options;
  const sources::DiveWorkspace workspace;
  if (auto why = options.Check()) return "synthetic dive options: " + *why;
  if (auto why = workspace.Check()) return "synthetic dive workspace: " + *why;
  sources::SyntheticDive dive(rig, options, workspace);
  sources::StereoFrame frame;
  if (!dive.Grab(frame, std::chrono::steady_clock::now() + std::chrono::seconds(5))) {
    return std::string("the synthetic dive gave no frame within 5 s");
  }
  const auto to_grey = [](const cv::Mat& in, cv::Mat& out) {
    if (in.channels() == 3) {
      cv::cvtColor(in, out, cv::COLOR_BGR2GRAY);
    } else {
      out = in.clone();
    }
  };
  to_grey(frame.left, left);
  to_grey(frame.right, right);
  return std::nullopt;
}

}  // namespace rovdepth::bench
