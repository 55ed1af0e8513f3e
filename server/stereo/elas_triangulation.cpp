#include "stereo/elas_triangulation.h"

#include <algorithm>
#include <cstdint>

namespace rovdepth::stereo::elas {

bool FitPlane(const double x[3], const double y[3], const double d[3], Plane& plane) {
  // Solve [x y 1] [a b c]^T = d by Cramer's rule on the differences to the first point.
  const double x1 = x[1] - x[0], y1 = y[1] - y[0], d1 = d[1] - d[0];
  const double x2 = x[2] - x[0], y2 = y[2] - y[0], d2 = d[2] - d[0];
  const double determinant = x1 * y2 - x2 * y1;
  const double scale = std::max({std::abs(x1), std::abs(y1), std::abs(x2), std::abs(y2), 1.0});
  if (std::abs(determinant) < 1e-9 * scale * scale) return false;
  plane.a = (d1 * y2 - d2 * y1) / determinant;
  plane.b = (x1 * d2 - x2 * d1) / determinant;
  plane.c = d[0] - plane.a * x[0] - plane.b * y[0];
  return true;
}

namespace {
// Subdiv2D numbers its vertices from 1; 1..3 are the corners of its enclosing triangle.
constexpr int kFirstRealVertex = 4;

}  // namespace

void FitTrianglePlane(const std::vector<SupportPoint>& points, View view, Triangle& triangle) {
  double u_left[3], u_right[3], v[3], d[3];
  for (int k = 0; k < 3; ++k) {
    const SupportPoint& p = points[triangle.corner[k]];
    u_left[k] = p.u;
    u_right[k] = p.u - p.d;
    v[k] = p.v;
    d[k] = p.d;
  }
  Plane left_plane, right_plane;
  const bool left_ok = FitPlane(u_left, v, d, left_plane);
  const bool right_ok = FitPlane(u_right, v, d, right_plane);
  triangle.plane = view == View::kLeft ? left_plane : right_plane;
  triangle.use_prior = left_ok && right_ok && std::abs(left_plane.a) < kMaxPlaneSlopeU &&
                       std::abs(right_plane.a) < kMaxPlaneSlopeU;
}

bool Triangulator::Compute(const std::vector<SupportPoint>& points, View view, int width,
                           int height, int disp_max, std::vector<Triangle>& triangles) {
  triangles.clear();
  if (points.size() < 3) return false;
  // Right-view columns reach -disp_max (image corners added with their disparity).
  const int margin = 8;
  const cv::Rect bounds(-disp_max - margin, -margin, width + disp_max + 2 * margin,
                        height + 2 * margin);
  try {
    subdivision_.initDelaunay(bounds);
    point_of_vertex_.assign(points.size() + kFirstRealVertex, -1);
    for (size_t k = 0; k < points.size(); ++k) {
      const SupportPoint& p = points[k];
      const int vertex = subdivision_.insert(
          cv::Point2f(static_cast<float>(ViewColumn(p, view)), static_cast<float>(p.v)));
      if (vertex >= 0 && vertex < static_cast<int>(point_of_vertex_.size()) &&
          point_of_vertex_[vertex] < 0) {
        point_of_vertex_[vertex] = static_cast<int>(k);
      }
    }
  } catch (const cv::Exception&) {
    return false;
  }
  // Edge e = 4 q + r of quad-edge q; r = 0 and 2 are the two directions of the primal edge, whose
  // left faces are the triangles. Quad-edge 0 is Subdiv2D's unused sentinel.
  const int quad_edges = subdivision_.quad_edge_count();
  edge_visited_.assign(static_cast<size_t>(quad_edges) * 4, 0);
  for (int q = 1; q < quad_edges; ++q) {
    if (subdivision_.IsFree(q)) continue;
    for (int start : {4 * q, 4 * q + 2}) {
      if (edge_visited_[start]) continue;
      const int second = subdivision_.getEdge(start, cv::Subdiv2D::NEXT_AROUND_LEFT);
      const int third = subdivision_.getEdge(second, cv::Subdiv2D::NEXT_AROUND_LEFT);
      if (second < 0 || third < 0) continue;
      edge_visited_[start] = 1;
      if (second < static_cast<int>(edge_visited_.size())) edge_visited_[second] = 1;
      if (third < static_cast<int>(edge_visited_.size())) edge_visited_[third] = 1;
      if (subdivision_.getEdge(third, cv::Subdiv2D::NEXT_AROUND_LEFT) != start) continue;
      const int vertices[3] = {subdivision_.edgeOrg(start), subdivision_.edgeOrg(second),
                               subdivision_.edgeOrg(third)};
      Triangle triangle;
      bool real = true;
      for (int k = 0; k < 3; ++k) {
        const int vertex = vertices[k];
        if (vertex < kFirstRealVertex || vertex >= static_cast<int>(point_of_vertex_.size()) ||
            point_of_vertex_[vertex] < 0) {
          real = false;
          break;
        }
        triangle.corner[k] = point_of_vertex_[vertex];
      }
      if (!real) continue;
      triangles.push_back(triangle);
    }
  }
  return true;
}

namespace {
// floor(a / b) for b > 0. In double: |a| < 2^31 and 0 < b < 2^15 here (coordinates below
// kMaxImageSide = 2^14), so a quotient that is not an integer lies at least 1 / b away from one,
// far more than the rounding error of the division, and floor gives the exact result; a double
// division is several times cheaper than an integer one.
inline int64_t FloorDiv(int64_t a, int64_t b) {
  const double quotient = static_cast<double>(a) / static_cast<double>(b);
  const int64_t truncated = static_cast<int64_t>(quotient);  // floor without a library call
  return truncated - (static_cast<double>(truncated) > quotient ? 1 : 0);
}
}  // namespace

void RasterizeTriangles(const std::vector<SupportPoint>& points,
                        const std::vector<Triangle>& triangles, View view, int width, int height,
                        std::vector<int32_t>& triangle_of_pixel, int row_step) {
  triangle_of_pixel.assign(static_cast<size_t>(width) * height, -1);
  for (size_t t = 0; t < triangles.size(); ++t) {
    int64_t x[3], y[3];
    for (int k = 0; k < 3; ++k) {
      const SupportPoint& p = points[triangles[t].corner[k]];
      x[k] = ViewColumn(p, view);
      y[k] = p.v;
    }
    const int64_t area2 = (x[1] - x[0]) * (y[2] - y[0]) - (y[1] - y[0]) * (x[2] - x[0]);
    if (area2 == 0) continue;
    if (area2 < 0) {
      std::swap(x[1], x[2]);
      std::swap(y[1], y[2]);
    }
    const int64_t y_min = std::max<int64_t>(0, std::min({y[0], y[1], y[2]}));
    const int64_t y_max = std::min<int64_t>(height - 1, std::max({y[0], y[1], y[2]}));
    const int64_t first_row = (y_min + row_step - 1) / row_step * row_step;
    for (int64_t row = first_row; row <= y_max; row += row_step) {
      int64_t x_lo = 0;
      int64_t x_hi = width - 1;
      for (int k = 0; k < 3 && x_lo <= x_hi; ++k) {
        const int next = (k + 1) % 3;
        const int64_t dx = x[next] - x[k];
        const int64_t dy = y[next] - y[k];
        // Inside: E(x) = dx (row - y_k) - dy (x - x_k) > 0; on the edge (E == 0) only for edges
        // that own their boundary. The owner rule flips with the edge direction, so of two
        // triangles sharing an edge exactly one takes its pixels.
        const bool owns_boundary = dy < 0 || (dy == 0 && dx > 0);
        const int64_t m = dx * (row - y[k]) + dy * x[k];
        // Condition: -dy * x + m > 0, or >= 0, i.e. k_x * x > threshold.
        const int64_t k_x = -dy;
        const int64_t threshold = owns_boundary ? -m - 1 : -m;
        if (k_x > 0) {
          x_lo = std::max(x_lo, FloorDiv(threshold, k_x) + 1);
        } else if (k_x < 0) {
          // x < threshold / k_x  <=>  x < (-threshold) / (-k_x)
          const int64_t num = -threshold;
          const int64_t den = -k_x;
          // largest integer strictly below num / den
          x_hi = std::min(x_hi, -FloorDiv(-num, den) - 1);
        } else if (!(0 > threshold)) {
          x_hi = x_lo - 1;  // empty
        }
      }
      int32_t* out = triangle_of_pixel.data() + row * width;
      for (int64_t col = x_lo; col <= x_hi; ++col) out[col] = static_cast<int32_t>(t);
    }
  }
}

}  // namespace rovdepth::stereo::elas
