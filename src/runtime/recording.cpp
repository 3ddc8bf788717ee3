#include "runtime/recording.hpp"

#include <cmath>
#include <cstdlib>
#include <fstream>
#include <sstream>
#include <stdexcept>

namespace csc::runtime {

int Recording::column(const std::string& name) const {
  for (std::size_t i = 0; i < columns.size(); ++i)
    if (columns[i] == name) return static_cast<int>(i);
  return -1;
}

double Recording::final_mean(const std::string& name, double window_s) const {
  const int c = column(name), t = column("t_s");
  if (c < 0 || t < 0) return std::nan("");
  const auto& tt = data[static_cast<std::size_t>(t)];
  const auto& v = data[static_cast<std::size_t>(c)];
  return window_mean(rows(), [&](std::size_t i) { return tt[i]; }, [&](std::size_t i) { return v[i]; }, window_s);
}

double Recording::at(const std::string& name, double t_s) const {
  const int c = column(name), t = column("t_s");
  if (c < 0 || t < 0 || rows() == 0) return std::nan("");
  const auto& tt = data[static_cast<std::size_t>(t)];
  const auto& v = data[static_cast<std::size_t>(c)];
  if (t_s < tt.front() || t_s > tt.back()) return std::nan("");
  std::size_t lo = 0, hi = tt.size() - 1;
  while (hi - lo > 1) {
    const std::size_t mid = (lo + hi) / 2;
    (tt[mid] <= t_s ? lo : hi) = mid;
  }
  if (tt[hi] == tt[lo]) return v[lo];
  const double w = (t_s - tt[lo]) / (tt[hi] - tt[lo]);
  return v[lo] + w * (v[hi] - v[lo]);
}

Recording read_recording(const std::string& path) {
  std::ifstream in(path);
  if (!in) throw std::runtime_error("cannot open recording " + path);
  Recording r;
  r.path = path;
  std::string line;
  if (!std::getline(in, line)) throw std::runtime_error(path + ": empty recording");
  {
    std::stringstream ss(line);
    std::string col;
    while (std::getline(ss, col, ',')) r.columns.push_back(col);
  }
  r.data.resize(r.columns.size());
  std::size_t lineno = 1;
  while (std::getline(in, line)) {
    ++lineno;
    if (line.empty()) continue;
    // A node killed mid-write leaves its last line without a newline: drop it.
    if (in.eof()) {
      r.truncated_last_line = true;
      break;
    }
    const char* p = line.c_str();
    for (std::size_t c = 0; c < r.columns.size(); ++c) {
      char* end = nullptr;
      const double v = std::strtod(p, &end);
      if (end == p) throw std::runtime_error(path + ":" + std::to_string(lineno) + ": bad value in column " + r.columns[c]);
      r.data[c].push_back(v);
      p = end;
      if (c + 1 < r.columns.size()) {
        if (*p != ',') throw std::runtime_error(path + ":" + std::to_string(lineno) + ": expected " +
                                                std::to_string(r.columns.size()) + " columns");
        ++p;
      }
    }
  }
  return r;
}

}  // namespace csc::runtime
