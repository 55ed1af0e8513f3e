#pragma once
// Reading and writing disparity maps and stereo test scenes.
//
// Every function returns nullopt on success, or why it failed: the file and what was expected
// (never throws, never aborts on bad files). Disparity maps follow stereo/disparity.h: CV_32FC1,
// pixels of the left image, kInvalidDisparity where there is none.
//
// File formats:
//  - PFM (Middlebury 2014, ETH3D, Scene Flow): header "Pf\n<width> <height>\n<scale>\n", then
//    float32 rows from the bottom row up; scale < 0 = little-endian, > 0 = big-endian; +inf
//    marks pixels without a disparity.
//  - KITTI PNG16: 16-bit grey, disparity = value / 256, 0 = invalid.
//  - Middlebury 2003/2005/2006 PNG8: 8-bit grey, disparity = value / scale, 0 = unknown.

#include <optional>
#include <string>
#include <string_view>

#include <opencv2/core.hpp>

namespace rovdepth::stereo {

// How a ground-truth file stores disparities (the gt_format / gt_scale / gt_invalid keys of the
// scene manifests in shared/data/stereo).
struct GroundTruthEncoding {
  enum class Format { kPng8, kPng16, kPfm };
  enum class Invalid { kZero, kInfinity, kNone };  // which stored value means "unknown"
  Format format = Format::kPfm;
  double scale = 1;  // disparity [px] = stored value / scale
  Invalid invalid = Invalid::kInfinity;
};

// How a mask file marks the pixels to evaluate.
enum class MaskEncoding {
  // Middlebury 2003 nonocc.png / all.png (255 = evaluated, 0 = skipped) and Middlebury 2014
  // mask0nocc.png (255 = non-occluded, 128 = occluded, 0 = no GT).
  kEvaluateWhere255,
  // Middlebury 2003 disc.png: 255 near a discontinuity, 128 elsewhere, 0 = occluded/unknown.
  kEvaluateWhereNonZero,
  // Scene Flow occ_left.png: 255 = occluded in the right view (skipped), 0 = visible.
  kSkipWhere255,
};

// A rectified stereo pair with optional ground truth.
struct StereoScene {
  std::string name;       // folder name, e.g. "mb2003_cones_Q"
  std::string folder;     // where it was loaded from
  cv::Mat left, right;    // CV_8UC1 (colour files are converted to grey)
  cv::Mat gt;             // CV_32FC1 left-view disparity [px], kInvalidDisparity = unknown; empty
                          // when the scene has no disparity ground truth
  cv::Mat mask;           // CV_8UC1, 255 = evaluate, 0 = skip (e.g. occluded); empty = everywhere
  std::string mask_kind;  // "nonocc", "not occluded", ... or "" without a mask
  int disp_max = 64;      // largest disparity worth searching [px]; the search starts at 0
};

// Reads a PFM file. It must be single-channel ("Pf"). `image` receives CV_32FC1 with rows top
// to bottom and the stored values unchanged (inf stays inf).
std::optional<std::string> ReadPfm(const std::string& path, cv::Mat& image);
// The same parser on a file's bytes already in memory; `name` stands for the file in messages.
std::optional<std::string> ReadPfmFromMemory(std::string_view bytes, const std::string& name,
                                             cv::Mat& image);

// Writes a disparity map (CV_32FC1) as PFM the Middlebury way: "Pf", scale -1 (little-endian),
// rows bottom to top, +inf where the disparity is invalid (or not finite).
std::optional<std::string> WritePfmDisparity(const std::string& path, const cv::Mat& disparity);

// Writes a disparity map as KITTI PNG16: round(d * 256), 0 = invalid. Valid disparities are
// clamped to 1/256 .. 65535/256 px so that a valid 0 px does not read back as invalid.
std::optional<std::string> WritePng16Disparity(const std::string& path, const cv::Mat& disparity);

// Reads a ground-truth disparity file in the given encoding into a disparity map.
std::optional<std::string> ReadGroundTruth(const std::string& path,
                                           const GroundTruthEncoding& encoding, cv::Mat& disparity);
// The same from the file's bytes in memory (PNG decoded by cv::imdecode instead of cv::imread);
// `name` stands for the file in messages.
std::optional<std::string> DecodeGroundTruth(std::string_view bytes, const std::string& name,
                                             const GroundTruthEncoding& encoding,
                                             cv::Mat& disparity);

// Reads a mask file (8-bit grey) into CV_8UC1 with 255 = evaluate, 0 = skip.
std::optional<std::string> ReadMask(const std::string& path, MaskEncoding encoding, cv::Mat& mask);

// Reads any image OpenCV can decode as CV_8UC1 (colour and alpha are converted to grey, 16-bit
// images are scaled down by 256).
std::optional<std::string> ReadGrey8(const std::string& path, cv::Mat& image);

// Loads a scene folder of shared/data/stereo from its scene.txt manifest: left, right, the
// non-occluded ground truth (gt_left) and the mask that selects non-occluded pixels (mask_nonocc,
// or mask_occ inverted). disp_max = ndisp - 1 where the manifest gives ndisp, else 1.1 x the
// largest ground-truth disparity, at least 64 (64 too without ground truth).
std::optional<std::string> LoadScene(const std::string& folder, StereoScene& scene);

// Loads the Middlebury Aloe pair shipped by Debian's opencv-doc (aloeL.jpg, aloeR.jpg,
// aloeGT.png: disparity = value, 0 = unknown) from `folder`, with disp_max 255. Its name is
// "aloe_opencv_doc".
std::optional<std::string> LoadOpencvDocAloe(const std::string& folder, StereoScene& scene);

// Where Debian's opencv-doc installs the Aloe pair.
inline constexpr const char* kOpencvDocDataDir = "/usr/share/doc/opencv-doc/examples/data";

}  // namespace rovdepth::stereo
