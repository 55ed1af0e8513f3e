#pragma once
// The net tests' own Backend: it makes real frames (cv::imencode of a generated image, the
// cloud message of a generated plane by depth::CloudEncoder, telemetry JSON) and follows the
// contract the pipeline must follow: encode only while someone watches or a snapshot was asked
// for, each product variant once per frame, shared by every viewer, then wake the server.

#include <atomic>
#include <chrono>
#include <cstdint>
#include <functional>
#include <map>
#include <memory>
#include <mutex>
#include <vector>

#include <opencv2/core.hpp>
#include <opencv2/imgcodecs.hpp>
#include <opencv2/imgproc.hpp>

#include "camera/rectifier.h"
#include "depth/distance_map.h"
#include "depth/point_cloud.h"
#include "net/backend.h"

namespace rovdepth::net::testing {

inline int64_t UnixMicrosecondsNow() {
  return std::chrono::duration_cast<std::chrono::microseconds>(
             std::chrono::system_clock::now().time_since_epoch())
      .count();
}

class TestBackend : public Backend {
 public:
  TestBackend(int width, int height)
      : width_(width), height_(height), rectifier_(PlaneRig(width, height)) {}

  // Makes frame number sequence() + 1. Encodes it (overlay JPEG, and the distance PNG when a
  // snapshot was asked for) only if it is watched or asked for; then wakes the server.
  // `noise` makes the JPEG large (hard to compress), for back-pressure tests.
  void Publish(bool noise = false) {
    const uint64_t sequence = ++sequence_;
    const bool snapshot = snapshot_wanted_.exchange(false);
    PublishProducts(sequence);
    if (viewers_.load() == 0 && !snapshot) {
      Wake();
      return;
    }
    cv::Mat image(height_, width_, CV_8UC3);
    if (noise) {
      cv::randu(image, cv::Scalar::all(0), cv::Scalar::all(255));
    } else {
      for (int v = 0; v < height_; ++v)
        for (int u = 0; u < width_; ++u)
          image.at<cv::Vec3b>(v, u) =
              cv::Vec3b(static_cast<uint8_t>(u + sequence * 7), static_cast<uint8_t>(v),
                        static_cast<uint8_t>(sequence * 13));
    }
    auto overlay = std::make_shared<EncodedImage>();
    overlay->sequence = overlay->frame_sequence = sequence;
    overlay->capture_unix_us = UnixMicrosecondsNow();
    cv::imencode(".jpg", image, overlay->bytes, {cv::IMWRITE_JPEG_QUALITY, 90});
    std::shared_ptr<EncodedImage> distance;
    if (snapshot) {
      // Millimetres rising to the right; the left quarter has no data (0).
      cv::Mat millimetres(height_, width_, CV_16U);
      for (int v = 0; v < height_; ++v)
        for (int u = 0; u < width_; ++u)
          millimetres.at<uint16_t>(v, u) = u < width_ / 4 ? 0 : static_cast<uint16_t>(100 + u);
      distance = std::make_shared<EncodedImage>();
      distance->sequence = distance->frame_sequence = sequence;
      distance->capture_unix_us = overlay->capture_unix_us;
      cv::imencode(".png", millimetres, distance->bytes);
    }
    std::function<void()> wake;
    {
      std::lock_guard lock(mutex_);
      published_[sequence] = overlay;
      if (published_.size() > 64) published_.erase(published_.begin());  // the newest 64
      overlay_ = std::move(overlay);
      if (distance) distance_ = std::move(distance);
      wake = wake_;
    }
    if (wake) wake();
  }

  // Wakes the server without a new frame (as a banner refresh or a spurious wake-up would).
  void Wake() {
    std::function<void()> wake;
    {
      std::lock_guard lock(mutex_);
      wake = wake_;
    }
    if (wake) wake();
  }

  // The overlay JPEG published as frame `sequence`, or nullptr if it was never encoded.
  std::shared_ptr<const EncodedImage> PublishedOverlay(uint64_t sequence) {
    std::lock_guard lock(mutex_);
    auto it = published_.find(sequence);
    return it == published_.end() ? nullptr : it->second;
  }
  // Every count the server passed to SetOverlayViewers, in order.
  std::vector<int> viewer_calls() {
    std::lock_guard lock(mutex_);
    return viewer_calls_;
  }

  uint64_t sequence() const { return sequence_.load(); }
  int viewers() const { return viewers_.load(); }
  int snapshot_requests() const { return snapshot_requests_.load(); }
  bool snapshot_wanted() const { return snapshot_wanted_.load(); }
  void set_status(nlohmann::json status) {
    std::lock_guard lock(mutex_);
    status_ = std::move(status);
  }

  std::shared_ptr<const EncodedImage> LatestOverlayJpeg() override {
    std::lock_guard lock(mutex_);
    return overlay_;
  }
  std::shared_ptr<const EncodedImage> LatestDistancePng() override {
    std::lock_guard lock(mutex_);
    return distance_;
  }
  std::shared_ptr<const EncodedImage> LatestCloudPly() override {
    std::lock_guard lock(mutex_);
    return ply_;
  }
  void SetProductSubscribers(const ProductKey& key, int count) override {
    std::lock_guard lock(mutex_);
    if (count == 0) {
      subscribers_.erase(key);
      products_.erase(key);
    } else {
      subscribers_[key] = count;
    }
  }
  std::shared_ptr<const EncodedImage> LatestProduct(const ProductKey& key) override {
    std::lock_guard lock(mutex_);
    auto it = products_.find(key);
    return it == products_.end() ? nullptr : it->second;
  }
  std::vector<TelemetryEvent> TelemetryEventsAfter(uint64_t after_id) override {
    std::lock_guard lock(mutex_);
    std::vector<TelemetryEvent> events;
    for (const TelemetryEvent& event : events_)
      if (event.id > after_id) events.push_back(event);
    return events;
  }

  // An event for every telemetry subscriber (the newest 32 are kept), then a wake-up.
  void PublishEvent(const nlohmann::json& event) {
    {
      std::lock_guard lock(mutex_);
      events_.push_back({++last_event_id_, std::make_shared<const std::string>(event.dump())});
      if (events_.size() > 32) events_.erase(events_.begin());
    }
    Wake();
  }
  // Subscribers the server reported for `key` (0 when none).
  int subscribers(const ProductKey& key) {
    std::lock_guard lock(mutex_);
    auto it = subscribers_.find(key);
    return it == subscribers_.end() ? 0 : it->second;
  }
  // How many times `key` was encoded.
  uint64_t encodes(const ProductKey& key) {
    std::lock_guard lock(mutex_);
    auto it = encodes_.find(key);
    return it == encodes_.end() ? 0 : it->second;
  }
  nlohmann::json Status() override {
    std::lock_guard lock(mutex_);
    return status_;
  }
  void SetOverlayViewers(int count) override {
    {
      std::lock_guard lock(mutex_);
      viewer_calls_.push_back(count);
    }
    viewers_.store(count);
  }
  void RequestSnapshot(SnapshotKind kind) override {
    ++snapshot_requests_;
    if (kind == SnapshotKind::kCloudPly) {
      ply_wanted_.store(true);
      return;
    }
    snapshot_wanted_.store(true);
  }
  void SetWakeCallback(std::function<void()> wake) override {
    std::lock_guard lock(mutex_);
    wake_ = std::move(wake);
  }

 private:
  static camera::StereoRig PlaneRig(int width, int height) {
    camera::StereoRig rig;
    rig.image_size = {width, height};
    rig.left.fx_px = rig.left.fy_px = 300;
    rig.left.cx_px = (width - 1) / 2.0;
    rig.left.cy_px = (height - 1) / 2.0;
    rig.right = rig.left;
    rig.right_from_left = geometry::RigidTransform::Translation({-100, 0, 0});
    return rig;
  }

  // Every subscribed product of frame `sequence`, once each; the PLY if it was asked for.
  void PublishProducts(uint64_t sequence) {
    std::map<ProductKey, int> wanted;
    {
      std::lock_guard lock(mutex_);
      wanted = subscribers_;
    }
    const bool ply = ply_wanted_.exchange(false);
    if (wanted.empty() && !ply) return;
    // A plane 1 m away whose left quarter has no disparity; the image as in Publish.
    const auto& geometry = rectifier_.geometry();
    cv::Mat disparity(
        height_, width_, CV_32FC1,
        cv::Scalar(static_cast<float>(geometry.focal_px * geometry.baseline_mm / 1000)));
    disparity.colRange(0, width_ / 4).setTo(-1);
    cv::Mat image(height_, width_, CV_8UC3);
    for (int v = 0; v < height_; ++v)
      for (int u = 0; u < width_; ++u)
        image.at<cv::Vec3b>(v, u) =
            cv::Vec3b(static_cast<uint8_t>(u + sequence * 7), static_cast<uint8_t>(v),
                      static_cast<uint8_t>(sequence * 13));
    const auto base_from_tool = geometry::RigidTransform::Translation({0, 0, 200});
    depth::DistanceMapOutputs distances;
    depth::ComputeDistanceMap(disparity, geometry, base_from_tool.inverse(), distances);
    const depth::CloudSource source{disparity,
                                    distances.distance_mm,
                                    image,
                                    geometry,
                                    geometry::RigidTransform::Identity(),
                                    base_from_tool,
                                    sequence,
                                    UnixMicrosecondsNow()};
    std::map<ProductKey, std::shared_ptr<const EncodedImage>> made;
    for (const auto& [key, count] : wanted) {
      auto product = std::make_shared<EncodedImage>();
      product->sequence = product->frame_sequence = sequence;
      product->capture_unix_us = source.capture_unix_us;
      if (key.kind == ProductKind::kCloudFull || key.kind == ProductKind::kCloudThin) {
        cloud_encoder_.Encode(source,
                              key.kind == ProductKind::kCloudFull ? depth::CloudEncoding::Full()
                                                                  : depth::CloudEncoding::Thin(),
                              product->bytes);
      } else if (key.kind == ProductKind::kTelemetry) {
        const std::string text = nlohmann::json{{"type", "frame"}, {"sequence", sequence}}.dump();
        product->bytes.assign(text.begin(), text.end());
      } else {
        cv::Mat scaled = image;
        if (key.width_px > 0 && key.width_px < width_)
          cv::resize(image, scaled, {key.width_px, height_ * key.width_px / width_});
        cv::imencode(".jpg", scaled, product->bytes,
                     {cv::IMWRITE_JPEG_QUALITY, key.jpeg_quality > 0 ? key.jpeg_quality : 80});
      }
      made[key] = std::move(product);
    }
    std::shared_ptr<EncodedImage> ply_image;
    if (ply) {
      depth::PointCloud cloud;
      depth::ExtractPointCloud(source, 1, cloud);
      ply_image = std::make_shared<EncodedImage>();
      ply_image->bytes = depth::WritePly(cloud);
      ply_image->sequence = ply_image->frame_sequence = sequence;
    }
    std::lock_guard lock(mutex_);
    for (auto& [key, product] : made) {
      ++encodes_[key];
      if (subscribers_.contains(key)) products_[key] = std::move(product);
    }
    if (ply_image) ply_ = std::move(ply_image);
  }

  const int width_, height_;
  const camera::Rectifier rectifier_;
  depth::CloudEncoder cloud_encoder_;  // Publish's thread only
  std::map<ProductKey, int> subscribers_;
  std::map<ProductKey, std::shared_ptr<const EncodedImage>> products_;
  std::map<ProductKey, uint64_t> encodes_;
  std::vector<TelemetryEvent> events_;
  uint64_t last_event_id_ = 0;
  std::shared_ptr<const EncodedImage> ply_;
  std::atomic<bool> ply_wanted_{false};
  std::mutex mutex_;
  std::shared_ptr<const EncodedImage> overlay_, distance_;
  std::map<uint64_t, std::shared_ptr<const EncodedImage>> published_;
  std::vector<int> viewer_calls_;
  nlohmann::json status_ = {{"source", "test"}};
  std::function<void()> wake_;
  std::atomic<uint64_t> sequence_{0};
  std::atomic<int> viewers_{0}, snapshot_requests_{0};
  std::atomic<bool> snapshot_wanted_{false};
};

}  // namespace rovdepth::net::testing
