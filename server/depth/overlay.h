#pragma once
// The augmented-reality view: each pixel's distance colour alpha-blended over the rectified left
// image; pixels without a distance keep the image as it is.

#include <optional>
#include <string>

#include <opencv2/core.hpp>

#include "depth/colormap.h"
#include "depth/depth_options.h"

namespace rovdepth::depth {

// image: CV_8UC1 or CV_8UC3 (BGR), distance_mm: CV_32FC1 of the same size. overlay_bgr is
// reused while the size holds.
void RenderOverlay(const cv::Mat& image, const cv::Mat& distance_mm,
                   const DistanceColormap& colormap, double alpha, cv::Mat& overlay_bgr);

// A banner across the top of the overlay, for viewers that only see the video (thin link,
// MJPEG in another program): e.g. "STALE: arm pose 0.8 s old". Red band, white text.
void DrawWarningBanner(cv::Mat& overlay_bgr, const std::string& text);

}  // namespace rovdepth::depth
