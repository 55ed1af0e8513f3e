#pragma once
// ELAS triangulation and disparity planes (Geiger et al., ACCV 2010, Sec. 3.2): a Delaunay
// triangulation of the support points, in left-image coordinates (u, v) and separately in
// right-image coordinates (u - d, v); each triangle carries the plane d = a u + b v + c through
// its corners, the prior mean of the dense matching (Eq. 3).

#include <cstdint>
#include <vector>

#include <opencv2/imgproc.hpp>

#include "stereo/elas_support.h"

namespace rovdepth::stereo::elas {

// Planes steeper than this along u (in either image) are not used as priors: there the
// left-to-right mapping is strongly foreshortened and the plane is mostly a bad fit.
inline constexpr double kMaxPlaneSlopeU = 0.7;

struct Plane {
  double a = 0;  // d / du
  double b = 0;  // d / dv
  double c = 0;
  double At(double u, double v) const { return a * u + b * v + c; }
};

// The plane through three (x, y, d) points, or false when they are (numerically) collinear.
bool FitPlane(const double x[3], const double y[3], const double d[3], Plane& plane);

struct Triangle {
  int corner[3] = {0, 0, 0};  // support point indices
  Plane plane;                // in the coordinates of the image this triangle belongs to
  // The plane fitted in left and in right coordinates both have |a| < kMaxPlaneSlopeU.
  bool use_prior = false;
};

enum class View { kLeft, kRight };

// Column of a support point in the given view.
inline int ViewColumn(const SupportPoint& p, View view) {
  return view == View::kLeft ? p.u : p.u - p.d;
}

// Fills triangle.plane (in the coordinates of `view`) and use_prior from its corners.
void FitTrianglePlane(const std::vector<SupportPoint>& points, View view, Triangle& triangle);

// cv::Subdiv2D with access to its quad-edge table: getLeadingEdgeList and getTriangleList
// allocate a mask on every call, enumerating the edges here does not.
class ReusableSubdivision : public cv::Subdiv2D {
 public:
  int quad_edge_count() const { return static_cast<int>(qedges.size()); }
  bool IsFree(int quad_edge) const { return qedges[quad_edge].isfree(); }
};

class Triangulator {
 public:
  // Delaunay triangulation (OpenCV Subdiv2D, reused across frames: after the first frame of a
  // size its vectors keep their capacity) of the points in the coordinates of `view`. Points that
  // fall on an already inserted point in that view are left out. Returns false (and no triangles)
  // when Subdiv2D refuses the input. Planes are left for FitTrianglePlane.
  bool Compute(const std::vector<SupportPoint>& points, View view, int width, int height,
               int disp_max, std::vector<Triangle>& triangles);

 private:
  ReusableSubdivision subdivision_;
  std::vector<int> point_of_vertex_;
  std::vector<uint8_t> edge_visited_;
};

// Triangle index per pixel (-1 outside all triangles), row-major width x height. Each pixel
// centre inside several triangles' closures belongs to exactly one of them (top-left rule on
// exact integer edge functions), so a pixel is matched once.
// row_step 2 (subsampling): only even rows are filled, the others stay -1.
void RasterizeTriangles(const std::vector<SupportPoint>& points,
                        const std::vector<Triangle>& triangles, View view, int width, int height,
                        std::vector<int32_t>& triangle_of_pixel, int row_step = 1);

}  // namespace rovdepth::stereo::elas
