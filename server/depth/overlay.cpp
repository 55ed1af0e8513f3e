#include "depth/overlay.h"

#include <opencv2/imgproc.hpp>

#include "depth/distance_map.h"

namespace rovdepth::depth {

void RenderOverlay(const cv::Mat& image, const cv::Mat& distance_mm,
                   const DistanceColormap& colormap, double alpha, cv::Mat& overlay_bgr) {
  CV_Assert(distance_mm.type() == CV_32FC1 && image.size() == distance_mm.size());
  CV_Assert(image.type() == CV_8UC1 || image.type() == CV_8UC3);
  overlay_bgr.create(image.size(), CV_8UC3);
  // Fixed-point blend: weight of the colour in 1/256.
  const int colour_weight = static_cast<int>(alpha * 256 + 0.5);
  const int image_weight = 256 - colour_weight;
  const bool grey = image.type() == CV_8UC1;
  for (int v = 0; v < image.rows; ++v) {
    const float* dist = distance_mm.ptr<float>(v);
    const uint8_t* in = image.ptr<uint8_t>(v);
    cv::Vec3b* out = overlay_bgr.ptr<cv::Vec3b>(v);
    for (int u = 0; u < image.cols; ++u) {
      const cv::Vec3b pixel = grey ? cv::Vec3b(in[u], in[u], in[u])
                                   : cv::Vec3b(in[3 * u], in[3 * u + 1], in[3 * u + 2]);
      if (dist[u] < 0) {
        out[u] = pixel;
        continue;
      }
      const cv::Vec3b colour = colormap.BgrOf(dist[u]);
      for (int c = 0; c < 3; ++c)
        out[u][c] =
            static_cast<uint8_t>((pixel[c] * image_weight + colour[c] * colour_weight) >> 8);
    }
  }
}

void DrawWarningBanner(cv::Mat& overlay_bgr, const std::string& text) {
  const int height = std::max(40, overlay_bgr.rows / 14);
  cv::Mat band = overlay_bgr(cv::Rect(0, 0, overlay_bgr.cols, std::min(height, overlay_bgr.rows)));
  band.setTo(cv::Scalar(0, 0, 190));
  const double scale = height / 32.0;
  int baseline = 0;
  const cv::Size size = cv::getTextSize(text, cv::FONT_HERSHEY_DUPLEX, scale, 2, &baseline);
  cv::putText(
      overlay_bgr, text,
      cv::Point(std::max(8, (overlay_bgr.cols - size.width) / 2), (height + size.height) / 2),
      cv::FONT_HERSHEY_DUPLEX, scale, cv::Scalar(255, 255, 255), 2, cv::LINE_AA);
}

}  // namespace rovdepth::depth
