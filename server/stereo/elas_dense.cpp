#include "stereo/elas_dense.h"

#include <algorithm>
#include <climits>
#include <cmath>
#include <cstdlib>

#include "stereo/disparity.h"

namespace rovdepth::stereo::elas {

void MatchDenseRows(const DenseMatchInputs& in, int row_begin, int row_end, cv::Mat& disparity) {
  const DescriptorImage& self = *in.self;
  const DescriptorImage& other = *in.other;
  const ElasParams& params = *in.params;
  const PriorTable& prior = *in.prior;
  const CandidateGrid& grid = *in.grid;
  const int width = self.width();
  const int radius = prior.radius();
  const int direction = in.direction;
  const int step = in.step;

  for (int r = row_begin; r < row_end; ++r) {
    const int v = r * step;
    float* out = disparity.ptr<float>(r);
    const int32_t* triangle_row = in.triangle_of_pixel->data() + static_cast<size_t>(v) * width;
    const uint8_t* other_linear_row = other.Row(v);
    const uint8_t* other_companded_row = in.other_companded->Row(v);
    for (int c = 0; c < disparity.cols; ++c) {
      const int u = c * step;
      out[c] = kInvalidDisparity;
      const int triangle_index = triangle_row[u];
      if (triangle_index < 0) continue;
      if (DescriptorTexture(in.texture->At(u, v)) < params.match_texture) continue;
      const bool faint = DescriptorTexture(self.At(u, v)) < kFaintTexture &&
                         CompandedTextureOnLinearScale(in.texture->At(u, v)) >= kFaintMinTexture;
      const __m128i descriptor = LoadDescriptor(self.At(u, v));
      const __m128i companded = LoadDescriptor(in.texture->At(u, v));
      const Triangle& triangle = (*in.triangles)[triangle_index];
      // Largest disparity whose match column stays inside the other image.
      const int d_max = std::min(params.disp_max, direction < 0 ? u : width - 1 - u);
      const int d_min = params.disp_min;
      if (d_max < d_min) continue;
      auto sad = [&](int d) {
        const ptrdiff_t offset = static_cast<ptrdiff_t>(u + direction * d) * kDescriptorBytes;
        const int linear = DescriptorSad(descriptor, other_linear_row + offset);
        return faint ? linear + DescriptorSad(companded, other_companded_row + offset) : linear;
      };

      int best_cost = INT_MAX;
      int best_d = -1;
      const int cell = grid.CellOf(u, v);
      for (const int16_t* candidate = grid.begin(cell); candidate != grid.end(cell); ++candidate) {
        const int d = *candidate;
        if (d > d_max) break;
        const int cost = sad(d);
        if (cost < best_cost) {
          best_cost = cost;
          best_d = d;
        }
      }
      int mu = 0;
      if (triangle.use_prior) {
        const double predicted = std::clamp(triangle.plane.At(u, v), -1e6, 1e6);
        mu = static_cast<int>(std::lround(predicted));
        const int lo = std::max(d_min, mu - radius);
        const int hi = std::min(d_max, mu + radius);
        for (int d = lo; d <= hi; ++d) {
          const int cost = sad(d) + prior[std::abs(d - mu)];
          if (cost < best_cost) {
            best_cost = cost;
            best_d = d;
          }
        }
      }
      if (best_d < 0) continue;
      float result = static_cast<float>(best_d);
      if (params.subpixel && best_d - 1 >= d_min && best_d + 1 <= d_max) {
        auto energy = [&](int d) {
          const int delta = std::abs(d - mu);
          return sad(d) + (triangle.use_prior && delta <= radius ? prior[delta] : 0);
        };
        const int below = energy(best_d - 1);
        const int centre = energy(best_d);
        const int above = energy(best_d + 1);
        const int curvature = below - 2 * centre + above;
        if (curvature > 0) {
          const float offset = 0.5f * static_cast<float>(below - above) / curvature;
          result += std::clamp(offset, -0.5f, 0.5f);
        }
      }
      out[c] = result;
    }
  }
}

}  // namespace rovdepth::stereo::elas
