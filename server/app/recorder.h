#pragma once
// Recording the running rig (issue 9 §4): net::RecordingApi over a sources::RecordingWriter fed
// by the pipeline's frame tap and the joint source's history. Recordings go to
// <state directory>/recordings/<name>/ (sources/recording.h has the layout); the config the rig
// runs is in each manifest, so `source.type: recording` with that config replays it.

#include <cstdint>
#include <filesystem>
#include <functional>
#include <memory>
#include <mutex>
#include <optional>
#include <string>

#include <nlohmann/json.hpp>

#include "net/recording_api.h"
#include "pipeline/pipeline.h"
#include "sources/joint_source.h"
#include "sources/recording.h"

namespace rovdepth::app {

// The progress as the API and the status write it.
nlohmann::json ProgressJson(const sources::RecordingProgress& progress);

class Recorder final : public net::RecordingApi {
 public:
  using ConfigDocument = std::function<nlohmann::json()>;  // the config the rig runs now
  // `joints`: its samples are recorded, and its bus frames when it reads a bus.
  Recorder(std::filesystem::path recordings_folder, pipeline::Pipeline& pipeline,
           sources::JointSource& joints, ConfigDocument config_document);
  ~Recorder() override;  // stops a recording that runs

  // Starts a recording named `name` (1-64 of [A-Za-z0-9._-]; empty: dive-YYYYMMDD-HHMMSS).
  // The progress, or the error envelope's status and message.
  net::ApiAnswer Start(const std::string& name, uint64_t min_free_bytes, bool compress = true);
  // Returns at once: what is queued is written by the recording's thread ("finishing", then
  // "complete" in GET). A destroyed Recorder waits for it.
  net::ApiAnswer Stop();

  nlohmann::json Recording() override;
  net::ApiAnswer Control(const nlohmann::json& body, net::Role role) override;

 private:
  // A writer that stopped itself (disk full) becomes the last one; a finishing one that is done
  // gives the last one's final progress.
  void RetireIfStopped();

  const std::filesystem::path folder_;
  pipeline::Pipeline& pipeline_;
  sources::JointSource& joints_;
  // Stops the taps feeding writer_ (returns once none is handing a frame over).
  void Untap();
  ConfigDocument config_document_;
  std::mutex mutex_;
  std::unique_ptr<sources::RecordingWriter> writer_;
  std::unique_ptr<sources::RecordingWriter> finishing_;  // stopped, still writing its queue
  std::optional<sources::RecordingProgress> last_;
};

}  // namespace rovdepth::app
