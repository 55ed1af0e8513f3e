// Wall-clock bounds of the frame loop (label "timing": run alone, see rovdepth_test()).

#include <chrono>

#include <gtest/gtest.h>

#include "pipeline/pipeline_harness.h"

namespace rovdepth::pipeline {
namespace {
using namespace std::chrono_literals;
using testing::Clock;
using testing::Harness;

TEST(Pipeline, StopsPromptly) {
  Harness h;
  h.pipeline.Start();
  h.WaitFor([](const PipelineSnapshot& s) { return s.has_frame; });
  const auto start = Clock::now();
  h.pipeline.Stop();
  EXPECT_LT(Clock::now() - start, 1s);
}

}  // namespace
}  // namespace rovdepth::pipeline
