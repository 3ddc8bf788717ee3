// csc-teleop — doubles as the shortest text that reads back to the same bits.
//
// Recordings are re-read (summaries, csc-compare, tests) and must equal the values in memory
// bit for bit; `%.9g` does not round-trip a double, `%.17g` is long and slow. This writes
// exactly what std::to_chars(first, last, v) writes (shortest round-trip form, fixed or
// scientific, whichever is shorter) with a fast path for values on a nanosecond grid (times,
// delays in ms, round numbers), which std::to_chars formats no faster than any other value.
#pragma once

#include <cstddef>

namespace csc::runtime {

/// Longest text write_shortest produces ("-2.2250738585072014e-308").
inline constexpr std::size_t kMaxDoubleChars = 24;

/// Writes `v` to `out` (room for kMaxDoubleChars) as std::to_chars(out, out + kMaxDoubleChars, v)
/// does, and returns the end. Real-time safe.
char* write_shortest(double v, char* out) noexcept;

}  // namespace csc::runtime
