// The pure helpers: path resolution under a root, content types, texts on the wire.

#include <gtest/gtest.h>

#include <array>
#include <cmath>
#include <cstdint>
#include <filesystem>
#include <fstream>

#include <nlohmann/json.hpp>

#include "net/http_format.h"
#include "net/static_files.h"

namespace rovdepth::net {
namespace {

class ResolveFileUnderTest : public ::testing::Test {
 protected:
  void SetUp() override {
    base_ =
        std::filesystem::temp_directory_path() / ("rovdepth_resolve_" + std::to_string(::getpid()));
    std::filesystem::remove_all(base_);
    std::filesystem::create_directories(base_ / "root" / "sub");
    std::ofstream(base_ / "root" / "index.html") << "page";
    std::ofstream(base_ / "root" / "sub" / "index.html") << "sub page";
    std::ofstream(base_ / "root" / "sub" / "a.js") << "js";
    std::ofstream(base_ / "secret.txt") << "secret";
    std::filesystem::create_symlink(base_ / "secret.txt", base_ / "root" / "out.txt");
    std::filesystem::create_symlink(base_ / "root" / "sub" / "a.js", base_ / "root" / "in.js");
    root_ = std::filesystem::canonical(base_ / "root");
  }
  void TearDown() override { std::filesystem::remove_all(base_); }

  int StatusOf(std::string_view relative) {
    auto result = ResolveFileUnder(root_, relative);
    if (std::holds_alternative<std::filesystem::path>(result)) return 200;
    return std::get<HttpError>(result).status;
  }

  std::filesystem::path base_, root_;
};

TEST_F(ResolveFileUnderTest, FindsFilesAndIndexes) {
  EXPECT_EQ(std::get<std::filesystem::path>(ResolveFileUnder(root_, "")), root_ / "index.html");
  EXPECT_EQ(std::get<std::filesystem::path>(ResolveFileUnder(root_, "sub/")),
            root_ / "sub" / "index.html");
  EXPECT_EQ(std::get<std::filesystem::path>(ResolveFileUnder(root_, "sub/a.js")),
            root_ / "sub" / "a.js");
  // A symlink that stays inside is fine; it resolves to its target.
  EXPECT_EQ(std::get<std::filesystem::path>(ResolveFileUnder(root_, "in.js")),
            root_ / "sub" / "a.js");
}

TEST_F(ResolveFileUnderTest, RefusesEveryWayOut) {
  for (std::string_view bad :
       {"..", "../secret.txt", "sub/../../secret.txt", "sub/..", "./x", "sub/./a.js",
        "%2e%2e/secret.txt", "..%2fsecret.txt", "sub\\..\\..\\secret.txt", "/etc/passwd",
        "//etc/passwd", "sub//a.js", "a\tb"}) {
    EXPECT_EQ(StatusOf(bad), 400) << bad;
  }
  EXPECT_EQ(StatusOf(std::string_view("index.html\0.png", 15)), 400);
  EXPECT_EQ(StatusOf("out.txt"), 404);  // symlink to outside
  EXPECT_EQ(StatusOf(".secret"), 404);  // hidden
  EXPECT_EQ(StatusOf("sub"), 404);      // a folder
  EXPECT_EQ(StatusOf("missing.js"), 404);
}

TEST(ContentTypeTest, KnownExtensionsCaseInsensitive) {
  EXPECT_EQ(ContentTypeFor("a.html"), "text/html; charset=utf-8");
  EXPECT_EQ(ContentTypeFor("a.js"), "text/javascript; charset=utf-8");
  EXPECT_EQ(ContentTypeFor("a.mjs"), "text/javascript; charset=utf-8");
  EXPECT_EQ(ContentTypeFor("a.css"), "text/css; charset=utf-8");
  EXPECT_EQ(ContentTypeFor("a.json"), "application/json");
  EXPECT_EQ(ContentTypeFor("a.js.map"), "application/json");
  EXPECT_EQ(ContentTypeFor("a.svg"), "image/svg+xml");
  EXPECT_EQ(ContentTypeFor("A.PNG"), "image/png");
  EXPECT_EQ(ContentTypeFor("a.jpg"), "image/jpeg");
  EXPECT_EQ(ContentTypeFor("favicon.ico"), "image/x-icon");
  EXPECT_EQ(ContentTypeFor("Makefile"), "application/octet-stream");
}

TEST(HttpFormatTest, UnixSecondsHaveSixDecimals) {
  char text[32];
  ASSERT_GT(FormatUnixSeconds(1796450000123456, text, sizeof text), 0u);
  EXPECT_STREQ(text, "1796450000.123456");
  FormatUnixSeconds(5, text, sizeof text);
  EXPECT_STREQ(text, "0.000005");
  FormatUnixSeconds(-1500000, text, sizeof text);
  EXPECT_STREQ(text, "-1.500000");
  EXPECT_EQ(FormatUnixSeconds(1796450000123456, text, 5), 0u);  // too small: nothing
}

TEST(HttpFormatTest, MjpegPartHeaderCarriesLengthTimestampAndSequence) {
  EncodedImage jpeg;
  jpeg.bytes.assign(1234, 0xff);
  jpeg.sequence = 91;  // the image's own count: not what the header tells
  jpeg.frame_sequence = 87;
  jpeg.capture_unix_us = 1796450000123456;
  char header[kMjpegPartHeaderBytes];
  const size_t n = FormatMjpegPartHeader(jpeg, header, sizeof header);
  EXPECT_EQ(std::string(header, n),
            "--rovdepthframe\r\nContent-Type: image/jpeg\r\nContent-Length: 1234\r\n"
            "X-Timestamp: 1796450000.123456\r\nX-Frame-Sequence: 87\r\n\r\n");
  EXPECT_EQ(FormatMjpegPartHeader(jpeg, header, 20), 0u);
}

// A measured frame at full size: every header, the pixel as measured.
TEST(HttpFormatTest, MjpegPartHeaderCarriesTheFramesMeasurement) {
  EncodedImage jpeg;
  jpeg.bytes.assign(10, 0xff);
  jpeg.frame_sequence = 5;
  jpeg.capture_unix_us = 1796450000000001;
  jpeg.measurement = {.frame_width_px = 1280,
                      .frame_height_px = 960,
                      .image_width_px = 1280,
                      .image_height_px = 960,
                      .nearest_surface_mm = 412.26,
                      .nearest_surface_pixel = std::array<int, 2>{631, 429},
                      .arm_offset_ms = 12.46};
  char header[kMjpegPartHeaderBytes];
  const size_t n = FormatMjpegPartHeader(jpeg, header, sizeof header);
  EXPECT_EQ(std::string(header, n),
            "--rovdepthframe\r\nContent-Type: image/jpeg\r\nContent-Length: 10\r\n"
            "X-Timestamp: 1796450000.000001\r\nX-Frame-Sequence: 5\r\n"
            "X-Nearest-Surface-mm: 412.3\r\nX-Nearest-Surface-Pixel: 631,429\r\n"
            "X-Frame-Size: 1280x960\r\nX-Arm-Offset-ms: 12.5\r\n\r\n");
  // Every length of a buffer too small is refused whole, never a cut header.
  for (size_t size = 0; size < n + 1; ++size)
    EXPECT_EQ(FormatMjpegPartHeader(jpeg, header, size), 0u) << size;
  // The largest header there can be fits the buffer the server keeps per viewer.
  jpeg.frame_sequence = UINT64_MAX;
  jpeg.capture_unix_us = INT64_MIN;
  jpeg.measurement = {.frame_width_px = 999999,
                      .frame_height_px = 999999,
                      .image_width_px = 999999,
                      .image_height_px = 999999,
                      .nearest_surface_mm = 1e12,
                      .nearest_surface_pixel = std::array<int, 2>{999998, 999998},
                      .arm_offset_ms = 1e12};
  EXPECT_GT(FormatMjpegPartHeader(jpeg, header, sizeof header), 0u);
}

TEST(HttpFormatTest, MeasurementHeadersScaleThePixelAndLeaveOutWhatIsUnknown) {
  FrameMeasurement m{.frame_width_px = 1280,
                     .frame_height_px = 960,
                     .image_width_px = 640,
                     .image_height_px = 480,
                     .nearest_surface_mm = 100.0,
                     .nearest_surface_pixel = std::array<int, 2>{1279, 1},
                     .arm_offset_ms = std::nullopt};
  MeasurementHeaders headers = FormatMeasurementHeaders(m);
  ASSERT_EQ(headers.count, 3u);
  EXPECT_EQ(headers.fields[0].name, "X-Nearest-Surface-mm");
  EXPECT_STREQ(headers.fields[0].value, "100.0");
  EXPECT_STREQ(headers.fields[0].lws_name, "x-nearest-surface-mm:");
  EXPECT_EQ(headers.fields[1].name, "X-Nearest-Surface-Pixel");
  EXPECT_STREQ(headers.fields[1].value, "639,0");  // in the pixels of the 640x480 image
  EXPECT_EQ(headers.fields[2].name, "X-Frame-Size");
  EXPECT_STREQ(headers.fields[2].value, "1280x960");  // the full frame, not the image

  // No reading (no pose, or too few points): neither distance nor pixel; joints: the offset.
  m.nearest_surface_mm.reset();
  m.arm_offset_ms = 0.04;
  headers = FormatMeasurementHeaders(m);
  ASSERT_EQ(headers.count, 2u);
  EXPECT_EQ(headers.fields[0].name, "X-Frame-Size");
  EXPECT_EQ(headers.fields[1].name, "X-Arm-Offset-ms");
  EXPECT_STREQ(headers.fields[1].value, "0.0");

  // A distance that is no number is no reading; a placeholder has nothing at all.
  m.nearest_surface_mm = std::nan("");
  m.nearest_surface_pixel.reset();
  EXPECT_EQ(FormatMeasurementHeaders(m).fields[0].name, "X-Frame-Size");
  EXPECT_EQ(FormatMeasurementHeaders(FrameMeasurement{}).count, 0u);
}

TEST(HttpFormatTest, ScalePixelKeepsThePixelWhoseAreaHoldsTheCentre) {
  EXPECT_EQ(ScalePixel(0, 1280, 640), 0);
  EXPECT_EQ(ScalePixel(1, 1280, 640), 0);
  EXPECT_EQ(ScalePixel(2, 1280, 640), 1);
  EXPECT_EQ(ScalePixel(1279, 1280, 640), 639);
  EXPECT_EQ(ScalePixel(1279, 1280, 100), 99);
  EXPECT_EQ(ScalePixel(640, 1280, 100), 50);  // (640.5 * 100 / 1280) = 50.04
  EXPECT_EQ(ScalePixel(99, 100, 300), 298);   // upscaled: the middle of the three
  EXPECT_EQ(ScalePixel(17, 0, 640), 17);      // size unknown: as measured
  EXPECT_EQ(ScalePixel(17, 1280, 1280), 17);
}

TEST(HttpFormatTest, ErrorEnvelopeSurvivesAnyBytes) {
  const auto document =
      nlohmann::json::parse(ErrorEnvelope(404, "not_found", "no route GET /\xff\xfe\"x"));
  EXPECT_EQ(document["error"]["status"], 404);
  EXPECT_EQ(document["error"]["code"], "not_found");
  EXPECT_TRUE(document["error"]["message"].get<std::string>().starts_with("no route GET /"));
}

}  // namespace
}  // namespace rovdepth::net
