// The CAN parsers: the input is a candump log (parsed by ParseCandumpLog), and the same bytes
// read as 16-byte struct can_frame records fed to a CANopen tracker with a joint layout taken
// from the first bytes (COB-IDs, offsets, widths, byte order, signedness).
//
// Invariants: a parsed log has records with non-decreasing times, classic frames of at most 8
// data bytes and line numbers in order; a refusal names the log and a line; the tracker never
// reads outside a frame's data, and every sample it produces has finite angles within
// +-pi * revolutions / gear ratio; its report names every joint.

#include <linux/can.h>

#include <cmath>
#include <cstddef>
#include <cstdint>
#include <cstring>
#include <numbers>
#include <sstream>
#include <string>

#include "fuzz_check.h"
#include "sources/can_joint_sources.h"
#include "sources/canopen.h"

namespace {

using namespace rovdepth::sources;

void CheckLog(const std::string& text) {
  std::istringstream in(text);
  const auto parsed = ParseCandumpLog(in, "fuzz.log");
  if (const auto* error = std::get_if<std::string>(&parsed)) {
    FUZZ_CHECK(error->rfind("fuzz.log", 0) == 0, "a refusal that does not name the log");
    return;
  }
  const auto& records = std::get<std::vector<CandumpRecord>>(parsed);
  FUZZ_CHECK(!records.empty(), "an accepted empty log");
  for (size_t i = 0; i < records.size(); ++i) {
    FUZZ_CHECK(records[i].frame.len <= CAN_MAX_DLEN, "a frame of %d bytes", records[i].frame.len);
    FUZZ_CHECK(std::isfinite(records[i].time_s), "a time that is not finite");
    if (i > 0) {
      FUZZ_CHECK(records[i].time_s >= records[i - 1].time_s, "time went back");
      FUZZ_CHECK(records[i].line > records[i - 1].line, "lines out of order");
    }
  }
}

void CheckTracker(const uint8_t* data, size_t size) {
  if (size < 10) return;
  CanopenOptions options;
  options.heartbeat_timeout_ms = data[0] % 2 == 0 ? 0 : 50;
  for (size_t i = 0; i < options.joints.size(); ++i) {
    CanopenJointMapping& joint = options.joints[i];
    joint.node_id = 1 + static_cast<int>(i);
    joint.cob_id = 0x180 + (data[1 + i] % 4);  // joints may share frames
    joint.width_bytes = 1 + data[6 + (i % 4)] % 4;
    joint.byte_offset = static_cast<int>(i % 3) * 2 % (9 - joint.width_bytes);
    joint.big_endian = (data[1 + i] & 0x10) != 0;
    joint.is_signed = (data[1 + i] & 0x20) != 0;
    joint.counts_per_revolution = 1u + data[1 + i];
    joint.revolutions = 1u + (data[6 + (i % 4)] >> 4);
    joint.gear_ratio = 1 + (data[1 + i] >> 6);
    joint.read_resolution_by_sdo = false;
  }
  if (options.Check()) return;  // overlapping fields: refused by the config, as they should be
  const auto start = std::chrono::steady_clock::now();
  CanopenJointTracker tracker(options, /*sdo_possible=*/true, start);
  tracker.StartupFrames(start);
  for (size_t at = 10; at + sizeof(can_frame) <= size; at += sizeof(can_frame)) {
    can_frame frame;
    std::memcpy(&frame, data + at, sizeof frame);
    const auto t = start + std::chrono::milliseconds(at);
    if (const auto sample = tracker.Accept(frame, t)) {
      for (size_t i = 0; i < sample->q_rad.size(); ++i) {
        const CanopenJointMapping& joint = options.joints[i];
        const double bound =
            std::numbers::pi * *joint.revolutions / joint.gear_ratio * (1 + 1e-12);
        FUZZ_CHECK(std::isfinite(sample->q_rad[i]) && std::abs(sample->q_rad[i]) <= bound,
                   "joint %zu angle %g outside +-%g", i, sample->q_rad[i], bound);
      }
    }
    tracker.TakeOutgoing();
  }
  HealthBoard board;
  tracker.Report(start + std::chrono::seconds(1), board);
  FUZZ_CHECK(board.Get().channels.size() == options.joints.size(), "a joint missing in the report");
}

}  // namespace

extern "C" int LLVMFuzzerTestOneInput(const uint8_t* data, size_t size) {
  CheckLog(std::string(reinterpret_cast<const char*>(data), size));
  CheckTracker(data, size);
  return 0;
}
