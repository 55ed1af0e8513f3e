#include "stereo/elas_postprocess.h"

#include <algorithm>
#include <cmath>

#include "stereo/disparity.h"

namespace rovdepth::stereo::elas {
namespace {

// Checks `self` against `other`: the partner of output column c (image column c * step) with
// disparity d is image column c * step + direction * d.
void CheckOneWay(const cv::Mat& self, const cv::Mat& other, int direction, float threshold,
                 int step, cv::Mat& out) {
  for (int r = 0; r < self.rows; ++r) {
    const float* in = self.ptr<float>(r);
    const float* partner_row = other.ptr<float>(r);
    float* result = out.ptr<float>(r);
    for (int c = 0; c < self.cols; ++c) {
      const float d = in[c];
      result[c] = kInvalidDisparity;
      if (!IsValidDisparity(d)) continue;
      const float partner_column = (static_cast<float>(c * step) + direction * d) / step;
      const int p = static_cast<int>(std::lround(partner_column));
      if (p < 0 || p >= other.cols) continue;
      const float d_partner = partner_row[p];
      if (!IsValidDisparity(d_partner) || std::abs(d_partner - d) > threshold) continue;
      result[c] = d;
    }
  }
}

}  // namespace

void LeftRightCheck(cv::Mat& left, cv::Mat& right, float threshold, int step, cv::Mat& scratch_left,
                    cv::Mat& scratch_right) {
  scratch_left.create(left.size(), CV_32FC1);
  scratch_right.create(right.size(), CV_32FC1);
  CheckOneWay(left, right, -1, threshold, step, scratch_left);
  CheckOneWay(right, left, +1, threshold, step, scratch_right);
  scratch_left.copyTo(left);
  scratch_right.copyTo(right);
}

void RemoveSmallSegments(cv::Mat& map, float similarity, int min_size,
                         std::vector<uint8_t>& visited, std::vector<int32_t>& queue) {
  const int width = map.cols;
  const int height = map.rows;
  const size_t pixels = static_cast<size_t>(width) * height;
  visited.assign(pixels, 0);
  if (queue.size() < pixels) queue.resize(pixels);
  float* data = map.ptr<float>(0);  // created continuous by the matcher
  for (size_t seed = 0; seed < pixels; ++seed) {
    if (visited[seed] || !IsValidDisparity(data[seed])) continue;
    size_t head = 0;
    size_t tail = 0;
    queue[tail++] = static_cast<int32_t>(seed);
    visited[seed] = 1;
    while (head < tail) {
      const int32_t index = queue[head++];
      const int u = index % width;
      const int v = index / width;
      const float d = data[index];
      const int neighbours[4][2] = {{u - 1, v}, {u + 1, v}, {u, v - 1}, {u, v + 1}};
      for (const auto& n : neighbours) {
        if (n[0] < 0 || n[0] >= width || n[1] < 0 || n[1] >= height) continue;
        const int32_t neighbour = n[1] * width + n[0];
        if (visited[neighbour] || !IsValidDisparity(data[neighbour])) continue;
        if (std::abs(data[neighbour] - d) > similarity) continue;
        visited[neighbour] = 1;
        queue[tail++] = neighbour;
      }
    }
    if (tail < static_cast<size_t>(min_size)) {
      for (size_t k = 0; k < tail; ++k) data[queue[k]] = kInvalidDisparity;
    }
  }
}

namespace {
// One line of `count` values `stride` floats apart.
void InterpolateLine(float* line, int count, ptrdiff_t stride, int max_gap) {
  int last_valid = -1;
  for (int i = 0; i < count; ++i) {
    const float d = line[i * stride];
    if (!IsValidDisparity(d)) continue;
    const int gap = i - last_valid - 1;
    if (last_valid >= 0 && gap > 0 && gap <= max_gap) {
      const float d_start = line[last_valid * stride];
      const float fill =
          std::abs(d - d_start) < kSimilarEnds ? 0.5f * (d + d_start) : std::min(d, d_start);
      for (int k = last_valid + 1; k < i; ++k) line[k * stride] = fill;
    }
    last_valid = i;
  }
}
}  // namespace

void InterpolateGaps(cv::Mat& map, int max_gap) {
  if (max_gap <= 0) return;
  const ptrdiff_t row_stride = static_cast<ptrdiff_t>(map.step1());
  for (int v = 0; v < map.rows; ++v) InterpolateLine(map.ptr<float>(v), map.cols, 1, max_gap);
  for (int u = 0; u < map.cols; ++u) {
    InterpolateLine(map.ptr<float>(0) + u, map.rows, row_stride, max_gap);
  }
}

namespace {
template <typename Filter>
void SeparablePass(const cv::Mat& in, cv::Mat& out, bool along_rows, int reach, Filter filter) {
  const int count = along_rows ? in.cols : in.rows;
  const int lines = along_rows ? in.rows : in.cols;
  const ptrdiff_t row_stride = static_cast<ptrdiff_t>(in.step1());
  const ptrdiff_t stride = along_rows ? 1 : row_stride;
  float taps[16];
  for (int line = 0; line < lines; ++line) {
    const float* src = along_rows ? in.ptr<float>(line) : in.ptr<float>(0) + line;
    float* dst = along_rows ? out.ptr<float>(line) : out.ptr<float>(0) + line;
    for (int i = 0; i < count; ++i) {
      const float centre = src[i * stride];
      if (!IsValidDisparity(centre)) {
        dst[i * stride] = centre;
        continue;
      }
      int n = 0;
      for (int k = std::max(0, i - reach); k <= std::min(count - 1, i + reach); ++k) {
        const float d = src[k * stride];
        if (k != i && IsValidDisparity(d)) taps[n++] = d;
      }
      dst[i * stride] = filter(centre, taps, n);
    }
  }
}
}  // namespace

void AdaptiveMeanFilter(cv::Mat& map, cv::Mat& scratch) {
  scratch.create(map.size(), CV_32FC1);
  auto mean = [](float centre, const float* taps, int n) {
    const float centre_weight = 4.0f;
    float weight_sum = centre_weight;
    float sum = centre_weight * centre;
    for (int k = 0; k < n; ++k) {
      const float weight = std::max(0.0f, 4.0f - std::abs(taps[k] - centre));
      weight_sum += weight;
      sum += weight * taps[k];
    }
    return sum / weight_sum;
  };
  SeparablePass(map, scratch, true, 4, mean);
  SeparablePass(scratch, map, false, 4, mean);
}

void MedianFilter(cv::Mat& map, cv::Mat& scratch) {
  scratch.create(map.size(), CV_32FC1);
  auto median = [](float centre, float* taps, int n) {
    taps[n++] = centre;
    std::sort(taps, taps + n);
    return taps[(n - 1) / 2];
  };
  SeparablePass(map, scratch, true, 3, median);
  SeparablePass(scratch, map, false, 3, median);
}

}  // namespace rovdepth::stereo::elas
