#pragma once
// The pipeline's clock: every source maps its device's timestamps into it.

#include <chrono>

namespace rovdepth::sources {

using SteadyTime = std::chrono::steady_clock::time_point;

}  // namespace rovdepth::sources
