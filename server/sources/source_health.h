#pragma once
// How an input (a camera pair, a joint feed) is doing, for the status and the pilot's banners:
// a state, a reason a person can act on, since when, and per-channel detail (one camera, one
// joint's encoder). Written by the source's own thread, read by the status.

#include <cstdint>
#include <map>
#include <mutex>
#include <string>
#include <string_view>
#include <vector>

#include "sources/steady_time.h"

namespace rovdepth::sources {

enum class HealthState {
  kStopped,   // not started (or stopped)
  kStarting,  // started, nothing received yet
  kOk,
  kNoDevice,  // the device or file is not there (or cannot be opened)
  kTimedOut,  // it was there and went silent
  kBusError,  // it answers, but with errors (CAN error frames, bus-off, malformed data)
};
// "stopped", "starting", "ok", "no device", "timed out", "bus error"
std::string_view Name(HealthState state);

// One part of an input: "left camera", "q3 (node 3)".
struct ChannelHealth {
  std::string name;
  bool ok = false;
  std::string detail;  // "position 12 ms old", "no heartbeat for 1.4 s"
  double age_ms = -1;  // since its newest datum; -1 = never received
};

struct SourceHealth {
  HealthState state = HealthState::kStopped;
  std::string reason;  // empty when ok; else what is wrong, naming the channel
  SteadyTime since;    // when state (or reason) last changed
  std::vector<ChannelHealth> channels;
  std::map<std::string, uint64_t> counters;  // frames, error frames, malformed, ...
};

// The latest SourceHealth, shared between the thread that writes it and the threads that read.
// `since` moves only when the state changes, so it tells how long a fault has lasted while its
// reason (which may name a growing age) is rewritten.
class HealthBoard {
 public:
  void Set(HealthState state, std::string reason, SteadyTime now);
  void SetChannels(std::vector<ChannelHealth> channels);
  void Count(const std::string& counter, uint64_t by = 1);
  void SetCounters(std::map<std::string, uint64_t> counters);
  SourceHealth Get() const;

 private:
  mutable std::mutex mutex_;
  SourceHealth health_;
};

}  // namespace rovdepth::sources
