#include "stereo/elas_matcher.h"

#include <algorithm>
#include <chrono>
#include <sstream>

#include <opencv2/imgproc.hpp>

#include "stereo/disparity.h"
#include "stereo/elas_postprocess.h"

namespace rovdepth::stereo {
namespace {

using Clock = std::chrono::steady_clock;
double Milliseconds(Clock::time_point from, Clock::time_point to) {
  return std::chrono::duration<double, std::milli>(to - from).count();
}

// Rows of the output map per matching task: small enough to balance 2 threads, large enough to
// keep the right image's rows in cache.
constexpr int kRowsPerTask = 8;
// Smallest image [px] with at least one support-lattice point.
constexpr int kMinImageSide = 2 * elas::kSupportMargin + 1;
// Largest image side [px]: pixel coordinates are packed into 16 bits in the segment search.
constexpr int kMaxImageSide = 16384;

}  // namespace

ElasMatcher::ElasMatcher(const ElasParams& params)
    : params_(params), pool_(params.threads >= 1 && params.threads <= 64 ? params.threads : 1) {
  if (auto why = params_.Check()) params_problem_ = *why;
  if (params_problem_.empty()) prior_.Compute(params_);
  argmin_ = elas::BestArgmin();
  range_argmin_ = elas::BestRangeArgmin();
  candidate_scratch_.resize(pool_.threads());
  const char* names[kStageCount] = {"descriptors", "support_points", "triangulation",
                                    "planes",      "grid",           "matching",
                                    "lr_check",    "postprocess"};
  for (int s = 0; s < kStageCount; ++s) stage_times_[s] = {names[s], 0.0};
}

void ElasMatcher::Match(const cv::Mat& left, const cv::Mat& right, cv::Mat& disparity) {
  Run(left, right, false);
  maps_[0].copyTo(disparity);
}

bool ElasMatcher::MatchBoth(const cv::Mat& left, const cv::Mat& right, cv::Mat& disparity_left,
                            cv::Mat& disparity_right) {
  const bool ok = Run(left, right, true);
  maps_[0].copyTo(disparity_left);
  maps_[1].copyTo(disparity_right);
  return ok;
}

std::vector<const void*> ElasMatcher::BufferAddresses() const {
  std::vector<const void*> addresses;
  for (int k = 0; k < 2; ++k) {
    addresses.insert(addresses.end(),
                     {grey_[k].data, descriptors_[k].data(), triangle_of_pixel_[k].data(),
                      maps_[k].data, triangles_[k].data()});
  }
  addresses.push_back(support_points_.data());
  addresses.insert(addresses.end(),
                   {lr_row_scratch_.data(), segment_scratch_.parent.data(),
                    segment_scratch_.rounded.data(), last_valid_row_.data(), filter_scratch_.data});
  return addresses;
}

void ElasMatcher::Fail(const std::string& why, cv::Size image_size) {
  last_ok_ = false;
  last_status_ = why;
  const int step = params_.subsampling ? 2 : 1;
  const cv::Size out(image_size.width / step, image_size.height / step);
  for (cv::Mat& map : maps_) {
    map.create(out, CV_32FC1);
    map.setTo(kInvalidDisparity);
  }
}

bool ElasMatcher::CheckInput(const cv::Mat& left, const cv::Mat& right) {
  const cv::Size size = left.empty() ? cv::Size(0, 0) : left.size();
  if (!params_problem_.empty()) {
    Fail("invalid ELAS parameters: " + params_problem_, size);
    return false;
  }
  std::ostringstream why;
  auto type_ok = [](const cv::Mat& m) {
    return m.type() == CV_8UC1 || m.type() == CV_8UC3 || m.type() == CV_8UC4;
  };
  if (left.empty() || right.empty()) {
    why << "empty input image (left " << left.cols << "x" << left.rows << ", right " << right.cols
        << "x" << right.rows << ")";
  } else if (left.size() != right.size()) {
    why << "left and right differ in size: " << left.cols << "x" << left.rows << " vs "
        << right.cols << "x" << right.rows;
  } else if (!type_ok(left) || !type_ok(right)) {
    why << "unsupported image type (left type " << left.type() << ", right type " << right.type()
        << "): need 8-bit grey (CV_8UC1), BGR (CV_8UC3) or BGRA (CV_8UC4)";
  } else if (left.cols > kMaxImageSide || left.rows > kMaxImageSide) {
    why << "image " << left.cols << "x" << left.rows << " is too large: at most " << kMaxImageSide
        << " px a side";
  } else if (left.cols < kMinImageSide || left.rows < kMinImageSide) {
    why << "image " << left.cols << "x" << left.rows << " is too small: need at least "
        << kMinImageSide << "x" << kMinImageSide;
  } else {
    return true;
  }
  Fail(why.str(), size);
  return false;
}

const cv::Mat& ElasMatcher::Grey(const cv::Mat& image, cv::Mat& converted) {
  if (image.type() == CV_8UC1) return image;
  cv::cvtColor(image, converted,
               image.type() == CV_8UC3 ? cv::COLOR_BGR2GRAY : cv::COLOR_BGRA2GRAY);
  return converted;
}

void ElasMatcher::Postprocess(cv::Mat& map) {
  const int step = params_.subsampling ? 2 : 1;
  const int speckle_size = params_.speckle_size / (step * step);
  const int gap = params_.ipol_gap_width / step;
  elas::RemoveSmallSegments(map, static_cast<float>(params_.speckle_sim_threshold), speckle_size,
                            segment_scratch_, &pool_);
  elas::InterpolateGaps(map, gap, last_valid_row_, &pool_);
  // The original order: segments, gaps, then the adaptive mean (the median, when also chosen, runs
  // before it here; the presets pick one of the two).
  if (params_.filter_median) elas::MedianFilter(map, filter_scratch_, &pool_);
  if (params_.filter_adaptive_mean) elas::AdaptiveMeanFilter(map, filter_scratch_, &pool_);
}

bool ElasMatcher::Run(const cv::Mat& left, const cv::Mat& right, bool want_right) {
  for (StageTime& t : stage_times_) t.ms = 0;
  if (!CheckInput(left, right)) return false;
  const int width = left.cols;
  const int height = left.rows;
  const int step = params_.subsampling ? 2 : 1;
  const cv::Mat* images[2] = {&Grey(left, grey_[0]), &Grey(right, grey_[1])};

  auto t0 = Clock::now();
  // Subsampling reads the linear descriptors on even rows only, the companded ones also on the
  // support lattice's rows and their diagonal neighbours (+-2).
  const std::vector<uint8_t>* linear_rows = nullptr;
  const std::vector<uint8_t>* companded_rows = nullptr;
  if (params_.subsampling) {
    linear_rows_.assign(height, 0);
    companded_rows_.assign(height, 0);
    for (int v = 0; v < height; v += 2) linear_rows_[v] = companded_rows_[v] = 1;
    for (int v = elas::kSupportMargin; v < height; v += params_.candidate_stepsize) {
      for (int k = std::max(0, v - 2); k <= std::min(height - 1, v + 2); ++k) {
        companded_rows_[k] = 1;
      }
    }
    linear_rows = &linear_rows_;
    companded_rows = &companded_rows_;
  }
  pool_.Run(4, [&](int task, int) {
    const int k = task % 2;
    const int stride = static_cast<int>(images[k]->step[0]);
    if (task < 2) {
      descriptors_[k].Compute(images[k]->data, width, height, stride, elas::ResponseScale::kLinear,
                              linear_rows);
    } else {
      support_descriptors_[k].Compute(images[k]->data, width, height, stride,
                                      elas::ResponseScale::kCompanded, companded_rows);
    }
  });
  auto t1 = Clock::now();
  stage_times_[kDescriptors].ms = Milliseconds(t0, t1);

  support_search_.Compute(support_descriptors_[0], support_descriptors_[1], descriptors_[0],
                          params_, pool_, support_points_);
  auto t2 = Clock::now();
  stage_times_[kSupportPoints].ms = Milliseconds(t1, t2);
  if (support_points_.size() < 3) {
    std::ostringstream why;
    why << "only " << support_points_.size()
        << " support points (need 3): too little texture or no match in disparity range "
        << params_.disp_min << " .. " << params_.disp_max;
    Fail(why.str(), left.size());
    return false;
  }

  bool triangulated[2] = {false, false};
  const elas::View views[2] = {elas::View::kLeft, elas::View::kRight};
  pool_.Run(2, [&](int k, int) {
    triangulated[k] = triangulators_[k].Compute(support_points_, views[k], width, height,
                                                params_.disp_max, triangles_[k]);
  });
  auto t3 = Clock::now();
  stage_times_[kTriangulation].ms = Milliseconds(t2, t3);
  if (!triangulated[0] || !triangulated[1]) {
    Fail("Delaunay triangulation of the support points failed", left.size());
    return false;
  }

  pool_.Run(2, [&](int k, int) {
    for (elas::Triangle& triangle : triangles_[k]) {
      elas::FitTrianglePlane(support_points_, views[k], triangle);
    }
    elas::RasterizeTriangles(support_points_, triangles_[k], views[k], width, height,
                             triangle_of_pixel_[k], step);
  });
  auto t4 = Clock::now();
  stage_times_[kPlanes].ms = Milliseconds(t3, t4);

  pool_.Run(
      2, [&](int k, int) { grids_[k].Compute(support_points_, views[k], width, height, params_); });
  auto t5 = Clock::now();
  stage_times_[kGrid].ms = Milliseconds(t4, t5);

  const cv::Size out_size(width / step, height / step);
  elas::DenseMatchInputs inputs[2];
  for (int k = 0; k < 2; ++k) {
    maps_[k].create(out_size, CV_32FC1);
    inputs[k].self = &descriptors_[k];
    inputs[k].other = &descriptors_[1 - k];
    inputs[k].texture = &support_descriptors_[k];
    inputs[k].other_companded = &support_descriptors_[1 - k];
    inputs[k].direction = k == 0 ? -1 : +1;
    inputs[k].triangle_of_pixel = &triangle_of_pixel_[k];
    inputs[k].triangles = &triangles_[k];
    inputs[k].grid = &grids_[k];
    inputs[k].prior = &prior_;
    inputs[k].params = &params_;
    inputs[k].step = step;
    inputs[k].argmin = argmin_;
    inputs[k].range_argmin = range_argmin_;
  }
  const int tasks_per_view = (out_size.height + kRowsPerTask - 1) / kRowsPerTask;
  pool_.Run(2 * tasks_per_view, [&](int task, int worker) {
    // Interleave the views so that two threads start on the left and right maps together.
    const int k = task % 2;
    const int first = (task / 2) * kRowsPerTask;
    elas::DenseMatchInputs task_inputs = inputs[k];
    task_inputs.scratch = &candidate_scratch_[worker];
    elas::MatchDenseRows(task_inputs, first, std::min(out_size.height, first + kRowsPerTask),
                         maps_[k]);
  });
  auto t6 = Clock::now();
  stage_times_[kMatching].ms = Milliseconds(t5, t6);

  // The right map is checked only when it is returned.
  elas::LeftRightCheck(maps_[0], maps_[1], static_cast<float>(params_.lr_threshold), step,
                       lr_row_scratch_, &pool_, want_right);
  auto t7 = Clock::now();
  stage_times_[kLrCheck].ms = Milliseconds(t6, t7);

  const bool both = want_right && !params_.postprocess_only_left;
  for (int k = 0; k < (both ? 2 : 1); ++k) Postprocess(maps_[k]);
  auto t8 = Clock::now();
  stage_times_[kPostprocess].ms = Milliseconds(t7, t8);

  last_ok_ = true;
  last_status_ = "ok";
  return true;
}

}  // namespace rovdepth::stereo
