// The telemetry messages against shared/telemetry.schema.json (the C++ validator of config/),
// and PipelineBackend's events (PublishTelemetryEvent).

#include <fstream>
#include <numbers>

#include <gtest/gtest.h>
#include <nlohmann/json.hpp>

#include "app/pipeline_backend.h"
#include "config/json_schema.h"
#include "net/websocket_control.h"
#include "pipeline/pipeline_harness.h"

namespace rovdepth::app {
namespace {

config::JsonSchema TelemetrySchema() {
  std::ifstream file(std::string(ROVDEPTH_SOURCE_DIR) + "/shared/telemetry.schema.json");
  auto compiled = config::JsonSchema::Compile(nlohmann::json::parse(file));
  if (auto* why = std::get_if<std::string>(&compiled)) ADD_FAILURE() << *why;
  return std::get<config::JsonSchema>(std::move(compiled));
}

std::string Violations(const config::JsonSchema& schema, const nlohmann::json& message,
                       const std::string& pointer) {
  std::string all;
  for (const auto& violation : schema.Validate(message, pointer))
    all += violation.ToString() + "\n";
  for (const auto& violation : schema.Validate(message)) all += violation.ToString() + "\n";
  return all;
}

pipeline::PipelineSnapshot MeasuredSnapshot() {
  pipeline::PipelineSnapshot s;
  s.has_frame = true;
  s.frame_sequence = 1234;
  s.capture_unix_us = 1'797'000'000'250'000;
  s.matcher_name = "elas";
  s.fps = 9.5;
  s.latency_last_ms = 87.25;
  sources::JointSample joints;
  joints.q_rad = {0.1, 0.2, -0.3, 1.5, 0};
  s.joints = joints;
  s.arm_offset_ms = 4.5;
  s.stereo_age_ms = 90;
  s.stereo_fresh = s.arm_fresh = true;
  s.base_from_tool = geometry::RigidTransform::Translation({10, 20, 30});
  s.nearest_surface_mm = 142.26;
  s.nearest_surface_pixel = cv::Point(630, 429);
  s.nearest_surface_in_camera_mm = Eigen::Vector3d(-0.2, -87.7, 964.0);
  geometry::ArmChain chain;
  for (int i = 0; i < geometry::kArmChainFrameCount; ++i)
    chain[i] = {geometry::kArmChainFrameNames[i],
                geometry::RigidTransform::Translation({0, 0, 100.0 * i})};
  s.arm_chain = chain;
  s.base_from_camera = geometry::RigidTransform::Translation({-50, 25, 0});
  camera::RectifiedGeometry rectified;
  rectified.image_size = {1280, 960};
  rectified.focal_px = 1100.5;
  rectified.cx_px = 640.25;
  rectified.cy_px = 480.75;
  // R1 a quarter turn about z: camera_from_rectified is its transpose.
  rectified.rectified_from_camera = cv::Matx33d(0, -1, 0, 1, 0, 0, 0, 0, 1);
  s.rectified = rectified;
  return s;
}

TEST(Telemetry, FrameMessagesFollowTheSchema) {
  const config::JsonSchema schema = TelemetrySchema();
  const nlohmann::json measured = TelemetryFrameJson(MeasuredSnapshot());
  EXPECT_EQ(Violations(schema, measured, "/$defs/frame"), "") << measured.dump(2);
  EXPECT_EQ(measured["sequence"], 1234);
  EXPECT_DOUBLE_EQ(measured["capture_unix_s"].get<double>(), 1'797'000'000.25);
  EXPECT_NEAR(measured["joints_deg"][1].get<double>(), 0.2 * 180 / std::numbers::pi, 1e-3);
  EXPECT_EQ(measured["nearest_surface"]["pixel"], nlohmann::json::array({630, 429}));
  EXPECT_EQ(measured["nearest_surface"]["point_in_camera_mm"][2], 964.0);
  EXPECT_EQ(measured["nearest_surface"]["distance_mm"], 142.3);
  EXPECT_EQ(measured["tool_pose"]["base_from_tool"][3], 10.0);  // row-major: x translation
  const nlohmann::json& frames = measured["arm"]["frames"];
  ASSERT_EQ(frames.size(), 9u);
  EXPECT_EQ(frames[0]["name"], "base");
  EXPECT_EQ(frames[5]["name"], "tilt_b");
  EXPECT_EQ(frames[8]["name"], "tool");
  EXPECT_EQ(frames[3]["base_from_frame"][11], 300.0);  // row-major: z translation of link3
  const nlohmann::json& camera = measured["camera"];
  EXPECT_EQ(camera["base_from_camera"][3], -50.0);
  EXPECT_EQ(camera["camera_from_rectified"], nlohmann::json::array({0, 1, 0, -1, 0, 0, 0, 0, 1}));
  EXPECT_EQ(camera["f_px"], 1100.5);
  EXPECT_EQ(camera["cx_px"], 640.25);
  EXPECT_EQ(camera["cy_px"], 480.75);
  EXPECT_EQ(camera["width_px"], 1280);
  EXPECT_EQ(camera["height_px"], 960);

  pipeline::PipelineSnapshot unmeasured = MeasuredSnapshot();
  unmeasured.joints.reset();
  unmeasured.nearest_surface_mm.reset();
  unmeasured.nearest_surface_pixel.reset();
  unmeasured.nearest_surface_in_camera_mm.reset();
  unmeasured.arm_offset_ms = -1;
  unmeasured.arm_chain.reset();
  const nlohmann::json without = TelemetryFrameJson(unmeasured);
  EXPECT_EQ(Violations(schema, without, "/$defs/frame"), "") << without.dump(2);
  EXPECT_TRUE(without["nearest_surface"].is_null());
  EXPECT_TRUE(without["arm"].is_null());
  EXPECT_TRUE(without["camera"].is_object());
  EXPECT_TRUE(without["fresh"]["arm_offset_ms"].is_null());

  // The schema is not a formality: a message without its sequence is refused.
  nlohmann::json broken = measured;
  broken.erase("sequence");
  EXPECT_NE(Violations(schema, broken, "/$defs/frame").find("sequence"), std::string::npos);
  // ... and an arm chain missing a frame, or a frame of another name, is refused too.
  broken = measured;
  broken["arm"]["frames"].erase(4);
  EXPECT_NE(Violations(schema, broken, "/$defs/frame").find("/arm/frames"), std::string::npos);
  broken = measured;
  broken["arm"]["frames"][2]["name"] = "elbow";
  EXPECT_NE(Violations(schema, broken, "/$defs/frame").find("/arm/frames/2/name"),
            std::string::npos);
  broken = measured;
  broken["camera"].erase("f_px");
  EXPECT_NE(Violations(schema, broken, "/$defs/frame").find("f_px"), std::string::npos);
}

TEST(Telemetry, ControlRepliesFollowTheSchema) {
  const config::JsonSchema schema = TelemetrySchema();
  const nlohmann::json subscribed = nlohmann::json::parse(
      net::SubscribedJson({ProductKey{ProductKind::kCloudThin}, net::kThinDefaultRateHz}));
  EXPECT_EQ(Violations(schema, subscribed, "/$defs/subscribed"), "") << subscribed.dump();
  const nlohmann::json error =
      nlohmann::json::parse(net::ControlErrorJson({"rate_hz = 1000: expected ..."}));
  EXPECT_EQ(Violations(schema, error, "/$defs/error"), "") << error.dump();
}

TEST(Telemetry, EventsReachEveryClientByIdAndOnlyTheNewestAreKept) {
  pipeline::testing::Harness h;
  PipelineBackend backend(h.pipeline);
  int wakes = 0;
  backend.SetWakeCallback([&] { ++wakes; });
  for (int i = 1; i <= 40; ++i)
    backend.PublishTelemetryEvent({{"type", "params"}, {"revision", i}});
  EXPECT_EQ(wakes, 40);
  const auto all = backend.TelemetryEventsAfter(0);
  ASSERT_EQ(all.size(), PipelineBackend::kKeptEvents);
  EXPECT_EQ(all.front().id, 40 - PipelineBackend::kKeptEvents + 1);
  EXPECT_EQ(nlohmann::json::parse(*all.back().json)["revision"], 40);
  const auto newer = backend.TelemetryEventsAfter(38);
  ASSERT_EQ(newer.size(), 2u);
  EXPECT_EQ(newer[0].id, 39u);
  const config::JsonSchema schema = TelemetrySchema();
  EXPECT_EQ(Violations(schema, nlohmann::json::parse(*newer[0].json), "/$defs/params"), "");
}

}  // namespace
}  // namespace rovdepth::app
