#include <algorithm>
#include <cassert>
#include <cstdlib>

#include "sources/joint_source.h"

namespace rovdepth::sources {

JointHistory::JointHistory(size_t capacity) : ring_(capacity) { assert(capacity > 0); }

void JointHistory::Push(const JointSample& sample) {
  std::lock_guard lock(mutex_);
  ring_[next_] = sample;
  next_ = (next_ + 1) % ring_.size();
  if (count_ < ring_.size()) ++count_;
  ++pushed_;
}

uint64_t JointHistory::CopySince(uint64_t& cursor, std::vector<JointSample>& out) const {
  std::lock_guard lock(mutex_);
  const uint64_t waiting = pushed_ - std::min(cursor, pushed_);
  const uint64_t kept = std::min<uint64_t>(waiting, count_);
  for (uint64_t i = kept; i > 0; --i)
    out.push_back(ring_[(next_ + ring_.size() - i) % ring_.size()]);
  cursor = pushed_;
  return waiting - kept;
}

std::optional<JointSample> JointHistory::Latest() const {
  std::lock_guard lock(mutex_);
  if (count_ == 0) return std::nullopt;
  return ring_[(next_ + ring_.size() - 1) % ring_.size()];
}

std::optional<JointSample> JointHistory::Nearest(SteadyTime t) const {
  std::lock_guard lock(mutex_);
  if (count_ == 0) return std::nullopt;
  std::optional<JointSample> best;
  auto best_gap = SteadyTime::duration::max();
  for (size_t i = 0; i < count_; ++i) {
    const JointSample& s = ring_[(next_ + ring_.size() - 1 - i) % ring_.size()];  // newest first
    const auto gap = s.sample_time > t ? s.sample_time - t : t - s.sample_time;
    if (gap < best_gap) {
      best_gap = gap;
      best = s;
    }
  }
  return best;
}

}  // namespace rovdepth::sources
