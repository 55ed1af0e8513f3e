#pragma once
// What the stereo tests and the bench share: where the public test data lives, where artifacts
// go, and the matchers under test (ELAS and SGBM).

#include <cstdlib>
#include <filesystem>
#include <memory>
#include <string>

#include "stereo/elas_matcher.h"
#include "stereo/elas_params.h"
#include "stereo/matcher.h"
#include "stereo/sgbm_matcher.h"

namespace rovdepth::test_support {

// The repository root: the ROVDEPTH_SOURCE_DIR environment variable (set by CTest), else the
// compile-time definition.
inline std::filesystem::path SourceDir() {
  if (const char* env = std::getenv("ROVDEPTH_SOURCE_DIR"); env != nullptr && *env != '\0') {
    return env;
  }
#ifdef ROVDEPTH_SOURCE_DIR
  return ROVDEPTH_SOURCE_DIR;
#else
  return ".";
#endif
}

// shared/data/stereo beside the repository (../shared in CI, /work/shared here).
inline std::filesystem::path StereoDataDir() {
  return SourceDir() / ".." / "shared" / "data" / "stereo";
}

inline std::unique_ptr<stereo::Matcher> MakeElasMatcher(const stereo::ElasParams& params) {
  return std::make_unique<stereo::ElasMatcher>(params);
}

// OpenCV StereoSGBM, MODE_SGBM_3WAY, block size 5, disparities 0 .. disp_max.
inline std::unique_ptr<stereo::Matcher> MakeSgbmMatcher(int disp_max, int threads) {
  stereo::SgbmParams params;
  params.disp_max = disp_max;
  params.block_size = 5;
  params.three_way = true;
  params.threads = threads;
  return std::make_unique<stereo::SgbmMatcher>(params);
}

}  // namespace rovdepth::test_support
