// The Calibrate window's coverage grid and stillness (app/calibration_service.h), on boards
// placed by hand.
#include <gtest/gtest.h>

#include "app/calibration_service.h"

namespace rovdepth::app {
namespace {

// A 9x6 board's corners as an axis-aligned grid from (x0, y0), `step` px apart.
std::vector<cv::Point2f> GridBoard(float x0, float y0, float step) {
  std::vector<cv::Point2f> corners;
  for (int r = 0; r < 6; ++r)
    for (int c = 0; c < 9; ++c) corners.emplace_back(x0 + c * step, y0 + r * step);
  return corners;
}

int Covered(const CoverageGrid::Cells& cells) {
  int n = 0;
  for (uint8_t cell : cells) n += cell;
  return n;
}

TEST(CoverageGrid, CoversTheCellsWhoseCentreIsInsideTheBoardOutline) {
  const calibration::Board board;  // 9x6
  const cv::Size image(640, 480);  // 40 x 40 px cells
  // Outline from (40, 40) to (360, 240): cell centres x = 60 .. 340, y = 60 .. 220 inside.
  const auto cells = CoverageGrid::CellsOf(GridBoard(40, 40, 40), board, image);
  EXPECT_EQ(Covered(cells), 8 * 5);
  EXPECT_EQ(cells[1 * CoverageGrid::kCols + 1], 1);  // centre (60, 60)
  EXPECT_EQ(cells[0 * CoverageGrid::kCols + 0], 0);  // centre (20, 20)
  EXPECT_EQ(cells[1 * CoverageGrid::kCols + 9], 0);  // centre (380, 60): right of the board
  EXPECT_EQ(cells[6 * CoverageGrid::kCols + 1], 0);  // centre (60, 260): below it
  // Not a whole board: nothing covered.
  auto partial = GridBoard(40, 40, 40);
  partial.pop_back();
  EXPECT_EQ(Covered(CoverageGrid::CellsOf(partial, board, image)), 0);
}

TEST(CoverageGrid, CountsViewsAndTellsWhatANewViewWouldAdd) {
  const calibration::Board board;
  const cv::Size image(640, 480);
  const auto first = CoverageGrid::CellsOf(GridBoard(40, 40, 40), board, image);
  const auto shifted =
      CoverageGrid::CellsOf(GridBoard(120, 40, 40), board, image);  // 2 cells right
  CoverageGrid grid;
  EXPECT_EQ(grid.NewCells(first), 40);
  grid.Add(first);
  EXPECT_EQ(grid.NewCells(first), 0);
  EXPECT_EQ(grid.NewCells(shifted), 2 * 5);
  EXPECT_DOUBLE_EQ(grid.CoveredFraction(), 40.0 / (16 * 12));
  grid.Add(shifted);
  EXPECT_EQ(grid.counts()[1 * CoverageGrid::kCols + 4], 2);
  grid.Remove(first);
  EXPECT_EQ(grid.counts()[1 * CoverageGrid::kCols + 1], 0);
  EXPECT_DOUBLE_EQ(grid.CoveredFraction(), 40.0 / (16 * 12));
}

TEST(StillnessTracker, CountsTheTimeTheCornersStayWithinTheTolerance) {
  StillnessTracker still(2.0);
  const auto board = GridBoard(100, 100, 20);
  EXPECT_EQ(still.Update(board, 10.0), 0);  // first sight: it may just have arrived
  EXPECT_DOUBLE_EQ(still.Update(board, 10.5), 0.5);
  EXPECT_DOUBLE_EQ(still.Update(GridBoard(101, 100.5, 20), 11.2), 1.2);  // 1.1 px: still
  EXPECT_EQ(still.Update(GridBoard(105, 100, 20), 11.4), 0);             // moved 4 px
  EXPECT_DOUBLE_EQ(still.Update(GridBoard(105, 100, 20), 12.0), 0.6);
  EXPECT_EQ(still.Update({}, 12.2), 0);  // lost
  EXPECT_EQ(still.Update(GridBoard(105, 100, 20), 12.4), 0);
}

}  // namespace
}  // namespace rovdepth::app
