#include "runtime/periodic_loop.hpp"

#include "runtime/clock.hpp"

namespace csc::runtime {

const char* to_string(OverrunPolicy p) noexcept {
  switch (p) {
    case OverrunPolicy::Skip: return "skip";
    case OverrunPolicy::CatchUp: return "catch_up";
    case OverrunPolicy::Stop: return "stop";
  }
  return "?";
}

double LoopStats::rate_hz() const noexcept {
  if (ticks < 2 || last_wake_ns <= first_wake_ns) return 0.0;
  return static_cast<double>(ticks - 1) * 1e9 / static_cast<double>(last_wake_ns - first_wake_ns);
}

PeriodicSchedule::PeriodicSchedule(std::int64_t t0_ns, std::int64_t period_ns, OverrunPolicy policy,
                                   std::uint64_t max_consecutive_overruns) noexcept
    : t0_(t0_ns), period_(period_ns), policy_(policy), deadline_(t0_ns), max_consecutive_(max_consecutive_overruns) {}

void PeriodicSchedule::use_servo_clock(device::Device& d, std::int64_t timeout_ns) noexcept {
  servo_ = &d;
  servo_timeout_ns_ = timeout_ns;
}

std::int64_t PeriodicSchedule::wait() noexcept {
  if (servo_ != nullptr) return wait_servo();
  sleep_until_ns(deadline_);
  wake_ = monotonic_ns();
  stats_.period_error.add(wake_ - deadline_);
  if (stats_.ticks == 0) stats_.first_wake_ns = wake_;
  stats_.last_wake_ns = wake_;
  ++stats_.ticks;
  return wake_;
}

std::int64_t PeriodicSchedule::wait_servo() noexcept {
  device::ServoTick t;
  while (true) {
    const std::int64_t timeout_at = (have_tick_ ? last_tick_.t_ns : t0_) + servo_timeout_ns_;
    servo_result_ = servo_->wait_servo_tick(timeout_at, t);
    wake_ = monotonic_ns();
    if (servo_result_ != device::TickWait::Tick) return wake_;
    if (t.t_ns >= t0_ - period_ / 2) break;  // ticks of the device before the run's start: not ours
    if (wake_ > t0_ + servo_timeout_ns_) {   // a device whose tick times never reach t0
      servo_result_ = device::TickWait::Timeout;
      return wake_;
    }
  }
  // Ticks that came while the loop was busy are gone (the vendor ran them without us).
  if (have_tick_ && t.index > last_tick_.index + 1) stats_.missed_deadlines += t.index - last_tick_.index - 1;
  have_tick_ = true;
  last_tick_ = t;
  deadline_ = t.t_ns;
  stats_.period_error.add(wake_ - deadline_);
  if (stats_.ticks == 0) stats_.first_wake_ns = wake_;
  stats_.last_wake_ns = wake_;
  ++stats_.ticks;
  return wake_;
}

bool PeriodicSchedule::overrun_continues() noexcept {
  ++stats_.overruns;
  ++consecutive_;
  if (consecutive_ > stats_.max_consecutive_overruns) stats_.max_consecutive_overruns = consecutive_;
  if (max_consecutive_ > 0 && consecutive_ >= max_consecutive_) {
    tripped_ = true;
    return false;
  }
  return policy_ != OverrunPolicy::Stop;
}

bool PeriodicSchedule::finish(std::int64_t end_ns) noexcept {
  stats_.compute.add(end_ns - wake_);
  if (servo_ != nullptr) {
    // The device's next tick is expected one period after this one; ending later is an overrun
    // (the ticks it covered are counted as missed by the next wait).
    if (end_ns > deadline_ + period_) {
      if (!overrun_continues()) return false;
    } else {
      consecutive_ = 0;
    }
    ++k_;
    return true;
  }
  const std::int64_t next = t0_ + static_cast<std::int64_t>(k_ + 1) * period_;
  if (end_ns > next) {
    if (!overrun_continues()) return false;
    if (policy_ == OverrunPolicy::Skip) {
      // Next deadline strictly in the future.
      const auto behind = static_cast<std::uint64_t>((end_ns - t0_) / period_);
      stats_.missed_deadlines += behind - k_;  // deadlines k_+1 … behind passed unserved
      k_ = behind + 1;
      deadline_ = t0_ + static_cast<std::int64_t>(k_) * period_;
      return true;
    }
  } else {
    consecutive_ = 0;
  }
  ++k_;
  deadline_ = next;  // CatchUp: a past deadline returns from sleep at once
  return true;
}

}  // namespace csc::runtime
