#pragma once
// Texts the server sends: the JSON error envelope, timestamps and MJPEG part headers.

#include <cstddef>
#include <cstdint>
#include <string>
#include <string_view>

#include <nlohmann/json.hpp>

#include "net/backend.h"

namespace rovdepth::net {

// The boundary between MJPEG parts (Content-Type: multipart/x-mixed-replace;boundary=...).
inline constexpr std::string_view kMjpegBoundary = "rovdepthframe";

// The one error document of every route:
//   {"error": {"status": 404, "code": "not_found", "message": "no route GET /foo"}}
// which may carry more: "problems": [{"path", "value", "expected"}] (one per offending JSON
// pointer, from net::ParameterApi or a refused body) and "at_byte" (where a body stopped being
// JSON). Bytes that are not UTF-8 (a request path may hold any) are replaced, never thrown on.
std::string ErrorEnvelope(int status, std::string_view code, std::string_view message);
// The same as a document, for answers that add "problems" or "at_byte" (serialise it with
// error_handler_t::replace).
nlohmann::json ErrorDocument(int status, std::string_view code, std::string_view message);

// Unix time in seconds with 6 decimals ("1796450000.123456"), as X-Timestamp carries it.
// Writes into `out` (at least 32 bytes) and returns the length.
size_t FormatUnixSeconds(int64_t unix_us, char* out, size_t out_size);

// The headers that tell what the frame of an image measured (FrameMeasurement), those that
// apply, in this order:
//   X-Nearest-Surface-mm: 412.3      (1 decimal; absent without a reading or without a pose)
//   X-Nearest-Surface-Pixel: 320,240 (integers u,v in the pixels of THIS image: scaled from the
//                                     full frame when the image is a smaller variant)
//   X-Frame-Size: 1280x960           (the full frame; absent for a placeholder)
//   X-Arm-Offset-ms: 12.5            (1 decimal; absent without joints)
// Fixed-size, so that a stream part is formatted without allocating.
struct HeaderField {
  std::string_view name;  // as above
  const char* lws_name;   // the same, lower case with a colon, as lws takes it (static)
  char value[32];
};
struct MeasurementHeaders {
  HeaderField fields[4];
  size_t count = 0;
};
MeasurementHeaders FormatMeasurementHeaders(const FrameMeasurement& measurement);

// Where pixel `u` of a `frame_px`-wide frame lies in the same picture resized to `image_px`
// (the pixel whose area holds that pixel's centre); `u` itself when either size is unknown.
int ScalePixel(int u, int frame_px, int image_px);

// The header block that opens one MJPEG part, boundary line included:
//   --rovdepthframe\r\nContent-Type: image/jpeg\r\nContent-Length: N\r\n
//   X-Timestamp: <capture s>\r\nX-Frame-Sequence: S\r\n<measurement headers>\r\n
// with S the stereo frame shown (EncodedImage::frame_sequence, as telemetry's "sequence") and
// the measurement headers of FormatMeasurementHeaders. The JPEG bytes and a closing "\r\n"
// follow it. Writes into `out` (kMjpegPartHeaderBytes suffice) without allocating; returns the
// length, or 0 if `out` is too small.
inline constexpr size_t kMjpegPartHeaderBytes = 512;
size_t FormatMjpegPartHeader(const EncodedImage& jpeg, char* out, size_t out_size);

}  // namespace rovdepth::net
