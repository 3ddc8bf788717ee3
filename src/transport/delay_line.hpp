// csc-teleop — the receiver-side delay line of one incoming stream (see delay_profile.hpp
// for the definition it implements). Owned and driven by the control loop thread: push()
// what the backend handed over, update(now) once per tick, read current().
#pragma once

#include <cstdint>
#include <memory>

#include "transport/delay_profile.hpp"
#include "transport/sample.hpp"

namespace csc::transport {

/// Counters of one delay line.
struct DelayLineCounters {
  std::uint64_t arrived = 0;     ///< samples pushed
  std::uint64_t lost = 0;        ///< dropped by the injected Bernoulli loss
  std::uint64_t overtaken = 0;   ///< became visible after a newer sequence: discarded
  std::uint64_t duplicates = 0;  ///< same sender epoch and sequence as the current sample: discarded
  std::uint64_t overflow = 0;    ///< buffer full (delay × rate exceeded the capacity): dropped
  std::uint64_t visible = 0;     ///< samples that became the current value
  std::uint64_t restarts = 0;    ///< sender incarnations seen after the first
};

class DelayLine {
 public:
  /// `capacity`: samples that may be in flight at once (≥ max delay × sample rate + margin).
  DelayLine(DelayProfile profile, std::size_t capacity);

  /// Trial start (time origin of the profile); clears everything.
  void reset(std::int64_t t0_ns) noexcept;
  /// Takes a sample that arrived at `s.arrival_ns`; computes its visible time. False when it
  /// was dropped (injected loss or overflow).
  bool push(const Sample& s) noexcept;
  /// Makes the newest-sequence sample with visible time ≤ now the current one. True when the
  /// current sample changed.
  bool update(std::int64_t now_ns) noexcept;
  /// The sample the law uses, or nullptr while none has become visible.
  const Sample* current() const noexcept { return has_current_ ? &current_ : nullptr; }
  /// Visible time of the current sample (receiver clock), 0 if none.
  std::int64_t current_visible_ns() const noexcept { return current_visible_ns_; }
  /// Arrival time of the newest sample pushed (receiver clock), 0 if none: the peer-loss
  /// watchdog runs on this.
  std::int64_t last_arrival_ns() const noexcept { return last_arrival_ns_; }
  /// Latest sample pushed (arrived), regardless of visibility; nullptr if none.
  const Sample* last_arrived() const noexcept { return arrived_any_ ? &last_arrived_ : nullptr; }
  std::size_t in_flight() const noexcept { return size_; }
  const DelayLineCounters& counters() const noexcept { return counters_; }
  const DelayProfile& profile() const noexcept { return profile_; }

 private:
  /// Ring index of the i-th pending sample (0: the next to become visible).
  std::size_t slot(std::size_t i) const noexcept {
    const std::size_t k = head_ + i;
    return k < cap_ ? k : k - cap_;
  }
  void prefetch_sample(std::size_t slot, bool for_write) const noexcept;
  /// Injected delay of a sample arriving at `arrival_ns`, ns (draws the jitter).
  std::int64_t delay_ns(std::int64_t arrival_ns) noexcept;

  DelayProfile profile_;
  /// A constant delay without jitter, ns, as delay_ns computes it; -1: computed per sample.
  std::int64_t fixed_delay_ns_ = -1;
  DelayRandom rng_;
  // The pending samples, a ring sorted by visible time. Times and epochs sit apart from the
  // samples: update() compares times every tick, a sample is read once, when it becomes
  // visible (a 0.5 s line holds ~500 samples: keeping its times dense keeps them in cache).
  std::size_t cap_;
  std::unique_ptr<std::int64_t[], FreeDeleter<std::int64_t>> visible_ns_;  // slots written before read
  std::unique_ptr<std::uint64_t[], FreeDeleter<std::uint64_t>> epoch_of_;  // the sender epoch of each
  std::unique_ptr<Sample[], FreeDeleter<Sample>> samples_;
  std::size_t head_ = 0, size_ = 0;
  std::int64_t t0_ns_ = 0;
  std::int64_t last_arrival_ns_ = 0;
  bool arrived_any_ = false;
  Sample last_arrived_{};
  // Sender incarnation tracking: a new incarnation id starts a new epoch; (epoch, seq)
  // orders samples, so a restarted sender is accepted from sequence zero again.
  std::uint64_t incarnation_ = 0;
  std::uint64_t epoch_ = 0;
  bool has_current_ = false;
  Sample current_{};
  std::uint64_t current_epoch_ = 0;
  std::int64_t current_visible_ns_ = 0;
  DelayLineCounters counters_;
};

}  // namespace csc::transport
