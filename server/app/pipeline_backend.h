#pragma once
// The adapter between the pipeline and the net module's hand-off interface: it hands over the
// pipeline's encoded images as they are and makes the status document. The net module sees only
// this through net::Backend. Everything here is cheap: it runs on the lws service thread.

#include <chrono>
#include <memory>

#include "config/rovdepth_config.h"
#include "net/backend.h"
#include "pipeline/pipeline.h"

namespace rovdepth::app {

class PipelineBackend final : public net::Backend {
 public:
  explicit PipelineBackend(pipeline::Pipeline& pipeline);

  std::shared_ptr<const net::EncodedImage> LatestOverlayJpeg() override;
  std::shared_ptr<const net::EncodedImage> LatestDistancePng() override;
  nlohmann::json Status() override;
  void SetOverlayViewers(int count) override;
  void RequestSnapshot(net::SnapshotKind kind) override;
  void SetWakeCallback(std::function<void()> wake) override;

 private:
  pipeline::Pipeline& pipeline_;
  std::chrono::steady_clock::time_point started_;
};

// The status document (shared/status.example.json) from a pipeline snapshot.
nlohmann::json StatusJson(const pipeline::PipelineSnapshot& snapshot, double uptime_s);

}  // namespace rovdepth::app
