// Disparity and ground-truth readers from memory: ReadPfmFromMemory (the parser behind ReadPfm)
// and DecodeGroundTruth (behind ReadGroundTruth) in its three encodings. The first byte picks
// the encoding and the invalid-value convention; the rest is the file.
//
// Invariants: a decoded map is non-empty CV_32FC1 whose values are finite and >= 0 or exactly
// kInvalidDisparity; a PFM's size fits the bytes it came from; a refusal has a message.

#include <cmath>
#include <cstddef>
#include <cstdint>
#include <cstdlib>
#include <string>
#include <string_view>

#include <opencv2/core.hpp>

#include "fuzz_check.h"
#include "stereo/disparity.h"
#include "stereo/stereo_io.h"

namespace {

using rovdepth::stereo::GroundTruthEncoding;

}  // namespace

extern "C" int LLVMFuzzerInitialize(int*, char***) {
  // OpenCV allocates the whole image a PNG header announces before decoding (up to 2^30
  // pixels): bounded here so that the run measures our code, not the machine's memory. Read by
  // OpenCV once, at its first decode.
  ::setenv("OPENCV_IO_MAX_IMAGE_PIXELS", "4194304", 1);
  cv::setNumThreads(0);
  return 0;
}

extern "C" int LLVMFuzzerTestOneInput(const uint8_t* data, size_t size) {
  if (size == 0) return 0;
  const std::string_view bytes(reinterpret_cast<const char*>(data + 1), size - 1);
  const std::string name = "fuzz-input";
  const uint8_t mode = data[0];

  if (mode % 4 == 3) {
    cv::Mat raw;
    if (auto why = rovdepth::stereo::ReadPfmFromMemory(bytes, name, raw)) {
      FUZZ_CHECK(why->find(name) != std::string::npos, "PFM refusal without the name");
      return 0;
    }
    FUZZ_CHECK(raw.type() == CV_32FC1 && !raw.empty(), "PFM read gave a bad Mat");
    FUZZ_CHECK(raw.total() * sizeof(float) <= bytes.size(), "PFM larger than its bytes");
    return 0;
  }
  GroundTruthEncoding encoding;
  encoding.format = mode % 4 == 0   ? GroundTruthEncoding::Format::kPng8
                    : mode % 4 == 1 ? GroundTruthEncoding::Format::kPng16
                                    : GroundTruthEncoding::Format::kPfm;
  encoding.invalid = (mode / 4) % 3 == 0   ? GroundTruthEncoding::Invalid::kZero
                     : (mode / 4) % 3 == 1 ? GroundTruthEncoding::Invalid::kInfinity
                                           : GroundTruthEncoding::Invalid::kNone;
  encoding.scale = (mode / 16) % 2 ? 256.0 : 1.0;
  cv::Mat disparity;
  if (auto why = rovdepth::stereo::DecodeGroundTruth(bytes, name, encoding, disparity)) {
    FUZZ_CHECK(!why->empty(), "refusal without a message");
    return 0;
  }
  FUZZ_CHECK(disparity.type() == CV_32FC1 && !disparity.empty(), "ground truth gave a bad Mat");
  for (int v = 0; v < disparity.rows; ++v) {
    const float* row = disparity.ptr<float>(v);
    for (int u = 0; u < disparity.cols; ++u) {
      const float d = row[u];
      FUZZ_CHECK(d == rovdepth::stereo::kInvalidDisparity || (std::isfinite(d) && d >= 0),
                 "disparity %g at (%d, %d)", static_cast<double>(d), u, v);
    }
  }
  return 0;
}
