#pragma once
// The server's one logger: lines on stderr with a level, a monotonic timestamp (seconds since the
// process started, so lines of one run compare at a glance) and the component that speaks:
//
//   [    12.345] E pipeline: match failed (1 in a row): ...
//
// Control characters in a message become spaces, so that one message is always one line.
// Thread-safe; a line is written whole. Repeated messages (a failing stage, a flood of bad
// requests) go through a Throttle so that they cannot fill the disk or hide everything else.

#include <chrono>
#include <cstdint>
#include <functional>
#include <mutex>
#include <sstream>
#include <string>
#include <string_view>

namespace rovdepth::log {

enum class Level { kDebug = 0, kInfo = 1, kWarning = 2, kError = 3 };

// "debug", "info", "warning", "error"; false when `name` is none of them.
bool ParseLevel(std::string_view name, Level& level);
std::string_view LevelName(Level level);

// Lines below `level` are dropped (default kInfo).
void SetLevel(Level level);
Level CurrentLevel();
// Where whole lines go (default: stderr). For tests; pass {} to restore stderr. The sink is
// called under the logger's lock: it must not log itself.
void SetSink(std::function<void(std::string_view line)> sink);

void Write(Level level, std::string_view component, std::string_view message) noexcept;

template <typename... Parts>
std::string Concat(const Parts&... parts) {
  std::ostringstream text;
  (text << ... << parts);
  return text.str();
}

template <typename... Parts>
void Debug(std::string_view component, const Parts&... parts) {
  if (CurrentLevel() <= Level::kDebug) Write(Level::kDebug, component, Concat(parts...));
}
template <typename... Parts>
void Info(std::string_view component, const Parts&... parts) {
  if (CurrentLevel() <= Level::kInfo) Write(Level::kInfo, component, Concat(parts...));
}
template <typename... Parts>
void Warning(std::string_view component, const Parts&... parts) {
  if (CurrentLevel() <= Level::kWarning) Write(Level::kWarning, component, Concat(parts...));
}
template <typename... Parts>
void Error(std::string_view component, const Parts&... parts) {
  Write(Level::kError, component, Concat(parts...));
}

// Lets one message through per `interval` and counts the ones held back; the next line that goes
// through says how many were. One Throttle per kind of message (e.g. per pipeline stage).
class Throttle {
 public:
  using Clock = std::chrono::steady_clock;
  explicit Throttle(Clock::duration interval) : interval_(interval) {}

  // Writes `message` now, or counts it. Returns whether it was written.
  bool Write(Level level, std::string_view component, std::string_view message,
             Clock::time_point now = Clock::now());
  uint64_t suppressed() const;  // held back since the last line written

 private:
  const Clock::duration interval_;
  mutable std::mutex mutex_;
  bool written_any_ = false;
  Clock::time_point last_written_{};
  uint64_t suppressed_ = 0;
};

}  // namespace rovdepth::log
