#pragma once
// Conversions between the photogrammetric (Fraser) model and OpenCV's, both ways.
//
// The linear part converts exactly. With zero distortion the photogrammetric model says
// X/Z = (1 + b1)·x̄ + b2·ȳ, Y/Z = ȳ with x̄ = (u − x0)/c, ȳ = (v − y0)/c, hence
//   u = x0 + c/(1 + b1)·X/Z − c·b2/(1 + b1)·Y/Z,   v = y0 + c·Y/Z,
// which is OpenCV's K with fx = c/(1 + b1), fy = c, skew = −b2 (K(0,1) = skew·fx), cx = x0,
// cy = y0; and back: c = fy, b1 = fy/fx − 1, b2 = −skew.
//
// The distortion runs in opposite directions (photogrammetric: measured → ideal; OpenCV: ideal →
// distorted) and the polynomials of one are not those of the other, so k1 k2 k3 p1 p2 are fitted
// by linear least squares over a dense grid of the image (every 8 px), restricted to the image
// circle: the pixels where the source model resolves (a pixel spans at most 20 times its
// central angle, as the synthetic dive draws it), each residual weighted by the source's
// d pixel / d ideal so that the fit minimises pixel errors. OpenCV's affinity and shear act on
// distorted coordinates (after the distortion), the Fraser b1, b2 on measured ones beside the
// distortion: the fitted distortion absorbs that difference as well as it can.
//
// How good that is depends on the lens: a Fraser correction of degree 7 cannot follow the
// inverse of a polynomial close to folding. Measured (tests/camera/model_conversion_test.cpp):
//   - the dive's left lens (config/synthetic-dive.json, k1 = −0.28, 1280×960, 85° across) to
//     photogrammetric: 0.82 px RMS over the image, 1.34 px max within 640 px of the centre,
//     28 px in the far corners (where OpenCV's polynomial of that lens turns back, 9 of 76800
//     pixels being beyond it); back to OpenCV 0.66 px RMS; OpenCV → photogrammetric → OpenCV
//     0.42 px max within 640 px of the centre.
//   - a third of that distortion (k1 = −0.1): 0.055 px RMS, 0.61 px max, 0.085 px within 640 px.
// So the conversion is fit for what it is used for (cv::stereoRectify's choice of the rectified
// cameras, a calibration's starting point); a camera is rendered, rectified and projected
// through its own model, never through its converted equivalent.

#include <opencv2/core.hpp>
#include <string>

#include "camera/photogrammetric_model.h"
#include "camera/stereo_rig.h"

namespace rovdepth::camera {

// How far the converted model is from the original, over the grid of the image where the
// original is one to one: each pixel's ideal ray under the original, projected by the converted
// model, against the pixel itself.
struct ConversionReport {
  double max_px = 0, rms_px = 0;
  // The share of the image (of the grid) inside the source model's image circle, 0 .. 1: the
  // rest folds over or barely resolves, sees nothing, and is left out of the fit and the errors.
  double inside_circle_fraction = 1;
  // What the target model cannot carry, in words (empty when nothing is lost).
  std::string lost;
};

// The nearest OpenCV camera to `model` over an image of `image` size; `photogrammetric` of the
// result is left unset (callers that keep the model in force set it). Precondition:
// model.Check() passed.
CameraIntrinsics OpenCvFromPhotogrammetric(const PhotogrammetricModel& model, cv::Size image,
                                           ConversionReport* report = nullptr);

// The nearest photogrammetric model to `camera`'s OpenCV fields (its own `photogrammetric`, if
// set, is ignored) over an image of `image` size. Precondition: fx_px, fy_px > 0.
PhotogrammetricModel PhotogrammetricFromOpenCv(const CameraIntrinsics& camera, cv::Size image,
                                               ConversionReport* report = nullptr);

}  // namespace rovdepth::camera
