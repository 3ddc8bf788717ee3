// csc-teleop — the checks a node applies to every stream sample it receives.
//
// One function, used by NodeRuntime::drain (the real-time loop) and by the received-sample
// fuzz target (fuzz/fuzz_sample_*.cpp), so that the fuzzer exercises the very code a node runs.
#pragma once

#include <cmath>
#include <cstdint>

#include "transport/sample.hpp"

namespace csc::runtime {

/// What the loop does with a received sample.
enum class SampleVerdict : std::uint8_t {
  Accepted,          ///< goes into the input's delay line
  WrongFingerprint,  ///< sent by a node of another trial design (counted, dropped)
  WrongShape,        ///< not `width` primary values, or more values than a Sample holds
  NonFinite,         ///< a NaN or infinity among its values
};

/// True if the first n + n_extra values of `s` are finite (n + n_extra ≤ kMaxValues checked by the caller).
inline bool finite_values(const transport::Sample& s) noexcept {
  for (int i = 0; i < s.n + s.n_extra; ++i)
    if (!std::isfinite(s.v[i])) return false;
  return true;
}

/// Acceptance of a received sample by an input expecting `width` primary values from a trial
/// whose fingerprint is `fingerprint`. Real-time safe (noexcept, no allocation). The shape is
/// checked before the values are read: a sample claiming more values than it holds is never
/// read past its end.
inline SampleVerdict accept_sample(const transport::Sample& s, std::uint64_t fingerprint, int width) noexcept {
  if (s.h.fingerprint != fingerprint) return SampleVerdict::WrongFingerprint;
  if (s.n != width || s.n + s.n_extra > static_cast<int>(transport::kMaxValues)) return SampleVerdict::WrongShape;
  if (!finite_values(s)) return SampleVerdict::NonFinite;
  return SampleVerdict::Accepted;
}

/// a − b for nanosecond times of the wire (a sender's stamps may be anything): wraps
/// instead of overflowing (signed overflow is undefined behaviour), so a hostile or corrupt
/// stamp gives a meaningless latency, never UB. Equal to a − b whenever that fits.
constexpr std::int64_t wrapping_sub_ns(std::int64_t a, std::int64_t b) noexcept {
  return static_cast<std::int64_t>(static_cast<std::uint64_t>(a) - static_cast<std::uint64_t>(b));
}

}  // namespace csc::runtime
