#pragma once
// Joint sources deliver timestamped arm joint samples (encoders over CAN, simulation, replay).

#include <linux/can.h>

#include <cstdint>
#include <functional>
#include <mutex>
#include <optional>
#include <string>
#include <vector>

#include "geometry/arm_model.h"
#include "sources/source_health.h"
#include "sources/stereo_source.h"

namespace rovdepth::sources {

struct JointSample {
  geometry::JointVector q_rad{};
  SteadyTime sample_time;
  uint64_t sequence = 0;
};

// Fixed-capacity history of the most recent samples, written by one thread, read by others.
class JointHistory {
 public:
  explicit JointHistory(size_t capacity = 256);
  void Push(const JointSample& sample);
  std::optional<JointSample> Latest() const;
  // The sample whose time is nearest `t` (ties: the later one); nullopt when empty.
  std::optional<JointSample> Nearest(SteadyTime t) const;
  // Appends to `out` the samples pushed since `cursor` (a count of pushes, 0 at first), oldest
  // first, and moves `cursor` on; returns how many were pushed since but already overwritten.
  uint64_t CopySince(uint64_t& cursor, std::vector<JointSample>& out) const;

 private:
  mutable std::mutex mutex_;
  std::vector<JointSample> ring_;
  size_t next_ = 0;
  size_t count_ = 0;
  uint64_t pushed_ = 0;
};

// A feed of joint samples with a lifecycle. Start() returns at once (devices are opened and
// reopened by the source's own thread, so a bus that is not there yet shows in health(), and
// the source recovers by itself when it comes); Stop() joins within a few tens of ms.
// Bus frames as a joint source reads them (time: the pipeline clock), for a recording's candump
// log. Called on the source's thread: it must only copy.
using CanFrameTap = std::function<void(const can_frame& frame, SteadyTime received)>;

// Where a source keeps its tap: set from any thread, called from the source's.
class CanFrameTapSlot {
 public:
  void Set(CanFrameTap tap) {
    std::lock_guard lock(mutex_);
    tap_ = std::move(tap);
  }
  void operator()(const can_frame& frame, SteadyTime received) {
    std::lock_guard lock(mutex_);
    if (tap_) tap_(frame, received);
  }

 private:
  std::mutex mutex_;
  CanFrameTap tap_;
};

class JointSource {
 public:
  virtual ~JointSource() = default;
  virtual std::string name() const = 0;  // "simulated arm", "CANopen on can0", ...
  virtual std::string type() const = 0;  // the config's joints.type: "simulated", "canopen", ...
  virtual const JointHistory& history() const = 0;
  virtual void Start() = 0;
  virtual void Stop() = 0;
  virtual SourceHealth health() const = 0;
  // Sources that read a CAN bus (or replay one) hand every frame to `tap` (empty: none); the
  // others have no frames and ignore it. Any thread; returns once no frame is being handed over.
  virtual void SetCanFrameTap(CanFrameTap tap) { (void)tap; }
};

}  // namespace rovdepth::sources
