// Wall-clock bounds of tests under a sanitizer. A bound such as "refused within 1 s" says the
// work stops early (at a size check, at a limit), not how fast this machine is; instrumented
// code runs several times slower (ASan + UBSan about 2-4x, more in the design solvers; TSan
// 5-15x), so a test multiplies its bound by time_scale() instead of leaving itself out of the
// sanitizer runs. The normal build's factor is 1: its bounds are unchanged.
#pragma once

#include <chrono>

namespace csc::test {

#if defined(__has_feature)
#if __has_feature(thread_sanitizer)
#define CSC_TEST_UNDER_TSAN 1
#endif
#if __has_feature(address_sanitizer)
#define CSC_TEST_UNDER_ASAN 1
#endif
#endif
#if defined(__SANITIZE_THREAD__)
#define CSC_TEST_UNDER_TSAN 1
#endif
#if defined(__SANITIZE_ADDRESS__)
#define CSC_TEST_UNDER_ASAN 1
#endif

/// Factor for the tests' own wall-clock bounds: 1 in the normal build, larger when instrumented.
constexpr double time_scale() noexcept {
#if defined(CSC_TEST_UNDER_TSAN)
  return 15.0;
#elif defined(CSC_TEST_UNDER_ASAN)
  return 10.0;
#else
  return 1.0;
#endif
}

/// A tool's or a test's time limit, scaled by time_scale().
template <typename Rep, typename Period>
constexpr std::chrono::seconds scaled(std::chrono::duration<Rep, Period> limit) noexcept {
  return std::chrono::ceil<std::chrono::seconds>(std::chrono::duration<double, Period>(limit) * time_scale());
}

}  // namespace csc::test
