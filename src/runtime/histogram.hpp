// csc-teleop — a fixed-size histogram of durations for loop and latency statistics.
//
// 50 000 bins (1 µs each by default: up to 50 ms) plus an overflow bin and the exact maximum:
// percentiles without storing samples and without allocating after construction. Values that
// can be long (the age of a delayed sample) take wider bins, so their percentiles stay
// resolved instead of falling into the overflow bin.
//
// One thread adds (the loop); another may read while it does (the status thread's latency
// percentile): every counter is accessed as a relaxed atomic (std::atomic_ref), loaded and
// stored, never read-modify-written (plain moves on x86-64, no lock, no fence), so such a read
// is a defined, possibly slightly stale, snapshot instead of a data race. The storage stays
// plain so that the bins can come from the kernel's zero pages.
#pragma once

#include <sys/mman.h>

#include <algorithm>
#include <array>
#include <atomic>
#include <cstdint>
#include <memory>
#include <new>
#include <type_traits>

namespace csc::runtime {

class DurationHistogram {
 public:
  static constexpr std::int64_t kBinNs = 1000;      ///< default bin width: 1 µs
  static constexpr std::size_t kBins = 50000;       ///< bins below the overflow bin

  /// `bin_ns` ≥ 1: the histogram resolves values up to kBins × bin_ns.
  explicit DurationHistogram(std::int64_t bin_ns = kBinNs) : bins_(zeroed_bins()), bin_ns_(bin_ns < 1 ? 1 : bin_ns) {}
  /// Moves take the bins (a moved-from histogram is only destroyed or assigned to).
  DurationHistogram(DurationHistogram&&) noexcept = default;
  DurationHistogram& operator=(DurationHistogram&&) noexcept = default;
  /// Copies allocate: not for the loop (statistics are copied out after it stops).
  DurationHistogram(const DurationHistogram& o) : DurationHistogram() { *this = o; }
  DurationHistogram& operator=(const DurationHistogram& o) {
    if (this != &o) {
      for (std::size_t b = 0; b <= kBins; ++b) set(bins_[b], get(o.bins_[b]));
      bin_ns_ = o.bin_ns_;
      last_ns_ = 0;
      last_bin_ = 0;
      set(count_, get(o.count_));
      set(sum_, get(o.sum_));
      set(max_, get(o.max_));
    }
    return *this;
  }

  /// Adds one value (negative values count as 0). Real-time safe; one adding thread at a time.
  void add(std::int64_t ns) noexcept {
    if (ns < 0) ns = 0;
    // Streams repeat their latency or delay (constant injected delays): skip the division.
    if (ns != last_ns_) {
      last_ns_ = ns;
      const std::size_t b = static_cast<std::size_t>(ns / bin_ns_);
      last_bin_ = b < kBins ? b : kBins;
    }
    set(bins_[last_bin_], get(bins_[last_bin_]) + 1);
    set(count_, get(count_) + 1);
    set(sum_, get(sum_) + static_cast<double>(ns));
    if (ns > get(max_)) set(max_, ns);
  }
  std::uint64_t count() const noexcept { return get(count_); }
  std::int64_t max_ns() const noexcept { return get(max_); }
  double mean_ns() const noexcept {
    const std::uint64_t n = get(count_);
    return n ? get(sum_) / static_cast<double>(n) : 0.0;
  }
  /// Value below which a fraction `q` of the samples lie (upper edge of the bin), ns.
  std::int64_t quantile_ns(double q) const noexcept {
    const std::uint64_t n = get(count_);
    const std::int64_t max = get(max_);
    if (n == 0) return 0;
    const auto target = static_cast<std::uint64_t>(q * static_cast<double>(n - 1)) + 1;
    std::uint64_t acc = 0;
    for (std::size_t b = 0; b <= kBins; ++b) {
      acc += get(bins_[b]);
      if (acc >= target) return b == kBins ? max : std::min<std::int64_t>(static_cast<std::int64_t>(b + 1) * bin_ns_, max);
    }
    return max;
  }
  /// Number of values strictly above `ns`.
  std::uint64_t count_above(std::int64_t ns) const noexcept {
    std::uint64_t acc = 0;
    for (std::size_t b = static_cast<std::size_t>(std::max<std::int64_t>(ns, 0) / bin_ns_) + 1; b <= kBins; ++b)
      acc += get(bins_[b]);
    return acc;
  }
  /// Width of one bin, ns.
  std::int64_t bin_ns() const noexcept { return bin_ns_; }
  /// Adds every value of `o` (same bin width; not real-time: loops over the bins).
  void merge(const DurationHistogram& o) noexcept {
    for (std::size_t b = 0; b <= kBins; ++b)
      if (const std::uint32_t v = get(o.bins_[b])) set(bins_[b], get(bins_[b]) + v);
    set(count_, get(count_) + get(o.count_));
    set(sum_, get(sum_) + get(o.sum_));
    if (get(o.max_) > get(max_)) set(max_, get(o.max_));
  }
  void reset() noexcept {
    if (get(count_) == 0) return;  // every bin is still 0 (their sum is count_): leave the pages untouched
    for (std::size_t b = 0; b <= kBins; ++b) set(bins_[b], 0u);
    set(count_, 0);
    set(sum_, 0.0);
    set(max_, 0);
  }

 private:
  // The bins come from the kernel's zero pages: only the pages of bins in use are ever touched
  // (a simulation builds dozens of histograms per run; clearing 200 kB each cost more than it).
  static constexpr std::size_t kBytes = (kBins + 1) * sizeof(std::uint32_t);
  struct Unmap {
    void operator()(std::uint32_t* p) const noexcept { munmap(p, kBytes); }
  };
  static std::uint32_t* zeroed_bins() {
    void* p = mmap(nullptr, kBytes, PROT_READ | PROT_WRITE, MAP_PRIVATE | MAP_ANONYMOUS, -1, 0);
    if (p == MAP_FAILED) throw std::bad_alloc();
    return static_cast<std::uint32_t*>(p);
  }
  template <typename T>
  static T get(const T& v) noexcept {
    return std::atomic_ref<const T>(v).load(std::memory_order_relaxed);
  }
  template <typename T>
  static void set(T& v, std::type_identity_t<T> x) noexcept {
    std::atomic_ref<T>(v).store(x, std::memory_order_relaxed);
  }

  std::unique_ptr<std::uint32_t[], Unmap> bins_;
  std::int64_t bin_ns_ = kBinNs;
  alignas(std::atomic_ref<std::uint64_t>::required_alignment) std::uint64_t count_ = 0;
  alignas(std::atomic_ref<double>::required_alignment) double sum_ = 0;
  alignas(std::atomic_ref<std::int64_t>::required_alignment) std::int64_t max_ = 0;
  std::int64_t last_ns_ = 0;  // the latest value added and its bin
  std::size_t last_bin_ = 0;
};

}  // namespace csc::runtime
