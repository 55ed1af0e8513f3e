#include "net/http_format.h"

#include <algorithm>
#include <cinttypes>
#include <cmath>
#include <cstdio>

#include <nlohmann/json.hpp>

namespace rovdepth::net {

nlohmann::json ErrorDocument(int status, std::string_view code, std::string_view message) {
  return {{"error", {{"status", status}, {"code", code}, {"message", message}}}};
}

std::string ErrorEnvelope(int status, std::string_view code, std::string_view message) {
  return ErrorDocument(status, code, message)
      .dump(-1, ' ', false, nlohmann::json::error_handler_t::replace);
}

size_t FormatUnixSeconds(int64_t unix_us, char* out, size_t out_size) {
  const bool negative = unix_us < 0;
  // Magnitude as unsigned so that INT64_MIN does not overflow.
  const uint64_t magnitude =
      negative ? uint64_t{0} - static_cast<uint64_t>(unix_us) : static_cast<uint64_t>(unix_us);
  const int n = std::snprintf(out, out_size, "%s%" PRIu64 ".%06" PRIu64, negative ? "-" : "",
                              magnitude / 1000000, magnitude % 1000000);
  return n < 0 || static_cast<size_t>(n) >= out_size ? 0 : static_cast<size_t>(n);
}

int ScalePixel(int u, int frame_px, int image_px) {
  if (frame_px <= 0 || image_px <= 0 || frame_px == image_px) return u;
  const int scaled = static_cast<int>((u + 0.5) * image_px / frame_px);
  return std::clamp(scaled, 0, image_px - 1);
}

MeasurementHeaders FormatMeasurementHeaders(const FrameMeasurement& m) {
  MeasurementHeaders headers;
  auto add = [&](std::string_view name, const char* lws_name, const char* format, auto... values) {
    HeaderField& field = headers.fields[headers.count];
    const int n = std::snprintf(field.value, sizeof field.value, format, values...);
    if (n <= 0 || static_cast<size_t>(n) >= sizeof field.value) return;  // cannot happen
    field.name = name;
    field.lws_name = lws_name;
    ++headers.count;
  };
  // A distance that is not finite is no reading (a header must never say "nan").
  // Rounded half away from zero first, as the telemetry and status numbers are (printf alone
  // rounds the binary value: 142.25 would be "142.2" here and 142.3 there).
  const auto tenths = [](double value) { return std::round(value * 10) / 10; };
  const bool reading = m.nearest_surface_mm && std::isfinite(*m.nearest_surface_mm);
  if (reading)
    add("X-Nearest-Surface-mm", "x-nearest-surface-mm:", "%.1f", tenths(*m.nearest_surface_mm));
  if (reading && m.nearest_surface_pixel)
    add("X-Nearest-Surface-Pixel", "x-nearest-surface-pixel:", "%d,%d",
        ScalePixel((*m.nearest_surface_pixel)[0], m.frame_width_px, m.image_width_px),
        ScalePixel((*m.nearest_surface_pixel)[1], m.frame_height_px, m.image_height_px));
  if (m.frame_width_px > 0 && m.frame_height_px > 0)
    add("X-Frame-Size", "x-frame-size:", "%dx%d", m.frame_width_px, m.frame_height_px);
  if (m.arm_offset_ms && std::isfinite(*m.arm_offset_ms))
    add("X-Arm-Offset-ms", "x-arm-offset-ms:", "%.1f", tenths(*m.arm_offset_ms));
  return headers;
}

size_t FormatMjpegPartHeader(const EncodedImage& jpeg, char* out, size_t out_size) {
  char timestamp[32];
  if (FormatUnixSeconds(jpeg.capture_unix_us, timestamp, sizeof timestamp) == 0) return 0;
  const int n = std::snprintf(out, out_size,
                              "--%.*s\r\n"
                              "Content-Type: image/jpeg\r\n"
                              "Content-Length: %zu\r\n"
                              "X-Timestamp: %s\r\n"
                              "X-Frame-Sequence: %" PRIu64 "\r\n",
                              static_cast<int>(kMjpegBoundary.size()), kMjpegBoundary.data(),
                              jpeg.bytes.size(), timestamp, jpeg.frame_sequence);
  if (n < 0 || static_cast<size_t>(n) >= out_size) return 0;
  size_t length = static_cast<size_t>(n);
  const MeasurementHeaders headers = FormatMeasurementHeaders(jpeg.measurement);
  for (size_t i = 0; i < headers.count; ++i) {
    const HeaderField& field = headers.fields[i];
    const int m =
        std::snprintf(out + length, out_size - length, "%.*s: %s\r\n",
                      static_cast<int>(field.name.size()), field.name.data(), field.value);
    if (m < 0 || static_cast<size_t>(m) >= out_size - length) return 0;
    length += static_cast<size_t>(m);
  }
  if (length + 2 >= out_size) return 0;
  out[length++] = '\r';
  out[length++] = '\n';
  out[length] = '\0';
  return length;
}

}  // namespace rovdepth::net
