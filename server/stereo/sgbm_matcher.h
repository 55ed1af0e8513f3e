#pragma once
// OpenCV StereoSGBM behind the Matcher interface (the selectable alternative to ELAS).

#include <memory>
#include <optional>
#include <string>

#include <opencv2/calib3d.hpp>

#include "stereo/matcher.h"

namespace rovdepth::stereo {

struct SgbmParams {
  int disp_min = 0;               // [px]
  int disp_max = 255;             // [px]; the searched range is rounded up to a multiple of 16
  int block_size = 5;             // odd, [px]
  bool three_way = true;          // MODE_SGBM_3WAY (parallel) instead of MODE_SGBM
  int uniqueness_ratio = 10;      // [%]
  int speckle_window_size = 100;  // [px]
  int speckle_range = 2;          // [px]
  int disp12_max_diff = 1;        // [px]
  bool subpixel = true;           // keep OpenCV's 1/16 px (else rounded to whole pixels)
  int threads = 2;                // OpenCV threads (process-wide, set when the matcher is built)

  std::optional<std::string> Check() const;
};

class SgbmMatcher final : public Matcher {
 public:
  explicit SgbmMatcher(const SgbmParams& params);  // precondition: params.Check() passed
  std::string name() const override { return "sgbm"; }
  void Match(const cv::Mat& left, const cv::Mat& right, cv::Mat& disparity) override;
  std::vector<StageTime> stage_times() const override { return stage_times_; }

 private:
  SgbmParams params_;
  cv::Ptr<cv::StereoSGBM> sgbm_;
  cv::Mat fixed_point_;  // CV_16S, 1/16 px
  std::vector<StageTime> stage_times_;
};

}  // namespace rovdepth::stereo
