#include "sources/canopen.h"

#include <linux/can/error.h>

#include <cmath>
#include <numbers>
#include <set>

#include "sources/can_channel.h"

namespace rovdepth::sources {

namespace {

constexpr uint32_t kHeartbeatBase = 0x700;
constexpr uint32_t kSdoReplyBase = 0x580;
constexpr uint32_t kSdoRequestBase = 0x600;

std::string Hex(uint32_t value, int digits) {
  static constexpr char kDigits[] = "0123456789ABCDEF";
  std::string text(static_cast<size_t>(digits), '0');
  for (int i = digits - 1; i >= 0; --i, value >>= 4)
    text[static_cast<size_t>(i)] = kDigits[value & 0xF];
  return "0x" + text;
}

std::string JointName(size_t i, const CanopenJointMapping& joint) {
  return "q" + std::to_string(i + 1) + " (node " + std::to_string(joint.node_id) + ")";
}

std::string Seconds(SteadyTime::duration d) {
  const double s = std::chrono::duration<double>(d).count();
  char text[32];
  std::snprintf(text, sizeof text, "%.1f s", s);
  return text;
}

double Milliseconds(SteadyTime::duration d) {
  return std::chrono::duration<double, std::milli>(d).count();
}

SteadyTime::duration FromMs(double ms) {
  return std::chrono::duration_cast<SteadyTime::duration>(
      std::chrono::duration<double, std::milli>(ms));
}

std::string BusErrorText(const can_frame& frame) {
  const canid_t bits = frame.can_id & CAN_ERR_MASK;
  std::string what;
  const auto add = [&](canid_t bit, const char* name) {
    if (bits & bit) what += (what.empty() ? "" : ", ") + std::string(name);
  };
  add(CAN_ERR_BUSOFF, "bus-off");
  add(CAN_ERR_TX_TIMEOUT, "transmit timeout");
  add(CAN_ERR_LOSTARB, "lost arbitration");
  add(CAN_ERR_CRTL, "controller problem");
  add(CAN_ERR_PROT, "protocol violation");
  add(CAN_ERR_TRX, "transceiver problem");
  add(CAN_ERR_ACK, "no acknowledgement");
  add(CAN_ERR_BUSERROR, "bus error");
  add(CAN_ERR_RESTARTED, "controller restarted");
  return what.empty() ? "error frame " + FormatCanFrame(frame) : what;
}

}  // namespace

std::optional<std::string> CanopenJointMapping::Check() const {
  if (node_id < 1 || node_id > 127)
    return "node_id = " + std::to_string(node_id) + ": expected 1 to 127";
  if (cob_id > 0x7FF) return "cob_id = " + std::to_string(cob_id) + ": expected 1 to 2047";
  if (width_bytes < 1 || width_bytes > 4)
    return "width_bytes = " + std::to_string(width_bytes) + ": expected 1 to 4";
  if (byte_offset < 0 || byte_offset + width_bytes > CAN_MAX_DLEN)
    return "byte_offset = " + std::to_string(byte_offset) + ": the " + std::to_string(width_bytes) +
           "-byte position must lie within the 8 data bytes";
  if (counts_per_revolution && *counts_per_revolution == 0)
    return "counts_per_revolution = 0: expected at least 1";
  if (revolutions && (*revolutions == 0 || *revolutions > 65536))
    return "revolutions = " + std::to_string(*revolutions) + ": expected 1 to 65536";
  if (direction != 1 && direction != -1)
    return "direction = " + std::to_string(direction) + ": expected 1 or -1";
  if (!(gear_ratio > 0) || gear_ratio > 10000 || !std::isfinite(gear_ratio))
    return "gear_ratio = " + std::to_string(gear_ratio) + ": expected above 0, at most 10000";
  return std::nullopt;
}

std::optional<std::string> CanopenOptions::Check() const {
  const auto range = [](double v, double hi, bool zero_ok) {
    return std::isfinite(v) && (zero_ok ? v >= 0 : v > 0) && v <= hi;
  };
  if (!range(heartbeat_timeout_ms, 60000, true))
    return "heartbeat_timeout_ms = " + std::to_string(heartbeat_timeout_ms) +
           ": expected 0 (not watched) to 60000";
  if (!range(position_timeout_ms, 60000, false))
    return "position_timeout_ms = " + std::to_string(position_timeout_ms) +
           ": expected above 0, at most 60000";
  if (!range(sdo_timeout_ms, 10000, false))
    return "sdo_timeout_ms = " + std::to_string(sdo_timeout_ms) +
           ": expected above 0, at most 10000";
  for (size_t i = 0; i < joints.size(); ++i) {
    if (auto why = joints[i].Check()) return "joints[" + std::to_string(i) + "]." + *why;
    for (size_t j = 0; j < i; ++j) {
      const CanopenJointMapping &a = joints[j], &b = joints[i];
      const bool overlap = a.position_cob_id() == b.position_cob_id() &&
                           a.byte_offset < b.byte_offset + b.width_bytes &&
                           b.byte_offset < a.byte_offset + a.width_bytes;
      if (overlap)
        return "joints[" + std::to_string(i) + "]: reads bytes " + std::to_string(b.byte_offset) +
               ".." + std::to_string(b.byte_offset + b.width_bytes - 1) + " of COB-ID " +
               Hex(b.position_cob_id(), 3) + ", as joints[" + std::to_string(j) +
               "] does: expected each joint its own field";
    }
  }
  return std::nullopt;
}

double JointAngleRad(const CanopenJointMapping& joint, int64_t counts,
                     uint32_t counts_per_revolution, uint32_t revolutions) {
  const int64_t range =
      static_cast<int64_t>(counts_per_revolution) * std::max<uint32_t>(revolutions, 1);
  int64_t delta = (counts - joint.zero_offset_counts) % range;
  if (delta < 0) delta += range;
  if (delta >= (range + 1) / 2) delta -= range;  // [-range/2, range/2)
  return joint.direction * 2 * std::numbers::pi * static_cast<double>(delta) /
         (static_cast<double>(counts_per_revolution) * joint.gear_ratio);
}

const char* CounterName(CanIgnored::Why why) {
  switch (why) {
    case CanIgnored::Why::kUnknownId:
      return "unknown id";
    case CanIgnored::Why::kRemoteRequest:
      return "remote request";
    case CanIgnored::Why::kExtendedId:
      return "extended id";
    case CanIgnored::Why::kWrongLength:
      return "wrong length";
    case CanIgnored::Why::kOtherCanopen:
      return "other CANopen";
  }
  return "ignored";
}

std::string NmtStateName(uint8_t state) {
  switch (state) {
    case 0x00:
      return "boot-up";
    case 0x04:
      return "stopped";
    case 0x05:
      return "operational";
    case 0x7F:
      return "pre-operational";
  }
  return "state " + Hex(state, 2);
}

CanopenDecoder::CanopenDecoder(const CanopenOptions& options) : options_(options) {}

CanopenMessage CanopenDecoder::Decode(const can_frame& frame) const {
  if (frame.can_id & CAN_ERR_FLAG)
    return CanBusError{(frame.can_id & CAN_ERR_BUSOFF) != 0, BusErrorText(frame)};
  if (frame.can_id & CAN_RTR_FLAG)
    return CanIgnored{CanIgnored::Why::kRemoteRequest, FormatCanFrame(frame)};
  if (frame.can_id & CAN_EFF_FLAG)
    return CanIgnored{CanIgnored::Why::kExtendedId,
                      FormatCanFrame(frame) + ": a 29-bit id; CANopen uses 11-bit ones"};
  const uint32_t id = frame.can_id & CAN_SFF_MASK;
  const int length = std::min<int>(frame.len, CAN_MAX_DLEN);

  CanopenPositions positions;
  for (size_t i = 0; i < options_.joints.size(); ++i) {
    const CanopenJointMapping& joint = options_.joints[i];
    if (joint.position_cob_id() != id) continue;
    if (length < joint.byte_offset + joint.width_bytes)
      return CanIgnored{CanIgnored::Why::kWrongLength,
                        FormatCanFrame(frame) + ": " + std::to_string(length) + " data bytes; " +
                            JointName(i, joint) + "'s position needs bytes " +
                            std::to_string(joint.byte_offset) + ".." +
                            std::to_string(joint.byte_offset + joint.width_bytes - 1)};
    uint64_t raw = 0;
    for (int b = 0; b < joint.width_bytes; ++b) {
      const int at =
          joint.big_endian ? joint.byte_offset + b : joint.byte_offset + joint.width_bytes - 1 - b;
      raw = (raw << 8) | frame.data[at];
    }
    int64_t counts = static_cast<int64_t>(raw);
    const int bits = 8 * joint.width_bytes;
    if (joint.is_signed && (raw >> (bits - 1)) & 1) counts -= int64_t{1} << bits;
    positions.readings.emplace_back(static_cast<int>(i), counts);
  }
  if (!positions.readings.empty()) return positions;

  if (id > kHeartbeatBase && id <= kHeartbeatBase + 127) {
    if (length != 1)
      return CanIgnored{CanIgnored::Why::kWrongLength,
                        FormatCanFrame(frame) + ": a heartbeat has 1 data byte, this has " +
                            std::to_string(length)};
    return CanopenHeartbeat{static_cast<int>(id - kHeartbeatBase), frame.data[0]};
  }
  if (id > kSdoReplyBase && id <= kSdoReplyBase + 127) {
    if (length != 8)
      return CanIgnored{CanIgnored::Why::kWrongLength,
                        FormatCanFrame(frame) + ": an SDO reply has 8 data bytes, this has " +
                            std::to_string(length)};
    CanopenSdoReply reply;
    reply.node_id = static_cast<int>(id - kSdoReplyBase);
    reply.index = static_cast<uint16_t>(frame.data[1] | frame.data[2] << 8);
    reply.subindex = frame.data[3];
    const uint32_t le = static_cast<uint32_t>(frame.data[4]) | frame.data[5] << 8 |
                        frame.data[6] << 16 | static_cast<uint32_t>(frame.data[7]) << 24;
    const uint8_t command = frame.data[0];
    if (command == 0x80) {
      reply.aborted = true;
      reply.value = le;
      return reply;
    }
    const bool upload_response = (command & 0xE0) == 0x40;
    const bool expedited = (command & 0x02) != 0;
    if (!upload_response || !expedited)
      return CanIgnored{CanIgnored::Why::kOtherCanopen,
                        FormatCanFrame(frame) + ": an SDO reply other than an expedited upload"};
    const int size = (command & 0x01) ? 4 - ((command >> 2) & 0x03) : 4;
    reply.value = size >= 4 ? le : le & ((uint32_t{1} << (8 * size)) - 1);
    return reply;
  }
  if (id == 0 || id == 0x80 || (id > 0x80 && id <= 0xFF) ||
      (id > kSdoRequestBase && id <= kSdoRequestBase + 127) || (id >= 0x180 && id < 0x580))
    return CanIgnored{
        CanIgnored::Why::kOtherCanopen,
        FormatCanFrame(frame) + ": NMT, SYNC, EMCY, SDO request or a PDO no joint reads"};
  return CanIgnored{CanIgnored::Why::kUnknownId, FormatCanFrame(frame)};
}

can_frame NmtStartAllNodes() {
  can_frame frame{};
  frame.can_id = 0x000;
  frame.len = 2;
  frame.data[0] = 0x01;  // start remote node
  frame.data[1] = 0x00;  // all nodes
  return frame;
}

can_frame SdoUploadRequest(int node_id, uint16_t index, uint8_t subindex) {
  can_frame frame{};
  frame.can_id = kSdoRequestBase + static_cast<uint32_t>(node_id);
  frame.len = 8;
  frame.data[0] = 0x40;  // initiate upload
  frame.data[1] = static_cast<uint8_t>(index & 0xFF);
  frame.data[2] = static_cast<uint8_t>(index >> 8);
  frame.data[3] = subindex;
  return frame;
}

CanopenJointTracker::CanopenJointTracker(const CanopenOptions& options, bool sdo_possible,
                                         SteadyTime start)
    : options_(options), decoder_(options), sdo_possible_(sdo_possible), start_(start) {
  for (size_t i = 0; i < joints_.size(); ++i) {
    joints_[i].counts_per_revolution = options_.joints[i].counts_per_revolution;
    joints_[i].revolutions = options_.joints[i].revolutions;
  }
}

std::vector<can_frame> CanopenJointTracker::StartupFrames(SteadyTime now) {
  std::vector<can_frame> frames;
  if (options_.nmt_start) frames.push_back(NmtStartAllNodes());
  if (!sdo_possible_) return frames;
  std::set<int> asked;
  for (size_t i = 0; i < joints_.size(); ++i) {
    const CanopenJointMapping& joint = options_.joints[i];
    if (!joint.read_resolution_by_sdo) continue;
    joints_[i].resolution_pending = joints_[i].turns_pending = true;
    joints_[i].sdo_deadline = now + FromMs(options_.sdo_timeout_ms);
    if (!asked.insert(joint.node_id).second) continue;
    frames.push_back(SdoUploadRequest(joint.node_id, kSingleTurnResolutionObject, 0));
    frames.push_back(SdoUploadRequest(joint.node_id, kTurnCountObject, 0));
  }
  return frames;
}

std::vector<can_frame> CanopenJointTracker::TakeOutgoing() {
  std::vector<can_frame> frames;
  frames.swap(outgoing_);
  return frames;
}

void CanopenJointTracker::ApplySdo(const CanopenSdoReply& reply) {
  for (size_t i = 0; i < joints_.size(); ++i) {
    if (options_.joints[i].node_id != reply.node_id) continue;
    JointState& joint = joints_[i];
    if (reply.index == kSingleTurnResolutionObject && joint.resolution_pending) {
      joint.resolution_pending = false;
      if (!reply.aborted && reply.value > 0) joint.counts_per_revolution = reply.value;
    } else if (reply.index == kTurnCountObject && joint.turns_pending) {
      joint.turns_pending = false;
      if (!reply.aborted && reply.value > 0 && reply.value <= 65536)
        joint.revolutions = reply.value;
    }
  }
}

void CanopenJointTracker::ResolveTimeouts(SteadyTime now) {
  for (JointState& joint : joints_) {
    if ((joint.resolution_pending || joint.turns_pending) && now >= joint.sdo_deadline)
      joint.resolution_pending = joint.turns_pending = false;  // the config's values stand
  }
}

std::optional<std::string> CanopenJointTracker::NotCurrent(size_t i, SteadyTime now) const {
  const JointState& joint = joints_[i];
  const CanopenJointMapping& mapping = options_.joints[i];
  if (joint.resolution_pending || joint.turns_pending)
    return "reading its resolution by SDO (0x6501, 0x6502)";
  if (!joint.counts_per_revolution)
    return "counts per revolution unknown: " +
           (sdo_possible_ && mapping.read_resolution_by_sdo
                ? "none from node " + std::to_string(mapping.node_id) + " by SDO (0x6501) and "
                : std::string()) +
           "none in the config";
  if (options_.heartbeat_timeout_ms > 0) {
    const NodeState& node = nodes_[static_cast<size_t>(mapping.node_id)];
    const auto limit = FromMs(options_.heartbeat_timeout_ms);
    if (!node.heard && now - start_ > limit) return "no heartbeat since the start";
    if (node.heard && now - node.heartbeat_time > limit)
      return "no heartbeat for " + Seconds(now - node.heartbeat_time) +
             " (last: " + NmtStateName(node.state) + ")";
  }
  if (!joint.counts) return "no position yet";
  if (now - joint.position_time > FromMs(options_.position_timeout_ms)) {
    std::string why = "no position for " + Seconds(now - joint.position_time);
    const NodeState& node = nodes_[static_cast<size_t>(mapping.node_id)];
    if (node.heard && node.state != 0x05) why += " (node " + NmtStateName(node.state) + ")";
    return why;
  }
  return std::nullopt;
}

std::optional<JointSample> CanopenJointTracker::Accept(const can_frame& frame, SteadyTime t) {
  ++counters_["frames"];
  const CanopenMessage message = decoder_.Decode(frame);
  if (!std::holds_alternative<CanBusError>(message)) bus_off_time_.reset();  // the bus works
  ResolveTimeouts(t);
  if (const auto* positions = std::get_if<CanopenPositions>(&message)) {
    ++counters_["positions"];
    for (const auto& [joint, counts] : positions->readings) {
      JointState& state = joints_[static_cast<size_t>(joint)];
      state.counts = counts;
      state.position_time = t;
      state.new_since_sample = true;
    }
    for (size_t i = 0; i < joints_.size(); ++i)
      if (!joints_[i].new_since_sample || NotCurrent(i, t)) return std::nullopt;
    for (JointState& state : joints_) state.new_since_sample = false;
    JointSample sample;
    sample.sample_time = t;
    sample.sequence = next_sequence_++;
    for (size_t i = 0; i < joints_.size(); ++i)
      sample.q_rad[i] =
          JointAngleRad(options_.joints[i], *joints_[i].counts, *joints_[i].counts_per_revolution,
                        joints_[i].revolutions.value_or(1));
    return sample;
  }
  if (const auto* heartbeat = std::get_if<CanopenHeartbeat>(&message)) {
    ++counters_["heartbeats"];
    NodeState& node = nodes_[static_cast<size_t>(heartbeat->node_id)];
    node.heard = true;
    node.heartbeat_time = t;
    node.state = heartbeat->state;
    if (heartbeat->state == 0x00) {
      ++counters_["boot-ups"];
      // A node that restarted is pre-operational and sends no positions until started again.
      if (options_.nmt_start) {
        can_frame start = NmtStartAllNodes();
        start.data[1] = static_cast<uint8_t>(heartbeat->node_id);
        outgoing_.push_back(start);
      }
    }
  } else if (const auto* reply = std::get_if<CanopenSdoReply>(&message)) {
    ++counters_[reply->aborted ? "SDO aborts" : "SDO replies"];
    ApplySdo(*reply);
  } else if (const auto* error = std::get_if<CanBusError>(&message)) {
    ++counters_["error frames"];
    last_bus_error_ = error->what;
    if (error->bus_off) {
      ++counters_["bus-off"];
      bus_off_time_ = t;
    }
  } else if (const auto* ignored = std::get_if<CanIgnored>(&message)) {
    ++counters_[CounterName(ignored->why)];
  }
  return std::nullopt;
}

void CanopenJointTracker::Report(SteadyTime now, HealthBoard& board) {
  ResolveTimeouts(now);
  std::vector<ChannelHealth> channels;
  std::string first_problem;
  int problems = 0;
  bool resolution_missing = false;
  for (size_t i = 0; i < joints_.size(); ++i) {
    ChannelHealth channel;
    channel.name = JointName(i, options_.joints[i]);
    if (joints_[i].counts) channel.age_ms = Milliseconds(now - joints_[i].position_time);
    const auto why = NotCurrent(i, now);
    channel.ok = !why;
    if (why) {
      channel.detail = *why;
      if (problems++ == 0) first_problem = channel.name + ": " + *why;
      if (!joints_[i].resolution_pending && !joints_[i].counts_per_revolution)
        resolution_missing = true;
    } else {
      char text[48];
      std::snprintf(text, sizeof text, "position %.0f ms old", channel.age_ms);
      channel.detail = text;
    }
    channels.push_back(std::move(channel));
  }
  board.SetChannels(std::move(channels));
  board.SetCounters(counters_);
  const auto frames = counters_.find("frames");
  const bool heard_anything = frames != counters_.end() && frames->second > 0;
  const auto grace = FromMs(std::max(options_.position_timeout_ms, options_.sdo_timeout_ms));
  if (bus_off_time_) {
    board.Set(HealthState::kBusError,
              "bus-off (" + last_bus_error_ + ") " + Seconds(now - *bus_off_time_) + " ago", now);
  } else if (problems == 0) {
    board.Set(HealthState::kOk, "", now);
  } else if (!heard_anything) {
    if (now - start_ < grace)
      board.Set(HealthState::kStarting, "waiting for the first frame", now);
    else
      board.Set(HealthState::kTimedOut, "nothing received for " + Seconds(now - start_), now);
  } else {
    if (problems > 1) first_problem += " (and " + std::to_string(problems - 1) + " more)";
    board.Set(resolution_missing ? HealthState::kNoDevice : HealthState::kTimedOut, first_problem,
              now);
  }
}

}  // namespace rovdepth::sources
