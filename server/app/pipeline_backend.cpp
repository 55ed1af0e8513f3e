#include "app/pipeline_backend.h"

#include <cmath>
#include <numbers>

namespace rovdepth::app {
namespace {

// Rounds for the wire: status numbers are for people and plots, not bit-exact.
double Round(double value, int decimals) {
  const double scale = std::pow(10.0, decimals);
  return std::round(value * scale) / scale;
}

// A transform as 16 numbers, row-major (rotation 1e-4, millimetres 1e-4 mm: plenty for
// drawings, a fraction of the digits on the wire).
nlohmann::json RowMajor(const geometry::RigidTransform& transform) {
  const Eigen::Matrix4d m = transform.matrix();
  nlohmann::json numbers = nlohmann::json::array();
  for (int i = 0; i < 4; ++i)
    for (int j = 0; j < 4; ++j) numbers.push_back(Round(m(i, j), 4));
  return numbers;
}

}  // namespace

PipelineBackend::PipelineBackend(pipeline::Pipeline& pipeline)
    : pipeline_(pipeline), started_(std::chrono::steady_clock::now()) {}

std::shared_ptr<const net::EncodedImage> PipelineBackend::LatestOverlayJpeg() {
  return pipeline_.LatestOverlayJpeg();
}

std::shared_ptr<const net::EncodedImage> PipelineBackend::LatestDistancePng() {
  return pipeline_.LatestDistancePng();
}

std::shared_ptr<const net::EncodedImage> PipelineBackend::LatestCloudPly() {
  return pipeline_.LatestCloudPly();
}

void PipelineBackend::SetProductSubscribers(const net::ProductKey& key, int count) {
  pipeline_.products().SetSubscribers(key, count);
  if (key.kind == net::ProductKind::kTelemetry && count == 0) telemetry_.reset();
}

std::shared_ptr<const net::EncodedImage> PipelineBackend::LatestProduct(
    const net::ProductKey& key) {
  if (key.kind != net::ProductKind::kTelemetry) return pipeline_.products().Latest(key);
  const auto now = std::chrono::steady_clock::now();
  const double max_hz = pipeline_.settings().streams.telemetry_max_hz;
  if (telemetry_ && now - telemetry_made_ < std::chrono::duration<double>(1.0 / max_hz))
    return telemetry_;
  const pipeline::PipelineSnapshot snapshot = pipeline_.Snapshot();
  if (!snapshot.has_frame) return telemetry_;
  if (telemetry_ && telemetry_->frame_sequence == snapshot.frame_sequence) return telemetry_;
  auto message = std::make_shared<net::EncodedImage>();
  const std::string text =
      TelemetryFrameJson(snapshot).dump(-1, ' ', false, nlohmann::json::error_handler_t::replace);
  message->bytes.assign(text.begin(), text.end());
  message->sequence = message->frame_sequence = snapshot.frame_sequence;
  message->capture_unix_us = snapshot.capture_unix_us;
  telemetry_ = std::move(message);
  telemetry_made_ = now;
  return telemetry_;
}

std::vector<net::TelemetryEvent> PipelineBackend::TelemetryEventsAfter(uint64_t after_id) {
  std::lock_guard lock(mutex_);
  std::vector<net::TelemetryEvent> events;
  for (const net::TelemetryEvent& event : events_)
    if (event.id > after_id) events.push_back(event);
  return events;
}

void PipelineBackend::PublishTelemetryEvent(const nlohmann::json& event) {
  auto text = std::make_shared<const std::string>(
      event.dump(-1, ' ', false, nlohmann::json::error_handler_t::replace));
  std::function<void()> wake;
  {
    std::lock_guard lock(mutex_);
    events_.push_back({++last_event_id_, std::move(text)});
    while (events_.size() > kKeptEvents) events_.pop_front();
    wake = wake_;
  }
  if (wake) wake();
}

nlohmann::json PipelineBackend::Status() {
  const double uptime_s =
      std::chrono::duration<double>(std::chrono::steady_clock::now() - started_).count();
  nlohmann::json status = StatusJson(pipeline_.Snapshot(), uptime_s);
  return status;
}

void PipelineBackend::SetOverlayViewers(int count) { pipeline_.SetOverlayViewers(count); }

void PipelineBackend::RequestSnapshot(net::SnapshotKind kind) {
  switch (kind) {
    case net::SnapshotKind::kOverlay:
      pipeline_.RequestOverlaySnapshot();
      break;
    case net::SnapshotKind::kDistance:
      pipeline_.RequestDistanceSnapshot();
      break;
    case net::SnapshotKind::kCloudPly:
      pipeline_.RequestCloudPly();
      break;
  }
}

void PipelineBackend::SetWakeCallback(std::function<void()> wake) {
  {
    std::lock_guard lock(mutex_);
    wake_ = wake;
  }
  pipeline_.SetPublishCallback(std::move(wake));
}

nlohmann::json TelemetryFrameJson(const pipeline::PipelineSnapshot& s) {
  using nlohmann::json;
  constexpr double kDegPerRad = 180.0 / std::numbers::pi;
  json message = {{"type", "frame"},
                  {"sequence", s.frame_sequence},
                  {"capture_unix_s", s.capture_unix_us / 1e6},
                  {"matcher", s.matcher_name},
                  {"settings_revision", s.settings_revision},
                  {"fps", Round(s.fps, 2)},
                  {"latency_ms", Round(s.latency_last_ms, 1)}};
  if (s.joints) {
    json joints = json::array();
    for (double q : s.joints->q_rad) joints.push_back(Round(q * kDegPerRad, 3));
    message["joints_deg"] = joints;
  } else {
    message["joints_deg"] = nullptr;
  }
  const Eigen::Matrix4d base_from_tool = s.base_from_tool.matrix();
  json matrix = json::array();
  for (int i = 0; i < 4; ++i)
    for (int j = 0; j < 4; ++j) matrix.push_back(base_from_tool(i, j));
  const Eigen::Vector3d& p = s.base_from_tool.translation_mm();
  message["tool_pose"] = {{"base_from_tool", matrix},
                          {"position_mm", {Round(p.x(), 2), Round(p.y(), 2), Round(p.z(), 2)}}};
  if (s.nearest_surface_mm && s.nearest_surface_pixel && s.nearest_surface_in_camera_mm) {
    const Eigen::Vector3d& point = *s.nearest_surface_in_camera_mm;
    message["nearest_surface"] = {
        {"distance_mm", Round(*s.nearest_surface_mm, 1)},
        {"pixel", {s.nearest_surface_pixel->x, s.nearest_surface_pixel->y}},
        {"point_in_camera_mm", {Round(point.x(), 1), Round(point.y(), 1), Round(point.z(), 1)}}};
  } else {
    message["nearest_surface"] = nullptr;
  }
  message["fresh"] = {
      {"stereo", s.stereo_fresh},
      {"arm", s.arm_fresh},
      {"stereo_age_ms", s.stereo_age_ms >= 0 ? json(Round(s.stereo_age_ms, 1)) : json()},
      {"arm_offset_ms", s.arm_offset_ms >= 0 ? json(Round(s.arm_offset_ms, 1)) : json()}};
  if (s.arm_chain) {
    json frames = json::array();
    for (const geometry::ArmChainFrame& frame : *s.arm_chain)
      frames.push_back(
          {{"name", frame.name}, {"base_from_frame", RowMajor(frame.base_from_frame)}});
    message["arm"] = {{"frames", frames}};
  } else {
    message["arm"] = nullptr;
  }
  if (s.rectified) {
    // The rectified image's rays are in the rectified frame: camera_from_rectified = R1^T.
    json rotation = json::array();
    for (int i = 0; i < 3; ++i)
      for (int j = 0; j < 3; ++j)
        rotation.push_back(Round(s.rectified->rectified_from_camera(j, i), 6));
    message["camera"] = {{"base_from_camera", RowMajor(s.base_from_camera)},
                         {"camera_from_rectified", rotation},
                         {"f_px", Round(s.rectified->focal_px, 3)},
                         {"cx_px", Round(s.rectified->cx_px, 3)},
                         {"cy_px", Round(s.rectified->cy_px, 3)},
                         {"width_px", s.rectified->image_size.width},
                         {"height_px", s.rectified->image_size.height}};
  } else {
    message["camera"] = nullptr;
  }
  return message;
}

nlohmann::json InputJson(const std::string& name, const std::string& type,
                         const sources::SourceHealth& health) {
  using nlohmann::json;
  json channels = json::array();
  for (const sources::ChannelHealth& channel : health.channels)
    channels.push_back({{"name", channel.name},
                        {"ok", channel.ok},
                        {"detail", channel.detail},
                        {"age_ms", channel.age_ms >= 0 ? json(Round(channel.age_ms, 1)) : json()}});
  const bool started = health.since != sources::SteadyTime{};
  return {{"name", name},
          {"type", type},
          {"state", sources::Name(health.state)},
          {"reason", health.reason},
          {"state_age_ms", started ? json(Round(std::chrono::duration<double, std::milli>(
                                                    std::chrono::steady_clock::now() - health.since)
                                                    .count(),
                                                1))
                                   : json()},
          {"channels", channels},
          {"counters", health.counters}};
}

nlohmann::json StatusJson(const pipeline::PipelineSnapshot& s, double uptime_s) {
  using nlohmann::json;
  constexpr double kDegPerRad = 180.0 / std::numbers::pi;
  json status;
  status["server"] = {{"version", ROVDEPTH_VERSION}, {"uptime_s", Round(uptime_s, 1)}};
  status["source"] = s.source_name;
  status["inputs"] = {{"stereo", InputJson(s.source_name, s.stereo_type, s.stereo_health)},
                      {"joints", InputJson(s.joints_name, s.joints_type, s.joints_health)}};
  status["matcher"] = s.matcher_name;
  status["frame"] = {{"width", s.width},
                     {"height", s.height},
                     {"sequence", s.frame_sequence},
                     {"capture_unix_s", s.has_frame ? json(s.capture_unix_us / 1e6) : json()}};
  status["fps"] = Round(s.fps, 2);
  status["latency_ms"] = {{"last", Round(s.latency_last_ms, 1)},
                          {"p50", Round(s.latency_p50_ms, 1)},
                          {"p95", Round(s.latency_p95_ms, 1)}};
  status["drops"] = {{"match", s.match_drops}, {"depth", s.depth_drops}};
  json errors = json::object(), failing = json::array();
  for (const pipeline::StageHealth& health : s.stage_health) {
    errors[health.stage] = health.errors;
    if (health.last_error_age_ms < 0) continue;
    failing.push_back({{"stage", health.stage},
                       {"state", health.down              ? "down"
                                 : health.consecutive > 0 ? "failing"
                                                          : "recovered"},
                       {"consecutive", health.consecutive},
                       {"last_error", health.last_error},
                       {"last_error_age_ms", Round(health.last_error_age_ms, 1)}});
  }
  status["errors"] = errors;
  status["stage_failures"] = failing;
  json stages = json::object();
  for (const auto& stage : s.stage_times) stages[stage.stage] = Round(stage.ms, 2);
  status["stage_ms"] = stages;
  if (s.joints) {
    json joints = json::array();
    for (double q : s.joints->q_rad) joints.push_back(Round(q * kDegPerRad, 3));
    status["joints_deg"] = joints;
  } else {
    status["joints_deg"] = nullptr;
  }
  status["joints_outside_limits"] = s.joints_outside_limits;
  const Eigen::Vector3d& p = s.base_from_tool.translation_mm();
  const Eigen::Matrix3d& r = s.base_from_tool.rotation();
  json rotation = json::array();
  for (int i = 0; i < 3; ++i)
    rotation.push_back({Round(r(i, 0), 6), Round(r(i, 1), 6), Round(r(i, 2), 6)});
  status["tool_in_base"] = {{"position_mm", {Round(p.x(), 2), Round(p.y(), 2), Round(p.z(), 2)}},
                            {"rotation", rotation}};
  status["nearest_surface_mm"] =
      s.nearest_surface_mm ? json(Round(*s.nearest_surface_mm, 1)) : json();
  status["valid_pixel_fraction"] = Round(s.valid_pixel_fraction, 4);
  status["overlay"] = {{"min_distance_mm", s.settings.overlay.min_distance_mm},
                       {"max_distance_mm", s.settings.overlay.max_distance_mm},
                       {"alpha", s.settings.overlay.alpha},
                       {"colormap", depth::Name(s.settings.overlay.colormap)}};
  status["settings"] = {{"revision", s.settings_revision},
                        {"applied_revision", s.applied_revision},
                        {"applies_from_frame", s.applies_from_frame}};
  status["fresh"] = {
      {"stereo", s.stereo_fresh},
      {"arm", s.arm_fresh},
      {"stereo_age_ms", s.stereo_age_ms >= 0 ? json(Round(s.stereo_age_ms, 1)) : json()},
      {"arm_age_ms", s.arm_age_ms >= 0 ? json(Round(s.arm_age_ms, 1)) : json()},
      {"arm_offset_ms", s.arm_offset_ms >= 0 ? json(Round(s.arm_offset_ms, 1)) : json()},
      {"stereo_limit_ms", s.settings.staleness.stereo_limit_ms},
      {"arm_limit_ms", s.settings.staleness.arm_limit_ms}};
  status["viewers"] = {{"overlay", s.overlay_viewers}};
  if (s.rejected_frames > 0)
    status["rejected_frames"] = {{"count", s.rejected_frames},
                                 {"last_reason", s.rejected_frame_reason}};
  return status;
}

}  // namespace rovdepth::app
