#pragma once
// A simulated CoMAS arm for the synthetic dive: a thread that samples a scripted, smooth joint
// trajectory at options.rate_hz, quantised like the arm's absolute encoders, into a JointHistory.

#include <condition_variable>
#include <mutex>
#include <string>
#include <thread>

#include "geometry/arm_model.h"
#include "sources/joint_source.h"
#include "sources/synthetic_dive_options.h"

namespace rovdepth::sources {

// The scripted trajectory at `time_s` (unquantised), period options.period_s:
//   blend(t) = (1 - cos(2 pi t / T)) / 2          0 at t = 0 (retracted), 1 at t = T/2 (approach)
//   q(t)     = (1 - blend) * (retracted + sway(t)) + blend * approach
//   sway_i(t) = sway_amplitude_i * sin(2 pi k t / T + 1.3 i),  k = sway_cycles_per_period
// Infinitely differentiable and T-periodic; every q(t) lies between the approach pose and the
// swayed retracted pose, joint by joint, so options.CheckAgainst(limits) bounds the whole path.
geometry::JointVector SimulatedArmPose(const SimulatedArmOptions& options, double time_s);

// Rounds each joint to the nearest multiple of 2 pi / 2^bits, as an absolute encoder reads it.
geometry::JointVector QuantiseToEncoder(const geometry::JointVector& q_rad, int encoder_bits);

class SimulatedArm final : public JointSource {
 public:
  // Preconditions: options.Check() and options.CheckAgainst(arm) passed. Time 0 of the
  // trajectory is the construction; nothing is sampled until Start().
  SimulatedArm(const SimulatedArmOptions& options, const geometry::ArmParameters& arm);
  ~SimulatedArm() override;  // stops the thread
  SimulatedArm(const SimulatedArm&) = delete;
  SimulatedArm& operator=(const SimulatedArm&) = delete;

  std::string name() const override { return "simulated arm"; }
  std::string type() const override { return "simulated"; }
  const JointHistory& history() const override { return history_; }
  SourceHealth health() const override { return board_.Get(); }

  // Starts the sampling thread (no-op if running). Samples carry sample_time = the steady-clock
  // instant they stand for, on the grid epoch + k / rate_hz, and increasing sequence numbers.
  void Start() override;
  // Stops and joins the thread (no-op if stopped); returns within about a millisecond.
  void Stop() override;
  bool running() const { return thread_.joinable(); }

  // The trajectory's time origin (steady clock).
  SteadyTime epoch() const { return epoch_; }
  // The sample the thread would push for instant `t`: QuantiseToEncoder(SimulatedArmPose(...)).
  JointSample SampleAt(SteadyTime t) const;

 private:
  void Run();

  SimulatedArmOptions options_;
  JointHistory history_;
  HealthBoard board_;
  SteadyTime epoch_;
  std::mutex mutex_;
  std::condition_variable wake_;
  bool stop_requested_ = false;
  uint64_t next_sequence_ = 0;  // written only by the sampling thread while it runs
  std::thread thread_;
};

}  // namespace rovdepth::sources
