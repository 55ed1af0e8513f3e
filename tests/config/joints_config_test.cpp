// joints.type canopen, candump and fixed (issue 9): bound to their options with the schema's
// defaults, written back by ToJson so that the effective document loads to the same config, and
// refused with a message naming the field when they cannot work.

#include <filesystem>
#include <fstream>
#include <numbers>

#include <gtest/gtest.h>
#include <nlohmann/json.hpp>

#include "config/config_testing.h"
#include "config/rovdepth_config.h"

namespace rovdepth::config {
namespace {

using nlohmann::json;
namespace fs = std::filesystem;

constexpr double kPi = std::numbers::pi;

json Shipped() { return testing::ShippedDive(); }

json Encoders() {
  json joints = json::array();
  for (int node = 1; node <= 5; ++node) joints.push_back({{"node_id", node}});
  return joints;
}

LoadResult Load(const json& document) {
  return ConfigFromJson(document, fs::temp_directory_path() / "rovdepth-joints" / "dive.json");
}

// The effective document validates, and loads back to itself.
using testing::ExpectRoundTrip;

TEST(JointsConfig, CanopenTakesTheDefaultsOfTheSchema) {
  json document = Shipped();
  document["joints"] = {{"type", "canopen"}, {"interface", "can0"}, {"joints", Encoders()}};
  const LoadResult loaded = Load(document);
  ASSERT_TRUE(loaded.ok()) << loaded.error;
  const RovdepthConfig& config = *loaded.config;
  EXPECT_EQ(config.joints_type, JointsType::kCanopen);
  EXPECT_EQ(config.canopen.interface, "can0");
  EXPECT_FALSE(config.canopen.nmt_start);
  EXPECT_EQ(config.canopen.heartbeat_timeout_ms, 1000);
  EXPECT_EQ(config.canopen.position_timeout_ms, 200);
  EXPECT_EQ(config.canopen.sdo_timeout_ms, 300);
  const sources::CanopenJointMapping& q3 = config.canopen.joints[2];
  EXPECT_EQ(q3.node_id, 3);
  EXPECT_EQ(q3.position_cob_id(), 0x183u);
  EXPECT_EQ(q3.byte_offset, 0);
  EXPECT_EQ(q3.width_bytes, 4);
  EXPECT_FALSE(q3.big_endian);
  EXPECT_FALSE(q3.is_signed);
  EXPECT_FALSE(q3.counts_per_revolution);
  EXPECT_EQ(q3.direction, 1);
  EXPECT_EQ(q3.gear_ratio, 1);
  EXPECT_TRUE(q3.read_resolution_by_sdo);
  ExpectRoundTrip(config);
}

TEST(JointsConfig, CanopenFieldsAreBound) {
  json document = Shipped();
  json joints = Encoders();
  joints[3] = {{"node_id", 40},
               {"cob_id", 672},
               {"byte_offset", 2},
               {"width_bytes", 2},
               {"byte_order", "big"},
               {"signed", true},
               {"counts_per_revolution", 8192},
               {"revolutions", 4},
               {"zero_offset_counts", -100},
               {"direction", -1},
               {"gear_ratio", 2.5},
               {"read_resolution_by_sdo", false}};
  document["joints"] = {{"type", "canopen"},         {"interface", "fd:3"},
                        {"nmt_start", true},         {"heartbeat_timeout_ms", 0},
                        {"position_timeout_ms", 50}, {"sdo_timeout_ms", 20},
                        {"joints", joints}};
  const LoadResult loaded = Load(document);
  ASSERT_TRUE(loaded.ok()) << loaded.error;
  const sources::CanopenOptions& can = loaded.config->canopen;
  EXPECT_TRUE(can.nmt_start);
  EXPECT_EQ(can.heartbeat_timeout_ms, 0);
  const sources::CanopenJointMapping& q4 = can.joints[3];
  EXPECT_EQ(q4.node_id, 40);
  EXPECT_EQ(q4.position_cob_id(), 672u);
  EXPECT_EQ(q4.byte_offset, 2);
  EXPECT_EQ(q4.width_bytes, 2);
  EXPECT_TRUE(q4.big_endian);
  EXPECT_TRUE(q4.is_signed);
  EXPECT_EQ(q4.counts_per_revolution, 8192u);
  EXPECT_EQ(q4.revolutions, 4u);
  EXPECT_EQ(q4.zero_offset_counts, -100);
  EXPECT_EQ(q4.direction, -1);
  EXPECT_EQ(q4.gear_ratio, 2.5);
  EXPECT_FALSE(q4.read_resolution_by_sdo);
  ExpectRoundTrip(*loaded.config);
}

TEST(JointsConfig, CandumpNeedsTheResolutionOfEveryJointAndNamesTheOneWithout) {
  json document = Shipped();
  json joints = Encoders();
  for (auto& joint : joints) joint["counts_per_revolution"] = 16384;
  document["joints"] = {{"type", "candump"}, {"file", "logs/dive.log"}, {"joints", joints}};
  LoadResult loaded = Load(document);
  ASSERT_TRUE(loaded.ok()) << loaded.error;
  EXPECT_EQ(loaded.config->joints_type, JointsType::kCandump);
  EXPECT_EQ(loaded.config->candump.file,
            fs::temp_directory_path() / "rovdepth-joints" / "logs" / "dive.log");
  EXPECT_EQ(loaded.config->candump.speed, 1);
  EXPECT_TRUE(loaded.config->candump.loop);
  ExpectRoundTrip(*loaded.config);

  document["joints"]["joints"][2].erase("counts_per_revolution");
  loaded = Load(document);
  ASSERT_FALSE(loaded.ok());
  EXPECT_NE(loaded.error.find("/joints/joints/2/counts_per_revolution is missing: a candump log "
                              "cannot answer the SDO read"),
            std::string::npos)
      << loaded.error;
}

TEST(JointsConfig, FixedPoseInDegreesBecomesRadians) {
  json document = Shipped();
  document["joints"] = {{"type", "fixed"}, {"q_deg", {-5, 50, 40, 170, 80}}, {"rate_hz", 20}};
  const LoadResult loaded = Load(document);
  ASSERT_TRUE(loaded.ok()) << loaded.error;
  EXPECT_EQ(loaded.config->joints_type, JointsType::kFixed);
  EXPECT_NEAR(loaded.config->fixed_joints.q_rad[3], 170 * kPi / 180, 1e-15);
  EXPECT_EQ(loaded.config->fixed_joints.rate_hz, 20);
  ExpectRoundTrip(*loaded.config);
}

TEST(JointsConfig, TwoJointsOnOneFieldAndOtherChecksAreRefusedNamingThem) {
  json document = Shipped();
  json joints = Encoders();
  joints[4]["cob_id"] = 0x181;  // q1's TPDO, bytes 0..3 too
  document["joints"] = {{"type", "canopen"}, {"interface", "can0"}, {"joints", joints}};
  const LoadResult loaded = Load(document);
  ASSERT_FALSE(loaded.ok());
  EXPECT_NE(loaded.error.find("/joints: joints[4]: reads bytes 0..3 of COB-ID 0x181, as joints[0] "
                              "does"),
            std::string::npos)
      << loaded.error;
}

TEST(JointsConfig, TheSchemaRefusesFieldsOfAnotherType) {
  json document = Shipped();
  document["joints"] = {{"type", "fixed"}, {"q_deg", {0, 0, 0, 0, 0}}, {"interface", "can0"}};
  const LoadResult loaded = Load(document);
  ASSERT_FALSE(loaded.ok());
  EXPECT_NE(loaded.error.find("/joints/interface"), std::string::npos) << loaded.error;
}

}  // namespace
}  // namespace rovdepth::config
