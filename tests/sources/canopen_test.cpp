// CANopen decoding (issue 9 §3): every kind of frame a joint bus carries, counts to angles, and
// the tracker that turns frames into joint samples and a health report (heartbeat loss, SDO
// resolution, bus-off).

#include "sources/canopen.h"

#include <linux/can/error.h>

#include <cmath>
#include <numbers>

#include <gtest/gtest.h>

#include "sources/can_testing.h"

namespace rovdepth::sources {
namespace {

using namespace std::chrono_literals;
using testing::Frame;
using testing::Position;
constexpr double kPi = std::numbers::pi;

// Five AR-63-like single-turn encoders, nodes 1..5, 4096 counts per revolution, TPDO1 default.
CanopenOptions FiveEncoders() {
  CanopenOptions options;
  options.interface = "fd:0";
  for (int i = 0; i < 5; ++i) {
    options.joints[static_cast<size_t>(i)].node_id = i + 1;
    options.joints[static_cast<size_t>(i)].counts_per_revolution = 4096;
    options.joints[static_cast<size_t>(i)].read_resolution_by_sdo = false;
  }
  return options;
}

can_frame Heartbeat(int node, uint8_t state = 0x05) {
  return Frame(0x700 + static_cast<canid_t>(node), {state});
}

TEST(CanopenDecoder, TpdoPositionLittleEndianUnsigned32) {
  const CanopenDecoder decoder(FiveEncoders());
  const auto message = decoder.Decode(Frame(0x183, {0x2A, 0x36, 0x6C, 0x2B}));
  const auto* positions = std::get_if<CanopenPositions>(&message);
  ASSERT_NE(positions, nullptr);
  ASSERT_EQ(positions->readings.size(), 1u);
  EXPECT_EQ(positions->readings[0].first, 2);  // node 3 is q3
  EXPECT_EQ(positions->readings[0].second, 0x2B6C362A);
}

TEST(CanopenDecoder, AnyCobIdAndFieldLayoutAsTheSsiGatewaySendsThem) {
  // The pan-tilt: one gateway frame 0x2A0 carrying q4 as a big-endian signed 16-bit field at
  // byte 2 and q5 as a little-endian 24-bit field at byte 4.
  CanopenOptions options = FiveEncoders();
  CanopenJointMapping& tilt = options.joints[3];
  tilt.node_id = 40;
  tilt.cob_id = 0x2A0;
  tilt.byte_offset = 2;
  tilt.width_bytes = 2;
  tilt.big_endian = true;
  tilt.is_signed = true;
  tilt.counts_per_revolution = 8192;
  CanopenJointMapping& pan = options.joints[4];
  pan.node_id = 40;
  pan.cob_id = 0x2A0;
  pan.byte_offset = 4;
  pan.width_bytes = 3;
  pan.counts_per_revolution = 1 << 20;
  ASSERT_FALSE(options.Check()) << *options.Check();
  const CanopenDecoder decoder(options);
  const auto message =
      decoder.Decode(Frame(0x2A0, {0xEE, 0xEE, 0xFF, 0x38, 0x01, 0x02, 0x03, 0xEE}));
  const auto* positions = std::get_if<CanopenPositions>(&message);
  ASSERT_NE(positions, nullptr);
  ASSERT_EQ(positions->readings.size(), 2u);
  EXPECT_EQ(positions->readings[0], (std::pair<int, int64_t>{3, -200}));      // 0xFF38
  EXPECT_EQ(positions->readings[1], (std::pair<int, int64_t>{4, 0x030201}));  // LE 24-bit
}

TEST(CanopenDecoder, TwoJointsOnTheSameBytesAreRefused) {
  CanopenOptions options = FiveEncoders();
  options.joints[4].node_id = 40;
  options.joints[4].cob_id = 0x181;  // q1's TPDO, bytes 0..3 as well
  const auto why = options.Check();
  ASSERT_TRUE(why);
  EXPECT_EQ(*why,
            "joints[4]: reads bytes 0..3 of COB-ID 0x181, as joints[0] does: expected each joint "
            "its own field");
}

TEST(CanopenDecoder, HeartbeatsAndBootUp) {
  const CanopenDecoder decoder(FiveEncoders());
  auto message = decoder.Decode(Heartbeat(2, 0x05));
  ASSERT_TRUE(std::holds_alternative<CanopenHeartbeat>(message));
  EXPECT_EQ(std::get<CanopenHeartbeat>(message).node_id, 2);
  EXPECT_EQ(NmtStateName(std::get<CanopenHeartbeat>(message).state), "operational");
  message = decoder.Decode(Heartbeat(9, 0x00));  // not a joint's node: still a heartbeat
  EXPECT_EQ(NmtStateName(std::get<CanopenHeartbeat>(message).state), "boot-up");
  EXPECT_EQ(NmtStateName(0x7F), "pre-operational");
  EXPECT_EQ(NmtStateName(0x04), "stopped");
  EXPECT_EQ(NmtStateName(0x42), "state 0x42");
}

TEST(CanopenDecoder, SdoUploadRepliesAndAborts) {
  const CanopenDecoder decoder(FiveEncoders());
  // 4 bytes, size indicated: 0x43; value 0x00001000 = 4096 counts per revolution.
  auto message = decoder.Decode(Frame(0x582, {0x43, 0x01, 0x65, 0x00, 0x00, 0x10, 0x00, 0x00}));
  auto* reply = std::get_if<CanopenSdoReply>(&message);
  ASSERT_NE(reply, nullptr);
  EXPECT_EQ(reply->node_id, 2);
  EXPECT_EQ(reply->index, kSingleTurnResolutionObject);
  EXPECT_EQ(reply->subindex, 0);
  EXPECT_FALSE(reply->aborted);
  EXPECT_EQ(reply->value, 4096u);
  // 2 bytes (0x4B: n = 2 unused): the upper bytes are not part of the value.
  message = decoder.Decode(Frame(0x582, {0x4B, 0x02, 0x65, 0x00, 0x00, 0x01, 0xAA, 0xBB}));
  EXPECT_EQ(std::get<CanopenSdoReply>(message).value, 256u);
  // Abort: object does not exist (0x06020000).
  message = decoder.Decode(Frame(0x582, {0x80, 0x02, 0x65, 0x00, 0x00, 0x00, 0x02, 0x06}));
  reply = std::get_if<CanopenSdoReply>(&message);
  ASSERT_NE(reply, nullptr);
  EXPECT_TRUE(reply->aborted);
  EXPECT_EQ(reply->value, 0x06020000u);
  // A segmented upload's initiate response is not something we asked for.
  message = decoder.Decode(Frame(0x582, {0x41, 0x08, 0x10, 0x00, 0x10, 0x00, 0x00, 0x00}));
  EXPECT_EQ(std::get<CanIgnored>(message).why, CanIgnored::Why::kOtherCanopen);
}

TEST(CanopenDecoder, WrongLengthsNameTheFrameAndWhatWasExpected) {
  const CanopenDecoder decoder(FiveEncoders());
  auto message = decoder.Decode(Frame(0x185, {0x01, 0x02}));
  auto* ignored = std::get_if<CanIgnored>(&message);
  ASSERT_NE(ignored, nullptr);
  EXPECT_EQ(ignored->why, CanIgnored::Why::kWrongLength);
  EXPECT_EQ(ignored->detail, "185#0102: 2 data bytes; q5 (node 5)'s position needs bytes 0..3");
  message = decoder.Decode(Frame(0x701, {0x05, 0x00}));
  EXPECT_EQ(std::get<CanIgnored>(message).detail,
            "701#0500: a heartbeat has 1 data byte, this has 2");
  message = decoder.Decode(Frame(0x581, {0x43, 0x01, 0x65}));
  EXPECT_EQ(std::get<CanIgnored>(message).why, CanIgnored::Why::kWrongLength);
}

TEST(CanopenDecoder, RemoteRequestsExtendedIdsUnknownIdsAndOtherCanopen) {
  const CanopenDecoder decoder(FiveEncoders());
  auto why = [&](const can_frame& frame) {
    return std::get<CanIgnored>(decoder.Decode(frame)).why;
  };
  can_frame rtr = Frame(0x181, {});
  rtr.can_id |= CAN_RTR_FLAG;
  EXPECT_EQ(why(rtr), CanIgnored::Why::kRemoteRequest);
  EXPECT_EQ(why(Frame(0x181 | CAN_EFF_FLAG, {1, 2, 3, 4})), CanIgnored::Why::kExtendedId);
  EXPECT_EQ(why(Frame(0x7F0 + 0x0F, {1})), CanIgnored::Why::kUnknownId);  // 0x7FF
  EXPECT_EQ(why(Frame(0x080, {})), CanIgnored::Why::kOtherCanopen);       // SYNC
  EXPECT_EQ(why(Frame(0x081, {0, 0x10, 1, 0, 0, 0, 0, 0})),
            CanIgnored::Why::kOtherCanopen);                                   // EMCY
  EXPECT_EQ(why(Frame(0x000, {1, 0})), CanIgnored::Why::kOtherCanopen);        // NMT
  EXPECT_EQ(why(Frame(0x186, {1, 2, 3, 4})), CanIgnored::Why::kOtherCanopen);  // node 6's TPDO
  EXPECT_STREQ(CounterName(CanIgnored::Why::kUnknownId), "unknown id");
}

TEST(CanopenDecoder, ErrorFramesAndBusOff) {
  const CanopenDecoder decoder(FiveEncoders());
  auto message = decoder.Decode(Frame(CAN_ERR_FLAG | CAN_ERR_BUSOFF, {0, 0, 0, 0, 0, 0, 0, 0}));
  auto* error = std::get_if<CanBusError>(&message);
  ASSERT_NE(error, nullptr);
  EXPECT_TRUE(error->bus_off);
  EXPECT_EQ(error->what, "bus-off");
  message =
      decoder.Decode(Frame(CAN_ERR_FLAG | CAN_ERR_CRTL | CAN_ERR_ACK, {0, 4, 0, 0, 0, 0, 0, 0}));
  error = std::get_if<CanBusError>(&message);
  ASSERT_NE(error, nullptr);
  EXPECT_FALSE(error->bus_off);
  EXPECT_EQ(error->what, "controller problem, no acknowledgement");
}

TEST(CanopenFrames, NmtStartAndSdoRequestAreTheStandardBytes) {
  const can_frame start = NmtStartAllNodes();
  EXPECT_EQ(start.can_id, 0x000u);
  ASSERT_EQ(start.len, 2);
  EXPECT_EQ(start.data[0], 0x01);
  EXPECT_EQ(start.data[1], 0x00);
  const can_frame sdo = SdoUploadRequest(3, 0x6501, 0);
  EXPECT_EQ(sdo.can_id, 0x603u);
  ASSERT_EQ(sdo.len, 8);
  EXPECT_EQ(sdo.data[0], 0x40);
  EXPECT_EQ(sdo.data[1], 0x01);
  EXPECT_EQ(sdo.data[2], 0x65);
  EXPECT_EQ(sdo.data[3], 0x00);
}

TEST(CanopenAngles, ZeroDirectionGearAndWrapAroundTheEncodersRange) {
  CanopenJointMapping joint;
  joint.zero_offset_counts = 4000;
  EXPECT_DOUBLE_EQ(JointAngleRad(joint, 4000, 4096, 1), 0);
  EXPECT_NEAR(JointAngleRad(joint, 4000 + 1024, 4096, 1), kPi / 2, 1e-12);  // wraps past 4095
  EXPECT_NEAR(JointAngleRad(joint, 4000 - 1024, 4096, 1), -kPi / 2, 1e-12);
  joint.direction = -1;
  EXPECT_NEAR(JointAngleRad(joint, 4000 + 1024, 4096, 1), -kPi / 2, 1e-12);
  joint.direction = 1;
  joint.gear_ratio = 2;  // two encoder turns per joint turn: a multi-turn encoder
  joint.zero_offset_counts = 0;
  EXPECT_NEAR(JointAngleRad(joint, 4096, 4096, 4), kPi, 1e-12);
  EXPECT_NEAR(JointAngleRad(joint, 4 * 4096 - 2048, 4096, 4), -kPi / 2, 1e-12);
}

TEST(CanopenTracker, OneSamplePerCompleteSetWithTheTimeOfTheFrameCompletingIt) {
  const auto start = std::chrono::steady_clock::now();
  CanopenJointTracker tracker(FiveEncoders(), /*sdo_possible=*/false, start);
  EXPECT_TRUE(tracker.StartupFrames(start).empty());  // no NMT asked, no SDO possible
  for (int node = 1; node <= 4; ++node)
    EXPECT_FALSE(
        tracker.Accept(Position(node, 1024 * static_cast<uint32_t>(node % 4)), start + 1ms));
  for (int node = 1; node <= 5; ++node) tracker.Accept(Heartbeat(node), start + 1ms);
  const auto sample = tracker.Accept(Position(5, 2048), start + 2ms);
  ASSERT_TRUE(sample);
  EXPECT_EQ(sample->sample_time, start + 2ms);
  const double expected[] = {kPi / 2, -kPi, -kPi / 2, 0, -kPi};
  for (size_t i = 0; i < 5; ++i) EXPECT_NEAR(sample->q_rad[i], expected[i], 1e-12) << i;
  EXPECT_EQ(tracker.counters().at("positions"), 5u);
  EXPECT_EQ(tracker.counters().at("heartbeats"), 5u);
  // The next cycle: no sample until all five have a new position.
  for (int node = 1; node <= 4; ++node)
    EXPECT_FALSE(tracker.Accept(Position(node, 0), start + 12ms));
  EXPECT_FALSE(tracker.Accept(Position(1, 0), start + 12ms)) << "q1 twice is not a set";
  const auto next = tracker.Accept(Position(5, 0), start + 13ms);
  ASSERT_TRUE(next);
  EXPECT_EQ(next->sequence, sample->sequence + 1);
}

TEST(CanopenTracker, ASilentNodeStopsTheSamplesAndTheReportNamesIt) {
  CanopenOptions options = FiveEncoders();
  options.heartbeat_timeout_ms = 300;
  options.position_timeout_ms = 100;
  const auto start = std::chrono::steady_clock::now();
  CanopenJointTracker tracker(options, false, start);
  HealthBoard board;
  auto feed = [&](auto t, bool node3) {
    for (int node = 1; node <= 5; ++node) {
      if (node == 3 && !node3) continue;
      tracker.Accept(Heartbeat(node), t);
    }
    std::optional<JointSample> last;
    for (int node = 1; node <= 5; ++node) {
      if (node == 3 && !node3) continue;
      if (auto s = tracker.Accept(Position(node, 100), t)) last = s;
    }
    return last;
  };
  EXPECT_TRUE(feed(start + 10ms, true));
  tracker.Report(start + 20ms, board);
  EXPECT_EQ(board.Get().state, HealthState::kOk);
  EXPECT_EQ(board.Get().channels.size(), 5u);
  EXPECT_TRUE(board.Get().channels[2].ok);

  // Node 3 goes silent: positions stop counting after 100 ms, the heartbeat after 300 ms.
  // A set without q3 is no sample, although its position (50 ms old) is still current.
  EXPECT_FALSE(feed(start + 60ms, false));
  tracker.Report(start + 60ms, board);
  EXPECT_EQ(board.Get().state, HealthState::kOk);
  EXPECT_FALSE(feed(start + 200ms, false));
  tracker.Report(start + 200ms, board);
  SourceHealth health = board.Get();
  EXPECT_EQ(health.state, HealthState::kTimedOut);
  EXPECT_EQ(health.reason, "q3 (node 3): no position for 0.2 s");
  EXPECT_FALSE(health.channels[2].ok);
  EXPECT_NEAR(health.channels[2].age_ms, 190, 1e-6);
  const auto since = health.since;
  feed(start + 400ms, false);
  tracker.Report(start + 400ms, board);
  health = board.Get();
  EXPECT_EQ(health.reason, "q3 (node 3): no heartbeat for 0.4 s (last: operational)");
  EXPECT_EQ(health.since, since) << "the fault's start stays while its reason is rewritten";

  // Back: samples again, the report ok.
  EXPECT_TRUE(feed(start + 450ms, true));
  tracker.Report(start + 450ms, board);
  EXPECT_EQ(board.Get().state, HealthState::kOk);
  EXPECT_EQ(board.Get().reason, "");
}

TEST(CanopenTracker, NothingHeardIsStartingThenTimedOut) {
  const auto start = std::chrono::steady_clock::now();
  CanopenJointTracker tracker(FiveEncoders(), false, start);
  HealthBoard board;
  tracker.Report(start + 100ms, board);
  EXPECT_EQ(board.Get().state, HealthState::kStarting);
  tracker.Report(start + 1500ms, board);
  EXPECT_EQ(board.Get().state, HealthState::kTimedOut);
  EXPECT_EQ(board.Get().reason, "nothing received for 1.5 s");
}

TEST(CanopenTracker, ResolutionBySdoWinsOverTheConfigAndItsAbsenceIsNamed) {
  CanopenOptions options = FiveEncoders();
  options.heartbeat_timeout_ms = 0;
  options.nmt_start = true;
  for (auto& joint : options.joints) joint.read_resolution_by_sdo = true;
  options.joints[1].counts_per_revolution.reset();  // q2: only SDO can tell
  options.joints[2].counts_per_revolution.reset();  // q3: neither will
  const auto start = std::chrono::steady_clock::now();
  CanopenJointTracker tracker(options, /*sdo_possible=*/true, start);
  const std::vector<can_frame> startup = tracker.StartupFrames(start);
  ASSERT_EQ(startup.size(), 1u + 5 * 2);  // NMT start, then 0x6501 and 0x6502 per node
  EXPECT_EQ(startup[0].can_id, 0x000u);
  EXPECT_EQ(startup[1].can_id, 0x601u);
  EXPECT_EQ(startup[2].data[1], 0x02);  // 0x6502
  // Node 1 answers 0x6501 = 8192 (the config said 4096); node 2 answers 16384 and is 4-turn.
  tracker.Accept(Frame(0x581, {0x43, 0x01, 0x65, 0x00, 0x00, 0x20, 0x00, 0x00}), start + 1ms);
  tracker.Accept(Frame(0x582, {0x43, 0x01, 0x65, 0x00, 0x00, 0x40, 0x00, 0x00}), start + 1ms);
  tracker.Accept(Frame(0x582, {0x4B, 0x02, 0x65, 0x00, 0x04, 0x00, 0x00, 0x00}), start + 1ms);
  tracker.Accept(Frame(0x583, {0x80, 0x01, 0x65, 0x00, 0x00, 0x00, 0x02, 0x06}), start + 1ms);
  HealthBoard board;
  for (int node = 1; node <= 5; ++node) tracker.Accept(Position(node, 2048), start + 2ms);
  tracker.Report(start + 2ms, board);
  EXPECT_EQ(board.Get().channels[3].detail, "reading its resolution by SDO (0x6501, 0x6502)");
  // After the SDO timeout: q3 has no resolution at all.
  const auto later = start + 400ms;
  for (int node = 1; node <= 5; ++node) tracker.Accept(Position(node, 2048), later);
  tracker.Report(later, board);
  const SourceHealth health = board.Get();
  EXPECT_EQ(health.state, HealthState::kNoDevice);
  EXPECT_EQ(health.reason,
            "q3 (node 3): counts per revolution unknown: none from node 3 by SDO (0x6501) and "
            "none in the config");
  EXPECT_TRUE(health.channels[0].ok);
  EXPECT_TRUE(health.channels[1].ok);
  EXPECT_FALSE(health.channels[2].ok);
  // With q3 given a resolution the sample shows each joint's own: q1 8192 → 2048 is a quarter
  // turn; q2 16384 x 4 turns → 2048 is an eighth of a turn.
  options.joints[2].counts_per_revolution = 4096;
  CanopenJointTracker resolved(options, true, start);
  resolved.StartupFrames(start);
  resolved.Accept(Frame(0x581, {0x43, 0x01, 0x65, 0x00, 0x00, 0x20, 0x00, 0x00}), start + 1ms);
  resolved.Accept(Frame(0x582, {0x43, 0x01, 0x65, 0x00, 0x00, 0x40, 0x00, 0x00}), start + 1ms);
  resolved.Accept(Frame(0x582, {0x4B, 0x02, 0x65, 0x00, 0x04, 0x00, 0x00, 0x00}), start + 1ms);
  std::optional<JointSample> sample;
  for (int node = 1; node <= 5; ++node) sample = resolved.Accept(Position(node, 2048), later);
  ASSERT_TRUE(sample);
  EXPECT_NEAR(sample->q_rad[0], kPi / 2, 1e-12);
  EXPECT_NEAR(sample->q_rad[1], kPi / 8 * 2, 1e-12);
  EXPECT_NEAR(sample->q_rad[2], -kPi, 1e-12);
}

TEST(CanopenTracker, BootUpAsksForNmtStartAgainAndBusOffIsABusError) {
  CanopenOptions options = FiveEncoders();
  options.nmt_start = true;
  const auto start = std::chrono::steady_clock::now();
  CanopenJointTracker tracker(options, false, start);
  tracker.Accept(Heartbeat(4, 0x00), start);
  const std::vector<can_frame> out = tracker.TakeOutgoing();
  ASSERT_EQ(out.size(), 1u);
  EXPECT_EQ(out[0].data[0], 0x01);
  EXPECT_EQ(out[0].data[1], 4);  // that node only
  EXPECT_TRUE(tracker.TakeOutgoing().empty());
  EXPECT_EQ(tracker.counters().at("boot-ups"), 1u);

  HealthBoard board;
  tracker.Accept(Frame(CAN_ERR_FLAG | CAN_ERR_BUSOFF, {0, 0, 0, 0, 0, 0, 0, 0}), start + 10ms);
  tracker.Report(start + 510ms, board);
  EXPECT_EQ(board.Get().state, HealthState::kBusError);
  EXPECT_EQ(board.Get().reason, "bus-off (bus-off) 0.5 s ago");
  EXPECT_EQ(board.Get().counters.at("error frames"), 1u);
  EXPECT_EQ(board.Get().counters.at("bus-off"), 1u);
  tracker.Accept(Heartbeat(1), start + 600ms);  // the bus carries frames again
  tracker.Report(start + 600ms, board);
  EXPECT_NE(board.Get().state, HealthState::kBusError);
}

}  // namespace
}  // namespace rovdepth::sources
