#include "transport/delay_line.hpp"

#include <cmath>

namespace csc::transport {

DelayLine::DelayLine(DelayProfile profile, std::size_t capacity)
    : profile_(std::move(profile)),
      rng_(profile_.seed),
      cap_(capacity < 2 ? 2 : capacity),
      visible_ns_(uninitialized_array<std::int64_t>(cap_)),
      epoch_of_(uninitialized_array<std::uint64_t>(cap_)),
      samples_(uninitialized_array<Sample>(cap_)) {
  if (profile_.base == DelayProfile::Base::Constant && profile_.jitter == DelayProfile::Jitter::None)
    fixed_delay_ns_ = delay_ns(0);
}

void DelayLine::prefetch_sample(std::size_t k, bool for_write) const noexcept {
  // A sample's header, counts and first values span its first two cache lines.
  const char* c = reinterpret_cast<const char*>(&samples_[k]);
  if (for_write) {
    __builtin_prefetch(c, 1);
    __builtin_prefetch(c + 64, 1);
  } else {
    __builtin_prefetch(c, 0);
    __builtin_prefetch(c + 64, 0);
  }
}

std::int64_t DelayLine::delay_ns(std::int64_t arrival_ns) noexcept {
  if (fixed_delay_ns_ >= 0) return fixed_delay_ns_;
  double T = profile_.base_delay(static_cast<double>(arrival_ns - t0_ns_) * 1e-9);
  if (profile_.jitter == DelayProfile::Jitter::Uniform) T += profile_.jitter_s * (2.0 * rng_.uniform() - 1.0);
  if (profile_.jitter == DelayProfile::Jitter::Gaussian) T += profile_.jitter_s * rng_.normal();
  if (!(T > 0.0)) T = 0.0;
  return static_cast<std::int64_t>(std::llround(T * 1e9));
}

void DelayLine::reset(std::int64_t t0_ns) noexcept {
  t0_ns_ = t0_ns;
  head_ = size_ = 0;
  last_arrival_ns_ = 0;
  arrived_any_ = false;
  incarnation_ = 0;
  epoch_ = 0;
  has_current_ = false;
  current_visible_ns_ = 0;
  counters_ = {};
  rng_ = DelayRandom(profile_.seed);
}

bool DelayLine::push(const Sample& s) noexcept {
  ++counters_.arrived;
  last_arrival_ns_ = s.arrival_ns;
  copy_sample(last_arrived_, s);
  if (!arrived_any_) {
    incarnation_ = s.h.incarnation;
  } else if (s.h.incarnation != incarnation_) {
    incarnation_ = s.h.incarnation;
    ++epoch_;
    ++counters_.restarts;
  }
  arrived_any_ = true;

  // Random draws happen in arrival order, so a seeded run is reproducible.
  if (profile_.loss_probability > 0.0 && rng_.uniform() < profile_.loss_probability) {
    ++counters_.lost;
    return false;
  }
  const std::int64_t visible = s.arrival_ns + delay_ns(s.arrival_ns);

  if (size_ == cap_) {
    ++counters_.overflow;
    return false;
  }
  // Keep the buffer sorted by visible time (stable for ties): arrivals are nearly sorted, so
  // the insertion walks back only as far as jitter reorders them.
  std::size_t i = size_;
  for (; i > 0 && visible_ns_[slot(i - 1)] > visible; --i) {
    const std::size_t to = slot(i), from = slot(i - 1);
    visible_ns_[to] = visible_ns_[from];
    epoch_of_[to] = epoch_of_[from];
    copy_sample_used(samples_[to], samples_[from]);
  }
  const std::size_t k = slot(i);
  visible_ns_[k] = visible;
  epoch_of_[k] = epoch_;
  copy_sample_used(samples_[k], s);
  // The ring's slots are cold (the line cycles through all of them): fetch the next one early.
  if (size_ + 1 < cap_) prefetch_sample(slot(size_ + 1), true);
  ++size_;
  return true;
}

bool DelayLine::update(std::int64_t now_ns) noexcept {
  bool changed = false;
  while (size_ > 0 && visible_ns_[head_] <= now_ns) {
    const Sample& p = samples_[head_];
    const std::uint64_t epoch = epoch_of_[head_];
    const bool newer = !has_current_ || epoch > current_epoch_ || (epoch == current_epoch_ && p.h.seq > current_.h.seq);
    if (newer) {
      copy_sample(current_, p);
      current_epoch_ = epoch;
      current_visible_ns_ = visible_ns_[head_];
      has_current_ = true;
      ++counters_.visible;
      changed = true;
    } else if (epoch == current_epoch_ && p.h.seq == current_.h.seq) {
      ++counters_.duplicates;
    } else {
      ++counters_.overtaken;
    }
    head_ = head_ + 1 == cap_ ? 0 : head_ + 1;
    --size_;
  }
  if (size_ > 0) prefetch_sample(head_, false);  // written a delay ago: likely out of cache
  return changed;
}

}  // namespace csc::transport
