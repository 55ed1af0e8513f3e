#pragma once
// The adapter between the pipeline and the net module's hand-off interface: it hands over the
// pipeline's encoded images as they are and makes the status document. The net module sees only
// this through net::Backend. Everything here is cheap: it runs on the lws service thread.

#include <chrono>
#include <deque>
#include <memory>
#include <mutex>

#include "config/rovdepth_config.h"
#include "net/backend.h"
#include "pipeline/pipeline.h"

namespace rovdepth::app {

class PipelineBackend final : public net::Backend {
 public:
  explicit PipelineBackend(pipeline::Pipeline& pipeline);

  std::shared_ptr<const net::EncodedImage> LatestOverlayJpeg() override;
  std::shared_ptr<const net::EncodedImage> LatestDistancePng() override;
  std::shared_ptr<const net::EncodedImage> LatestCloudPly() override;
  void SetProductSubscribers(const net::ProductKey& key, int count) override;
  // Telemetry: the newest frame's message (TelemetryFrameJson), made at most once per frame and
  // at most streams.telemetry_max_hz times a second, on the first call after the frame.
  std::shared_ptr<const net::EncodedImage> LatestProduct(const net::ProductKey& key) override;
  std::vector<net::TelemetryEvent> TelemetryEventsAfter(uint64_t after_id) override;
  nlohmann::json Status() override;
  void SetOverlayViewers(int count) override;
  void RequestSnapshot(net::SnapshotKind kind) override;
  void SetWakeCallback(std::function<void()> wake) override;

  // Pushes `event` (an object with a "type", e.g. {"type": "params", ...}) to every telemetry
  // subscriber. Thread-safe; the integrator connects ControlService::SetChangeListener here.
  // The newest kKeptEvents are kept for clients that have not taken them yet.
  void PublishTelemetryEvent(const nlohmann::json& event);
  static constexpr size_t kKeptEvents = 32;

 private:
  pipeline::Pipeline& pipeline_;
  std::chrono::steady_clock::time_point started_;
  std::mutex mutex_;  // guards what follows (the pipeline's and ControlService's threads)
  std::function<void()> wake_;
  std::deque<net::TelemetryEvent> events_;
  uint64_t last_event_id_ = 0;
  std::shared_ptr<const net::EncodedImage> telemetry_;  // lws thread only
  std::chrono::steady_clock::time_point telemetry_made_{};
};

// The telemetry frame message (shared/telemetry.schema.json, "type": "frame").
nlohmann::json TelemetryFrameJson(const pipeline::PipelineSnapshot& snapshot);

// One input's part of the status ("inputs": {"joints": ...}): name, type, health state, reason,
// how long the state has lasted, per-channel detail and counters.
nlohmann::json InputJson(const std::string& name, const std::string& type,
                         const sources::SourceHealth& health);

// The status document (shared/status.example.json) from a pipeline snapshot.
nlohmann::json StatusJson(const pipeline::PipelineSnapshot& snapshot, double uptime_s);

}  // namespace rovdepth::app
