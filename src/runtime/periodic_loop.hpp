// csc-teleop — the fixed-rate schedule of a node's control loop and its timing statistics.
//
// Deadlines are absolute (t0 + k·period) on CLOCK_MONOTONIC with clock_nanosleep
// (TIMER_ABSTIME), so the loop does not drift. A tick that ends after the next deadline is
// an overrun; the policy decides what happens to the ticks it covered.
//
// Paced by a device's servo clock instead (`loop_clock: device`: an OpenHaptics scheduler
// callback, a HIL task's sample clock), each tick starts at the device's tick: the deadline
// of a tick is the device's tick time, the wake latency is measured against it, ticks the
// loop was too busy to take (the device's tick index jumped) are missed deadlines, and no tick
// within the servo timeout stops the loop (servo_lost).
#pragma once

#include <cstdint>

#include "device/device.hpp"
#include "runtime/histogram.hpp"

namespace csc::runtime {

/// What to do with deadlines that passed during an overrun.
enum class OverrunPolicy : std::uint8_t {
  Skip,     ///< drop the missed deadlines; the next tick is the next future deadline
  CatchUp,  ///< run the missed ticks back to back until on schedule again
  Stop,     ///< stop the node (safe state) at the first overrun
};

const char* to_string(OverrunPolicy p) noexcept;

/// Timing statistics of one loop (read off the loop after it stops, or racily for status).
struct LoopStats {
  DurationHistogram period_error;  ///< wake time − deadline, ns
  DurationHistogram compute;       ///< tick duration, ns
  std::uint64_t ticks = 0;
  std::uint64_t overruns = 0;             ///< ticks that ended after the next deadline
  std::uint64_t missed_deadlines = 0;     ///< deadlines skipped (Skip policy)
  std::uint64_t max_consecutive_overruns = 0;
  std::int64_t first_wake_ns = 0, last_wake_ns = 0;
  /// Measured rate over the run, Hz.
  double rate_hz() const noexcept;
};

class PeriodicSchedule {
 public:
  /// `max_consecutive_overruns` > 0: a watchdog — finish() returns false once that many ticks
  /// in a row have overrun, whatever the policy (a loop that cannot keep its rate any more,
  /// like libfranka's communication-constraints stop). 0: no watchdog.
  PeriodicSchedule(std::int64_t t0_ns, std::int64_t period_ns, OverrunPolicy policy,
                   std::uint64_t max_consecutive_overruns = 0) noexcept;

  /// Paces the loop by `d`'s servo loop (Device::wait_servo_tick) from now on: a tick waits for
  /// the device's next tick at or after t0, at most `timeout_ns` past the previous one (the
  /// first: past t0). The policy must be Skip or Stop: missed vendor ticks cannot be replayed.
  void use_servo_clock(device::Device& d, std::int64_t timeout_ns) noexcept;
  /// Sleeps until the next deadline (or the device's next tick) and returns the wake time
  /// (CLOCK_MONOTONIC). Paced by a servo clock, check servo_lost() after it.
  std::int64_t wait() noexcept;
  /// Paced by a servo clock: the last wait() got no tick (Timeout or Fault); the loop must stop.
  bool servo_lost() const noexcept { return servo_result_ != device::TickWait::Tick; }
  /// Why the last wait() got no tick (Tick when it did).
  device::TickWait servo_result() const noexcept { return servo_result_; }
  /// True when the loop is paced by a device's servo clock.
  bool servo_paced() const noexcept { return servo_ != nullptr; }
  /// Accounts the tick that started at the last wake and ended at `end_ns`. Returns false
  /// when the policy says the loop must stop.
  bool finish(std::int64_t end_ns) noexcept;
  /// Deadline of the tick in progress.
  std::int64_t deadline_ns() const noexcept { return deadline_; }
  std::int64_t period_ns() const noexcept { return period_; }
  std::uint64_t consecutive_overruns() const noexcept { return consecutive_; }
  /// True once finish() returned false because of the consecutive-overrun watchdog.
  bool watchdog_tripped() const noexcept { return tripped_; }
  const LoopStats& stats() const noexcept { return stats_; }

 private:
  std::int64_t wait_servo() noexcept;
  /// Counts an overrun; false when the watchdog tripped or the policy is Stop.
  bool overrun_continues() noexcept;

  std::int64_t t0_, period_;
  OverrunPolicy policy_;
  std::uint64_t k_ = 0;  // index of the tick in progress
  std::int64_t deadline_;
  std::int64_t wake_ = 0;
  std::uint64_t consecutive_ = 0;
  std::uint64_t max_consecutive_;
  bool tripped_ = false;
  LoopStats stats_;
  device::Device* servo_ = nullptr;  // the servo clock, or null: the timer
  std::int64_t servo_timeout_ns_ = 0;
  device::TickWait servo_result_ = device::TickWait::Tick;
  bool have_tick_ = false;
  device::ServoTick last_tick_{};
};

}  // namespace csc::runtime
