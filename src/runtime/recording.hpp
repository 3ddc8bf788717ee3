// csc-teleop — reading recordings back (csc-launch's summary table, csc-sim, tests).
#pragma once

#include <cmath>
#include <cstddef>
#include <string>
#include <vector>

namespace csc::runtime {

/// A CSV recording held in memory, column-major.
struct Recording {
  std::string path;
  std::vector<std::string> columns;
  std::vector<std::vector<double>> data;  ///< data[column][row]; "nan" reads as NaN
  bool truncated_last_line = false;       ///< an unterminated last line (killed writer) was dropped

  /// Index of a column, -1 if absent.
  int column(const std::string& name) const;
  std::size_t rows() const { return data.empty() ? 0 : data[0].size(); }
  /// Mean of `name` over the last `window_s` seconds (by column "t_s"), NaN if absent.
  double final_mean(const std::string& name, double window_s) const;
  /// Linear interpolation of `name` at time t (by "t_s"), NaN outside the recording.
  double at(const std::string& name, double t_s) const;
};

/// Mean of the finite values v(i) of the rows whose time t(i) ≥ t(last) − window_s, walking back
/// from the last of `rows` rows; NaN if none. The one definition of a recording's final mean
/// (Recording::final_mean, and FinalsWindow while a simulation runs: same values, same sum).
template <class Time, class Value>
double window_mean(std::size_t rows, Time&& t, Value&& v, double window_s) {
  if (rows == 0) return std::nan("");
  const double t_end = t(rows - 1);
  double sum = 0;
  std::size_t n = 0;
  for (std::size_t i = rows; i-- > 0 && t(i) >= t_end - window_s;) {
    if (std::isfinite(v(i))) {
      sum += v(i);
      ++n;
    }
  }
  return n ? sum / static_cast<double>(n) : std::nan("");
}

/// Reads a recording; throws std::runtime_error naming the file and line on malformed input.
Recording read_recording(const std::string& path);

}  // namespace csc::runtime
