#include "runtime/shortest_text.hpp"

#include <charconv>
#include <cmath>
#include <cstdint>
#include <cstring>

namespace csc::runtime {

namespace {

/// Writes m · 10^p (m > 0, at most 15 digits, not a multiple of 10) in fixed notation, as
/// std::to_chars does when that is not longer than scientific notation; nullptr when it is.
char* write_fixed(std::uint64_t m, int p, bool negative, char* out) noexcept {
  char digits[16];
  int d = 0;
  for (std::uint64_t r = m; r != 0; r /= 10) digits[15 - d++] = static_cast<char>('0' + r % 10);
  const char* first = digits + 16 - d;
  const int fixed_len = p >= 0 ? d + p : (d + p > 0 ? d + 1 : 2 - p);
  const int e = d - 1 + p;  // decimal exponent of the first digit
  const int sci_len = d + (d > 1 ? 1 : 0) + 2 + (e >= 100 || e <= -100 ? 3 : 2);
  if (fixed_len > sci_len) return nullptr;  // to_chars writes scientific: not this path's job
  if (negative) *out++ = '-';
  if (p >= 0) {
    std::memcpy(out, first, static_cast<std::size_t>(d));
    out += d;
    std::memset(out, '0', static_cast<std::size_t>(p));
    return out + p;
  }
  if (d + p > 0) {
    const auto int_digits = static_cast<std::size_t>(d + p);
    std::memcpy(out, first, int_digits);
    out += int_digits;
    *out++ = '.';
    std::memcpy(out, first + int_digits, static_cast<std::size_t>(-p));
    return out - p;
  }
  *out++ = '0';
  *out++ = '.';
  std::memset(out, '0', static_cast<std::size_t>(-p - d));
  out += -p - d;
  std::memcpy(out, first, static_cast<std::size_t>(d));
  return out + d;
}

}  // namespace

char* write_shortest(double v, char* out) noexcept {
  // Fast path: v is the double nearest to n · 10⁻⁹ for an integer n < 10¹⁵ (division of exact
  // integers is correctly rounded). That decimal then has at most 15 significant digits, and
  // two distinct decimals of ≤ 15 digits never round to the same double (DBL_DIG = 15): it is
  // the unique shortest text that reads back as v, the digits std::to_chars chooses.
  const double a = std::fabs(v);
  if (a >= 1e-9 && a < 1e6) {
    const auto n = static_cast<std::uint64_t>(a * 1e9 + 0.5);
    if (static_cast<double>(n) / 1e9 == a) {
      std::uint64_t m = n;
      int p = -9;
      while (m % 10 == 0) {
        m /= 10;
        ++p;
      }
      if (char* end = write_fixed(m, p, std::signbit(v), out)) return end;
    }
  }
  return std::to_chars(out, out + kMaxDoubleChars, v).ptr;
}

}  // namespace csc::runtime
