#include "sources/simulated_arm.h"

#include <cassert>
#include <cmath>
#include <numbers>

namespace rovdepth::sources {

geometry::JointVector SimulatedArmPose(const SimulatedArmOptions& options, double time_s) {
  const double phase = 2 * std::numbers::pi * time_s / options.period_s;
  const double blend = 0.5 * (1 - std::cos(phase));
  geometry::JointVector q{};
  for (int i = 0; i < geometry::kArmJointCount; ++i) {
    const double sway =
        options.sway_amplitude_rad[i] * std::sin(options.sway_cycles_per_period * phase + 1.3 * i);
    q[i] = (1 - blend) * (options.retracted_q_rad[i] + sway) + blend * options.approach_q_rad[i];
  }
  return q;
}

geometry::JointVector QuantiseToEncoder(const geometry::JointVector& q_rad, int encoder_bits) {
  const double step = 2 * std::numbers::pi / std::ldexp(1.0, encoder_bits);
  geometry::JointVector quantised{};
  for (int i = 0; i < geometry::kArmJointCount; ++i) {
    quantised[i] = std::round(q_rad[i] / step) * step;
  }
  return quantised;
}

SimulatedArm::SimulatedArm(const SimulatedArmOptions& options, const geometry::ArmParameters& arm)
    : options_(options), epoch_(std::chrono::steady_clock::now()) {
  assert(!options.Check());
  assert(!options.CheckAgainst(arm));
  (void)arm;  // only checked
}

SimulatedArm::~SimulatedArm() { Stop(); }

JointSample SimulatedArm::SampleAt(SteadyTime t) const {
  JointSample sample;
  sample.sample_time = t;
  sample.q_rad = QuantiseToEncoder(
      SimulatedArmPose(options_, std::chrono::duration<double>(t - epoch_).count()),
      options_.encoder_bits);
  return sample;
}

void SimulatedArm::Start() {
  if (thread_.joinable()) return;
  {
    std::lock_guard lock(mutex_);
    stop_requested_ = false;
  }
  board_.Set(HealthState::kOk, "", std::chrono::steady_clock::now());
  thread_ = std::thread([this] { Run(); });
}

void SimulatedArm::Stop() {
  if (!thread_.joinable()) return;
  {
    std::lock_guard lock(mutex_);
    stop_requested_ = true;
  }
  wake_.notify_all();
  thread_.join();
  board_.Set(HealthState::kStopped, "", std::chrono::steady_clock::now());
}

void SimulatedArm::Run() {
  const auto period = std::chrono::duration_cast<SteadyTime::duration>(
      std::chrono::duration<double>(1.0 / options_.rate_hz));
  // Samples sit on the grid epoch + k * period; after a stall the thread skips to the present
  // rather than pushing a burst of stale samples.
  auto ticks = (std::chrono::steady_clock::now() - epoch_) / period + 1;
  std::unique_lock lock(mutex_);
  while (!stop_requested_) {
    const SteadyTime due = epoch_ + ticks * period;
    if (wake_.wait_until(lock, due, [this] { return stop_requested_; })) break;
    JointSample sample = SampleAt(due);
    sample.sequence = next_sequence_++;
    history_.Push(sample);
    ticks = std::max(ticks + 1, (std::chrono::steady_clock::now() - epoch_) / period + 1);
  }
}

}  // namespace rovdepth::sources
