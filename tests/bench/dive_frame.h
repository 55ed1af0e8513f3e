#pragma once
// One rectified frame of the built-in synthetic dive for the bench.

#include <optional>
#include <string>

#include <opencv2/core.hpp>

namespace rovdepth::bench {

// Renders one stereo pair of the synthetic dive, rectified, as CV_8UC1 of `size`; returns why
// it cannot (bad dive options, or no frame within 5 s), or nullopt.
std::optional<std::string> RenderDiveFrame(cv::Size size, cv::Mat& left, cv::Mat& right);

}  // namespace rovdepth::bench
