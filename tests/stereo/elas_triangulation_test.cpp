// ELAS triangulation: plane fitting, the slope rule of the prior, and the rasterisation that
// gives every pixel inside the support hull to exactly one triangle.

#include <cmath>
#include <random>
#include <set>
#include <vector>

#include <gtest/gtest.h>

#include "stereo/elas_triangulation.h"

namespace rovdepth::stereo::elas {
namespace {

TEST(ElasPlanes, FitRecoversPlane) {
  const double x[3] = {3, 40, 17}, y[3] = {5, 9, 33};
  double d[3];
  for (int k = 0; k < 3; ++k) d[k] = 0.25 * x[k] - 0.5 * y[k] + 12;
  Plane plane;
  ASSERT_TRUE(FitPlane(x, y, d, plane));
  EXPECT_NEAR(plane.a, 0.25, 1e-12);
  EXPECT_NEAR(plane.b, -0.5, 1e-12);
  EXPECT_NEAR(plane.c, 12, 1e-12);
  EXPECT_NEAR(plane.At(10, 10), 9.5, 1e-12);
}

TEST(ElasPlanes, CollinearPointsHaveNoPlane) {
  const double x[3] = {0, 10, 20}, y[3] = {0, 5, 10}, d[3] = {1, 2, 3};
  Plane plane;
  EXPECT_FALSE(FitPlane(x, y, d, plane));
}

// d = a u + c seen from the right image (u_r = u - d) has slope a / (1 - a): a triangle is a
// prior only if both slopes are below kMaxPlaneSlopeU.
TEST(ElasPlanes, PriorNeedsGentleSlopeInBothViews) {
  auto triangle_with_slope = [](double a) {
    std::vector<SupportPoint> points;
    const int corners[3][2] = {{100, 10}, {160, 10}, {130, 60}};
    for (const auto& c : corners) {
      points.push_back({c[0], c[1], static_cast<int>(std::lround(a * c[0] - 10))});
    }
    Triangle triangle;
    triangle.corner[0] = 0;
    triangle.corner[1] = 1;
    triangle.corner[2] = 2;
    FitTrianglePlane(points, View::kLeft, triangle);
    return triangle;
  };
  EXPECT_TRUE(triangle_with_slope(0.2).use_prior);
  EXPECT_NEAR(triangle_with_slope(0.2).plane.a, 0.2, 1e-9);
  // Left slope 0.5 is fine, but the right-view slope is 0.5 / 0.5 = 1.
  EXPECT_FALSE(triangle_with_slope(0.5).use_prior);
  EXPECT_FALSE(triangle_with_slope(0.8).use_prior);
}

bool InsideClosed(const int x[3], const int y[3], int px, int py) {
  long e[3];
  for (int k = 0; k < 3; ++k) {
    const int n = (k + 1) % 3;
    e[k] =
        static_cast<long>(x[n] - x[k]) * (py - y[k]) - static_cast<long>(y[n] - y[k]) * (px - x[k]);
  }
  return (e[0] >= 0 && e[1] >= 0 && e[2] >= 0) || (e[0] <= 0 && e[1] <= 0 && e[2] <= 0);
}

bool InsideOpen(const int x[3], const int y[3], int px, int py) {
  long e[3];
  for (int k = 0; k < 3; ++k) {
    const int n = (k + 1) % 3;
    e[k] =
        static_cast<long>(x[n] - x[k]) * (py - y[k]) - static_cast<long>(y[n] - y[k]) * (px - x[k]);
  }
  return (e[0] > 0 && e[1] > 0 && e[2] > 0) || (e[0] < 0 && e[1] < 0 && e[2] < 0);
}

void CheckRaster(View view) {
  const int width = 120, height = 90;
  std::mt19937 random(11);
  std::vector<SupportPoint> points;
  std::set<std::pair<int, int>> used;
  // A lattice (many cocircular quadruples, as in ELAS) plus random points.
  for (int v = 4; v < height - 4; v += 10) {
    for (int u = 4; u < width - 4; u += 10) {
      const int d = static_cast<int>(random() % 4);
      if (used.insert({view == View::kLeft ? u : u - d, v}).second) points.push_back({u, v, d});
    }
  }
  for (int k = 0; k < 40; ++k) {
    const int u = 4 + static_cast<int>(random() % (width - 8));
    const int v = 4 + static_cast<int>(random() % (height - 8));
    const int d = static_cast<int>(random() % 4);
    if (used.insert({view == View::kLeft ? u : u - d, v}).second) points.push_back({u, v, d});
  }
  Triangulator triangulator;
  std::vector<Triangle> triangles;
  ASSERT_TRUE(triangulator.Compute(points, view, width, height, 10, triangles));
  ASSERT_GT(triangles.size(), 100u);
  std::vector<int32_t> owner;
  RasterizeTriangles(points, triangles, view, width, height, owner);
  long covered = 0;
  for (int v = 0; v < height; ++v) {
    for (int u = 0; u < width; ++u) {
      int closed = 0, open = -1;
      for (size_t t = 0; t < triangles.size(); ++t) {
        int x[3], y[3];
        for (int k = 0; k < 3; ++k) {
          x[k] = ViewColumn(points[triangles[t].corner[k]], view);
          y[k] = points[triangles[t].corner[k]].v;
        }
        if (InsideClosed(x, y, u, v)) ++closed;
        if (InsideOpen(x, y, u, v)) open = static_cast<int>(t);
      }
      const int assigned = owner[v * width + u];
      if (closed == 0) {
        ASSERT_EQ(assigned, -1) << "pixel " << u << "," << v << " outside all triangles";
        continue;
      }
      if (open >= 0) {
        ASSERT_EQ(assigned, open) << "interior pixel " << u << "," << v;
      }
      // On an edge shared by two triangles it must go to one of them; a vertex on the hull may be
      // left out.
      bool is_vertex = false;
      for (const SupportPoint& p : points) is_vertex |= ViewColumn(p, view) == u && p.v == v;
      if (closed >= 2 && !is_vertex) {
        ASSERT_GE(assigned, 0) << "shared edge pixel " << u << "," << v;
      }
      if (assigned >= 0) {
        int x[3], y[3];
        for (int k = 0; k < 3; ++k) {
          x[k] = ViewColumn(points[triangles[assigned].corner[k]], view);
          y[k] = points[triangles[assigned].corner[k]].v;
        }
        ASSERT_TRUE(InsideClosed(x, y, u, v));
        ++covered;
      }
    }
  }
  EXPECT_GT(covered, 0.8 * (width - 8) * (height - 8));
}

TEST(ElasTriangulation, EveryPixelInExactlyOneTriangleLeft) { CheckRaster(View::kLeft); }
TEST(ElasTriangulation, EveryPixelInExactlyOneTriangleRight) { CheckRaster(View::kRight); }

TEST(ElasTriangulation, TooFewPoints) {
  Triangulator triangulator;
  std::vector<Triangle> triangles;
  EXPECT_FALSE(
      triangulator.Compute({{10, 10, 1}, {20, 10, 1}}, View::kLeft, 50, 50, 10, triangles));
  EXPECT_TRUE(triangles.empty());
}

}  // namespace
}  // namespace rovdepth::stereo::elas
