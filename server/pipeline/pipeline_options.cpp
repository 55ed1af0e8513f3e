#include "pipeline/pipeline_options.h"

#include <sstream>

namespace rovdepth::pipeline {

std::optional<std::string> StalenessOptions::Check() const {
  std::ostringstream why;
  if (!(stereo_limit_ms >= 10 && stereo_limit_ms <= 60000))
    why << "staleness.stereo_limit_ms = " << stereo_limit_ms << " is outside 10 .. 60000";
  else if (!(arm_limit_ms >= 1 && arm_limit_ms <= 60000))
    why << "staleness.arm_limit_ms = " << arm_limit_ms << " is outside 1 .. 60000";
  else
    return std::nullopt;
  return why.str();
}

}  // namespace rovdepth::pipeline
