#pragma once
// One render of the shipped dive per scale, shared by the cases of one test process (CTest runs
// every case in its own process, so each renders at most what it uses).

#include <map>
#include <memory>

#include "sources/dive_testing.h"
#include "sources/synthetic_dive.h"

namespace rovdepth::sources::testing {

#if defined(__SANITIZE_ADDRESS__)
constexpr bool kSanitized = true;
#else
constexpr bool kSanitized = false;
#endif

// Full size but under the sanitizers, where timing means nothing and the render is slow.
constexpr int kFullSize = kSanitized ? 2 : 1;

// Each case renders (once) at the smallest scale that tests what it tests: the shipped rig at full
// size (1) where the look and timing matter, the same rig scaled down (1/2, 1/4) where geometry and
// Grab() behaviour are resolution- independent. Under the sanitizers (about 3x slower) the texture
// is not supersampled.
struct SharedDive {
  ShippedDive shipped;
  camera::StereoRig rig;  // the shipped rig, scaled
  std::unique_ptr<SyntheticDive> dive;
};

inline SyntheticDiveOptions TestOptions() {
  SyntheticDiveOptions options;
  options.texture_samples_per_axis = kSanitized ? 1 : 2;
  return options;
}

// The rig imaged at 1/divisor of its size: focal lengths and principal point scale (pixel
// centres stay pixel centres), distortion and extrinsics do not.
inline camera::StereoRig ScaledRig(const camera::StereoRig& rig, int divisor) {
  camera::StereoRig scaled = rig;
  scaled.image_size = cv::Size(rig.image_size.width / divisor, rig.image_size.height / divisor);
  for (camera::CameraIntrinsics* c : {&scaled.left, &scaled.right}) {
    c->fx_px /= divisor;
    c->fy_px /= divisor;
    c->cx_px = (c->cx_px + 0.5) / divisor - 0.5;
    c->cy_px = (c->cy_px + 0.5) / divisor - 0.5;
  }
  return scaled;
}

inline SharedDive& Shared(int divisor) {
  static std::map<int, SharedDive> renders;
  auto found = renders.find(divisor);
  if (found == renders.end()) {
    SharedDive s;
    s.shipped = LoadShippedDive();
    s.rig = ScaledRig(s.shipped.rig, divisor);
    s.dive = std::make_unique<SyntheticDive>(s.rig, TestOptions(), ShippedWorkspace(s.shipped));
    found = renders.emplace(divisor, std::move(s)).first;
  }
  return found->second;
}

}  // namespace rovdepth::sources::testing
