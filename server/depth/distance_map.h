#pragma once
// From disparity to distances from the tool tip (the quantity shown to the pilot).
//
// A rectified left pixel (u, v) with disparity d reprojects with Q (cv::stereoRectify) to a
// point in the rectified left frame; R1 (rectified_from_camera) takes it back to the camera
// frame {C}; tool_from_camera = tool_from_base * base_from_camera takes it to the tool frame,
// whose origin is the tool tip. Distance = |point_in_tool| in mm.

#include <opencv2/core.hpp>

#include "camera/rectifier.h"
#include "geometry/rigid_transform.h"

namespace rovdepth::depth {

inline constexpr float kNoDistance = -1.0f;  // distance maps hold this where there is no data

// The rigid map from the rectified left frame to the tool frame.
geometry::RigidTransform ToolFromRectified(const camera::RectifiedGeometry& rectified,
                                           const geometry::RigidTransform& tool_from_camera);

struct DistanceMapOutputs {
  cv::Mat distance_mm;         // CV_32FC1, kNoDistance where the disparity is invalid
  cv::Mat depth_in_camera_mm;  // CV_32FC1, z of the point in {C}; kNoDistance where invalid
  int valid_pixels = 0;
};

// Fills `out` (buffers reused while the size holds). Disparities below `min_disparity_px`
// (points at or beyond the far range) count as invalid.
void ComputeDistanceMap(const cv::Mat& disparity, const camera::RectifiedGeometry& rectified,
                        const geometry::RigidTransform& tool_from_camera, DistanceMapOutputs& out,
                        float min_disparity_px = 0.5f);

// 16-bit millimetres for the distance.png snapshot: round(mm) clamped to 1 .. 65535, 0 = none.
void DistanceToMillimetres16(const cv::Mat& distance_mm, cv::Mat& distance_u16);

}  // namespace rovdepth::depth
