#pragma once
// A stop request a worker thread can sleep on: Wait* return early (true) once Request() is called.

#include <chrono>
#include <condition_variable>
#include <mutex>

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

}  // namespace rovdepth::sources
