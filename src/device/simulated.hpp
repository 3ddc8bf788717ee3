// csc-teleop — what every simulated device shares: the time-stepping rule, the held
// command, saturation and the counters.
//
// Time stepping. The physics advance inside `read(now_ns)` in fixed steps of `step_ns`:
//   while (t_plant + step ≤ now + step/2) { advance one step; t_plant += step; }
// with the last written command held over each step (zero-order hold). When `now` moves
// by exactly one period per call (the offline simulator, step = period) exactly one step
// happens per call; a caller that is up to half a step early or late still gets one; a real
// clock that stalls 5 periods gets 5 steps on the next read, like a real plant that kept
// moving. `DeviceState::t_ns` is the plant time the state refers to (within half a step of
// `now`). A clock jump of more than `kMaxStepsPerRead` steps (a debugger pause, a suspended
// process) is not integrated: the plant time resyncs to `now`, the skipped steps are counted
// in `dropped_steps()`, and that read reports `ok = false`.
//
// Commands. `write` saturates each joint at `info().command_limit`; a non-finite value is
// replaced by 0 and counted in `nonfinite_commands()`. `zero_output` holds 0.
//
// Watchdog (`info().command_timeout_ns` > 0): a step that begins that long after the last
// `write` holds 0 instead of the last command — the plant stops being driven by itself, as an
// amplifier whose watchdog expired; counted in `watchdog_expiries()`; the next write re-arms it.
#pragma once

#include <array>
#include <cstdint>

#include "device/device.hpp"

namespace csc::device {

class SimulatedDevice : public Device {
 public:
  static constexpr std::uint64_t kMaxStepsPerRead = 10000;

  const DeviceInfo& info() const noexcept final { return info_; }
  /// Resets the physics to the configured initial state, the held command to 0, the
  /// counters to 0 and the plant time to t0.
  void start(std::int64_t t0_ns) final;
  void read(std::int64_t now_ns, DeviceState& out) noexcept final;
  void write(std::int64_t now_ns, const double* command) noexcept final;
  void zero_output() noexcept final;

  std::int64_t step_ns() const noexcept { return step_ns_; }
  double step_s() const noexcept { return static_cast<double>(step_ns_) * 1e-9; }
  std::int64_t plant_time_ns() const noexcept { return t_plant_ns_; }
  /// Plant time since `start`, s.
  double elapsed_s() const noexcept { return static_cast<double>(t_plant_ns_ - t0_ns_) * 1e-9; }
  std::uint64_t steps_taken() const noexcept { return steps_; }
  std::uint64_t dropped_steps() const noexcept { return dropped_; }
  std::uint64_t writes() const noexcept { return writes_; }
  /// Joint values that were not finite (replaced by 0), since `start`.
  std::uint64_t nonfinite_commands() const noexcept { return nonfinite_; }
  /// Joint values clipped at the command limit, since `start`.
  std::uint64_t saturated_commands() const noexcept { return saturated_; }
  /// The command held now (after saturation), joint `j`.
  double held_command(int j = 0) const noexcept { return held_[static_cast<std::size_t>(j)]; }
  /// Sets the command watchdog (0: none); before `start`.
  void set_command_timeout_ns(std::int64_t timeout_ns) noexcept { info_.command_timeout_ns = timeout_ns; }
  /// Times the watchdog zeroed the output because writes stopped, since `start`.
  std::uint64_t watchdog_expiries() const noexcept { return expiries_; }

 protected:
  /// `step_ns` > 0.
  SimulatedDevice(DeviceInfo info, std::int64_t step_ns);

  /// Back to the initial conditions (not real-time).
  virtual void reset_physics() = 0;
  /// One step of h seconds starting at plant time `t_s` (since start), `command` held.
  virtual void advance(double t_s, double h_s, const std::array<double, kMaxJoints>& command) noexcept = 0;
  /// Fills position/velocity/force/button of `out` (already zeroed, t_ns set).
  virtual void measure(DeviceState& out) const noexcept = 0;

 private:
  DeviceInfo info_;
  std::int64_t step_ns_;
  std::int64_t t0_ns_ = 0;
  std::int64_t t_plant_ns_ = 0;
  std::array<double, kMaxJoints> held_{};
  std::uint64_t steps_ = 0;
  std::uint64_t dropped_ = 0;
  std::uint64_t writes_ = 0;
  std::uint64_t nonfinite_ = 0;
  std::uint64_t saturated_ = 0;
  std::int64_t last_write_ns_ = 0;  // clock time of the last write (start: t0)
  bool expired_ = false;            // the watchdog holds 0 until the next write
  std::uint64_t expiries_ = 0;
};

}  // namespace csc::device
