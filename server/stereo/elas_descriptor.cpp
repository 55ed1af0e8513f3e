#include "stereo/elas_descriptor.h"

#include <algorithm>
#include <array>
#include <cmath>
#include <cstddef>
#include <cstring>
#include <type_traits>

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

inline __m128i Widen(const uint8_t* p, bool high) {
  const __m128i bytes = _mm_loadu_si128(reinterpret_cast<const __m128i*>(p));
  return high ? _mm_unpackhi_epi8(bytes, _mm_setzero_si128())
              : _mm_unpacklo_epi8(bytes, _mm_setzero_si128());
}

// ScaledResponse of 8 responses (16-bit lanes, |r| <= 1020) as 8 16-bit values 0..255. The same
// arithmetic as the scalar code: truncating division, single-precision sqrt (correctly rounded
// in both), truncation to int.
template <ResponseScale kScale>
inline __m128i ScaledResponses8(__m128i response) {
  const __m128i offset = _mm_set1_epi16(128);
  const __m128i negative = _mm_srai_epi16(response, 15);
  if constexpr (kScale == ResponseScale::kLinear) {
    static_assert(kLinearDivisor == 4);
    // Division by 4 toward zero: add 3 to negative values before the arithmetic shift.
    const __m128i quotient =
        _mm_srai_epi16(_mm_add_epi16(response, _mm_and_si128(negative, _mm_set1_epi16(3))), 2);
    return _mm_add_epi16(quotient, offset);
  } else {
    const __m128i magnitude = _mm_sub_epi16(_mm_xor_si128(response, negative), negative);
    const __m128 gain = _mm_set1_ps(static_cast<float>(kCompandingGain));
    const __m128i zero = _mm_setzero_si128();
    const __m128 low =
        _mm_mul_ps(gain, _mm_sqrt_ps(_mm_cvtepi32_ps(_mm_unpacklo_epi16(magnitude, zero))));
    const __m128 high =
        _mm_mul_ps(gain, _mm_sqrt_ps(_mm_cvtepi32_ps(_mm_unpackhi_epi16(magnitude, zero))));
    __m128i value = _mm_packs_epi32(_mm_cvttps_epi32(low), _mm_cvttps_epi32(high));
    value = _mm_min_epi16(value, _mm_set1_epi16(127));
    // 128 - value where the response is negative, 128 + value elsewhere.
    return _mm_add_epi16(offset, _mm_sub_epi16(_mm_xor_si128(value, negative), negative));
  }
}

// Output planes of one Sobel pass: either scale may be left out (nullptr).
struct SobelOutputs {
  uint8_t* linear_du = nullptr;
  uint8_t* linear_dv = nullptr;
  uint8_t* companded_du = nullptr;
  uint8_t* companded_dv = nullptr;
};

// Both gradients of the 16 pixels at above/row/below[0..15] (reading one pixel either side),
// computed once and stored at each wanted scale (offset: the pixels' index in the planes).
template <bool kLinear, bool kCompanded>
inline void SixteenSobelResponses(const uint8_t* above, const uint8_t* row, const uint8_t* below,
                                  const SobelOutputs& out, size_t offset) {
  __m128i gradients[2][2];  // [horizontal / vertical][half]
  for (int half = 0; half < 2; ++half) {
    const bool high = half == 1;
    const __m128i above_left = Widen(above - 1, high), above_centre = Widen(above, high),
                  above_right = Widen(above + 1, high);
    const __m128i row_left = Widen(row - 1, high), row_right = Widen(row + 1, high);
    const __m128i below_left = Widen(below - 1, high), below_centre = Widen(below, high),
                  below_right = Widen(below + 1, high);
    gradients[0][half] =
        _mm_add_epi16(_mm_add_epi16(_mm_sub_epi16(above_right, above_left),
                                    _mm_slli_epi16(_mm_sub_epi16(row_right, row_left), 1)),
                      _mm_sub_epi16(below_right, below_left));
    gradients[1][half] =
        _mm_add_epi16(_mm_add_epi16(_mm_sub_epi16(below_left, above_left),
                                    _mm_slli_epi16(_mm_sub_epi16(below_centre, above_centre), 1)),
                      _mm_sub_epi16(below_right, above_right));
  }
  // Unsigned saturation to 0..255 is the scalar clamp.
  auto store = [&](auto scale_tag, uint8_t* du, uint8_t* dv) {
    constexpr ResponseScale kScale = decltype(scale_tag)::value;
    _mm_storeu_si128(reinterpret_cast<__m128i*>(du + offset),
                     _mm_packus_epi16(ScaledResponses8<kScale>(gradients[0][0]),
                                      ScaledResponses8<kScale>(gradients[0][1])));
    _mm_storeu_si128(reinterpret_cast<__m128i*>(dv + offset),
                     _mm_packus_epi16(ScaledResponses8<kScale>(gradients[1][0]),
                                      ScaledResponses8<kScale>(gradients[1][1])));
  };
  if constexpr (kLinear) {
    store(std::integral_constant<ResponseScale, ResponseScale::kLinear>{}, out.linear_du,
          out.linear_dv);
  }
  if constexpr (kCompanded) {
    store(std::integral_constant<ResponseScale, ResponseScale::kCompanded>{}, out.companded_du,
          out.companded_dv);
  }
}

// 3x3 Sobel of the interior at the wanted scales; the 1-pixel border is 128 (no response) so no
// read leaves the image.
template <bool kLinear, bool kCompanded>
void ComputeSobel(const uint8_t* grey, int width, int height, int stride, const SobelOutputs& out) {
  uint8_t* planes[4] = {out.linear_du, out.linear_dv, out.companded_du, out.companded_dv};
  for (uint8_t* plane : planes) {
    if (plane == nullptr) continue;
    // Only the border is set here; every interior value is written below.
    std::memset(plane, 128, width);
    std::memset(plane + static_cast<size_t>(height - 1) * width, 128, width);
    for (int v = 1; v + 1 < height; ++v) {
      plane[static_cast<size_t>(v) * width] = plane[static_cast<size_t>(v) * width + width - 1] =
          128;
    }
  }
  for (int v = 1; v + 1 < height; ++v) {
    const uint8_t* above = grey + static_cast<size_t>(v - 1) * stride;
    const uint8_t* row = grey + static_cast<size_t>(v) * stride;
    const uint8_t* below = grey + static_cast<size_t>(v + 1) * stride;
    const size_t row_offset = static_cast<size_t>(v) * width;
    int u = 1;
    // 16 pixels at a time (reads reach u + 16); the rest, and the reference, below.
    for (; u + 16 < width; u += 16) {
      SixteenSobelResponses<kLinear, kCompanded>(above + u, row + u, below + u, out,
                                                 row_offset + u);
    }
    for (; u + 1 < width; ++u) {
      const int horizontal = (above[u + 1] - above[u - 1]) + 2 * (row[u + 1] - row[u - 1]) +
                             (below[u + 1] - below[u - 1]);
      const int vertical =
          (below[u - 1] - above[u - 1]) + 2 * (below[u] - above[u]) + (below[u + 1] - above[u + 1]);
      if constexpr (kLinear) {
        out.linear_du[row_offset + u] = ScaledResponse<ResponseScale::kLinear>(horizontal);
        out.linear_dv[row_offset + u] = ScaledResponse<ResponseScale::kLinear>(vertical);
      }
      if constexpr (kCompanded) {
        out.companded_du[row_offset + u] = ScaledResponse<ResponseScale::kCompanded>(horizontal);
        out.companded_dv[row_offset + u] = ScaledResponse<ResponseScale::kCompanded>(vertical);
      }
    }
  }
}

// Source plane and offset of tap t (0..15) of the descriptor byte order.
inline const uint8_t* TapPointer(const uint8_t* du, const uint8_t* dv, int width, int u, int v,
                                 int t) {
  const Tap tap = t < 12 ? kHorizontalTaps[t] : kVerticalTaps[t - 12];
  const uint8_t* plane = t < 12 ? du : dv;
  return plane + static_cast<std::ptrdiff_t>(v + tap.dv) * width + (u + tap.du);
}

constexpr int BitReverse4(int x) {
  return ((x & 1) << 3) | ((x & 2) << 1) | ((x & 4) >> 1) | ((x & 8) >> 3);
}
// As a table: the store loops are not unrolled, so the expression would be evaluated per store.
constexpr std::array<int, 16> kBitReverse4 = [] {
  std::array<int, 16> table{};
  for (int x = 0; x < 16; ++x) table[x] = BitReverse4(x);
  return table;
}();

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
    _mm_storeu_si128(reinterpret_cast<__m128i*>(out + kBitReverse4[r] * kDescriptorBytes), a[r]);
    texture[kBitReverse4[r]] = static_cast<uint16_t>(DescriptorTexture(a[r]));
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
    const int pixel = kBitReverse4[r];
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

void SobelPlanes::Resize(int width, int height) {
  if (width != width_ || height != height_) {
    width_ = width;
    height_ = height;
    du_.assign(static_cast<size_t>(width) * height, 128);
    dv_.assign(static_cast<size_t>(width) * height, 128);
  }
}

void SobelPlanes::Compute(const uint8_t* grey, int width, int height, int stride,
                          ResponseScale scale) {
  Resize(width, height);
  if (scale == ResponseScale::kLinear) {
    ComputeSobel<true, false>(grey, width, height, stride, {du_.data(), dv_.data()});
  } else {
    ComputeSobel<false, true>(grey, width, height, stride,
                              {nullptr, nullptr, du_.data(), dv_.data()});
  }
}

void SobelPlanes::ComputeBoth(const uint8_t* grey, int width, int height, int stride,
                              SobelPlanes& linear, SobelPlanes& companded) {
  linear.Resize(width, height);
  companded.Resize(width, height);
  ComputeSobel<true, true>(
      grey, width, height, stride,
      {linear.du_.data(), linear.dv_.data(), companded.du_.data(), companded.dv_.data()});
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
