#pragma once
// Our ELAS stereo matcher: A. Geiger, M. Roser, R. Urtasun, "Efficient Large-Scale Stereo
// Matching", ACCV 2010, written from the paper. Stages: descriptors (Sec. 2), support points
// (Sec. 3.1), Delaunay triangulation and disparity planes (Sec. 3.2), candidate grid and dense
// maximum-a-posteriori matching (Sec. 3.3, Eq. 5), left-right check and post-processing
// (Sec. 3.4). Additions over the original: sub-pixel refinement, no per-frame allocation once the
// image size holds, deterministic output for any thread count.
//
// Disparities are in pixels of the rectified left image (u_left - u_right), kInvalidDisparity
// where there is none. With params.subsampling only every second row and column is matched: the
// maps are (width / 2) x (height / 2), output pixel (c, r) is image pixel (2c, 2r), and the values
// stay full-resolution disparities (the descriptors and support points are full resolution).
// speckle_size then counts output pixels / 4 and ipol_gap_width output pixels / 2, so the
// parameters keep their full-resolution meaning.
//
// Memory: the frame keeps the Sobel planes of both images; the 16-byte descriptors (4 sets of 16
// bytes per pixel, ~79 MB at 1280x960) are built band by band by the worker that matches the band
// and never exist for the whole image. The "descriptors" stage time is that of the planes; the
// band builds count in the support-point and matching stages.
//
// Choices of ours (measured on the public scenes of shared/data/stereo):
// - Two descriptor sets per image (elas_descriptor.h): linear Sobel bytes (r / 4) for dense
//   matching, companded ones (4 sqrt|r|) for the support points, the texture tests and "faint"
//   pixels (all gradients truncated away linearly), which add the companded SAD to their cost.
// - Texture: support_texture is compared on the unquantised linear scale, match_texture on the
//   companded bytes (so only truly flat pixels are skipped).
// - Small segments are grown on the integer winners, so sub-pixel values do not split them.
// - Per pixel the candidates are the grid list and then the plane range; ties go to the earlier
//   candidate, identically in the SSE2 and AVX2 kernels.

#include <array>
#include <memory>
#include <string>
#include <vector>

#include <opencv2/core.hpp>

#include "stereo/elas_dense.h"
#include "stereo/elas_descriptor.h"
#include "stereo/elas_grid.h"
#include "stereo/elas_params.h"
#include "stereo/elas_postprocess.h"
#include "stereo/elas_support.h"
#include "stereo/elas_thread_pool.h"
#include "stereo/elas_triangulation.h"
#include "stereo/matcher.h"

namespace rovdepth::stereo {

class ElasMatcher final : public Matcher {
 public:
  // Invalid params (params.Check() fails) are not fatal: every Match then returns an invalid map
  // and last_status() names the field.
  explicit ElasMatcher(const ElasParams& params);
  std::string name() const override { return "elas"; }

  // left, right: rectified, same size, CV_8UC1 (CV_8UC3 / CV_8UC4 are converted from BGR/BGRA).
  // disparity: the left map. On bad input or too few support points the map (sized for left when
  // it is non-empty) is all kInvalidDisparity and last_status() says why.
  void Match(const cv::Mat& left, const cv::Mat& right, cv::Mat& disparity) override;
  // Both maps (right map: disparity of right pixel u_r is u_left - u_r). Returns last_ok().
  bool MatchBoth(const cv::Mat& left, const cv::Mat& right, cv::Mat& disparity_left,
                 cv::Mat& disparity_right);

  std::vector<StageTime> stage_times() const override {
    return {stage_times_.begin(), stage_times_.end()};
  }
  bool last_ok() const { return last_ok_; }
  const std::string& last_status() const { return last_status_; }
  const ElasParams& params() const { return params_; }

  // For tests: the SSE2 dense-matching kernels instead of the best ones for this CPU (their
  // results must be identical).
  void UseBaselineDenseKernels() {
    argmin_ = elas::ArgminSse2;
    range_argmin_ = elas::RangeArgminSse2;
  }

  // Diagnostics of the last frame.
  const std::vector<elas::SupportPoint>& support_points() const { return support_points_; }
  size_t triangle_count(elas::View view) const { return triangles_[Index(view)].size(); }
  // Data pointers of all per-frame buffers: equal across frames of one size when nothing is
  // reallocated.
  std::vector<const void*> BufferAddresses() const;

 private:
  enum Stage {
    kDescriptors,
    kSupportPoints,
    kTriangulation,
    kPlanes,
    kGrid,
    kMatching,
    kLrCheck,
    kPostprocess,
    kStageCount
  };
  static int Index(elas::View view) { return view == elas::View::kLeft ? 0 : 1; }

  bool Run(const cv::Mat& left, const cv::Mat& right, bool want_right);
  bool CheckInput(const cv::Mat& left, const cv::Mat& right);
  const cv::Mat& Grey(const cv::Mat& image, cv::Mat& converted);
  void Postprocess(cv::Mat& map);  // segments, gaps, median, adaptive mean: each over the pool
  void Fail(const std::string& why, cv::Size image_size);

  ElasParams params_;
  std::string params_problem_;  // empty when params_ passed Check()
  elas::ThreadPool pool_;
  elas::PriorTable prior_;
  std::array<StageTime, kStageCount> stage_times_;
  bool last_ok_ = false;
  std::string last_status_ = "no frame matched yet";

  // Per worker: the descriptors of one band of rows of both images and the candidate list.
  struct BandScratch {
    elas::DescriptorImage linear[2];     // linear responses: dense matching
    elas::DescriptorImage companded[2];  // companded: texture tests and faint pixels
    std::vector<int32_t> candidates;
  };

  cv::Mat grey_[2];
  elas::SobelPlanes linear_planes_[2];
  elas::SobelPlanes companded_planes_[2];  // also the support points'
  elas::SupportSearch support_search_;
  std::vector<elas::SupportPoint> support_points_;
  elas::Triangulator triangulators_[2];
  std::vector<elas::Triangle> triangles_[2];
  std::vector<int32_t> triangle_of_pixel_[2];
  elas::CandidateGrid grids_[2];
  cv::Mat maps_[2];
  // Post-processing scratch, shared by the two views: they are post-processed one after the
  // other, each over the whole pool.
  std::vector<uint8_t> lr_row_scratch_;
  elas::SegmentScratch segment_scratch_;
  std::vector<int32_t> last_valid_row_;
  cv::Mat filter_scratch_;
  elas::ArgminFunction argmin_ = elas::ArgminSse2;
  elas::RangeArgminFunction range_argmin_ = elas::RangeArgminSse2;
  std::vector<BandScratch> band_scratch_;  // per worker
};

}  // namespace rovdepth::stereo
