#pragma once
// ELAS pixel descriptors (Geiger, Roser, Urtasun, ACCV 2010, Sec. 2): 3x3 Sobel responses of the
// grey image, offset to 128 and saturated to 8 bits, sampled on a sparse pattern around each
// pixel into 16 bytes, one SSE register, compared by the sum of absolute differences.

#include <immintrin.h>

#include <cstdint>
#include <vector>

namespace rovdepth::stereo::elas {

inline constexpr int kDescriptorBytes = 16;
inline constexpr int kMaxSobelResponse = 1020;
// Two scales of the Sobel response r (-1020 .. 1020) to a byte around 128:
// linear, 128 + r / kLinearDivisor (truncated toward zero, saturated): faint gradients vanish
// and strong edges dominate the SAD, which suits dense matching of noisy real images;
// companded, 128 + sign(r) floor(kCompandingGain sqrt(|r|)) (never saturates): faint texture
// keeps steps of its own, which finds support points inside weakly textured surfaces.
enum class ResponseScale { kLinear, kCompanded };
inline constexpr int kLinearDivisor = 4;
inline constexpr double kCompandingGain = 4.0;
uint8_t LinearResponse(int response);
uint8_t CompandedResponse(int response);
// A descriptor needs its taps (and their Sobel 3x3 support) inside the image: pixels closer than
// this to the border get the neutral descriptor (all 128, texture 0).
inline constexpr int kDescriptorBorder = 2;

struct Tap {
  int du;
  int dv;
};
// Byte order of a descriptor. Bytes 0..11: horizontal gradient on a radius-2 diamond (11
// positions, the centre twice, which weights the pixel itself); bytes 12..15: vertical gradient
// of the 4-neighbourhood.
inline constexpr Tap kHorizontalTaps[12] = {{0, -2}, {-1, -1}, {1, -1}, {-2, 0}, {-1, 0}, {0, 0},
                                            {0, 0},  {1, 0},   {2, 0},  {-1, 1}, {1, 1},  {0, 2}};
inline constexpr Tap kVerticalTaps[4] = {{0, -1}, {-1, 0}, {1, 0}, {0, 1}};

// The 3x3 Sobel responses of one image at one scale, as bytes around 128 (the 1-pixel border is
// 128). Two planes of width x height bytes: what the descriptors are sampled from.
class SobelPlanes {
 public:
  // Resizes the planes only when the size changes. grey: CV_8UC1 pixels with a row stride in
  // bytes.
  void Compute(const uint8_t* grey, int width, int height, int stride, ResponseScale scale);
  // Both scales in one pass over the image (the gradients are computed once).
  static void ComputeBoth(const uint8_t* grey, int width, int height, int stride,
                          SobelPlanes& linear, SobelPlanes& companded);
  int width() const { return width_; }
  int height() const { return height_; }
  const uint8_t* horizontal() const { return du_.data(); }
  const uint8_t* vertical() const { return dv_.data(); }

 private:
  void Resize(int width, int height);

  int width_ = 0;
  int height_ = 0;
  std::vector<uint8_t> du_;
  std::vector<uint8_t> dv_;
};

// Descriptors of one image, kDescriptorBytes per pixel, for all rows or for a window of rows
// (first_row + k * row_step, k < row_count): the matcher builds them band by band right where
// they are matched, so they stay in cache and a frame never holds them all (4 x 16 bytes per
// pixel would be ~79 MB at 1280x960). At(u, v) is valid for rows of the window only.
class DescriptorImage {
 public:
  // All rows of `grey` (tests and diagnostics; keeps its own Sobel planes).
  void Compute(const uint8_t* grey, int width, int height, int stride, ResponseScale scale);
  // The window's rows from `planes`. Buffers grow only when the window needs more rows.
  void ComputeRows(const SobelPlanes& planes, int first_row, int row_step, int row_count);
  // Grows the buffers to hold row_count rows of `width` pixels (so that a later ComputeRows of that
  // size allocates nothing).
  void Reserve(int width, int row_count);
  int width() const { return width_; }
  int height() const { return height_; }
  const uint8_t* Row(int v) const {
    return descriptors_.data() + static_cast<size_t>(Slot(v)) * width_ * kDescriptorBytes;
  }
  const uint8_t* At(int u, int v) const {
    return Row(v) + static_cast<size_t>(u) * kDescriptorBytes;
  }
  // Sobel planes of a full Compute (for tests and diagnostics).
  const uint8_t* horizontal_sobel() const { return own_planes_.horizontal(); }
  const uint8_t* vertical_sobel() const { return own_planes_.vertical(); }
  const uint8_t* data() const { return descriptors_.data(); }
  // DescriptorTexture of every pixel of row v, computed with the descriptors.
  const uint16_t* TextureRow(int v) const {
    return texture_.data() + static_cast<size_t>(Slot(v)) * width_;
  }

 private:
  int Slot(int v) const { return row_step_ == 1 ? v - first_row_ : (v - first_row_) / row_step_; }

  int width_ = 0;
  int height_ = 0;
  int first_row_ = 0;
  int row_step_ = 1;
  std::vector<uint8_t> descriptors_;
  std::vector<uint16_t> texture_;
  SobelPlanes own_planes_;
};

inline __m128i LoadDescriptor(const uint8_t* d) {
  return _mm_loadu_si128(reinterpret_cast<const __m128i*>(d));
}

// Sum of absolute differences of two descriptors (SSE2 psadbw).
inline int DescriptorSad(__m128i a, const uint8_t* b) {
  const __m128i s = _mm_sad_epu8(a, LoadDescriptor(b));
  return _mm_cvtsi128_si32(s) + _mm_extract_epi16(s, 4);
}
inline int DescriptorSad(const uint8_t* a, const uint8_t* b) {
  return DescriptorSad(LoadDescriptor(a), b);
}

// Texture of a descriptor: sum over its 16 bytes of |byte - 128|, i.e. the SAD against the
// neutral descriptor. 0 on flat image regions and at the border.
inline int DescriptorTexture(__m128i a) {
  const __m128i s = _mm_sad_epu8(a, _mm_set1_epi8(static_cast<char>(128)));
  return _mm_cvtsi128_si32(s) + _mm_extract_epi16(s, 4);
}
inline int DescriptorTexture(const uint8_t* a) { return DescriptorTexture(LoadDescriptor(a)); }

// Texture of a companded descriptor on the linear scale without its quantisation: since
// byte - 128 ~ kCompandingGain sqrt(|r|), sum (byte - 128)^2 / (gain^2 kLinearDivisor) ~
// sum |r| / kLinearDivisor, the texture that LinearResponse bytes would have before truncation.
inline int CompandedTextureOnLinearScale(const uint8_t* companded) {
  const __m128i bytes = LoadDescriptor(companded);
  const __m128i offset = _mm_set1_epi8(static_cast<char>(128));
  // |byte - 128| as 16-bit lanes, squared and pairwise summed by pmaddwd.
  const __m128i magnitude =
      _mm_or_si128(_mm_subs_epu8(bytes, offset), _mm_subs_epu8(offset, bytes));
  const __m128i zero = _mm_setzero_si128();
  const __m128i low = _mm_unpacklo_epi8(magnitude, zero);
  const __m128i high = _mm_unpackhi_epi8(magnitude, zero);
  __m128i sum = _mm_add_epi32(_mm_madd_epi16(low, low), _mm_madd_epi16(high, high));
  sum = _mm_add_epi32(sum, _mm_shuffle_epi32(sum, _MM_SHUFFLE(1, 0, 3, 2)));
  sum = _mm_add_epi32(sum, _mm_shuffle_epi32(sum, _MM_SHUFFLE(2, 3, 0, 1)));
  constexpr int kScale = static_cast<int>(kCompandingGain * kCompandingGain) * kLinearDivisor;
  return _mm_cvtsi128_si32(sum) / kScale;
}

}  // namespace rovdepth::stereo::elas
