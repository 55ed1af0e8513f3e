#pragma once
// The net tests' own Backend: it makes real frames (cv::imencode of a generated image) and
// follows the contract the pipeline must follow: encode only while someone watches or a
// snapshot was asked for, once per frame, shared by every viewer, then wake the server.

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

#include "net/backend.h"

namespace rovdepth::net::testing {

inline int64_t UnixMicrosecondsNow() {
  return std::chrono::duration_cast<std::chrono::microseconds>(
             std::chrono::system_clock::now().time_since_epoch())
      .count();
}

class TestBackend : public Backend {
 public:
  TestBackend(int width, int height) : width_(width), height_(height) {}

  // Makes frame number sequence() + 1. Encodes it (overlay JPEG, and the distance PNG when a
  // snapshot was asked for) only if it is watched or asked for; then wakes the server.
  // `noise` makes the JPEG large (hard to compress), for back-pressure tests.
  void Publish(bool noise = false) {
    const uint64_t sequence = ++sequence_;
    const bool snapshot = snapshot_wanted_.exchange(false);
    if (viewers_.load() == 0 && !snapshot) return;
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
    overlay->sequence = sequence;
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
      distance->sequence = sequence;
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
  void RequestSnapshot(SnapshotKind) override {
    ++snapshot_requests_;
    snapshot_wanted_.store(true);
  }
  void SetWakeCallback(std::function<void()> wake) override {
    std::lock_guard lock(mutex_);
    wake_ = std::move(wake);
  }

 private:
  const int width_, height_;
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
