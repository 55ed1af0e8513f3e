#include "app/recorder.h"

#include <chrono>
#include <ctime>

#include "base/log.h"
#include "net/request_route.h"

namespace rovdepth::app {
namespace {

using nlohmann::json;

net::ApiAnswer Error(int status, const std::string& code, const std::string& message) {
  return {status, {{"error", {{"status", status}, {"code", code}, {"message", message}}}}};
}

std::string DefaultName() {
  const std::time_t now = std::time(nullptr);
  std::tm utc{};
  gmtime_r(&now, &utc);
  char name[32];
  std::strftime(name, sizeof name, "dive-%Y%m%d-%H%M%S", &utc);
  return name;
}

}  // namespace

json ProgressJson(const sources::RecordingProgress& progress) {
  return {{"state", progress.state},
          {"stop_reason", progress.stop_reason},
          {"folder", progress.folder.string()},
          {"name", progress.folder.filename().string()},
          {"frames", progress.frames},
          {"dropped_frames", progress.dropped_frames},
          {"joint_samples", progress.joint_samples},
          {"bytes", progress.bytes},
          {"can_frames", progress.can_frames},
          {"dropped_can_frames", progress.dropped_can_frames},
          {"seconds", progress.seconds}};
}

Recorder::Recorder(std::filesystem::path recordings_folder, pipeline::Pipeline& pipeline,
                   sources::JointSource& joints, ConfigDocument config_document)
    : folder_(std::move(recordings_folder)),
      pipeline_(pipeline),
      joints_(joints),
      config_document_(std::move(config_document)) {}

Recorder::~Recorder() {
  Stop();
  std::lock_guard lock(mutex_);
  if (finishing_) finishing_->Stop();
}

void Recorder::Untap() {
  pipeline_.SetFrameTap("recording", {});
  joints_.SetCanFrameTap({});
}

void Recorder::RetireIfStopped() {
  if (finishing_ && finishing_->finished()) {
    last_ = finishing_->Stop();  // joins at once
    finishing_.reset();
  }
  if (!writer_ || !writer_->stopped()) return;
  Untap();
  last_ = writer_->Stop();
  log::Warning("recording", "stopped by itself: ", last_->stop_reason, " (", last_->frames,
               " frames in ", last_->folder.string(), ")");
  writer_.reset();
}

net::ApiAnswer Recorder::Start(const std::string& name, uint64_t min_free_bytes, bool compress) {
  std::lock_guard lock(mutex_);
  RetireIfStopped();
  if (writer_)
    return Error(409, "already_recording",
                 "a recording runs already (" + writer_->progress().folder.filename().string() +
                     "): stop it first");
  const std::string chosen = name.empty() ? DefaultName() : name;
  if (!net::IsPresetName(chosen))
    return Error(422, "invalid_recording",
                 "name = \"" + chosen.substr(0, 80) + "\": expected 1-64 of A-Z a-z 0-9 . _ -");
  sources::RecordingWriterOptions options;
  options.folder = folder_ / chosen;
  options.min_free_bytes = min_free_bytes;
  options.compress = compress;
  std::string error;
  using Refusal = sources::RecordingWriter::Refusal;
  Refusal refusal = Refusal::kCannotWrite;
  writer_ = sources::RecordingWriter::Create(options, config_document_(), &joints_.history(), error,
                                             &refusal);
  if (!writer_) {
    switch (refusal) {
      case Refusal::kDiskFull:
        return Error(507, "disk_full", error);
      case Refusal::kFolderNotEmpty:
        return Error(409, "recording_exists", error);
      case Refusal::kCannotWrite:
        break;
    }
    return Error(500, "recording_failed", error);
  }
  sources::RecordingWriter* writer = writer_.get();
  pipeline_.SetFrameTap("recording",
                        [writer](const sources::StereoFrame& frame) { writer->Add(frame); });
  joints_.SetCanFrameTap([writer](const can_frame& frame, sources::SteadyTime received) {
    writer->AddCanFrame(frame, received);
  });
  log::Info("recording", "started: ", options.folder.string());
  return {201, ProgressJson(writer_->progress())};
}

net::ApiAnswer Recorder::Stop() {
  std::lock_guard lock(mutex_);
  RetireIfStopped();
  if (!writer_) return Error(409, "not_recording", "no recording runs");
  Untap();
  writer_->RequestStop();
  // One finishing at a time: an earlier one still writing is waited for here (rare: a stop, a
  // start and a stop again within its last pairs).
  if (finishing_) last_ = finishing_->Stop();
  finishing_ = std::move(writer_);
  last_ = finishing_->progress();
  log::Info("recording", "stopped: ", last_->frames, " frames written, the rest of its queue ",
            "follows, in ", last_->folder.string());
  return {200, ProgressJson(*last_)};
}

json Recorder::Recording() {
  std::lock_guard lock(mutex_);
  RetireIfStopped();
  if (!writer_ && finishing_) last_ = finishing_->progress();
  return {{"recording", writer_ != nullptr},
          {"current", writer_ ? ProgressJson(writer_->progress()) : json()},
          {"last", last_ ? ProgressJson(*last_) : json()},
          {"folder", folder_.string()}};
}

net::ApiAnswer Recorder::Control(const json& body, net::Role role) {
  if (role != net::Role::kPilot)
    return Error(403, "forbidden", "an observer may read but not change anything");
  if (!body.is_object() || !body.contains("action") || !body["action"].is_string())
    return Error(422, "invalid_recording",
                 "/action: expected \"start\" or \"stop\" in a JSON object");
  for (const auto& [key, value] : body.items()) {
    if (key != "action" && key != "name" && key != "min_free_mb" && key != "compress")
      return Error(
          422, "invalid_recording",
          "/" + key.substr(0, 80) + ": unknown; expected action, name, min_free_mb, compress");
  }
  const std::string action = body["action"].get<std::string>();
  if (action == "stop") return Stop();
  if (action != "start")
    return Error(422, "invalid_recording",
                 "/action = \"" + action.substr(0, 80) + "\": expected \"start\" or \"stop\"");
  std::string name;
  if (body.contains("name")) {
    if (!body["name"].is_string())
      return Error(422, "invalid_recording", "/name: expected a string");
    name = body["name"].get<std::string>();
  }
  uint64_t min_free_bytes = sources::RecordingWriterOptions{}.min_free_bytes;
  if (body.contains("min_free_mb")) {
    const json& value = body["min_free_mb"];
    if (!value.is_number() || value.get<double>() < 0 || value.get<double>() > 1e7)
      return Error(422, "invalid_recording", "/min_free_mb: expected a number 0 .. 10000000");
    min_free_bytes = static_cast<uint64_t>(value.get<double>() * 1024 * 1024);
  }
  bool compress = true;
  if (body.contains("compress")) {
    if (!body["compress"].is_boolean())
      return Error(422, "invalid_recording", "/compress: expected true (PNG) or false (TIFF)");
    compress = body["compress"].get<bool>();
  }
  return Start(name, min_free_bytes, compress);
}

}  // namespace rovdepth::app
