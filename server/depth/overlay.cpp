#include "depth/overlay.h"

#include <array>
#include <cstdint>

#include <opencv2/imgproc.hpp>

#include "depth/distance_map.h"

namespace rovdepth::depth {

namespace {
// One image row; `kChannels` is a template parameter so the per-pixel loop has no branch on it.
template <int kChannels>
void BlendRow(const uint8_t* in, const float* distance, int width, const DistanceColormap& colormap,
              const std::array<std::array<uint16_t, 3>, DistanceColormap::kLevels>& weighted_colour,
              int image_weight, uint8_t* out) {
  for (int u = 0; u < width; ++u, in += kChannels, out += 3) {
    const uint8_t b = in[0], g = in[kChannels == 3 ? 1 : 0], r = in[kChannels == 3 ? 2 : 0];
    if (distance[u] < 0) {
      out[0] = b;
      out[1] = g;
      out[2] = r;
      continue;
    }
    const std::array<uint16_t, 3>& colour = weighted_colour[colormap.Level(distance[u])];
    out[0] = static_cast<uint8_t>((b * image_weight + colour[0]) >> 8);
    out[1] = static_cast<uint8_t>((g * image_weight + colour[1]) >> 8);
    out[2] = static_cast<uint8_t>((r * image_weight + colour[2]) >> 8);
  }
}
}  // namespace

void RenderOverlay(const cv::Mat& image, const cv::Mat& distance_mm,
                   const DistanceColormap& colormap, double alpha, cv::Mat& overlay_bgr) {
  CV_Assert(distance_mm.type() == CV_32FC1 && image.size() == distance_mm.size());
  CV_Assert(image.type() == CV_8UC1 || image.type() == CV_8UC3);
  overlay_bgr.create(image.size(), CV_8UC3);
  // Fixed-point blend: weight of the colour in 1/256. The colour's share of each level is
  // computed once per call, not once per pixel.
  const int colour_weight = static_cast<int>(alpha * 256 + 0.5);
  const int image_weight = 256 - colour_weight;
  std::array<std::array<uint16_t, 3>, DistanceColormap::kLevels> weighted_colour;
  for (int level = 0; level < DistanceColormap::kLevels; ++level) {
    const cv::Vec3b colour = colormap.BgrOfLevel(level);
    for (int c = 0; c < 3; ++c)
      weighted_colour[level][c] = static_cast<uint16_t>(colour[c] * colour_weight);
  }
  const bool grey = image.type() == CV_8UC1;
  for (int v = 0; v < image.rows; ++v) {
    const float* dist = distance_mm.ptr<float>(v);
    const uint8_t* in = image.ptr<uint8_t>(v);
    uint8_t* out = overlay_bgr.ptr<uint8_t>(v);
    if (grey)
      BlendRow<1>(in, dist, image.cols, colormap, weighted_colour, image_weight, out);
    else
      BlendRow<3>(in, dist, image.cols, colormap, weighted_colour, image_weight, out);
  }
}

void DrawWarningBanner(cv::Mat& overlay_bgr, const std::string& text) {
  const int height = std::max(40, overlay_bgr.rows / 14);
  cv::Mat band = overlay_bgr(cv::Rect(0, 0, overlay_bgr.cols, std::min(height, overlay_bgr.rows)));
  band.setTo(cv::Scalar(0, 0, 190));
  // As large as the band allows, smaller where a long message (a stage's error) would otherwise
  // run off the right edge.
  double scale = height / 32.0;
  int baseline = 0;
  cv::Size size = cv::getTextSize(text, cv::FONT_HERSHEY_DUPLEX, scale, 2, &baseline);
  if (size.width > overlay_bgr.cols - 16 && size.width > 0) {
    scale *= static_cast<double>(overlay_bgr.cols - 16) / size.width;
    size = cv::getTextSize(text, cv::FONT_HERSHEY_DUPLEX, scale, 2, &baseline);
  }
  cv::putText(
      overlay_bgr, text,
      cv::Point(std::max(8, (overlay_bgr.cols - size.width) / 2), (height + size.height) / 2),
      cv::FONT_HERSHEY_DUPLEX, scale, cv::Scalar(255, 255, 255), 2, cv::LINE_AA);
}

}  // namespace rovdepth::depth
