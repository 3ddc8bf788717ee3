// csc-teleop — a fixed-size histogram of durations for loop and latency statistics.
//
// 50 000 bins (1 µs each by default: up to 50 ms) plus an overflow bin and the exact maximum:
// percentiles without storing samples and without allocating after construction. Values that
// can be long (the age of a delayed sample) take wider bins, so their percentiles stay
// resolved instead of falling into the overflow bin.
#pragma once

#include <sys/mman.h>

#include <algorithm>
#include <array>
#include <cstdint>
#include <memory>
#include <new>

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
      std::copy(o.bins_.get(), o.bins_.get() + kBins + 1, bins_.get());
      bin_ns_ = o.bin_ns_;
      last_ns_ = 0;
      last_bin_ = 0;
      count_ = o.count_;
      sum_ = o.sum_;
      max_ = o.max_;
    }
    return *this;
  }

  /// Adds one value (negative values count as 0). Real-time safe.
  void add(std::int64_t ns) noexcept {
    if (ns < 0) ns = 0;
    // Streams repeat their latency or delay (constant injected delays): skip the division.
    if (ns != last_ns_) {
      last_ns_ = ns;
      const std::size_t b = static_cast<std::size_t>(ns / bin_ns_);
      last_bin_ = b < kBins ? b : kBins;
    }
    ++bins_[last_bin_];
    ++count_;
    sum_ += static_cast<double>(ns);
    if (ns > max_) max_ = ns;
  }
  std::uint64_t count() const noexcept { return count_; }
  std::int64_t max_ns() const noexcept { return max_; }
  double mean_ns() const noexcept { return count_ ? sum_ / static_cast<double>(count_) : 0.0; }
  /// Value below which a fraction `q` of the samples lie (upper edge of the bin), ns.
  std::int64_t quantile_ns(double q) const noexcept {
    if (count_ == 0) return 0;
    const auto target = static_cast<std::uint64_t>(q * static_cast<double>(count_ - 1)) + 1;
    std::uint64_t acc = 0;
    for (std::size_t b = 0; b <= kBins; ++b) {
      acc += bins_[b];
      if (acc >= target) return b == kBins ? max_ : std::min<std::int64_t>(static_cast<std::int64_t>(b + 1) * bin_ns_, max_);
    }
    return max_;
  }
  /// Number of values strictly above `ns`.
  std::uint64_t count_above(std::int64_t ns) const noexcept {
    std::uint64_t acc = 0;
    for (std::size_t b = static_cast<std::size_t>(std::max<std::int64_t>(ns, 0) / bin_ns_) + 1; b <= kBins; ++b) acc += bins_[b];
    return acc;
  }
  /// Width of one bin, ns.
  std::int64_t bin_ns() const noexcept { return bin_ns_; }
  /// Adds every value of `o` (same bin width; not real-time: loops over the bins).
  void merge(const DurationHistogram& o) noexcept {
    for (std::size_t b = 0; b <= kBins; ++b) bins_[b] += o.bins_[b];
    count_ += o.count_;
    sum_ += o.sum_;
    if (o.max_ > max_) max_ = o.max_;
  }
  void reset() noexcept {
    if (count_ == 0) return;  // every bin is still 0 (their sum is count_): leave the pages untouched
    std::fill(bins_.get(), bins_.get() + kBins + 1, 0u);
    count_ = 0;
    sum_ = 0;
    max_ = 0;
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
  std::unique_ptr<std::uint32_t[], Unmap> bins_;
  std::int64_t bin_ns_ = kBinNs;
  std::uint64_t count_ = 0;
  double sum_ = 0;
  std::int64_t max_ = 0;
  std::int64_t last_ns_ = 0;  // the latest value added and its bin
  std::size_t last_bin_ = 0;
};

}  // namespace csc::runtime
