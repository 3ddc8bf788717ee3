// csc-teleop — the transport's names for the stream sample (seam/sample.hpp): the plain value
// every hand-off buffer carries lives a layer below the transport, so a law can fill one
// without depending on it.
#pragma once

#include <cstddef>
#include <cstdint>
#include <cstdlib>
#include <memory>
#include <new>
#include <type_traits>

#include "seam/sample.hpp"

namespace csc::transport {

using seam::kMaxValues;
using seam::Sample;
using seam::SampleHeader;
using seam::StreamKind;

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
