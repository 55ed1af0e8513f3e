#include "depth/distance_map.h"

#include <algorithm>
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
  const float q32 = static_cast<float>(q(3, 2)), q33 = static_cast<float>(q(3, 3));
  const geometry::RigidTransform tool_from_rectified =
      ToolFromRectified(rectified, tool_from_camera);
  const Eigen::Matrix3d r = tool_from_rectified.rotation();
  const Eigen::Vector3d t = tool_from_rectified.translation_mm();
  // Row 2 of camera_from_rectified (R1^T), for the camera-frame depth.
  const Eigen::Vector3d camera_z(rectified.rectified_from_camera(0, 2),
                                 rectified.rectified_from_camera(1, 2),
                                 rectified.rectified_from_camera(2, 2));
  // The rectified point is p = (u q00 + q03, v q11 + q13, q23) / w, w = d q32 + q33, so
  // r p + t = (row_part + u * column_step) / w + t with row_part and column_step fixed per row:
  // per pixel a few multiply-adds, one division and one square root, in float, branch-free so
  // that the compiler vectorises it. Invalid pixels are computed too, then replaced.
  const Eigen::Vector3d column_step = r.col(0) * q00;
  const float step_x = static_cast<float>(column_step.x()),
              step_y = static_cast<float>(column_step.y()),
              step_z = static_cast<float>(column_step.z());
  const float depth_step = static_cast<float>(camera_z.x() * q00);
  const float t_x = static_cast<float>(t.x()), t_y = static_cast<float>(t.y()),
              t_z = static_cast<float>(t.z());
  const float threshold = std::max(min_disparity_px, 0.0f);  // also IsValidDisparity
  int valid = 0;
  for (int v = 0; v < disparity.rows; ++v) {
    const float* d_row = disparity.ptr<float>(v);
    float* dist_row = out.distance_mm.ptr<float>(v);
    float* depth_row = out.depth_in_camera_mm.ptr<float>(v);
    const Eigen::Vector3d row_point(q03, v * q11 + q13, q23);
    const Eigen::Vector3d row_part = r * row_point;
    const float row_x = static_cast<float>(row_part.x()), row_y = static_cast<float>(row_part.y()),
                row_z = static_cast<float>(row_part.z());
    const float depth_row_part = static_cast<float>(camera_z.dot(row_point));
    int row_valid = 0;
    for (int u = 0; u < disparity.cols; ++u) {
      const float d = d_row[u];
      const float column = static_cast<float>(u);
      const float inv_w = 1.0f / (d * q32 + q33);
      const float x = (row_x + column * step_x) * inv_w + t_x;
      const float y = (row_y + column * step_y) * inv_w + t_y;
      const float z = (row_z + column * step_z) * inv_w + t_z;
      const float distance = std::sqrt(x * x + y * y + z * z);
      const float depth = (depth_row_part + column * depth_step) * inv_w;
      const bool usable = d >= threshold;  // false for NaN too
      dist_row[u] = usable ? distance : kNoDistance;
      depth_row[u] = usable ? depth : kNoDistance;
      row_valid += usable;
    }
    valid += row_valid;
  }
  out.valid_pixels = valid;
}

void DistanceToMillimetres16(const cv::Mat& distance_mm, cv::Mat& distance_u16) {
  CV_Assert(distance_mm.type() == CV_32FC1);
  distance_u16.create(distance_mm.size(), CV_16UC1);
  for (int v = 0; v < distance_mm.rows; ++v) {
    const float* in = distance_mm.ptr<float>(v);
    uint16_t* out = distance_u16.ptr<uint16_t>(v);
    for (int u = 0; u < distance_mm.cols; ++u) {
      // round(mm) clamped to 1 .. 65535: for 0 <= mm <= 65535, mm + 0.5 is exact or rounds to
      // the same integer, and truncation vectorises where std::round would be a call.
      const float clamped = std::min(in[u], 65535.0f);
      const int mm = std::max(1, static_cast<int>(clamped + 0.5f));
      out[u] = in[u] < 0 ? 0 : static_cast<uint16_t>(mm);
    }
  }
}

}  // namespace rovdepth::depth
