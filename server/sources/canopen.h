#pragma once
// CANopen (CiA 301) absolute encoders (CiA 406), as on the CoMAS arm's joints (Acuro AR-63), and
// any other device whose frames carry a position at a known place (the pan-tilt's SSI encoders
// through a gateway): a mapping per joint from a COB-ID and a field layout to a joint angle.
//
// Pure functions and plain data: the decoding of one frame, the conversion of counts to an angle,
// the frames the server sends (NMT start, SDO uploads), and the bookkeeping that turns a stream
// of frames into joint samples and a health report (CanopenJointTracker). The threads that read
// a bus or a log are in can_joint_sources.h.

#include <linux/can.h>

#include <array>
#include <cstdint>
#include <map>
#include <optional>
#include <string>
#include <variant>
#include <vector>

#include "geometry/arm_model.h"
#include "sources/joint_source.h"
#include "sources/source_health.h"

namespace rovdepth::sources {

// CiA 406 objects read by SDO at start.
inline constexpr uint16_t kSingleTurnResolutionObject = 0x6501;  // counts per revolution
inline constexpr uint16_t kTurnCountObject = 0x6502;             // distinguishable revolutions

struct CanopenJointMapping {
  int node_id = 1;      // 1..127: heartbeat 0x700 + id, SDO 0x600/0x580 + id
  uint32_t cob_id = 0;  // the frame carrying the position; 0 = TPDO1 of the node, 0x180 + id
  int byte_offset = 0;  // first byte of the position in the frame's data
  int width_bytes = 4;  // 1..4
  bool big_endian = false;
  bool is_signed = false;
  std::optional<uint32_t> counts_per_revolution;  // config fallback when SDO gives none
  std::optional<uint32_t> revolutions;            // likewise; 1 = single-turn
  int64_t zero_offset_counts = 0;                 // the reading at joint angle 0
  int direction = 1;                              // +1 or -1
  double gear_ratio = 1;                          // encoder revolutions per joint revolution
  bool read_resolution_by_sdo = true;

  uint32_t position_cob_id() const { return cob_id != 0 ? cob_id : 0x180u + node_id; }
  std::optional<std::string> Check() const;  // names the field and what was expected
};

struct CanopenOptions {
  std::string interface;  // canopen: "can0" or "fd:N"; unused for a candump log
  bool nmt_start = false;
  double heartbeat_timeout_ms = 1000;  // 0 = heartbeats not watched
  double position_timeout_ms = 200;
  double sdo_timeout_ms = 300;
  std::array<CanopenJointMapping, geometry::kArmJointCount> joints{};

  // Ranges, and no two joints reading the same bytes of the same frame.
  std::optional<std::string> Check() const;
};

// The angle [rad] a reading stands for: the difference to the zero reading, wrapped into the
// encoder's range (counts_per_revolution x revolutions, centred on the zero so that a joint at
// either side of it is near 0), turned by direction and divided by the gear ratio.
double JointAngleRad(const CanopenJointMapping& joint, int64_t counts,
                     uint32_t counts_per_revolution, uint32_t revolutions);

// What one frame is for the joints of an options set.
struct CanopenPositions {
  std::vector<std::pair<int, int64_t>> readings;  // (joint index 0..4, raw counts)
};
struct CanopenHeartbeat {
  int node_id = 0;
  uint8_t state = 0;  // 0x00 boot-up, 0x04 stopped, 0x05 operational, 0x7F pre-operational
};
struct CanopenSdoReply {
  int node_id = 0;
  uint16_t index = 0;
  uint8_t subindex = 0;
  bool aborted = false;
  uint32_t value = 0;  // the expedited upload's value, or the abort code
};
struct CanBusError {
  bool bus_off = false;
  std::string what;  // "bus-off", "controller problem 0x04", ...
};
// Frames that are no joint's business, sorted by why (each kind is a counter in the status).
struct CanIgnored {
  enum class Why { kUnknownId, kRemoteRequest, kExtendedId, kWrongLength, kOtherCanopen };
  Why why = Why::kUnknownId;
  std::string detail;
};
using CanopenMessage =
    std::variant<CanopenPositions, CanopenHeartbeat, CanopenSdoReply, CanBusError, CanIgnored>;
const char* CounterName(CanIgnored::Why why);  // "unknown id", "remote request", ...

// "operational", "pre-operational", "stopped", "boot-up", or "state 0x.."
std::string NmtStateName(uint8_t state);

class CanopenDecoder {
 public:
  explicit CanopenDecoder(const CanopenOptions& options);
  CanopenMessage Decode(const can_frame& frame) const;

 private:
  CanopenOptions options_;
};

can_frame NmtStartAllNodes();  // 000#0100
// Expedited SDO upload request (read) of index:subindex from a node: 600+id#40 LL HH SS 00...
can_frame SdoUploadRequest(int node_id, uint16_t index, uint8_t subindex);

// Turns the frames of one bus (live or replayed) into joint samples and a health report.
// Not thread-safe: one reader thread owns it and publishes what it produces.
class CanopenJointTracker {
 public:
  // `sdo_possible`: the frames come from a live bus that can answer SDO requests (a log cannot:
  // its joints need counts_per_revolution in the config, CanopenOptions checked by the caller).
  CanopenJointTracker(const CanopenOptions& options, bool sdo_possible, SteadyTime start);

  // The frames to send once the bus is open: NMT start if asked, SDO uploads of the resolution.
  std::vector<can_frame> StartupFrames(SteadyTime now);

  // One frame received at `t`. A sample when it completes a set (every joint has a new position
  // since the last sample: one sample per SYNC cycle, each joint's value of that cycle) and every
  // joint is current (a position no older than position_timeout_ms, a known resolution, a
  // heartbeat within heartbeat_timeout_ms when watched); its time is `t`. A silent node stops
  // the samples at once, so the arm pose goes stale rather than mixing in an old angle.
  std::optional<JointSample> Accept(const can_frame& frame, SteadyTime t);

  // Frames to send that Accept queued (NMT start again for a node that booted up).
  std::vector<can_frame> TakeOutgoing();

  // Re-judges every joint at `now` (timeouts pass without frames) and fills `board`.
  void Report(SteadyTime now, HealthBoard& board);

  // Counts something the tracker does not see itself (malformed records, failed sends).
  void Count(const std::string& counter) { ++counters_[counter]; }
  // Counters since construction, by name ("frames", "unknown id", "error frames", ...).
  const std::map<std::string, uint64_t>& counters() const { return counters_; }

 private:
  struct JointState {
    std::optional<int64_t> counts;
    SteadyTime position_time;
    bool new_since_sample = false;
    std::optional<uint32_t> counts_per_revolution, revolutions;  // known values
    bool resolution_pending = false, turns_pending = false;      // an SDO answer may come
    SteadyTime sdo_deadline;
  };
  struct NodeState {
    bool heard = false;
    SteadyTime heartbeat_time;
    uint8_t state = 0;
  };
  // Why joint i is not current at `now`, or nullopt.
  std::optional<std::string> NotCurrent(size_t i, SteadyTime now) const;
  void ApplySdo(const CanopenSdoReply& reply);
  void ResolveTimeouts(SteadyTime now);

  CanopenOptions options_;
  CanopenDecoder decoder_;
  bool sdo_possible_;
  SteadyTime start_;
  std::array<JointState, geometry::kArmJointCount> joints_{};
  std::array<NodeState, 128> nodes_{};
  std::map<std::string, uint64_t> counters_;
  std::optional<SteadyTime> bus_off_time_;
  std::string last_bus_error_;
  std::vector<can_frame> outgoing_;
  uint64_t next_sequence_ = 0;
};

}  // namespace rovdepth::sources
