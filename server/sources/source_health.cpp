#include "sources/source_health.h"

namespace rovdepth::sources {

std::string_view Name(HealthState state) {
  switch (state) {
    case HealthState::kStopped:
      return "stopped";
    case HealthState::kStarting:
      return "starting";
    case HealthState::kOk:
      return "ok";
    case HealthState::kNoDevice:
      return "no device";
    case HealthState::kTimedOut:
      return "timed out";
    case HealthState::kBusError:
      return "bus error";
  }
  return "unknown";
}

void HealthBoard::Set(HealthState state, std::string reason, SteadyTime now) {
  std::lock_guard lock(mutex_);
  if (health_.state != state) health_.since = now;
  health_.state = state;
  health_.reason = std::move(reason);
}

void HealthBoard::SetChannels(std::vector<ChannelHealth> channels) {
  std::lock_guard lock(mutex_);
  health_.channels = std::move(channels);
}

void HealthBoard::Count(const std::string& counter, uint64_t by) {
  std::lock_guard lock(mutex_);
  health_.counters[counter] += by;
}

void HealthBoard::SetCounters(std::map<std::string, uint64_t> counters) {
  std::lock_guard lock(mutex_);
  health_.counters = std::move(counters);
}

SourceHealth HealthBoard::Get() const {
  std::lock_guard lock(mutex_);
  return health_;
}

}  // namespace rovdepth::sources
