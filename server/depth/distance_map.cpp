#include "depth/distance_map.h"

#include <cmath>

#include "stereo/disparity.h"

namespace rovdepth::depth {

geometry::RigidTransform ToolFromRectified(const camera::RectifiedGeometry& rectified,
                                           const geometry::RigidTransform& tool_from_camera) {
  Eigen::Matrix3d rectified_from_camera;
  for (int i = 0; i < 3; ++i)
    for (int j = 0; j < 3; ++j) rectified_from_camera(i, j) = rectified.rectified_from_camera(i, j);
  const geometry::RigidTransform camera_from_rectified(rectified_from_camera.transpose(),
                                                       Eigen::Vector3d::Zero());
  return tool_from_camera * camera_from_rectified;
}

void ComputeDistanceMap(const cv::Mat& disparity, const camera::RectifiedGeometry& rectified,
                        const geometry::RigidTransform& tool_from_camera, DistanceMapOutputs& out,
                        float min_disparity_px) {
  CV_Assert(disparity.type() == CV_32FC1);
  out.distance_mm.create(disparity.size(), CV_32FC1);
  out.depth_in_camera_mm.create(disparity.size(), CV_32FC1);
  const cv::Matx44d& q = rectified.disparity_to_depth;
  // Q maps [u v d 1] to [X Y Z W]; with CALIB_ZERO_DISPARITY only these entries are non-zero.
  const double q00 = q(0, 0), q03 = q(0, 3), q11 = q(1, 1), q13 = q(1, 3), q23 = q(2, 3);
  const double q32 = q(3, 2), q33 = q(3, 3);
  const geometry::RigidTransform tool_from_rectified =
      ToolFromRectified(rectified, tool_from_camera);
  const Eigen::Matrix3d r = tool_from_rectified.rotation();
  const Eigen::Vector3d t = tool_from_rectified.translation_mm();
  // Row 2 of camera_from_rectified (R1^T), for the camera-frame depth.
  const Eigen::Vector3d camera_z(rectified.rectified_from_camera(0, 2),
                                 rectified.rectified_from_camera(1, 2),
                                 rectified.rectified_from_camera(2, 2));
  int valid = 0;
  for (int v = 0; v < disparity.rows; ++v) {
    const float* d_row = disparity.ptr<float>(v);
    float* dist_row = out.distance_mm.ptr<float>(v);
    float* depth_row = out.depth_in_camera_mm.ptr<float>(v);
    const double y_num = v * q11 + q13;
    for (int u = 0; u < disparity.cols; ++u) {
      const float d = d_row[u];
      if (!stereo::IsValidDisparity(d) || d < min_disparity_px) {
        dist_row[u] = kNoDistance;
        depth_row[u] = kNoDistance;
        continue;
      }
      const double inv_w = 1.0 / (d * q32 + q33);
      const Eigen::Vector3d p((u * q00 + q03) * inv_w, y_num * inv_w, q23 * inv_w);
      const Eigen::Vector3d p_tool = r * p + t;
      dist_row[u] = static_cast<float>(p_tool.norm());
      depth_row[u] = static_cast<float>(camera_z.dot(p));
      ++valid;
    }
  }
  out.valid_pixels = valid;
}

void DistanceToMillimetres16(const cv::Mat& distance_mm, cv::Mat& distance_u16) {
  distance_u16.create(distance_mm.size(), CV_16UC1);
  for (int v = 0; v < distance_mm.rows; ++v) {
    const float* in = distance_mm.ptr<float>(v);
    uint16_t* out = distance_u16.ptr<uint16_t>(v);
    for (int u = 0; u < distance_mm.cols; ++u) {
      if (in[u] < 0) {
        out[u] = 0;
      } else {
        const float mm = std::round(in[u]);
        out[u] = mm < 1 ? 1 : (mm > 65535 ? 65535 : static_cast<uint16_t>(mm));
      }
    }
  }
}

}  // namespace rovdepth::depth
