#pragma once
// Views of a calibration board with known answers: corners projected through a rig's exact model
// (CameraIntrinsics::Project: OpenCV's or the photogrammetric one) at varied, plausible poses,
// with Gaussian corner noise.

#include <Eigen/Core>
#include <cmath>
#include <numbers>
#include <random>
#include <vector>

#include "calibration/calibration.h"
#include "camera/stereo_rig.h"
#include "geometry/rigid_transform.h"

namespace rovdepth::calibration::testing {

// The synthetic dive's rig (config/synthetic-dive.json): wide angle, k1 = −0.28.
inline camera::StereoRig DiveRig() {
  camera::StereoRig rig;
  rig.image_size = {1280, 960};
  rig.left = {700.0, 700.0, 641.2, 481.7, 0, -0.28, 0.09, 0.0006, -0.0004, -0.012, std::nullopt};
  rig.right = {702.5, 701.8, 636.4, 478.9, 0, -0.276, 0.087, 0.0004, -0.0002, -0.011, std::nullopt};
  rig.right_from_left =
      geometry::RigidTransform::Translation({-100.2, 0.3, -0.5}) *
      geometry::RigidTransform::Rotation({0.25, -0.35, 0.15}, 0.46 * std::numbers::pi / 180);
  return rig;
}

// A rig whose cameras are photogrammetric (barrel lens: the correction to ideal pushes
// outwards, K1 > 0), with affinity and shear.
inline camera::StereoRig PhotogrammetricRig() {
  camera::StereoRig rig = DiveRig();
  camera::PhotogrammetricModel left{700.0, 641.2, 481.7, 0.25, 0.06,
                                    0.01,  2e-4,  -1e-4, 3e-4, -2e-4};
  camera::PhotogrammetricModel right{702.0, 636.4, 478.9, 0.24,  0.05,
                                     0.012, 1e-4,  1e-4,  -2e-4, 1e-4};
  rig.left = camera::CameraIntrinsics{};
  rig.left.photogrammetric = left;
  rig.right = camera::CameraIntrinsics{};
  rig.right.photogrammetric = right;
  return rig;
}

struct SyntheticSet {
  std::vector<View> views;
  std::vector<geometry::RigidTransform> left_from_world;  // the truth, per view
};

inline bool AllInside(const std::vector<cv::Point2f>& corners, cv::Size size, double margin) {
  for (const cv::Point2f& c : corners) {
    if (!(c.x > margin && c.y > margin && c.x < size.width - margin && c.y < size.height - margin))
      return false;
  }
  return true;
}

// `count` views, the board tilted up to ±40° about x and y, 350–750 mm away, anywhere in the
// image; every corner at least 15 px inside both images. Deterministic for a seed.
inline SyntheticSet MakeViews(const camera::StereoRig& rig, const Board& board, int count,
                              bool stereo, double noise_px, unsigned seed = 7) {
  std::mt19937 random(seed);
  std::uniform_real_distribution<double> unit(-1, 1);
  std::normal_distribution<double> noise(0, noise_px > 0 ? noise_px : 1);
  const std::vector<cv::Point3f> object = board.ObjectPoints();
  const Eigen::Vector3d centre(0.5 * (board.cols - 1) * board.square_mm,
                               0.5 * (board.rows - 1) * board.square_mm, 0);
  SyntheticSet set;
  const double deg = std::numbers::pi / 180;
  while (static_cast<int>(set.views.size()) < count) {
    const double z = 550 + 200 * unit(random);
    const geometry::RigidTransform pose =
        geometry::RigidTransform::Translation(
            {0.35 * z * unit(random), 0.25 * z * unit(random), z}) *
        geometry::RigidTransform::RotationX(40 * deg * unit(random)) *
        geometry::RigidTransform::RotationY(40 * deg * unit(random)) *
        geometry::RigidTransform::RotationZ(20 * deg * unit(random)) *
        geometry::RigidTransform::Translation(-centre);
    View view;
    view.name = "synthetic" + std::to_string(set.views.size() + 1) + ".png";
    for (const bool is_left : {true, false}) {
      if (!is_left && !stereo) break;
      const camera::CameraIntrinsics& camera = is_left ? rig.left : rig.right;
      const geometry::RigidTransform camera_from_world =
          is_left ? pose : rig.right_from_left * pose;
      auto& corners = is_left ? view.left : view.right;
      for (const cv::Point3f& p : object) {
        const cv::Point2d pixel =
            camera.Project(camera_from_world * Eigen::Vector3d(p.x, p.y, p.z));
        const double du = noise_px > 0 ? noise(random) : 0, dv = noise_px > 0 ? noise(random) : 0;
        corners.emplace_back(static_cast<float>(pixel.x + du), static_cast<float>(pixel.y + dv));
      }
    }
    if (!AllInside(view.left, rig.image_size, 15)) continue;
    if (stereo && !AllInside(view.right, rig.image_size, 15)) continue;
    set.views.push_back(std::move(view));
    set.left_from_world.push_back(pose);
  }
  return set;
}

}  // namespace rovdepth::calibration::testing
