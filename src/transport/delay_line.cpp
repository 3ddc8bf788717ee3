#include "transport/delay_line.hpp"

#include <cmath>

namespace csc::transport {

DelayLine::DelayLine(DelayProfile profile, std::size_t capacity)
    : profile_(std::move(profile)),
      rng_(profile_.seed),
      buf_(std::make_unique<Pending[]>(capacity < 2 ? 2 : capacity)),
      cap_(capacity < 2 ? 2 : capacity) {}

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
  last_arrived_ = s;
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
  double T = profile_.base_delay(static_cast<double>(s.arrival_ns - t0_ns_) * 1e-9);
  if (profile_.jitter == DelayProfile::Jitter::Uniform) T += profile_.jitter_s * (2.0 * rng_.uniform() - 1.0);
  if (profile_.jitter == DelayProfile::Jitter::Gaussian) T += profile_.jitter_s * rng_.normal();
  if (!(T > 0.0)) T = 0.0;
  const std::int64_t visible = s.arrival_ns + static_cast<std::int64_t>(std::llround(T * 1e9));

  if (size_ == cap_) {
    ++counters_.overflow;
    return false;
  }
  // Keep the buffer sorted by visible time (stable for ties): arrivals are nearly sorted, so
  // the insertion walks back only as far as jitter reorders them.
  std::size_t i = size_;
  while (i > 0 && at(i - 1).visible_ns > visible) {
    at(i) = at(i - 1);
    --i;
  }
  Pending& p = at(i);
  p.visible_ns = visible;
  p.epoch = epoch_;
  p.sample = s;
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
      current_ = p.sample;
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
    head_ = (head_ + 1) % cap_;
    --size_;
  }
  return changed;
}

}  // namespace csc::transport
