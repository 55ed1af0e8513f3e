# The calibration library: synthetic views with known answers, and opencv-doc's chessboard pairs
# (skipped where the Debian opencv-doc package is not installed).
rovdepth_test(calibration calibration_test
  SOURCES calibration_test.cpp
  DEPS rovdepth_calibration rovdepth_config opencv_imgproc GTest::gmock)
