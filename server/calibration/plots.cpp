#include "calibration/plots.h"

#include <algorithm>
#include <cmath>
#include <cstdio>
#include <opencv2/imgproc.hpp>

namespace rovdepth::calibration {
namespace {

const cv::Scalar kWhite(255, 255, 255), kBlack(0, 0, 0), kGrid(220, 220, 220), kGrey(170, 170, 170),
    kLeftColour(200, 120, 30), kRightColour(30, 140, 240), kOutlierColour(40, 40, 220);

std::string Fixed(double value, int decimals) {
  char text[32];
  std::snprintf(text, sizeof text, "%.*f", decimals, value);
  return text;
}

void Text(cv::Mat& image, const std::string& text, cv::Point at, double scale = 0.45,
          const cv::Scalar& colour = kBlack) {
  cv::putText(image, text, at, cv::FONT_HERSHEY_SIMPLEX, scale, colour, 1, cv::LINE_AA);
}

// A colour per view, spread around the hue circle.
cv::Scalar ViewColour(size_t view, size_t count) {
  const double hue = 179.0 * static_cast<double>(view) / std::max<size_t>(count, 1);
  cv::Mat hsv(1, 1, CV_8UC3, cv::Scalar(hue, 220, 210)), bgr;
  cv::cvtColor(hsv, bgr, cv::COLOR_HSV2BGR);
  const cv::Vec3b c = bgr.at<cv::Vec3b>(0, 0);
  return {static_cast<double>(c[0]), static_cast<double>(c[1]), static_cast<double>(c[2])};
}

void DrawBars(cv::Mat& canvas, cv::Rect area, const Result& result) {
  const size_t count = result.views.size();
  double top = 0;
  std::vector<double> rms;
  for (const ViewResult& view : result.views) {
    top = std::max({top, view.rms_left_px, view.rms_right_px});
    rms.push_back(std::max(view.rms_left_px, view.rms_right_px));
  }
  top = std::max(top * 1.15, 0.05);
  const int plot_left = area.x + 50, plot_bottom = area.y + area.height - 30;
  const int plot_width = area.width - 60, plot_height = area.height - 60;
  const auto y_of = [&](double px) {
    return plot_bottom - static_cast<int>(std::lround(px / top * plot_height));
  };
  for (int tick = 0; tick <= 4; ++tick) {
    const double value = top * tick / 4;
    cv::line(canvas, {plot_left, y_of(value)}, {plot_left + plot_width, y_of(value)}, kGrid);
    Text(canvas, Fixed(value, 2), {area.x + 5, y_of(value) + 4}, 0.4);
  }
  Text(canvas,
       std::string("RMS per view [px], ") + MethodName(result.method) + ": all " +
           Fixed(result.rms_px, 3) + " px",
       {plot_left, area.y + 18}, 0.5);
  if (count == 0) return;
  const double slot = static_cast<double>(plot_width) / count;
  const int bar = std::max(2, static_cast<int>(slot * (result.stereo ? 0.35 : 0.7)));
  for (size_t i = 0; i < count; ++i) {
    const ViewResult& view = result.views[i];
    const int x = plot_left + static_cast<int>(slot * i + slot * 0.15);
    const auto colour = [&](const cv::Scalar& normal) {
      return view.outlier ? kOutlierColour : (view.used ? normal : kGrey);
    };
    cv::rectangle(canvas, cv::Point(x, y_of(view.rms_left_px)), cv::Point(x + bar, plot_bottom),
                  colour(kLeftColour), cv::FILLED);
    if (result.stereo) {
      cv::rectangle(canvas, cv::Point(x + bar, y_of(view.rms_right_px)),
                    cv::Point(x + 2 * bar, plot_bottom), colour(kRightColour), cv::FILLED);
    }
    Text(canvas, std::to_string(i + 1), {x, plot_bottom + 16}, 0.4);
  }
  std::vector<double> sorted = rms;
  std::sort(sorted.begin(), sorted.end());
  const double median = sorted[sorted.size() / 2];
  cv::line(canvas, {plot_left, y_of(median)}, {plot_left + plot_width, y_of(median)}, kBlack, 1,
           cv::LINE_AA);
  Text(canvas, "median", {plot_left + plot_width - 55, y_of(median) - 4}, 0.4);
  cv::line(canvas, {plot_left, plot_bottom}, {plot_left + plot_width, plot_bottom}, kBlack);
}

void DrawScatter(cv::Mat& canvas, cv::Rect area, const Result& result, bool left) {
  double largest = 1.0;
  for (const ViewResult& view : result.views) {
    for (const cv::Point2f& r : left ? view.residuals_left : view.residuals_right) {
      largest = std::max(largest, static_cast<double>(std::hypot(r.x, r.y)));
    }
  }
  const cv::Point centre(area.x + area.width / 2, area.y + area.height / 2 + 10);
  const double radius = 0.5 * std::min(area.width, area.height - 40) - 5;
  const double scale = radius / largest;
  for (const double ring : {0.5, 1.0, 2.0, 4.0}) {
    if (ring > largest) break;
    cv::circle(canvas, centre, static_cast<int>(ring * scale), kGrid, 1, cv::LINE_AA);
    Text(canvas, Fixed(ring, 1), centre + cv::Point(static_cast<int>(ring * scale) + 2, -2), 0.35,
         kGrey);
  }
  cv::line(canvas, centre - cv::Point(static_cast<int>(radius), 0),
           centre + cv::Point(static_cast<int>(radius), 0), kGrid);
  cv::line(canvas, centre - cv::Point(0, static_cast<int>(radius)),
           centre + cv::Point(0, static_cast<int>(radius)), kGrid);
  const double rms = left ? result.rms_left_px : result.rms_right_px;
  Text(canvas,
       std::string(left ? "left" : "right") + " residuals [px], RMS " + Fixed(rms, 3) +
           ", outer ring " + Fixed(largest, 2),
       {area.x + 5, area.y + 15}, 0.45);
  // Views left out first, so that the used ones are drawn over them.
  for (const bool used : {false, true}) {
    for (const ViewResult& view : result.views) {
      if (view.used != used) continue;
      const cv::Scalar colour = used ? (left ? kLeftColour : kRightColour) : kGrey;
      for (const cv::Point2f& r : left ? view.residuals_left : view.residuals_right) {
        const cv::Point at(centre.x + static_cast<int>(std::lround(r.x * scale)),
                           centre.y + static_cast<int>(std::lround(r.y * scale)));
        cv::circle(canvas, at, 2, colour, cv::FILLED, cv::LINE_AA);
      }
    }
  }
}

void DrawCoverage(cv::Mat& canvas, cv::Rect area, const Result& result,
                  const std::vector<View>& views, bool left) {
  const double scale = std::min((area.width - 20.0) / result.image_size.width,
                                (area.height - 40.0) / result.image_size.height);
  const cv::Point origin(area.x + 10, area.y + 30);
  const auto at = [&](const cv::Point2f& pixel) {
    return cv::Point(origin.x + static_cast<int>(std::lround(pixel.x * scale)),
                     origin.y + static_cast<int>(std::lround(pixel.y * scale)));
  };
  cv::rectangle(canvas, origin,
                at(cv::Point2f(static_cast<float>(result.image_size.width),
                               static_cast<float>(result.image_size.height))),
                kBlack);
  Text(canvas,
       std::string(left ? "left" : "right") + " camera: corners of " +
           std::to_string(views.size()) + " views over the " +
           std::to_string(result.image_size.width) + "x" +
           std::to_string(result.image_size.height) + " image",
       {area.x + 10, area.y + 18}, 0.45);
  for (size_t i = 0; i < views.size(); ++i) {
    const std::vector<cv::Point2f>& corners = left ? views[i].left : views[i].right;
    if (corners.empty()) continue;
    const cv::Scalar colour = ViewColour(i, views.size());
    std::vector<cv::Point2f> hull;
    cv::convexHull(corners, hull);
    std::vector<cv::Point> outline;
    for (const cv::Point2f& p : hull) outline.push_back(at(p));
    cv::polylines(canvas, outline, true, colour, 1, cv::LINE_AA);
    for (const cv::Point2f& corner : corners) cv::circle(canvas, at(corner), 2, colour, cv::FILLED);
    Text(canvas, std::to_string(i + 1), outline.empty() ? at(corners[0]) : outline[0], 0.4, colour);
  }
}

}  // namespace

cv::Mat ResidualPlot(const Result& result) {
  const int width = 900, bars_height = 300, scatter_height = 420;
  cv::Mat canvas(bars_height + scatter_height, width, CV_8UC3, kWhite);
  DrawBars(canvas, {0, 0, width, bars_height}, result);
  if (result.stereo) {
    DrawScatter(canvas, {0, bars_height, width / 2, scatter_height}, result, true);
    DrawScatter(canvas, {width / 2, bars_height, width / 2, scatter_height}, result, false);
  } else {
    DrawScatter(canvas, {width / 4, bars_height, width / 2, scatter_height}, result, true);
  }
  return canvas;
}

cv::Mat CoveragePlot(const Result& result, const std::vector<View>& views) {
  const int panel_width = 660;
  const int panel_height = static_cast<int>(40 + (panel_width - 20.0) * result.image_size.height /
                                                     std::max(result.image_size.width, 1)) +
                           10;
  cv::Mat canvas(panel_height, panel_width * (result.stereo ? 2 : 1), CV_8UC3, kWhite);
  DrawCoverage(canvas, {0, 0, panel_width, panel_height}, result, views, true);
  if (result.stereo) {
    DrawCoverage(canvas, {panel_width, 0, panel_width, panel_height}, result, views, false);
  }
  return canvas;
}

}  // namespace rovdepth::calibration
