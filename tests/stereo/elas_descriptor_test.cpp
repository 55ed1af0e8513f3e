// ELAS descriptors: Sobel scaling, tap layout, neutral border, SIMD transpose vs a plain reference.

#include <cstdint>
#include <cstring>
#include <random>
#include <vector>

#include <gtest/gtest.h>

#include "stereo/elas_descriptor.h"

namespace rovdepth::stereo::elas {
namespace {

std::vector<uint8_t> Ramp(int width, int height, int du, int dv) {
  std::vector<uint8_t> image(static_cast<size_t>(width) * height);
  for (int v = 0; v < height; ++v) {
    for (int u = 0; u < width; ++u) image[v * width + u] = static_cast<uint8_t>(du * u + dv * v);
  }
  return image;
}

TEST(ElasDescriptor, ResponseScales) {
  EXPECT_EQ(LinearResponse(0), 128);
  EXPECT_EQ(LinearResponse(16), 132);
  EXPECT_EQ(LinearResponse(-16), 124);
  EXPECT_EQ(LinearResponse(-3), 128);  // truncation toward zero: symmetric
  EXPECT_EQ(LinearResponse(1020), 255);
  EXPECT_EQ(LinearResponse(-1020), 0);
  EXPECT_EQ(CompandedResponse(0), 128);
  EXPECT_EQ(CompandedResponse(1), 132);    // 4 sqrt(1)
  EXPECT_EQ(CompandedResponse(-16), 112);  // 4 sqrt(16)
  EXPECT_EQ(CompandedResponse(1020), 255);
  EXPECT_EQ(CompandedResponse(-1020), 1);
}

// On I = 2u + 3v the Sobel responses are 8 * 2 = 16 (horizontal) and 8 * 3 = 24 (vertical)
// everywhere inside: the 12 horizontal taps read 128 + 16 / 4, the 4 vertical ones 128 + 24 / 4.
TEST(ElasDescriptor, BytesOnKnownPatch) {
  const int width = 40, height = 12;
  const std::vector<uint8_t> image = Ramp(width, height, 2, 3);
  DescriptorImage descriptors;
  descriptors.Compute(image.data(), width, height, width, ResponseScale::kLinear);
  for (int v = 3; v < height - 3; ++v) {
    for (int u = 3; u < width - 3; ++u) {
      const uint8_t* d = descriptors.At(u, v);
      for (int t = 0; t < 12; ++t) ASSERT_EQ(d[t], 132) << "u " << u << " v " << v << " t " << t;
      for (int t = 12; t < 16; ++t) ASSERT_EQ(d[t], 134) << "u " << u << " v " << v << " t " << t;
    }
  }
  DescriptorImage companded;
  companded.Compute(image.data(), width, height, width, ResponseScale::kCompanded);
  const uint8_t* d = companded.At(10, 6);
  EXPECT_EQ(d[0], 128 + 16);   // 4 sqrt(16)
  EXPECT_EQ(d[15], 128 + 19);  // floor(4 sqrt(24)) = 19
}

TEST(ElasDescriptor, BorderIsNeutral) {
  const int width = 30, height = 20;
  std::mt19937 random(3);
  std::vector<uint8_t> image(width * height);
  for (auto& p : image) p = static_cast<uint8_t>(random());
  DescriptorImage descriptors;
  descriptors.Compute(image.data(), width, height, width, ResponseScale::kLinear);
  for (int v = 0; v < height; ++v) {
    for (int u = 0; u < width; ++u) {
      const bool border = u < kDescriptorBorder || v < kDescriptorBorder ||
                          u >= width - kDescriptorBorder || v >= height - kDescriptorBorder;
      if (!border) continue;
      const uint8_t* d = descriptors.At(u, v);
      for (int t = 0; t < kDescriptorBytes; ++t) ASSERT_EQ(d[t], 128);
      EXPECT_EQ(DescriptorTexture(d), 0);
      EXPECT_EQ(descriptors.TextureRow(v)[u], 0);
    }
  }
}

// The 16-pixel SIMD transpose must give exactly the taps of the documented layout, also on rows
// whose width leaves a scalar tail, and with a row stride larger than the width.
TEST(ElasDescriptor, SimdMatchesTapLayout) {
  for (const int width : {21, 37, 64, 83}) {
    const int height = 9;
    const int stride = width + 5;
    std::mt19937 random(width);
    std::vector<uint8_t> image(static_cast<size_t>(stride) * height);
    for (auto& p : image) p = static_cast<uint8_t>(random());
    DescriptorImage descriptors;
    descriptors.Compute(image.data(), width, height, stride, ResponseScale::kLinear);
    auto pixel = [&](int u, int v) { return static_cast<int>(image[v * stride + u]); };
    auto sobel = [&](int u, int v, bool horizontal) {
      if (u < 1 || v < 1 || u >= width - 1 || v >= height - 1) return 128;
      const int response = horizontal ? (pixel(u + 1, v - 1) - pixel(u - 1, v - 1)) +
                                            2 * (pixel(u + 1, v) - pixel(u - 1, v)) +
                                            (pixel(u + 1, v + 1) - pixel(u - 1, v + 1))
                                      : (pixel(u - 1, v + 1) - pixel(u - 1, v - 1)) +
                                            2 * (pixel(u, v + 1) - pixel(u, v - 1)) +
                                            (pixel(u + 1, v + 1) - pixel(u + 1, v - 1));
      return static_cast<int>(LinearResponse(response));
    };
    for (int v = kDescriptorBorder; v < height - kDescriptorBorder; ++v) {
      for (int u = kDescriptorBorder; u < width - kDescriptorBorder; ++u) {
        const uint8_t* d = descriptors.At(u, v);
        ASSERT_EQ(descriptors.TextureRow(v)[u], DescriptorTexture(d)) << "u " << u << " v " << v;
        for (int t = 0; t < 12; ++t) {
          const Tap tap = kHorizontalTaps[t];
          ASSERT_EQ(d[t], sobel(u + tap.du, v + tap.dv, true))
              << "width " << width << " u " << u << " v " << v << " tap " << t;
        }
        for (int t = 0; t < 4; ++t) {
          const Tap tap = kVerticalTaps[t];
          ASSERT_EQ(d[12 + t], sobel(u + tap.du, v + tap.dv, false))
              << "width " << width << " u " << u << " v " << v << " tap " << 12 + t;
        }
      }
    }
  }
}

// A window of rows (as the matcher builds band by band, with a row step when subsampling, and
// reaching into the border rows) holds exactly the rows of a full pass.
TEST(ElasDescriptor, WindowRowsMatchFullComputation) {
  const int width = 70, height = 31;
  std::mt19937 random(17);
  std::vector<uint8_t> image(width * height);
  for (auto& p : image) p = static_cast<uint8_t>(random());
  struct Window {
    int first, step, count;
  };
  for (const ResponseScale scale : {ResponseScale::kLinear, ResponseScale::kCompanded}) {
    DescriptorImage full;
    full.Compute(image.data(), width, height, width, scale);
    SobelPlanes planes;
    planes.Compute(image.data(), width, height, width, scale);
    DescriptorImage window;  // reused: windows of any shape refill it
    for (const Window w :
         {Window{0, 1, 8}, Window{5, 2, 7}, Window{25, 1, 6}, Window{3, 4, 2}, Window{0, 2, 16}}) {
      window.ComputeRows(planes, w.first, w.step, w.count);
      for (int k = 0; k < w.count; ++k) {
        const int v = w.first + k * w.step;
        for (int u = 0; u < width; ++u) {
          ASSERT_EQ(0, std::memcmp(full.At(u, v), window.At(u, v), kDescriptorBytes))
              << "u " << u << " v " << v << " window first " << w.first << " step " << w.step;
          ASSERT_EQ(full.TextureRow(v)[u], window.TextureRow(v)[u]);
        }
      }
    }
  }
}

// One pass for both scales gives the planes of two separate passes (widths around the 16-pixel
// blocks).
TEST(ElasDescriptor, BothScalesInOnePassMatchSeparatePasses) {
  std::mt19937 random(23);
  for (const int width : {9, 17, 18, 33, 70}) {
    const int height = 13;
    std::vector<uint8_t> image(width * height);
    for (auto& p : image) p = static_cast<uint8_t>(random());
    SobelPlanes linear, companded, both_linear, both_companded;
    linear.Compute(image.data(), width, height, width, ResponseScale::kLinear);
    companded.Compute(image.data(), width, height, width, ResponseScale::kCompanded);
    SobelPlanes::ComputeBoth(image.data(), width, height, width, both_linear, both_companded);
    const size_t bytes = static_cast<size_t>(width) * height;
    EXPECT_EQ(0, std::memcmp(linear.horizontal(), both_linear.horizontal(), bytes)) << width;
    EXPECT_EQ(0, std::memcmp(linear.vertical(), both_linear.vertical(), bytes)) << width;
    EXPECT_EQ(0, std::memcmp(companded.horizontal(), both_companded.horizontal(), bytes)) << width;
    EXPECT_EQ(0, std::memcmp(companded.vertical(), both_companded.vertical(), bytes)) << width;
  }
}

TEST(ElasDescriptor, SadAndTexture) {
  uint8_t a[16], b[16];
  int expected = 0, texture = 0;
  for (int k = 0; k < 16; ++k) {
    a[k] = static_cast<uint8_t>(10 * k);
    b[k] = static_cast<uint8_t>(255 - 7 * k);
    expected += std::abs(a[k] - b[k]);
    texture += std::abs(a[k] - 128);
  }
  EXPECT_EQ(DescriptorSad(a, b), expected);
  EXPECT_EQ(DescriptorTexture(a), texture);
  // (byte - 128)^2 / 64: a companded byte of 128 + 4 sqrt(|r|) gives back |r| / 4.
  uint8_t companded[16];
  for (auto& c : companded) c = CompandedResponse(64);  // 128 + 32
  EXPECT_EQ(CompandedTextureOnLinearScale(companded), 16 * 64 / 4);
}

}  // namespace
}  // namespace rovdepth::stereo::elas
