// The pure helpers: path resolution under a root, content types, texts on the wire.

#include <gtest/gtest.h>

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
  jpeg.sequence = 87;
  jpeg.capture_unix_us = 1796450000123456;
  char header[256];
  const size_t n = FormatMjpegPartHeader(jpeg, header, sizeof header);
  EXPECT_EQ(std::string(header, n),
            "--rovdepthframe\r\nContent-Type: image/jpeg\r\nContent-Length: 1234\r\n"
            "X-Timestamp: 1796450000.123456\r\nX-Frame-Sequence: 87\r\n\r\n");
  EXPECT_EQ(FormatMjpegPartHeader(jpeg, header, 20), 0u);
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
