#include "stereo/elas_descriptor.h"

#include <algorithm>
#include <cmath>
#include <cstring>

namespace rovdepth::stereo::elas {

uint8_t CompandedResponse(int response) {
  // Single precision, as in the vectorised Sobel loop: floor(4 sqrt(r)) never lies within float
  // rounding of an integer for integer r <= 1020 unless it is one exactly.
  const float magnitude =
      static_cast<float>(kCompandingGain) * std::sqrt(static_cast<float>(std::abs(response)));
  const int value = std::min(127, static_cast<int>(magnitude));
  return static_cast<uint8_t>(response < 0 ? 128 - value : 128 + value);
}

uint8_t LinearResponse(int response) {
  return static_cast<uint8_t>(std::clamp(128 + response / kLinearDivisor, 0, 255));
}

namespace {

// The byte of a Sobel response, written so that the compiler vectorises the row loop.
template <ResponseScale kScale>
inline uint8_t ScaledResponse(int response) {
  if constexpr (kScale == ResponseScale::kLinear) {
    return static_cast<uint8_t>(std::clamp(128 + response / kLinearDivisor, 0, 255));
  } else {
    const float magnitude =
        static_cast<float>(kCompandingGain) * std::sqrt(static_cast<float>(std::abs(response)));
    const int value = std::min(127, static_cast<int>(magnitude));
    return static_cast<uint8_t>(response < 0 ? 128 - value : 128 + value);
  }
}

// 3x3 Sobel of the interior; the 1-pixel border is 128 (no response) so no read leaves the image.
template <ResponseScale kScale>
void ComputeSobel(const uint8_t* grey, int width, int height, int stride, uint8_t* du,
                  uint8_t* dv) {
  // Only the border is set here; every interior value is written below.
  std::memset(du, 128, width);
  std::memset(dv, 128, width);
  std::memset(du + static_cast<size_t>(height - 1) * width, 128, width);
  std::memset(dv + static_cast<size_t>(height - 1) * width, 128, width);
  for (int v = 1; v + 1 < height; ++v) {
    du[static_cast<size_t>(v) * width] = dv[static_cast<size_t>(v) * width] = 128;
    du[static_cast<size_t>(v) * width + width - 1] =
        dv[static_cast<size_t>(v) * width + width - 1] = 128;
  }
  for (int v = 1; v + 1 < height; ++v) {
    const uint8_t* above = grey + static_cast<size_t>(v - 1) * stride;
    const uint8_t* row = grey + static_cast<size_t>(v) * stride;
    const uint8_t* below = grey + static_cast<size_t>(v + 1) * stride;
    uint8_t* out_du = du + static_cast<size_t>(v) * width;
    uint8_t* out_dv = dv + static_cast<size_t>(v) * width;
    // Plain integer loops: the compiler vectorises them (SSE2/AVX2).
    for (int u = 1; u + 1 < width; ++u) {
      const int horizontal = (above[u + 1] - above[u - 1]) + 2 * (row[u + 1] - row[u - 1]) +
                             (below[u + 1] - below[u - 1]);
      const int vertical =
          (below[u - 1] - above[u - 1]) + 2 * (below[u] - above[u]) + (below[u + 1] - above[u + 1]);
      out_du[u] = ScaledResponse<kScale>(horizontal);
      out_dv[u] = ScaledResponse<kScale>(vertical);
    }
  }
}

// Source plane and offset of tap t (0..15) of the descriptor byte order.
inline const uint8_t* TapPointer(const uint8_t* du, const uint8_t* dv, int width, int u, int v,
                                 int t) {
  const Tap tap = t < 12 ? kHorizontalTaps[t] : kVerticalTaps[t - 12];
  const uint8_t* plane = t < 12 ? du : dv;
  return plane + static_cast<ptrdiff_t>(v + tap.dv) * width + (u + tap.du);
}

constexpr int BitReverse4(int x) {
  return ((x & 1) << 3) | ((x & 2) << 1) | ((x & 4) >> 1) | ((x & 8) >> 3);
}

// Descriptors of 16 consecutive pixels: 16 tap loads (tap t of pixels u0..u0+15) and a 16x16 byte
// transpose in 4 unpack stages. After the 4 stages register r holds pixel BitReverse4(r).
inline void SixteenDescriptors(const uint8_t* du, const uint8_t* dv, int width, int u0, int v,
                               uint8_t* out, uint16_t* texture) {
  __m128i a[16];
  __m128i b[16];
  for (int t = 0; t < 16; ++t) {
    a[t] = _mm_loadu_si128(reinterpret_cast<const __m128i*>(TapPointer(du, dv, width, u0, v, t)));
  }
  for (int i = 0; i < 8; ++i) {
    b[i] = _mm_unpacklo_epi8(a[2 * i], a[2 * i + 1]);
    b[i + 8] = _mm_unpackhi_epi8(a[2 * i], a[2 * i + 1]);
  }
  for (int i = 0; i < 8; ++i) {
    a[i] = _mm_unpacklo_epi16(b[2 * i], b[2 * i + 1]);
    a[i + 8] = _mm_unpackhi_epi16(b[2 * i], b[2 * i + 1]);
  }
  for (int i = 0; i < 8; ++i) {
    b[i] = _mm_unpacklo_epi32(a[2 * i], a[2 * i + 1]);
    b[i + 8] = _mm_unpackhi_epi32(a[2 * i], a[2 * i + 1]);
  }
  for (int i = 0; i < 8; ++i) {
    a[i] = _mm_unpacklo_epi64(b[2 * i], b[2 * i + 1]);
    a[i + 8] = _mm_unpackhi_epi64(b[2 * i], b[2 * i + 1]);
  }
  for (int r = 0; r < 16; ++r) {
    _mm_storeu_si128(reinterpret_cast<__m128i*>(out + BitReverse4(r) * kDescriptorBytes), a[r]);
    texture[BitReverse4(r)] = static_cast<uint16_t>(DescriptorTexture(a[r]));
  }
}

// The same for 32 pixels: AVX2 unpacks work within each 128-bit lane, so one pass performs the
// 16x16 transposes of pixels u0..u0+15 (low lanes) and u0+16..u0+31 (high lanes) at once.
__attribute__((target("avx2"))) void ThirtyTwoDescriptors(const uint8_t* du, const uint8_t* dv,
                                                          int width, int u0, int v, uint8_t* out,
                                                          uint16_t* texture) {
  __m256i a[16];
  __m256i b[16];
  for (int t = 0; t < 16; ++t) {
    a[t] =
        _mm256_loadu_si256(reinterpret_cast<const __m256i*>(TapPointer(du, dv, width, u0, v, t)));
  }
  for (int i = 0; i < 8; ++i) {
    b[i] = _mm256_unpacklo_epi8(a[2 * i], a[2 * i + 1]);
    b[i + 8] = _mm256_unpackhi_epi8(a[2 * i], a[2 * i + 1]);
  }
  for (int i = 0; i < 8; ++i) {
    a[i] = _mm256_unpacklo_epi16(b[2 * i], b[2 * i + 1]);
    a[i + 8] = _mm256_unpackhi_epi16(b[2 * i], b[2 * i + 1]);
  }
  for (int i = 0; i < 8; ++i) {
    b[i] = _mm256_unpacklo_epi32(a[2 * i], a[2 * i + 1]);
    b[i + 8] = _mm256_unpackhi_epi32(a[2 * i], a[2 * i + 1]);
  }
  for (int i = 0; i < 8; ++i) {
    a[i] = _mm256_unpacklo_epi64(b[2 * i], b[2 * i + 1]);
    a[i + 8] = _mm256_unpackhi_epi64(b[2 * i], b[2 * i + 1]);
  }
  const __m256i neutral = _mm256_set1_epi8(static_cast<char>(128));
  for (int r = 0; r < 16; ++r) {
    const int pixel = BitReverse4(r);
    _mm_storeu_si128(reinterpret_cast<__m128i*>(out + pixel * kDescriptorBytes),
                     _mm256_castsi256_si128(a[r]));
    _mm_storeu_si128(reinterpret_cast<__m128i*>(out + (pixel + 16) * kDescriptorBytes),
                     _mm256_extracti128_si256(a[r], 1));
    const __m256i sums = _mm256_sad_epu8(a[r], neutral);
    texture[pixel] =
        static_cast<uint16_t>(_mm256_extract_epi16(sums, 0) + _mm256_extract_epi16(sums, 4));
    texture[pixel + 16] =
        static_cast<uint16_t>(_mm256_extract_epi16(sums, 8) + _mm256_extract_epi16(sums, 12));
  }
}

}  // namespace

void SobelPlanes::Compute(const uint8_t* grey, int width, int height, int stride,
                          ResponseScale scale) {
  if (width != width_ || height != height_) {
    width_ = width;
    height_ = height;
    du_.assign(static_cast<size_t>(width) * height, 128);
    dv_.assign(static_cast<size_t>(width) * height, 128);
  }
  if (scale == ResponseScale::kLinear) {
    ComputeSobel<ResponseScale::kLinear>(grey, width, height, stride, du_.data(), dv_.data());
  } else {
    ComputeSobel<ResponseScale::kCompanded>(grey, width, height, stride, du_.data(), dv_.data());
  }
}

void DescriptorImage::Compute(const uint8_t* grey, int width, int height, int stride,
                              ResponseScale scale) {
  own_planes_.Compute(grey, width, height, stride, scale);
  ComputeRows(own_planes_, 0, 1, height);
}

void DescriptorImage::Reserve(int width, int row_count) {
  const size_t pixels = static_cast<size_t>(width) * row_count;
  if (descriptors_.size() < pixels * kDescriptorBytes) {
    descriptors_.resize(pixels * kDescriptorBytes);
    texture_.resize(pixels);
  }
}

void DescriptorImage::ComputeRows(const SobelPlanes& planes, int first_row, int row_step,
                                  int row_count) {
  const int width = planes.width();
  const int height = planes.height();
  width_ = width;
  height_ = height;
  first_row_ = first_row;
  row_step_ = row_step;
  Reserve(width, row_count);
  const int border = kDescriptorBorder;
  const size_t row_bytes = static_cast<size_t>(width) * kDescriptorBytes;
  const uint8_t* du = planes.horizontal();
  const uint8_t* dv = planes.vertical();
  const bool use_avx2 = __builtin_cpu_supports("avx2");
  for (int k = 0; k < row_count; ++k) {
    const int v = first_row + k * row_step;
    uint8_t* row = descriptors_.data() + static_cast<size_t>(k) * row_bytes;
    uint16_t* texture = texture_.data() + static_cast<size_t>(k) * width;
    // Rows and columns within the border get the neutral descriptor (texture 0).
    if (v < border || v >= height - border) {
      std::memset(row, 128, row_bytes);
      std::fill(texture, texture + width, uint16_t{0});
      continue;
    }
    const int side = std::min(border, width);
    std::memset(row, 128, static_cast<size_t>(side) * kDescriptorBytes);
    std::memset(row + row_bytes - static_cast<size_t>(side) * kDescriptorBytes, 128,
                static_cast<size_t>(side) * kDescriptorBytes);
    std::fill(texture, texture + side, uint16_t{0});
    std::fill(texture + width - side, texture + width, uint16_t{0});
    int u = border;
    // Taps reach 2 columns right of the last pixel of a block.
    if (use_avx2) {
      for (; u + 31 + 2 < width; u += 32) {
        ThirtyTwoDescriptors(du, dv, width, u, v, row + static_cast<size_t>(u) * kDescriptorBytes,
                             texture + u);
      }
    }
    for (; u + 15 + 2 < width; u += 16) {
      SixteenDescriptors(du, dv, width, u, v, row + static_cast<size_t>(u) * kDescriptorBytes,
                         texture + u);
    }
    for (; u < width - border; ++u) {
      uint8_t* out = row + static_cast<size_t>(u) * kDescriptorBytes;
      for (int t = 0; t < 16; ++t) out[t] = *TapPointer(du, dv, width, u, v, t);
      texture[u] = static_cast<uint16_t>(DescriptorTexture(out));
    }
  }
}

}  // namespace rovdepth::stereo::elas
