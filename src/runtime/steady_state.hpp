// csc-teleop — the steady state a trial's summary prints: the mean over the last second of
// each node's headline signals, from a recording (csc-launch) or while simulating (csc-sim,
// which need not re-read its recordings, or write any).
#pragma once

#include <cstddef>
#include <map>
#include <string>
#include <vector>

#include "runtime/recording.hpp"

namespace csc::runtime {

/// Signals the summary shows, in its column order; a multi-joint law records <name>_j1, _j2, ….
inline constexpr const char* kHeadlineSignals[] = {"x_op", "F_m", "x_m1", "s_m", "F_r", "x_s1", "s_s", "F_e"};

/// A node's headline columns (table order) and their means over the window.
struct NodeFinals {
  std::vector<std::string> names;
  std::vector<double> means;
  /// Index of `name` in names, -1 if absent.
  int find(const std::string& name) const;
};
/// By node name.
using TrialFinals = std::map<std::string, NodeFinals>;

/// The headline columns among `columns`, in table order (each name, or its _j1, _j2, … columns).
std::vector<std::string> headline_columns(const std::vector<std::string>& columns);

/// The finals of a recording: Recording::final_mean of each headline column.
NodeFinals node_finals(const Recording& r, double window_s);

/// The same while rows are produced: keeps t_s and the headline values of the newest rows in a
/// ring (no allocation per row) and computes the means as from the recording of those rows, bit
/// for bit (window_mean). `max_rows` must cover the rows of one window (the ring only
/// forgets rows older than that).
class FinalsWindow {
 public:
  /// `columns`: the rows' columns (a node's record_columns()); throws std::invalid_argument
  /// when they have no "t_s".
  FinalsWindow(const std::vector<std::string>& columns, double window_s, std::size_t max_rows);
  /// One row of `columns` values.
  void add(const double* row) noexcept;
  NodeFinals finals() const;

 private:
  std::vector<std::string> names_;
  std::vector<std::size_t> index_;  // column of each name in a row
  std::size_t t_index_ = 0;
  double window_s_;
  std::size_t capacity_;
  std::vector<double> ring_;  // capacity_ rows of (t, values…)
  std::size_t rows_ = 0;      // rows added
};

}  // namespace csc::runtime
