// The plane prior of Eq. 3-4 in SAD units and the candidate grid (Geiger et al., ACCV 2010).

#include <gtest/gtest.h>

#include "stereo/elas_grid.h"

namespace rovdepth::stereo::elas {
namespace {

TEST(ElasPrior, RoboticsValues) {
  const ElasParams params = ElasParams::Robotics();
  const int expected[5] = {-14, -9, -2, 0, 0};
  for (int delta = 0; delta < 5; ++delta) EXPECT_EQ(PriorCost(params, delta), expected[delta]);
  PriorTable table;
  table.Compute(params);
  EXPECT_EQ(table.radius(), 2);  // max(ceil(sigma * sradius) = 2, 2)
  for (int delta = 0; delta <= table.radius(); ++delta) EXPECT_EQ(table[delta], expected[delta]);
}

TEST(ElasPrior, MiddleburyValues) {
  const ElasParams params = ElasParams::Middlebury();
  const int expected[5] = {-9, -5, -1, 0, 0};
  for (int delta = 0; delta < 5; ++delta) EXPECT_EQ(PriorCost(params, delta), expected[delta]);
  PriorTable table;
  table.Compute(params);
  EXPECT_EQ(table.radius(), 3);
  for (int delta = 0; delta <= table.radius(); ++delta) EXPECT_EQ(table[delta], expected[delta]);
}

ElasParams GridParams() {
  ElasParams params;
  params.disp_min = 0;
  params.disp_max = 100;
  params.grid_size = 10;
  return params;
}

// A point in the top-left cell votes d-1..d+1 into its cell; after the 3x3 dilation the cells
// around it (clamped at the grid border) hold them, cells two away do not.
TEST(ElasGrid, DilationClampedAtBorders) {
  const ElasParams params = GridParams();
  CandidateGrid grid;
  grid.Compute({{3, 4, 50}}, View::kLeft, 45, 35, params);
  ASSERT_EQ(grid.columns(), 5);
  ASSERT_EQ(grid.rows(), 4);
  for (int row = 0; row < grid.rows(); ++row) {
    for (int column = 0; column < grid.columns(); ++column) {
      const int cell = row * grid.columns() + column;
      const bool near = row <= 1 && column <= 1;
      for (int d = 49; d <= 51; ++d) {
        EXPECT_EQ(grid.Contains(cell, d), near) << "cell " << column << "," << row << " d " << d;
      }
      EXPECT_FALSE(grid.Contains(cell, 48));
      EXPECT_FALSE(grid.Contains(cell, 52));
      EXPECT_EQ(grid.end(cell) - grid.begin(cell), near ? 3 : 0);
    }
  }
  // The bottom-right corner cell reaches its in-grid neighbours only.
  grid.Compute({{44, 34, 0}}, View::kLeft, 45, 35, params);
  const int corner = grid.CellOf(44, 34);
  EXPECT_TRUE(grid.Contains(corner, 0));
  EXPECT_TRUE(grid.Contains(corner, 1));
  EXPECT_FALSE(grid.Contains(corner, -1));  // d - 1 clamped at disp_min
  EXPECT_TRUE(grid.Contains(grid.CellOf(30, 20), 1));
  EXPECT_FALSE(grid.Contains(grid.CellOf(20, 20), 1));
}

TEST(ElasGrid, RightViewUsesRightColumns) {
  const ElasParams params = GridParams();
  CandidateGrid grid;
  // Left column 44, disparity 40: right column 4, i.e. the first column of cells.
  grid.Compute({{44, 5, 40}}, View::kRight, 60, 30, params);
  EXPECT_TRUE(grid.Contains(grid.CellOf(0, 0), 40));
  EXPECT_TRUE(grid.Contains(grid.CellOf(15, 15), 41));
  EXPECT_FALSE(grid.Contains(grid.CellOf(45, 5), 40));
  // Candidate lists are ascending.
  grid.Compute({{5, 5, 20}, {6, 6, 7}, {7, 7, 90}}, View::kLeft, 60, 30, params);
  const int cell = grid.CellOf(5, 5);
  for (const int32_t* d = grid.begin(cell); d + 1 < grid.end(cell); ++d) EXPECT_LT(d[0], d[1]);
  EXPECT_EQ(grid.end(cell) - grid.begin(cell), 9);
}

}  // namespace
}  // namespace rovdepth::stereo::elas
