#include "base/log.h"

#include <atomic>
#include <cstdio>
#include <utility>

namespace rovdepth::log {
namespace {

struct Logger {
  std::mutex mutex;  // the sink, and whole lines
  std::function<void(std::string_view)> sink;
};

Logger& TheLogger() {
  static Logger logger;  // built on first use; thread-safe since C++11
  return logger;
}

// Read during static initialisation, before main: the timestamps count from the process's start.
const std::chrono::steady_clock::time_point g_started = std::chrono::steady_clock::now();

std::atomic<Level> g_level{Level::kInfo};

constexpr char LevelLetter(Level level) {
  switch (level) {
    case Level::kDebug:
      return 'D';
    case Level::kInfo:
      return 'I';
    case Level::kWarning:
      return 'W';
    case Level::kError:
      return 'E';
  }
  return '?';
}

}  // namespace

bool ParseLevel(std::string_view name, Level& level) {
  for (Level candidate : {Level::kDebug, Level::kInfo, Level::kWarning, Level::kError}) {
    if (name == LevelName(candidate)) {
      level = candidate;
      return true;
    }
  }
  return false;
}

std::string_view LevelName(Level level) {
  switch (level) {
    case Level::kDebug:
      return "debug";
    case Level::kInfo:
      return "info";
    case Level::kWarning:
      return "warning";
    case Level::kError:
      return "error";
  }
  return "?";
}

void SetLevel(Level level) { g_level = level; }
Level CurrentLevel() { return g_level; }

void SetSink(std::function<void(std::string_view line)> sink) {
  Logger& logger = TheLogger();
  std::lock_guard lock(logger.mutex);
  logger.sink = std::move(sink);
}

void Write(Level level, std::string_view component, std::string_view message) noexcept {
  if (level < g_level) return;
  // Logging runs inside catch handlers and lws callbacks: it must never throw itself.
  try {
    const double seconds =
        std::chrono::duration<double>(std::chrono::steady_clock::now() - g_started).count();
    char stamp[32];
    std::snprintf(stamp, sizeof stamp, "[%10.3f] %c ", seconds, LevelLetter(level));
    std::string line = stamp;
    line.append(component).append(": ");
    // A message that ends in a newline (lws's do) leaves no empty line behind; one inside it
    // (an exception's text, a request's) cannot start a line that looks like another message.
    while (!message.empty() && (message.back() == '\n' || message.back() == '\r'))
      message.remove_suffix(1);
    for (char c : message) line.push_back(static_cast<unsigned char>(c) < 0x20 ? ' ' : c);
    line.push_back('\n');
    Logger& logger = TheLogger();
    std::lock_guard lock(logger.mutex);
    if (logger.sink) {
      logger.sink(line);
    } else {
      std::fwrite(line.data(), 1, line.size(), stderr);
      std::fflush(stderr);
    }
  } catch (...) {
    // Out of memory, or a test's sink that threw: the line is lost, the caller goes on.
  }
}

bool Throttle::Write(Level level, std::string_view component, std::string_view message,
                     Clock::time_point now) {
  if (level < CurrentLevel()) return false;  // a dropped line must not use up the interval
  uint64_t held_back;
  {
    std::lock_guard lock(mutex_);
    if (written_any_ && now - last_written_ < interval_) {
      ++suppressed_;
      return false;
    }
    written_any_ = true;
    last_written_ = now;
    held_back = std::exchange(suppressed_, 0);
  }
  if (held_back == 0) {
    log::Write(level, component, message);
  } else {
    log::Write(level, component,
               std::string(message) + " (and " + std::to_string(held_back) +
                   " like it held back since the last)");
  }
  return true;
}

uint64_t Throttle::suppressed() const {
  std::lock_guard lock(mutex_);
  return suppressed_;
}

}  // namespace rovdepth::log
