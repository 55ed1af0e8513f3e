#pragma once
// Pictures of a calibration for a person (rovdepth-calibrate writes them beside its JSON; the
// Calibrate window may show them): BGR images drawn with OpenCV, no plotting library.

#include <opencv2/core.hpp>
#include <vector>

#include "calibration/calibration.h"

namespace rovdepth::calibration {

// Top: each view's RMS as bars (left camera blue, right orange; an outlier's bars red), with the
// median as a line. Bottom, per camera: every corner's residual
// (detected − reprojected) as a dot around the origin, circles at 0.5 and 1 px, scaled to the
// largest residual; the views left out in grey.
cv::Mat ResidualPlot(const Result& result);

// Per camera, the image frame with every view's corners (a colour per view) and the outline of
// the board in each view: where the target has been seen and where it has not. `views` as given
// to Calibrate (the same order as result.views).
cv::Mat CoveragePlot(const Result& result, const std::vector<View>& views);

}  // namespace rovdepth::calibration
