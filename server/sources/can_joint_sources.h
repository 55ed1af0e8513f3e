#pragma once
// Joint sources beyond the simulation: CANopen encoders on a live bus, a candump log replayed,
// and a fixed pose (a bench test, an arm without encoders). Each owns one thread.

#include <filesystem>
#include <functional>
#include <istream>
#include <memory>
#include <string>
#include <thread>
#include <variant>
#include <vector>

#include "sources/can_channel.h"
#include "sources/canopen.h"
#include "sources/joint_source.h"
#include "sources/stop_signal.h"

namespace rovdepth::sources {

// CANopen encoders on a bus (CanopenOptions::interface). The thread opens the channel, sends the
// startup frames (NMT start, SDO reads of the resolution), turns frames into samples, and reopens
// the channel a second after it fails or closes, so a bus that comes back is read again.
class CanopenJointSource final : public JointSource {
 public:
  using Opener = std::function<std::variant<std::unique_ptr<CanChannel>, std::string>()>;
  // Precondition: options.Check() passed. `open` defaults to CanChannel::Open(options.interface).
  explicit CanopenJointSource(CanopenOptions options, Opener open = {});
  ~CanopenJointSource() override;
  CanopenJointSource(const CanopenJointSource&) = delete;
  CanopenJointSource& operator=(const CanopenJointSource&) = delete;

  std::string name() const override { return "CANopen on " + options_.interface; }
  std::string type() const override { return "canopen"; }
  const JointHistory& history() const override { return history_; }
  void Start() override;
  void Stop() override;
  SourceHealth health() const override { return board_.Get(); }
  void SetCanFrameTap(CanFrameTap tap) override { tap_.Set(std::move(tap)); }

 private:
  void Run();

  CanopenOptions options_;
  Opener open_;
  CanFrameTapSlot tap_;
  JointHistory history_;
  HealthBoard board_;
  SourceThread worker_;
};

// One line of a can-utils log: "(1436509052.249713) can0 185#2A366C2B".
struct CandumpRecord {
  double time_s = 0;
  std::string interface;
  can_frame frame{};
  int line = 0;
};

// The records of a log as `candump -l` writes and `canplayer` reads: "(SECONDS) IFACE ID#DATA"
// with ID three hex digits (standard), or eight (extended, or an error frame with
// CAN_ERR_FLAG), DATA up to 8 bytes as hex pairs (dots allowed between them), "ID#R" a remote
// request; an optional trailing R/T (received/sent) is accepted. On error: one message naming
// `name`, the line number, the text and what was expected. Blank lines are skipped; CAN FD
// records (ID##...) are refused.
std::variant<std::vector<CandumpRecord>, std::string> ParseCandumpLog(std::istream& in,
                                                                      const std::string& name);
std::variant<std::vector<CandumpRecord>, std::string> ReadCandumpLog(
    const std::filesystem::path& file);

// A log's frames through the same CANopen decoding as a live bus, at the log's pace (`speed`
// times real time), from the start again at the end when `loop`. Frames stand for the instant
// they are replayed: the pipeline pairs them with the frames being captured now.
class CandumpJointSource final : public JointSource {
 public:
  // Preconditions: options.Check() passed; every joint has counts_per_revolution (a log cannot
  // answer SDO); `records` not empty; speed > 0.
  CandumpJointSource(CanopenOptions options, std::vector<CandumpRecord> records,
                     std::string log_name, double speed, bool loop);
  ~CandumpJointSource() override;
  CandumpJointSource(const CandumpJointSource&) = delete;
  CandumpJointSource& operator=(const CandumpJointSource&) = delete;

  std::string name() const override { return "candump " + log_name_; }
  std::string type() const override { return "candump"; }
  const JointHistory& history() const override { return history_; }
  void Start() override;
  void Stop() override;
  SourceHealth health() const override { return board_.Get(); }
  void SetCanFrameTap(CanFrameTap tap) override { tap_.Set(std::move(tap)); }
  // Records replayed so far (all loops), for tests and progress.
  uint64_t replayed() const { return replayed_.load(); }

 private:
  void Run();

  CanopenOptions options_;
  std::vector<CandumpRecord> records_;
  std::string log_name_;
  double speed_;
  bool loop_;
  CanFrameTapSlot tap_;
  JointHistory history_;
  HealthBoard board_;
  std::atomic<uint64_t> replayed_{0};
  SourceThread worker_;
};

// The same pose at `rate_hz`, always current: for a bench, or an arm held in a known pose.
class FixedJoints final : public JointSource {
 public:
  FixedJoints(const geometry::JointVector& q_rad, double rate_hz);
  ~FixedJoints() override;
  FixedJoints(const FixedJoints&) = delete;
  FixedJoints& operator=(const FixedJoints&) = delete;

  std::string name() const override { return "fixed pose"; }
  std::string type() const override { return "fixed"; }
  const JointHistory& history() const override { return history_; }
  void Start() override;
  void Stop() override;
  SourceHealth health() const override { return board_.Get(); }

 private:
  geometry::JointVector q_rad_;
  double rate_hz_;
  JointHistory history_;
  HealthBoard board_;
  SourceThread worker_;
};

}  // namespace rovdepth::sources
