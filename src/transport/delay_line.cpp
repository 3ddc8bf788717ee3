#include "transport/delay_line.hpp"

#include <cmath>

namespace csc::transport {

DelayLine::DelayLine(DelayProfile profile, std::size_t capacity)
    : profile_(std::move(profile)),
      rng_(profile_.seed),
      buf_(uninitialized_array<Pending>(capacity < 2 ? 2 : capacity)),
      cap_(capacity < 2 ? 2 : capacity) {
  if (profile_.base == DelayProfile::Base::Constant && profile_.jitter == DelayProfile::Jitter::None)
    fixed_delay_ns_ = delay_ns(0);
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
  while (i > 0 && at(i - 1).visible_ns > visible) {
    Pending& to = at(i);
    const Pending& from = at(i - 1);
    to.visible_ns = from.visible_ns;
    to.epoch = from.epoch;
    copy_sample_used(to.sample, from.sample);
    --i;
  }
  Pending& p = at(i);
  p.visible_ns = visible;
  p.epoch = epoch_;
  copy_sample_used(p.sample, s);
  // The ring's slots are cold (the line cycles through all of them): fetch the next one early.
  if (size_ + 1 < cap_) __builtin_prefetch(&at(size_ + 1), 1);
  ++size_;
  return true;
}

bool DelayLine::update(std::int64_t now_ns) noexcept {
  bool changed = false;
  while (size_ > 0 && at(0).visible_ns <= now_ns) {
    const Pending& p = at(0);
    const bool newer = !has_current_ || p.epoch > current_epoch_ ||
                       (p.epoch == current_epoch_ && p.sample.h.seq > current_.h.seq);
    if (newer) {
      copy_sample(current_, p.sample);
      current_epoch_ = p.epoch;
      current_visible_ns_ = p.visible_ns;
      has_current_ = true;
      ++counters_.visible;
      changed = true;
    } else if (p.epoch == current_epoch_ && p.sample.h.seq == current_.h.seq) {
      ++counters_.duplicates;
    } else {
      ++counters_.overtaken;
    }
    head_ = head_ + 1 == cap_ ? 0 : head_ + 1;
    --size_;
  }
  if (size_ > 0) __builtin_prefetch(&at(0));  // written a delay ago: likely out of cache
  return changed;
}

}  // namespace csc::transport
