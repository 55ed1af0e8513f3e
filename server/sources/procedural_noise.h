#pragma once
// Procedural noise for the synthetic dive: lattice hashing, gradient (Perlin-style) noise in 2-D
// and 3-D, smooth value noise, and fractal sums of octaves. Solid (3-D) noise is evaluated at the
// surface point itself, so both cameras of the rig see the same texture on the same point.
//
// Everything is a pure function of its arguments (no tables, no state), so it is thread-safe.

#include <cmath>
#include <cstdint>

namespace rovdepth::sources::noise {

// A well-mixed 32-bit hash of a lattice point and a seed: the coordinates are spread by large odd
// multipliers, then the "lowbias32" integer finaliser (C. Wellons) mixes all bits.
inline uint32_t HashLattice(int32_t x, int32_t y, int32_t z, uint32_t seed) {
  uint32_t h = (seed * 0x9E3779B9u) ^ (static_cast<uint32_t>(x) * 0x8DA6B343u) ^
               (static_cast<uint32_t>(y) * 0xD8163841u) ^ (static_cast<uint32_t>(z) * 0xCB1AB31Fu);
  h ^= h >> 16;
  h *= 0x7FEB352Du;
  h ^= h >> 15;
  h *= 0x846CA68Bu;
  h ^= h >> 16;
  return h;
}

// Lattice cell of a coordinate: baseline x86-64 has no rounding instruction, and floor() as a
// library call costs more than the rest of a noise lookup. Valid for |x| < 2^31.
inline int32_t FloorToInt(double x) {
  const auto truncated = static_cast<int32_t>(x);
  return truncated - static_cast<int32_t>(x < truncated);
}

// Quintic fade: C2 continuity of the interpolated noise (and so continuous normals).
inline double Fade(double t) { return t * t * t * (t * (t * 6 - 15) + 10); }
inline double Lerp(double a, double b, double t) { return a + t * (b - a); }

// Gradient tables, indexed by hash bits (lookups rather than a switch: the hash is random, so a
// branch per lattice corner would be mispredicted half the time). 3-D: the 12 cube-edge
// directions plus 4 of them repeated (Perlin 2002); 2-D: 8 unit directions.
inline constexpr double kGradient3[16][3] = {
    {1, 1, 0}, {-1, 1, 0}, {1, -1, 0}, {-1, -1, 0}, {1, 0, 1}, {-1, 0, 1}, {1, 0, -1}, {-1, 0, -1},
    {0, 1, 1}, {0, -1, 1}, {0, 1, -1}, {0, -1, -1}, {1, 1, 0}, {-1, 1, 0}, {0, -1, 1}, {0, -1, -1}};
inline constexpr double kDiagonal = 0.70710678118654752;
inline constexpr double kGradient2[8][2] = {{1, 0},
                                            {-1, 0},
                                            {0, 1},
                                            {0, -1},
                                            {kDiagonal, kDiagonal},
                                            {kDiagonal, -kDiagonal},
                                            {-kDiagonal, kDiagonal},
                                            {-kDiagonal, -kDiagonal}};

inline double GradientDot3(uint32_t hash, double x, double y, double z) {
  const double* g = kGradient3[hash & 15u];
  return g[0] * x + g[1] * y + g[2] * z;
}

// Gradient noise in 3-D, roughly in [-1, 1], zero at lattice points; unit lattice spacing.
inline double Gradient3(double x, double y, double z, uint32_t seed) {
  const int32_t ix = FloorToInt(x), iy = FloorToInt(y), iz = FloorToInt(z);
  const double fx = ix, fy = iy, fz = iz;
  const double dx = x - fx, dy = y - fy, dz = z - fz;
  const double u = Fade(dx), v = Fade(dy), w = Fade(dz);
  auto corner = [&](int cx, int cy, int cz) {
    return GradientDot3(HashLattice(ix + cx, iy + cy, iz + cz, seed), dx - cx, dy - cy, dz - cz);
  };
  const double x00 = Lerp(corner(0, 0, 0), corner(1, 0, 0), u);
  const double x10 = Lerp(corner(0, 1, 0), corner(1, 1, 0), u);
  const double x01 = Lerp(corner(0, 0, 1), corner(1, 0, 1), u);
  const double x11 = Lerp(corner(0, 1, 1), corner(1, 1, 1), u);
  return Lerp(Lerp(x00, x10, v), Lerp(x01, x11, v), w);
}

// Gradient noise in 2-D, roughly in [-1, 1]; gradients from 8 directions of unit length.
inline double Gradient2(double x, double y, uint32_t seed) {
  const int32_t ix = FloorToInt(x), iy = FloorToInt(y);
  const double fx = ix, fy = iy;
  const double dx = x - fx, dy = y - fy;
  const double u = Fade(dx), v = Fade(dy);
  auto corner = [&](int cx, int cy) {
    const double* g = kGradient2[HashLattice(ix + cx, iy + cy, 0, seed) & 7u];
    return g[0] * (dx - cx) + g[1] * (dy - cy);
  };
  return 1.4 * Lerp(Lerp(corner(0, 0), corner(1, 0), u), Lerp(corner(0, 1), corner(1, 1), u), v);
}

// Smooth value noise in 3-D, in [0, 1]: a random value per lattice point, quintic interpolation.
inline double Value3(double x, double y, double z, uint32_t seed) {
  const int32_t ix = FloorToInt(x), iy = FloorToInt(y), iz = FloorToInt(z);
  const double fx = ix, fy = iy, fz = iz;
  const double u = Fade(x - fx), v = Fade(y - fy), w = Fade(z - fz);
  auto corner = [&](int cx, int cy, int cz) {
    return (HashLattice(ix + cx, iy + cy, iz + cz, seed) >> 8) * (1.0 / 16777216.0);
  };
  const double x00 = Lerp(corner(0, 0, 0), corner(1, 0, 0), u);
  const double x10 = Lerp(corner(0, 1, 0), corner(1, 1, 0), u);
  const double x01 = Lerp(corner(0, 0, 1), corner(1, 0, 1), u);
  const double x11 = Lerp(corner(0, 1, 1), corner(1, 1, 1), u);
  return Lerp(Lerp(x00, x10, v), Lerp(x01, x11, v), w);
}

// Fractal sum of `octaves` gradient-noise octaves, wavelength halving and amplitude halving per
// octave, normalised to roughly [-1, 1]. `wavelength` is in the units of the point (mm).
inline double Fractal3(double x, double y, double z, double wavelength, int octaves,
                       uint32_t seed) {
  double sum = 0, amplitude = 1, norm = 0, frequency = 1 / wavelength;
  for (int i = 0; i < octaves; ++i) {
    // Octaves are decorrelated by their seed and by a small shift of the lattice.
    sum += amplitude * Gradient3(x * frequency + 0.31 * i, y * frequency - 0.17 * i,
                                 z * frequency + 0.53 * i, seed + 101u * static_cast<uint32_t>(i));
    norm += amplitude;
    amplitude *= 0.5;
    frequency *= 2.03;
  }
  return sum / norm;
}

// A smooth periodic wave (period 2 pi, range [-1, 1], C1) that costs a fraction of std::sin:
// the parabola approximation of sin with one refinement (error below 0.001). Shapes ripples.
inline double Wave(double phase) {
  constexpr double kTwoPi = 6.283185307179586, kPi = 3.141592653589793;
  const double x = phase - kTwoPi * FloorToInt(phase / kTwoPi + 0.5);  // [-pi, pi)
  const double y = (4 / kPi) * x - (4 / (kPi * kPi)) * x * std::abs(x);
  return 0.225 * (y * std::abs(y) - y) + y;
}

inline double SmoothStep(double edge0, double edge1, double x) {
  const double t = std::fmin(1.0, std::fmax(0.0, (x - edge0) / (edge1 - edge0)));
  return t * t * (3 - 2 * t);
}

}  // namespace rovdepth::sources::noise
