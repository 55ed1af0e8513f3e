#pragma once
// A one-place hand-off between two pipeline stages where the newest value wins: the producer
// never waits for the consumer, and a value the consumer did not take in time is dropped (and
// counted). Values are exchanged by swap, so frame buffers circulate instead of being
// reallocated.

#include <chrono>
#include <condition_variable>
#include <cstdint>
#include <mutex>
#include <utility>

namespace rovdepth::pipeline {

template <typename T>
class LatestSlot {
 public:
  // Publishes `value` and gives back in it a buffer to reuse. Returns true when this
  // overwrote a value that was never taken (a drop).
  bool Put(T& value) {
    bool dropped;
    {
      std::lock_guard lock(mutex_);
      using std::swap;
      swap(value_, value);
      dropped = full_;
      full_ = true;
      if (dropped) ++drops_;
    }
    ready_.notify_one();
    return dropped;
  }

  // Waits until a value is there, `deadline` passes or Close() is called. On success the value
  // is swapped into `out` (whose old contents go back to the producer for reuse).
  template <typename Clock, typename Duration>
  bool Take(T& out, std::chrono::time_point<Clock, Duration> deadline) {
    std::unique_lock lock(mutex_);
    if (!ready_.wait_until(lock, deadline, [&] { return full_ || closed_; })) return false;
    if (!full_) return false;
    using std::swap;
    swap(value_, out);
    full_ = false;
    return true;
  }

  void Close() {
    {
      std::lock_guard lock(mutex_);
      closed_ = true;
    }
    ready_.notify_all();
  }

  uint64_t drops() const {
    std::lock_guard lock(mutex_);
    return drops_;
  }

 private:
  mutable std::mutex mutex_;
  std::condition_variable ready_;
  T value_{};
  bool full_ = false;
  bool closed_ = false;
  uint64_t drops_ = 0;
};

}  // namespace rovdepth::pipeline
