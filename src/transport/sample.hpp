// csc-teleop — the fixed-size sample that crosses every hand-off buffer.
//
// A DDS backend turns its wire types (idl/csc_msgs.idl) into this plain struct on its own
// thread; the control loop only ever sees `Sample`s, so it never touches DDS, strings or the
// heap. The in-process backend (csc-sim) carries the very same struct.
#pragma once

#include <cstddef>
#include <cstdint>
#include <cstdlib>
#include <memory>
#include <new>
#include <type_traits>

namespace csc::transport {

/// Largest number of doubles one sample carries (composites per joint plus, for the
/// full-state architectures, the states themselves).
inline constexpr std::size_t kMaxValues = 32;

/// Header every stream sample carries. Times are nanoseconds on the *sender's* clock
/// (CLOCK_MONOTONIC on a real node, the virtual clock in csc-sim).
struct SampleHeader {
  std::uint64_t fingerprint = 0;   ///< trial fingerprint of the sender (control params + gains)
  std::uint64_t incarnation = 0;   ///< random id drawn when the sending process starts
  std::uint64_t seq = 0;           ///< per-writer sequence number, from 0
  std::int64_t stamp_ns = 0;       ///< sender clock when the sample was produced
  std::int64_t echo_stamp_ns = 0;  ///< stamp of the newest sample the sender received back from us (0: none)
  std::int64_t echo_hold_ns = 0;   ///< time that echoed sample spent at the sender before this one left
  std::uint32_t source = 0;        ///< index of the sending node in the trial (see runtime::NodeId)
};

/// One received or to-be-sent stream sample.
struct Sample {
  SampleHeader h;
  std::int64_t arrival_ns = 0;  ///< receiver clock when the backend handed it over (set on receive)
  std::uint16_t n = 0;          ///< number of primary values (composites or forces, one per joint)
  std::uint16_t n_extra = 0;    ///< number of extra values after the primary ones (full states)
  double v[kMaxValues] = {};    ///< primary values then extra values
};

/// Storage for `count` plain items, not initialised: rings of samples are mostly never touched
/// (a simulator builds dozens per run; zeroing megabytes of slots cost more than the run).
/// Every slot is written before it is read. malloc creates such implicit-lifetime objects.
template <class T>
struct FreeDeleter {
  void operator()(T* p) const noexcept { std::free(p); }
};
template <class T>
std::unique_ptr<T[], FreeDeleter<T>> uninitialized_array(std::size_t count) {
  static_assert(std::is_trivially_copyable_v<T> && std::is_trivially_destructible_v<T>, "plain data only");
  void* p = std::malloc(count * sizeof(T));
  if (!p) throw std::bad_alloc();
  return std::unique_ptr<T[], FreeDeleter<T>>(static_cast<T*>(p));
}

/// Values `s` carries: n + n_extra, at most kMaxValues (a malformed count reads no further).
inline std::size_t used_values(const Sample& s) noexcept {
  const std::size_t used = static_cast<std::size_t>(s.n) + s.n_extra;
  return used < kMaxValues ? used : kMaxValues;
}

/// dst = src as far as anyone reads a sample: the header, the counts and the values it carries
/// (a Sample is 328 bytes; a composite uses 8 of its 256 value bytes). Values dst carried
/// beyond src's are zeroed, so the values past the counts of a sample copied only this way
/// from zero-initialised ones stay zero.
/// Copies `count` values. Samples carry a few values: an element loop beats the `rep movs` a
/// compiler emits for a memcpy of unknown length (tens of cycles to start on x86).
inline void copy_values(double* dst, const double* src, std::size_t count) noexcept {
  for (std::size_t i = 0; i < count; ++i) dst[i] = src[i];
}

/// Like copy_sample but leaves dst's values beyond src's counts as they were (and never reads
/// dst, whose cache line may be cold): for ring slots whose values past the counts nobody reads.
inline void copy_sample_used(Sample& dst, const Sample& src) noexcept {
  dst.h = src.h;
  dst.arrival_ns = src.arrival_ns;
  dst.n = src.n;
  dst.n_extra = src.n_extra;
  copy_values(dst.v, src.v, used_values(src));
}

inline void copy_sample(Sample& dst, const Sample& src) noexcept {
  const std::size_t before = used_values(dst), used = used_values(src);
  dst.h = src.h;
  dst.arrival_ns = src.arrival_ns;
  dst.n = src.n;
  dst.n_extra = src.n_extra;
  copy_values(dst.v, src.v, used);
  for (std::size_t i = used; i < before; ++i) dst.v[i] = 0.0;
}

}  // namespace csc::transport
