#pragma once
// A stop request a worker thread can sleep on: Wait* return early (true) once Request() is called.

#include <chrono>
#include <condition_variable>
#include <mutex>
#include <thread>

namespace rovdepth::sources {

class StopSignal {
 public:
  void Request() {
    {
      std::lock_guard lock(mutex_);
      requested_ = true;
    }
    wake_.notify_all();
  }
  void Reset() {
    std::lock_guard lock(mutex_);
    requested_ = false;
  }
  bool requested() const {
    std::lock_guard lock(mutex_);
    return requested_;
  }
  // True when stop was requested before `deadline`.
  template <class Clock, class Duration>
  bool WaitUntil(std::chrono::time_point<Clock, Duration> deadline) {
    std::unique_lock lock(mutex_);
    return wake_.wait_until(lock, deadline, [this] { return requested_; });
  }
  template <class Rep, class Period>
  bool WaitFor(std::chrono::duration<Rep, Period> timeout) {
    return WaitUntil(std::chrono::steady_clock::now() + timeout);
  }

 private:
  mutable std::mutex mutex_;
  std::condition_variable wake_;
  bool requested_ = false;
};

// The one worker thread of a source: Start runs `body` on it (the source checks running()
// first), Stop requests the stop, so that the body's waits on stop() return true, and joins.
// Called from the thread that starts and stops the source. Declared last in its source, it is
// joined before the members the body uses are destroyed.
class SourceThread {
 public:
  SourceThread() = default;
  SourceThread(const SourceThread&) = delete;
  SourceThread& operator=(const SourceThread&) = delete;
  ~SourceThread() { Stop(); }

  bool running() const { return thread_.joinable(); }
  StopSignal& stop() { return stop_; }
  template <class Body>
  void Start(Body body) {
    stop_.Reset();
    thread_ = std::thread(std::move(body));
  }
  // False when no thread ran.
  bool Stop() {
    if (!thread_.joinable()) return false;
    stop_.Request();
    thread_.join();
    return true;
  }

 private:
  StopSignal stop_;
  std::thread thread_;
};

}  // namespace rovdepth::sources
