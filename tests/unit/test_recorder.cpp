// Recordings hold the exact values: the shortest round-trip text (checked against
// std::to_chars and read back with strtod, as read_recording does), the recorder's text
// reuse (unchanged values, repeated values in a row) against formatting every value afresh,
// and a recording read back equal to the pushed rows bit for bit.
#include <gtest/gtest.h>

#include <bit>
#include <charconv>
#include <cmath>
#include <cstdlib>
#include <cstring>
#include <limits>
#include <random>
#include <string>
#include <vector>

#include "runtime/recorder.hpp"
#include "runtime/recording.hpp"
#include "runtime/shortest_text.hpp"
#include "support/reference.hpp"

using namespace csc;

namespace {

std::string shortest(double v) {
  char b[runtime::kMaxDoubleChars];
  return std::string(b, runtime::write_shortest(v, b));
}

std::string to_chars(double v) {
  char b[64];
  return std::string(b, std::to_chars(b, b + sizeof b, v).ptr);
}

double from_bits(std::uint64_t b) { return std::bit_cast<double>(b); }

// Values a recording holds: trial times on a 1 ms grid (computed as the runtime does), round
// numbers, states of every magnitude, specials.
std::vector<double> sample_values(std::size_t n, std::uint64_t seed) {
  std::mt19937_64 g(seed);
  std::vector<double> v;
  for (std::int64_t k = 0; k < 200000; ++k) v.push_back(static_cast<double>(k * 1'000'000) * 1e-9);
  for (std::size_t i = 0; i < n; ++i) {
    v.push_back(from_bits(g()));                                           // any bits
    v.push_back(static_cast<double>(g() % 1'000'000'000'000'000ull) * 1e-9);  // nanosecond grid
    v.push_back(static_cast<double>(g() % 100000) * std::pow(10.0, static_cast<int>(g() % 40) - 20));
    v.push_back(std::ldexp(static_cast<double>(g() >> 11), static_cast<int>(g() % 200) - 150));
  }
  for (double s : {0.0, -0.0, 1.0, -1.0, 0.1, 500.0, 1e-3, 1e-4, 1e5, 1e6, 1e15, 1e16, 123456.789,
                   std::numeric_limits<double>::min(), std::numeric_limits<double>::denorm_min(),
                   std::numeric_limits<double>::max(), std::numeric_limits<double>::lowest(),
                   std::numeric_limits<double>::infinity(), -std::numeric_limits<double>::infinity()})
    v.push_back(s);
  return v;
}

}  // namespace

TEST(ShortestText, WritesWhatToCharsWrites) {
  std::size_t mismatches = 0;
  for (double v : sample_values(200000, 1)) {
    if (shortest(v) != to_chars(v) && mismatches++ < 5) ADD_FAILURE() << to_chars(v) << " written as " << shortest(v);
    if (shortest(-v) != to_chars(-v) && mismatches++ < 5) ADD_FAILURE() << to_chars(-v) << " written as " << shortest(-v);
  }
  EXPECT_EQ(mismatches, 0u);
  EXPECT_EQ(shortest(14.998), "14.998");
  EXPECT_EQ(shortest(1e-4), "1e-04");  // scientific is shorter there, as std::to_chars decides
}

TEST(ShortestText, ReadsBackBitForBit) {
  // strtod is what read_recording parses with; %.9g (the old format) would fail this.
  std::size_t mismatches = 0;
  for (double v : sample_values(100000, 2)) {
    const std::string s = shortest(v);
    const double back = std::strtod(s.c_str(), nullptr);
    // A NaN reads back as a NaN of the same sign (its payload is not text).
    const bool same = std::isnan(v) ? std::isnan(back) && std::signbit(back) == std::signbit(v)
                                    : std::bit_cast<std::uint64_t>(back) == std::bit_cast<std::uint64_t>(v);
    if (!same && mismatches++ < 5)
      ADD_FAILURE() << s << " reads back as " << back;
  }
  EXPECT_EQ(mismatches, 0u);
  char b[32];
  std::snprintf(b, sizeof b, "%.9g", 0.1 + 0.2);
  EXPECT_NE(std::strtod(b, nullptr), 0.1 + 0.2) << "positive control: %.9g loses bits";
  EXPECT_EQ(std::strtod(shortest(0.1 + 0.2).c_str(), nullptr), 0.1 + 0.2);
}

TEST(CsvRowFormatter, ReusedTextEqualsFreshText) {
  // Rows where columns keep their value, repeat an earlier column or change: the formatter's
  // text reuse must give the line a formatter seeing each row first would write.
  const std::size_t cols = 24;
  std::mt19937_64 g(3);
  runtime::CsvRowFormatter reused(cols);
  std::vector<double> row(cols, 0.0);
  std::vector<char> a(reused.max_row_chars()), b(reused.max_row_chars());
  for (int r = 0; r < 20000; ++r) {
    for (std::size_t c = 0; c < cols; ++c) {
      switch (g() % 4) {
        case 0: break;                                                        // unchanged
        case 1: row[c] = row[g() % cols]; break;                              // another column's value
        case 2: row[c] = from_bits(g()); break;                              // anything (NaN, inf, …)
        default: row[c] = static_cast<double>(r) * 1e-3 + static_cast<double>(c); break;
      }
    }
    runtime::CsvRowFormatter fresh(cols);
    const std::string x(a.data(), reused.format(row.data(), a.data()));
    const std::string y(b.data(), fresh.format(row.data(), b.data()));
    ASSERT_EQ(x, y) << "row " << r;
    ASSERT_LE(x.size(), reused.max_row_chars());
  }
}

TEST(Recorder, ReadBackEqualsPushedRowsBitForBit) {
  test::TempDir dir("recorder");
  const std::vector<std::string> cols{"t_s", "a", "b", "c", "same_as_a", "constant"};
  const std::vector<double> values = sample_values(20000, 4);
  std::vector<std::vector<double>> rows;
  {
    // A small ring: push_wait waits for the writer many times.
    runtime::Recorder rec(dir / "r.csv", cols, 16);
    for (std::size_t i = 0; i + 3 < values.size() && rows.size() < 50000; i += 3) {
      std::vector<double> row{static_cast<double>(rows.size()) * 1e-3, values[i], values[i + 1], values[i + 2], values[i], 42.0};
      rec.push_wait(row.data());
      rows.push_back(row);
    }
    rec.close();
    EXPECT_EQ(rec.rows_written(), rows.size());
    EXPECT_EQ(rec.rows_dropped(), 0u);
  }
  const runtime::Recording r = runtime::read_recording(dir / "r.csv");
  ASSERT_EQ(r.columns, cols);
  ASSERT_EQ(r.rows(), rows.size());
  std::size_t mismatches = 0;
  for (std::size_t i = 0; i < rows.size(); ++i)
    for (std::size_t c = 0; c < cols.size(); ++c) {
      const double want = rows[i][c], got = r.data[c][i];
      const bool same = std::isnan(want) ? std::isnan(got) : std::bit_cast<std::uint64_t>(want) == std::bit_cast<std::uint64_t>(got);
      if (!same && mismatches++ < 5) ADD_FAILURE() << "row " << i << " column " << cols[c] << ": " << want << " read as " << got;
    }
  EXPECT_EQ(mismatches, 0u);
}

TEST(Recorder, FullRingDropsAndCountsWithoutBlocking) {
  test::TempDir dir("recorder_drop");
  runtime::Recorder rec(dir / "r.csv", {"t_s"}, 4);
  std::uint64_t refused = 0;
  for (int i = 0; i < 100000; ++i) {
    const double v = i;
    refused += rec.push(&v) ? 0 : 1;
  }
  rec.close();
  EXPECT_EQ(rec.rows_dropped(), refused);
  EXPECT_EQ(rec.rows_written() + rec.rows_dropped(), 100000u);
  EXPECT_EQ(runtime::read_recording(dir / "r.csv").rows(), rec.rows_written());
}

TEST(Recorder, UncreatableFileIsAnError) {
  EXPECT_THROW(runtime::Recorder("/nonexistent-dir/x.csv", {"t_s"}), std::runtime_error);
  EXPECT_THROW(runtime::Recorder("/tmp/x.csv", std::vector<std::string>(runtime::Recorder::kMaxColumns + 1, "c")),
               std::runtime_error);
}
