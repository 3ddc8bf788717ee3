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

std::int64_t PeriodicSchedule::wait() noexcept {
  sleep_until_ns(deadline_);
  wake_ = monotonic_ns();
  stats_.period_error.add(wake_ - deadline_);
  if (stats_.ticks == 0) stats_.first_wake_ns = wake_;
  stats_.last_wake_ns = wake_;
  ++stats_.ticks;
  return wake_;
}

bool PeriodicSchedule::finish(std::int64_t end_ns) noexcept {
  stats_.compute.add(end_ns - wake_);
  const std::int64_t next = t0_ + static_cast<std::int64_t>(k_ + 1) * period_;
  if (end_ns > next) {
    ++stats_.overruns;
    ++consecutive_;
    if (consecutive_ > stats_.max_consecutive_overruns) stats_.max_consecutive_overruns = consecutive_;
    if (max_consecutive_ > 0 && consecutive_ >= max_consecutive_) {
      tripped_ = true;
      return false;
    }
    if (policy_ == OverrunPolicy::Stop) return false;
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
