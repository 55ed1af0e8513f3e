// The pipeline's product registry: clouds and video variants are encoded on the depth thread
// only while subscribed, once per frame; the PLY once per request; the nearest surface's
// location reaches the snapshot.

#include <chrono>
#include <string>

#include <gtest/gtest.h>
#include <opencv2/imgcodecs.hpp>

#include "depth/point_cloud.h"
#include "pipeline/pipeline_harness.h"

namespace rovdepth::pipeline {
namespace {
using namespace std::chrono_literals;
using testing::Harness;

TEST(Products, CloudsAreEncodedOnlyWhileSubscribed) {
  Harness h;
  h.pipeline.Start();
  const ProductKey full{ProductKind::kCloudFull}, thin{ProductKind::kCloudThin};
  h.WaitFor([](const auto& s) { return s.frame_sequence >= 3; });
  EXPECT_EQ(h.pipeline.products().Publications(full), 0u) << "a cloud nobody asked for";

  h.pipeline.products().SetSubscribers(full, 2);
  h.pipeline.products().SetSubscribers(thin, 1);
  std::shared_ptr<const EncodedImage> message;
  h.WaitFor([&](const auto&) { return (message = h.pipeline.products().Latest(full)) != nullptr; });
  ASSERT_NE(message, nullptr);
  depth::PointCloud cloud;
  ASSERT_EQ(depth::DecodeCloud(message->bytes, cloud), std::nullopt);
  EXPECT_EQ(cloud.sequence, message->frame_sequence);
  EXPECT_GT(cloud.count(), 320u * 240 / 2);  // the textured plane matches almost everywhere
  // The plane is 1 m in front of the camera: the median depth says so.
  std::vector<float> z;
  for (size_t i = 2; i < cloud.positions_mm.size(); i += 3) z.push_back(cloud.positions_mm[i]);
  std::nth_element(z.begin(), z.begin() + z.size() / 2, z.end());
  EXPECT_NEAR(z[z.size() / 2], 1000, 20);
  ASSERT_NE(h.pipeline.products().Latest(thin), nullptr);
  depth::PointCloud thin_cloud;
  ASSERT_EQ(depth::DecodeCloud(h.pipeline.products().Latest(thin)->bytes, thin_cloud),
            std::nullopt);
  EXPECT_LT(thin_cloud.count() * 8, cloud.count());

  // One encode per frame for both subscribers, and no more than streams.cloud_max_fps (10).
  const auto start = std::chrono::steady_clock::now();
  const uint64_t frames_before = h.pipeline.Snapshot().frame_sequence;
  const uint64_t published_before = h.pipeline.products().Publications(full);
  h.WaitFor([&](const auto& s) { return s.frame_sequence >= frames_before + 25; });
  const double elapsed_s =
      std::chrono::duration<double>(std::chrono::steady_clock::now() - start).count();
  const uint64_t frames = h.pipeline.Snapshot().frame_sequence - frames_before;
  const uint64_t published = h.pipeline.products().Publications(full) - published_before;
  EXPECT_GE(published, 2u);
  EXPECT_LE(published, frames);
  EXPECT_LE(static_cast<double>(published), elapsed_s * 10 + 1.5) << frames << " frames";

  h.pipeline.products().SetSubscribers(full, 0);
  h.pipeline.products().SetSubscribers(thin, 0);
  EXPECT_EQ(h.pipeline.products().Latest(full), nullptr);
  const uint64_t after_leaving = h.pipeline.products().Publications(full);
  const uint64_t frames_then = h.pipeline.Snapshot().frame_sequence;
  h.WaitFor([&](const auto& s) { return s.frame_sequence >= frames_then + 4; });
  EXPECT_LE(h.pipeline.products().Publications(full), after_leaving + 1)  // one in flight
      << "clouds encoded for nobody";
  h.pipeline.Stop();
}

TEST(Products, VideoVariantsHaveTheirWidthAndTheDistanceVideoIsBlackWithoutData) {
  Harness h;
  h.pipeline.Start();
  const ProductKey left{ProductKind::kLeftVideo, 160, 50};
  const ProductKey distance{ProductKind::kDistanceVideo};
  const ProductKey right{ProductKind::kRightVideo};
  for (const ProductKey& key : {left, distance, right})
    h.pipeline.products().SetSubscribers(key, 1);
  h.WaitFor([&](const auto&) {
    return h.pipeline.products().Latest(left) && h.pipeline.products().Latest(distance) &&
           h.pipeline.products().Latest(right);
  });
  const cv::Mat left_image =
      cv::imdecode(h.pipeline.products().Latest(left)->bytes, cv::IMREAD_COLOR);
  EXPECT_EQ(left_image.size(), cv::Size(160, 120));
  const cv::Mat distance_image =
      cv::imdecode(h.pipeline.products().Latest(distance)->bytes, cv::IMREAD_COLOR);
  ASSERT_EQ(distance_image.size(), cv::Size(320, 240));
  // The plane has distances in the middle (coloured) and none in the leftmost columns, where
  // the right camera does not see it (black, unlike the camera image there).
  const cv::Vec3b middle = distance_image.at<cv::Vec3b>(120, 200);
  EXPECT_GT(middle[0] + middle[1] + middle[2], 100);
  const cv::Vec3b edge = distance_image.at<cv::Vec3b>(120, 2);
  EXPECT_LT(edge[0] + edge[1] + edge[2], 40);
  EXPECT_EQ(h.pipeline.LatestOverlayJpeg(), nullptr) << "the plain overlay nobody watches";
  h.pipeline.Stop();
}

TEST(Products, PlyIsMadeOncePerRequestAndTheNearestSurfaceHasALocation) {
  Harness h;
  h.pipeline.Start();
  const PipelineSnapshot snapshot = h.WaitFor(
      [](const auto& s) { return s.frame_sequence >= 3 && s.nearest_surface_mm.has_value(); });
  ASSERT_TRUE(snapshot.nearest_surface_pixel);
  ASSERT_TRUE(snapshot.nearest_surface_in_camera_mm);
  EXPECT_NEAR(snapshot.nearest_surface_in_camera_mm->z(), 1000, 20);  // on the plane
  EXPECT_EQ(h.pipeline.LatestCloudPly(), nullptr);
  h.pipeline.RequestCloudPly();
  h.WaitFor([&](const auto&) { return h.pipeline.LatestCloudPly() != nullptr; });
  const auto ply = h.pipeline.LatestCloudPly();
  ASSERT_NE(ply, nullptr);
  const std::string text(ply->bytes.begin(), ply->bytes.end());
  const size_t count_at = text.find("element vertex ");
  const size_t end = text.find("end_header\n");
  ASSERT_NE(count_at, std::string::npos);
  ASSERT_NE(end, std::string::npos);
  const size_t count = std::stoul(text.substr(count_at + 15));
  EXPECT_EQ(ply->bytes.size(), end + 11 + 19 * count);
  const uint64_t frames_then = h.pipeline.Snapshot().frame_sequence;
  h.WaitFor([&](const auto& s) { return s.frame_sequence >= frames_then + 3; });
  EXPECT_EQ(h.pipeline.LatestCloudPly(), ply) << "a PLY without a request";
  h.pipeline.Stop();
}

}  // namespace
}  // namespace rovdepth::pipeline

namespace rovdepth::pipeline {
namespace {

// Issue 10: every image carries what its frame measured (the MJPEG part and snapshot headers),
// equal to the status of that frame; a scaled variant knows its own size and the frame's.
TEST(Products, ImagesCarryTheirFramesMeasurement) {
  Harness h;
  h.pipeline.SetOverlayViewers(1);
  const ProductKey left_small{ProductKind::kLeftVideo, 160, 0};
  h.pipeline.products().SetSubscribers(left_small, 1);
  h.pipeline.RequestDistanceSnapshot();
  h.pipeline.Start();
  h.WaitFor([](const auto& s) { return s.frame_sequence >= 3 && s.nearest_surface_mm; });
  // No new frame from here on: the latest images and the status are of one frame.
  h.source.paused = true;
  std::this_thread::sleep_for(300ms);
  h.pipeline.RequestDistanceSnapshot();
  // Frames captured before the pause may still be in flight (a loaded machine): wait until every
  // image is of the frame the status describes.
  const PipelineSnapshot s = h.WaitFor([&](const auto& s) {
    const auto png = h.pipeline.LatestDistancePng();
    const auto overlay = h.pipeline.LatestOverlayJpeg();
    const auto left = h.pipeline.products().Latest(left_small);
    if (!png || png->frame_sequence != s.frame_sequence) h.pipeline.RequestDistanceSnapshot();
    return png && overlay && left && png->frame_sequence == s.frame_sequence &&
           overlay->frame_sequence == s.frame_sequence && left->frame_sequence == s.frame_sequence;
  });
  ASSERT_TRUE(s.nearest_surface_mm);
  ASSERT_TRUE(s.nearest_surface_pixel);
  ASSERT_TRUE(s.joints);
  const auto overlay = h.pipeline.LatestOverlayJpeg();
  const auto left = h.pipeline.products().Latest(left_small);
  const auto png = h.pipeline.LatestDistancePng();
  for (const auto& image : {overlay, left, png}) {
    ASSERT_NE(image, nullptr);
    EXPECT_EQ(image->frame_sequence, s.frame_sequence);
    const FrameMeasurement& m = image->measurement;
    EXPECT_EQ(m.frame_width_px, 320);
    EXPECT_EQ(m.frame_height_px, 240);
    EXPECT_EQ(m.nearest_surface_mm, s.nearest_surface_mm);
    ASSERT_TRUE(m.nearest_surface_pixel);
    EXPECT_EQ((*m.nearest_surface_pixel)[0], s.nearest_surface_pixel->x);  // of the full frame
    EXPECT_EQ((*m.nearest_surface_pixel)[1], s.nearest_surface_pixel->y);
    ASSERT_TRUE(m.arm_offset_ms);
    EXPECT_DOUBLE_EQ(*m.arm_offset_ms, s.arm_offset_ms);
  }
  EXPECT_EQ(overlay->measurement.image_width_px, 320);
  EXPECT_EQ(overlay->measurement.image_height_px, 240);
  EXPECT_EQ(left->measurement.image_width_px, 160);
  EXPECT_EQ(left->measurement.image_height_px, 120);
  const cv::Mat decoded = cv::imdecode(left->bytes, cv::IMREAD_UNCHANGED);
  EXPECT_EQ(decoded.cols, left->measurement.image_width_px);
  EXPECT_EQ(decoded.rows, left->measurement.image_height_px);
  // The arm chain of that frame ends at its tool pose; the camera is the frame's.
  ASSERT_TRUE(s.arm_chain);
  EXPECT_STREQ(s.arm_chain->back().name, "tool");
  EXPECT_LE((s.arm_chain->back().base_from_frame.matrix() - s.base_from_tool.matrix())
                .cwiseAbs()
                .maxCoeff(),
            1e-9);
  ASSERT_TRUE(s.rectified);
  EXPECT_EQ(s.rectified->image_size, cv::Size(320, 240));
}

}  // namespace
}  // namespace rovdepth::pipeline
