// Snapshots without viewers: a distance PNG is encoded once per request, on the depth thread, of
// the newest measured frame; the overlay JPEG for the frames after a request. Nothing is encoded
// for nobody.

#include <chrono>
#include <thread>

#include <gtest/gtest.h>
#include <opencv2/imgcodecs.hpp>

#include "pipeline/pipeline_harness.h"

namespace rovdepth::pipeline {
namespace {
using namespace std::chrono_literals;
using testing::Harness;

TEST(Snapshots, ADistancePngIsEncodedOncePerRequestOfTheNewestFrame) {
  Harness h;
  h.pipeline.Start();
  h.WaitFor([](const auto& s) { return s.frame_sequence >= 3; });
  EXPECT_EQ(h.pipeline.LatestDistancePng(), nullptr) << "a PNG nobody asked for";

  h.pipeline.RequestDistanceSnapshot();
  std::shared_ptr<const EncodedImage> png;
  h.WaitFor([&](const auto&) { return (png = h.pipeline.LatestDistancePng()) != nullptr; });
  ASSERT_NE(png, nullptr) << "no PNG after a request";
  EXPECT_FALSE(png->placeholder);
  EXPECT_GE(png->frame_sequence, 3u);
  EXPECT_EQ(png->sequence, png->frame_sequence);
  const cv::Mat millimetres = cv::imdecode(png->bytes, cv::IMREAD_UNCHANGED);
  ASSERT_EQ(millimetres.type(), CV_16UC1);
  EXPECT_EQ(millimetres.size(), cv::Size(320, 240));
  // The plane is ~725 mm from the tool tip (pipeline_test derives it): the centre says so.
  EXPECT_NEAR(millimetres.at<uint16_t>(120, 160), 725, 40);

  // One request, one PNG: frames measured later are not encoded.
  const uint64_t frames_then = h.pipeline.Snapshot().frame_sequence;
  h.WaitFor([&](const auto& s) { return s.frame_sequence >= frames_then + 5; });
  EXPECT_EQ(h.pipeline.LatestDistancePng(), png) << "PNGs encoded without a request";

  // The next request gets a newer frame's.
  h.pipeline.RequestDistanceSnapshot();
  h.WaitFor([&](const auto&) { return h.pipeline.LatestDistancePng() != png; });
  ASSERT_NE(h.pipeline.LatestDistancePng(), png);
  EXPECT_GT(h.pipeline.LatestDistancePng()->frame_sequence, png->frame_sequence);
  EXPECT_EQ(h.pipeline.LatestOverlayJpeg(), nullptr) << "a JPEG nobody asked for";
  h.pipeline.Stop();
}

TEST(Snapshots, APngAskedForWhileNoFrameComesIsOfTheNewestMeasurement) {
  Harness h;
  h.pipeline.Start();
  h.WaitFor([](const auto& s) { return s.frame_sequence >= 3; });
  h.source.paused = true;
  std::this_thread::sleep_for(300ms);  // the frame in flight is measured
  const uint64_t newest = h.pipeline.Snapshot().frame_sequence;
  h.pipeline.RequestDistanceSnapshot();
  h.WaitFor([&](const auto&) { return h.pipeline.LatestDistancePng() != nullptr; }, 5s);
  const auto png = h.pipeline.LatestDistancePng();
  ASSERT_NE(png, nullptr) << "a PNG request waited for a frame that does not come";
  EXPECT_EQ(png->frame_sequence, newest);
  h.pipeline.Stop();
}

}  // namespace
}  // namespace rovdepth::pipeline
