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

// Rows of the output map per matching task: the band's descriptors of both images (4 sets of 16
// bytes per pixel, ~330 KB at 1280 px) stay in the worker's L2 cache while both views are matched.
constexpr int kRowsPerTask = 4;
// Smallest image [px] with at least one support-lattice point.
constexpr int kMinImageSide = 2 * elas::kSupportMargin + 1;
// Largest image side [px]: keeps pixel indices within 32 bits and the rasterizer's edge arithmetic
// exact in double precision (elas_triangulation.cpp).
constexpr int kMaxImageSide = 16384;

}  // namespace

ElasMatcher::ElasMatcher(const ElasParams& params)
    : params_(params), pool_(params.threads >= 1 && params.threads <= 64 ? params.threads : 1) {
  if (auto why = params_.Check()) params_problem_ = *why;
  if (params_problem_.empty()) prior_.Compute(params_);
  argmin_ = elas::BestArgmin();
  range_argmin_ = elas::BestRangeArgmin();
  band_scratch_.resize(pool_.threads());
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
                     {grey_[k].data, linear_planes_[k].horizontal(), linear_planes_[k].vertical(),
                      companded_planes_[k].horizontal(), companded_planes_[k].vertical(),
                      triangle_of_pixel_[k].data(), maps_[k].data, triangles_[k].data()});
  }
  for (const BandScratch& band : band_scratch_) {
    for (int k = 0; k < 2; ++k) {
      addresses.insert(addresses.end(), {band.linear[k].data(), band.companded[k].data()});
    }
    addresses.push_back(band.candidates.data());
  }
  const std::vector<const void*> support = support_search_.BufferAddresses();
  addresses.insert(addresses.end(), support.begin(), support.end());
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
  // The Sobel planes; the descriptors are built from them band by band by the support search and
  // the dense matching (elas_descriptor.h), so the stage time of the descriptors is the planes'.
  pool_.Run(2, [&](int k, int) {
    elas::SobelPlanes::ComputeBoth(images[k]->data, width, height,
                                   static_cast<int>(images[k]->step[0]), linear_planes_[k],
                                   companded_planes_[k]);
  });
  auto t1 = Clock::now();
  stage_times_[kDescriptors].ms = Milliseconds(t0, t1);

  support_search_.Compute(companded_planes_[0], companded_planes_[1], params_, pool_,
                          support_points_);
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
  for (BandScratch& band : band_scratch_) {
    for (int k = 0; k < 2; ++k) {
      band.linear[k].Reserve(width, kRowsPerTask);
      band.companded[k].Reserve(width, kRowsPerTask);
    }
    // Here, not on a worker's first task: a worker the pool gives no task in the first frames
    // would otherwise allocate in a later one (a fresh-clone test run saw "heap allocations during
    // one frame").
    band.candidates.resize(elas::kDenseScratchInts);
  }
  const int tasks = (out_size.height + kRowsPerTask - 1) / kRowsPerTask;
  pool_.Run(tasks, [&](int task, int worker) {
    // One band of output rows, both views: the band's descriptors of both images are built once,
    // here, and read while they are still in cache.
    const int first = task * kRowsPerTask;
    const int last = std::min(out_size.height, first + kRowsPerTask);
    BandScratch& band = band_scratch_[worker];
    for (int k = 0; k < 2; ++k) {
      band.linear[k].ComputeRows(linear_planes_[k], first * step, step, last - first);
      band.companded[k].ComputeRows(companded_planes_[k], first * step, step, last - first);
    }
    for (int k = 0; k < 2; ++k) {
      elas::DenseMatchInputs task_inputs = inputs[k];
      task_inputs.self = &band.linear[k];
      task_inputs.other = &band.linear[1 - k];
      task_inputs.texture = &band.companded[k];
      task_inputs.other_companded = &band.companded[1 - k];
      task_inputs.scratch = &band.candidates;
      elas::MatchDenseRows(task_inputs, first, last, maps_[k]);
    }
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
