#pragma once
// Disparity maps: CV_32FC1, in pixels of the rectified left image (u_left - u_right).
// A pixel without a disparity holds kInvalidDisparity (negative); test validity with
// IsValidDisparity, never by comparing with NaN.

namespace rovdepth::stereo {

inline constexpr float kInvalidDisparity = -1.0f;
inline bool IsValidDisparity(float d) { return d >= 0.0f; }

}  // namespace rovdepth::stereo
