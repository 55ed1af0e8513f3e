#pragma once
// Settings of the frame loop: how old each input may be before the display must say so.

#include <optional>
#include <string>

namespace rovdepth::pipeline {

struct StalenessOptions {
  double stereo_limit_ms = 1000;  // a frame older than this is stale
  double arm_limit_ms = 200;      // the joint sample nearest the frame must be this close to it
  std::optional<std::string> Check() const;
};

}  // namespace rovdepth::pipeline
