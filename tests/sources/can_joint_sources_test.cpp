// The joint sources beyond the simulation (issue 9 §3): CANopen on a bus fed through a
// socketpair (a silent node, a closed bus and its return), candump logs parsed and replayed,
// and a fixed pose.

#include "sources/can_joint_sources.h"

#include <linux/can/error.h>
#include <sys/socket.h>
#include <unistd.h>

#include <atomic>
#include <chrono>
#include <cmath>
#include <filesystem>
#include <mutex>
#include <numbers>
#include <sstream>
#include <thread>

#include <gtest/gtest.h>

#include "sources/can_testing.h"
#include "sources/recording.h"

namespace rovdepth::sources {
namespace {

using namespace std::chrono_literals;
using testing::Frame;
using testing::Position;
using Clock = std::chrono::steady_clock;
constexpr double kPi = std::numbers::pi;

CanopenOptions FiveEncoders() {
  CanopenOptions options;
  options.interface = "test bus";
  options.heartbeat_timeout_ms = 300;
  options.position_timeout_ms = 100;
  options.sdo_timeout_ms = 100;
  for (size_t i = 0; i < 5; ++i) {
    options.joints[i].node_id = static_cast<int>(i) + 1;
    options.joints[i].counts_per_revolution = 4096;
  }
  return options;
}

// Five encoders on the far end of a socketpair at 100 Hz, with a heartbeat every 100 ms; a node
// can be silenced. Each (re)connection is a new socketpair, handed out by opener().
class FakeBus {
 public:
  ~FakeBus() { StopSending(); }

  CanopenJointSource::Opener opener() {
    return [this]() -> std::variant<std::unique_ptr<CanChannel>, std::string> {
      std::lock_guard lock(mutex_);
      if (!available_) return std::string("test bus: not there");
      int fds[2];
      if (socketpair(AF_UNIX, SOCK_SEQPACKET | SOCK_CLOEXEC, 0, fds) != 0)
        return std::string("socketpair failed");
      if (far_ >= 0) close(far_);
      far_ = fds[1];
      ++connections_;
      return CanChannel::FromDescriptor(fds[0], "test bus");
    };
  }

  void StartSending() {
    sending_ = true;
    sender_ = std::thread([this] {
      for (int tick = 0; sending_; ++tick) {
        {
          std::lock_guard lock(mutex_);
          if (far_ >= 0) {
            for (int node = 1; node <= 5; ++node) {
              if (node == silent_node_) continue;
              Send(Position(node, 1024 * static_cast<uint32_t>(node)));
              if (tick % 10 == 0) Send(Frame(0x700 + static_cast<canid_t>(node), {0x05}));
            }
          }
        }
        std::this_thread::sleep_for(10ms);
      }
    });
  }
  void StopSending() {
    sending_ = false;
    if (sender_.joinable()) sender_.join();
  }
  void Silence(int node) {
    std::lock_guard lock(mutex_);
    silent_node_ = node;
  }
  // The bus goes away (the far end closes) and stays away until Return().
  void Unplug() {
    std::lock_guard lock(mutex_);
    available_ = false;
    if (far_ >= 0) close(far_);
    far_ = -1;
  }
  void Return() {
    std::lock_guard lock(mutex_);
    available_ = true;
  }
  int connections() {
    std::lock_guard lock(mutex_);
    return connections_;
  }
  // Frames the source sent (NMT, SDO requests), read from the far end without waiting.
  std::vector<can_frame> Received() {
    std::lock_guard lock(mutex_);
    std::vector<can_frame> frames;
    can_frame frame;
    while (far_ >= 0 && recv(far_, &frame, sizeof frame, MSG_DONTWAIT) == sizeof frame)
      frames.push_back(frame);
    return frames;
  }

 private:
  void Send(const can_frame& frame) { (void)!send(far_, &frame, sizeof frame, MSG_DONTWAIT); }

  std::mutex mutex_;
  int far_ = -1;
  bool available_ = true;
  int silent_node_ = 0;
  int connections_ = 0;
  std::atomic<bool> sending_{false};
  std::thread sender_;
};

template <class Predicate>
bool WaitFor(Predicate predicate, std::chrono::milliseconds timeout = 5000ms) {
  const auto end = Clock::now() + timeout;
  while (Clock::now() < end) {
    if (predicate()) return true;
    std::this_thread::sleep_for(5ms);
  }
  return predicate();
}

TEST(CanopenJointSource, FramesOnTheBusBecomeJointSamplesWithTheirAngles) {
  FakeBus bus;
  CanopenOptions options = FiveEncoders();
  options.nmt_start = true;
  options.joints[0].read_resolution_by_sdo = false;
  for (size_t i = 1; i < 5; ++i) options.joints[i].read_resolution_by_sdo = true;
  CanopenJointSource source(options, bus.opener());
  EXPECT_EQ(source.type(), "canopen");
  EXPECT_EQ(source.health().state, HealthState::kStopped);
  source.Start();
  ASSERT_TRUE(WaitFor([&] { return bus.connections() == 1; }));
  // At start it sends NMT start and asks nodes 2..5 for their resolution.
  std::vector<can_frame> sent;
  ASSERT_TRUE(WaitFor([&] {
    for (const can_frame& f : bus.Received()) sent.push_back(f);
    return sent.size() >= 9;
  }));
  EXPECT_EQ(sent[0].can_id, 0x000u);
  EXPECT_EQ(sent[1].can_id, 0x602u);
  EXPECT_EQ(sent[1].data[1], 0x01);  // 0x6501
  EXPECT_EQ(sent[8].can_id, 0x605u);
  bus.StartSending();
  // The nodes never answer the SDO: after its timeout the config's 4096 counts stand.
  ASSERT_TRUE(WaitFor([&] { return source.history().Latest().has_value(); }));
  const JointSample sample = *source.history().Latest();
  const double expected[] = {kPi / 2, -kPi, -kPi / 2, 0, kPi / 2};  // 1024 * node counts
  for (size_t i = 0; i < 5; ++i) EXPECT_NEAR(sample.q_rad[i], expected[i], 1e-9) << i;
  EXPECT_LE(Clock::now() - sample.sample_time, 100ms);
  ASSERT_TRUE(WaitFor([&] { return source.health().state == HealthState::kOk; }));
  const SourceHealth health = source.health();
  EXPECT_GT(health.counters.at("positions"), 0u);
  ASSERT_EQ(health.channels.size(), 5u);
  EXPECT_EQ(health.channels[2].name, "q3 (node 3)");
  source.Stop();
  EXPECT_EQ(source.health().state, HealthState::kStopped);
}

// A source on a fake bus at 100 Hz, the configured resolutions taken (no SDO), running and ok.
struct SourceOnFakeBus {
  FakeBus bus;
  std::unique_ptr<CanopenJointSource> source;
  SourceOnFakeBus() {
    CanopenOptions options = FiveEncoders();
    for (auto& joint : options.joints) joint.read_resolution_by_sdo = false;
    source = std::make_unique<CanopenJointSource>(options, bus.opener());
    source->Start();
    bus.StartSending();
    EXPECT_TRUE(WaitFor([&] { return source->health().state == HealthState::kOk; }));
  }
};

TEST(CanopenJointSource, ASilentNodeMakesTheSourceSayWhichAndSamplesStop) {
  SourceOnFakeBus running;
  FakeBus& bus = running.bus;
  CanopenJointSource& source = *running.source;
  bus.Silence(3);
  const auto silenced = Clock::now();
  ASSERT_TRUE(WaitFor([&] { return source.health().state == HealthState::kTimedOut; }));
  const auto noticed = Clock::now() - silenced;
  EXPECT_LT(noticed, 1s) << "position_timeout_ms is 100";
  EXPECT_EQ(source.health().reason.rfind("q3 (node 3): no position for", 0), 0u)
      << source.health().reason;
  // No sample comes after the silence: the newest is from before it, and the arm goes stale.
  std::this_thread::sleep_for(200ms);
  EXPECT_GT(Clock::now() - source.history().Latest()->sample_time, 150ms);
  ASSERT_TRUE(
      WaitFor([&] { return source.health().reason.find("no heartbeat") != std::string::npos; }));
  bus.Silence(0);
  ASSERT_TRUE(WaitFor([&] { return source.health().state == HealthState::kOk; }));
  EXPECT_LE(Clock::now() - source.history().Latest()->sample_time, 100ms);
}

TEST(CanopenJointSource, ABusThatGoesAwayIsReopenedWhenItReturns) {
  SourceOnFakeBus running;
  FakeBus& bus = running.bus;
  CanopenJointSource& source = *running.source;
  bus.Unplug();
  ASSERT_TRUE(WaitFor([&] { return source.health().state == HealthState::kNoDevice; }));
  const std::string reason = source.health().reason;
  EXPECT_TRUE(reason == "test bus: the other end closed the bus" || reason == "test bus: not there")
      << reason;
  bus.Return();
  ASSERT_TRUE(WaitFor([&] { return source.health().state == HealthState::kOk; }));
  EXPECT_EQ(bus.connections(), 2);
}

TEST(CanopenJointSource, AnInterfaceThatCannotBeOpenedIsNoDeviceAndRetried) {
  CanopenOptions options = FiveEncoders();
  options.interface = "can0";
  CanopenJointSource source(options);  // the real CanChannel::Open
  source.Start();
  ASSERT_TRUE(WaitFor([&] { return source.health().state == HealthState::kNoDevice; }));
  EXPECT_EQ(source.health().reason.rfind("CAN interface \"can0\": ", 0), 0u);
  const auto stop_start = Clock::now();
  source.Stop();
  EXPECT_LT(Clock::now() - stop_start, 500ms) << "stop does not wait out the reopen delay";
}

TEST(CanopenJointSource, ARecordingTakesTheBusFramesAsACandumpLogThatReplaysToTheSameAngles) {
  SourceOnFakeBus running;
  CanopenJointSource& source = *running.source;
  const std::filesystem::path folder = std::filesystem::temp_directory_path() /
                                       ("rovdepth-can-recording-" + std::to_string(getpid()));
  std::filesystem::remove_all(folder);
  std::string error;
  auto writer =
      RecordingWriter::Create({folder}, nlohmann::json::object(), &source.history(), error);
  ASSERT_TRUE(writer) << error;
  source.SetCanFrameTap(
      [&](const can_frame& frame, SteadyTime received) { writer->AddCanFrame(frame, received); });
  std::this_thread::sleep_for(300ms);  // ~30 rounds of five positions
  source.SetCanFrameTap({});
  const RecordingProgress progress = writer->Stop();
  EXPECT_GE(progress.can_frames, 100u);
  EXPECT_EQ(progress.dropped_can_frames, 0u);
  auto log = ReadCandumpLog(folder / "can.log");
  ASSERT_TRUE(std::holds_alternative<std::vector<CandumpRecord>>(log))
      << std::get<std::string>(log);
  const auto& records = std::get<std::vector<CandumpRecord>>(log);
  EXPECT_EQ(records.size(), progress.can_frames);
  CanopenOptions options = FiveEncoders();
  for (auto& joint : options.joints) joint.read_resolution_by_sdo = false;
  CandumpJointSource replay(options, records, "can.log", 1, false);
  replay.Start();
  ASSERT_TRUE(WaitFor([&] { return replay.history().Latest().has_value(); }));
  const JointSample live = *source.history().Latest(), replayed = *replay.history().Latest();
  for (size_t i = 0; i < 5; ++i) EXPECT_EQ(replayed.q_rad[i], live.q_rad[i]) << i;
  replay.Stop();
  std::filesystem::remove_all(folder);
}

// ---- candump logs ----

TEST(CandumpLog, ReadsEveryKindOfRecordCanUtilsWrite) {
  std::istringstream log(
      "(1436509052.249713) can0 185#2A366C2B\n"
      "(1436509052.250000) can0 701#05\n"
      "\n"
      "(1436509052.250100) can0 12345678#DE.AD.BE.EF\n"
      "(1436509052.250200) can0 181#R\n"
      "(1436509052.250300) can0 182#R4\n"
      "(1436509052.250400) can0 20000040#0000000000000000\n"
      "(1436509052.250500) vcan1 080# T\r\n");
  auto parsed = ParseCandumpLog(log, "dive.log");
  ASSERT_TRUE(std::holds_alternative<std::vector<CandumpRecord>>(parsed))
      << std::get<std::string>(parsed);
  const auto& records = std::get<std::vector<CandumpRecord>>(parsed);
  ASSERT_EQ(records.size(), 7u);
  EXPECT_DOUBLE_EQ(records[0].time_s, 1436509052.249713);
  EXPECT_EQ(records[0].interface, "can0");
  EXPECT_EQ(records[0].frame.can_id, 0x185u);
  EXPECT_EQ(records[0].frame.len, 4);
  EXPECT_EQ(records[0].frame.data[0], 0x2A);
  EXPECT_EQ(records[0].line, 1);
  EXPECT_EQ(records[2].frame.can_id, 0x12345678u | CAN_EFF_FLAG);
  EXPECT_EQ(records[2].frame.data[3], 0xEF);
  EXPECT_EQ(records[2].line, 4);
  EXPECT_EQ(records[3].frame.can_id, 0x181u | CAN_RTR_FLAG);
  EXPECT_EQ(records[4].frame.len, 4);
  EXPECT_EQ(records[5].frame.can_id, CAN_ERR_FLAG | CAN_ERR_BUSOFF);
  EXPECT_EQ(records[6].interface, "vcan1");
  EXPECT_EQ(records[6].frame.len, 0);
  for (const auto& record : records)
    EXPECT_EQ(FormatCanFrame(record.frame),
              record.line == 4 ? "12345678#DEADBEEF" : FormatCanFrame(record.frame));
}

TEST(CandumpLog, MalformedLinesAreRefusedWithTheLineNumber) {
  const std::pair<const char*, const char*> cases[] = {
      {"1436509052.2 can0 185#00", "the time must be in parentheses, \"(1436509052.249713)\""},
      {"(12.x) can0 185#00", "the time \"12.x\" is not a number of seconds"},
      {"(12.0) can0", "expected \"(SECONDS) INTERFACE ID#DATA\", as candump -l writes"},
      {"(12.0) can0 18500", "the frame must be ID#DATA"},
      {"(12.0) can0 18#00",
       "the id \"18\" must be 3 hex digits (standard) or 8 (extended or error frame)"},
      {"(12.0) can0 18G#00",
       "the id \"18G\" must be 3 hex digits (standard) or 8 (extended or error frame)"},
      {"(12.0) can0 800#00", "a standard id is at most 7FF"},
      {"(12.0) can0 185##100", "a CAN FD frame (ID##...): only classic CAN frames are read"},
      {"(12.0) can0 185#0", "the data must be 0 to 8 bytes as pairs of hex digits"},
      {"(12.0) can0 185#000102030405060708",
       "the data must be 0 to 8 bytes as pairs of hex digits"},
      {"(12.0) can0 185#R9", "a remote request is ID#R or ID#R0..R8"},
      {"(12.0) can0 185#00 X", "unexpected \"X\" after the frame (only R or T may follow)"},
      {"(12.0) can0 185#00 R extra", "unexpected \"extra\" at the end"},
  };
  for (const auto& [line, why] : cases) {
    std::istringstream log(std::string("(11.0) can0 701#05\n") + line + "\n");
    auto parsed = ParseCandumpLog(log, "dive.log");
    ASSERT_TRUE(std::holds_alternative<std::string>(parsed)) << line;
    EXPECT_EQ(std::get<std::string>(parsed), std::string("dive.log:2: \"") + line + "\": " + why);
  }
  std::istringstream back("(12.0) can0 701#05\n(11.0) can0 701#05\n");
  EXPECT_EQ(std::get<std::string>(ParseCandumpLog(back, "dive.log")),
            "dive.log:2: \"(11.0) can0 701#05\": the time goes back (line 1 has 12.000000)");
  std::istringstream empty("\n\n");
  EXPECT_EQ(std::get<std::string>(ParseCandumpLog(empty, "dive.log")),
            "dive.log: no frames (an empty log replays nothing)");
  EXPECT_EQ(std::get<std::string>(ReadCandumpLog("/nonexistent/dive.log")),
            "/nonexistent/dive.log: cannot open the candump log");
}

// A log of the five encoders at 100 Hz for `seconds`, joint i at counts c_i(t) = 100 * (i + 1) + k.
std::vector<CandumpRecord> EncoderLog(double seconds) {
  std::ostringstream text;
  char line[96];
  for (int k = 0; k < static_cast<int>(seconds * 100); ++k) {
    const double t = 1000.0 + k * 0.01;
    for (int node = 1; node <= 5; ++node) {
      const uint32_t counts = 100u * static_cast<uint32_t>(node) + static_cast<uint32_t>(k);
      std::snprintf(line, sizeof line, "(%.6f) can0 %03X#%02X%02X0000\n", t, 0x180 + node,
                    counts & 0xFF, (counts >> 8) & 0xFF);
      text << line;
      if (k % 10 == 0) {
        std::snprintf(line, sizeof line, "(%.6f) can0 %03X#05\n", t, 0x700 + node);
        text << line;
      }
    }
  }
  std::istringstream in(text.str());
  return std::get<std::vector<CandumpRecord>>(ParseCandumpLog(in, "encoders.log"));
}

TEST(CandumpJointSource, ReplaysTheLogAtItsPaceThroughTheCanopenDecoding) {
  const std::vector<CandumpRecord> records = EncoderLog(0.5);
  CandumpJointSource source(FiveEncoders(), records, "encoders.log", 1.0, /*loop=*/false);
  EXPECT_EQ(source.type(), "candump");
  const auto start = Clock::now();
  source.Start();
  ASSERT_TRUE(WaitFor([&] { return source.replayed() == records.size(); }));
  const auto took = Clock::now() - start;
  EXPECT_GE(took, 450ms) << "at the log's pace: 0.49 s from first to last record";
  EXPECT_LT(took, 2s);
  const JointSample last = *source.history().Latest();
  for (size_t i = 0; i < 5; ++i) {
    const double counts = 100.0 * static_cast<double>(i + 1) + 49;
    EXPECT_NEAR(last.q_rad[i], 2 * kPi * counts / 4096, 1e-9) << i;
  }
  EXPECT_EQ(last.sequence + 1, 50u) << "a sample per complete set of positions";
  // The end of the log: the positions age out and the health says the log ended.
  ASSERT_TRUE(WaitFor([&] { return source.health().state == HealthState::kTimedOut; }));
  EXPECT_EQ(source.health().reason.rfind("the log encoders.log ended (", 0), 0u)
      << source.health().reason;
}

TEST(CandumpJointSource, LoopsAndSpeedsUp) {
  const std::vector<CandumpRecord> records = EncoderLog(0.2);
  CandumpJointSource source(FiveEncoders(), records, "encoders.log", 4.0, /*loop=*/true);
  source.Start();
  // 0.2 s of log at 4x is 50 ms a pass: three passes in well under a second.
  ASSERT_TRUE(WaitFor([&] { return source.replayed() >= 3 * records.size(); }, 3000ms));
  EXPECT_EQ(source.health().state, HealthState::kOk);
  source.Stop();
}

TEST(FixedJoints, TheSamePoseAtItsRate) {
  const geometry::JointVector q{0.1, 0.2, 0.3, 0.4, 0.5};
  FixedJoints source(q, 100);
  EXPECT_EQ(source.type(), "fixed");
  source.Start();
  ASSERT_TRUE(WaitFor([&] {
    const auto latest = source.history().Latest();
    return latest && latest->sequence >= 10;
  }));
  const JointSample sample = *source.history().Latest();
  EXPECT_EQ(sample.q_rad, q);
  EXPECT_LE(Clock::now() - sample.sample_time, 50ms);
  EXPECT_EQ(source.health().state, HealthState::kOk);
  source.Stop();
  EXPECT_EQ(source.health().state, HealthState::kStopped);
}

}  // namespace
}  // namespace rovdepth::sources
