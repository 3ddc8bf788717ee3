// Test support: how far a trial's recording over DDS is from csc-sim's on the same file.
#pragma once

#include <gtest/gtest.h>

#include <algorithm>
#include <cmath>
#include <cstdio>
#include <string>

#include "runtime/recording.hpp"

namespace csc::test {

/// The largest |dds − sim| of `signal` over [0, duration − 0.1] s (every 5 ms) and the range
/// of csc-sim's signal there.
struct Deviation {
  double worst = 0;
  double range = 0;
};
inline Deviation deviation_from_sim(const std::string& dds_csv, const std::string& sim_csv, double duration_s,
                                    const std::string& signal = "x_s1") {
  const auto dds = runtime::read_recording(dds_csv);
  const auto off = runtime::read_recording(sim_csv);
  double lo = 1e300, hi = -1e300, worst = 0;
  for (double t = 0.0; t <= duration_s - 0.1; t += 0.005) {
    const double v = off.at(signal, t);
    lo = std::min(lo, v), hi = std::max(hi, v);
    worst = std::max(worst, std::abs(dds.at(signal, t) - v));
  }
  return {worst, hi - lo};
}

/// The slave's x_s1 over DDS within `share` of its range (+1e-4) of csc-sim's on the same file
/// (3 %: the runs differ only by when samples become visible, < 1 ms of a period); the range
/// must be non-trivial, or the comparison would be vacuous. Returns the deviation.
inline Deviation expect_slave_follows_sim(const std::string& dds_csv, const std::string& sim_csv, double duration_s,
                                          const char* what, double share = 0.03) {
  const Deviation d = deviation_from_sim(dds_csv, sim_csv, duration_s);
  std::printf("%s: x_s1 largest deviation from csc-sim %.3g (%.2f %% of its range %.3g)\n", what, d.worst,
              100 * d.worst / d.range, d.range);
  EXPECT_GT(d.range, 1e-3) << what;
  EXPECT_LE(d.worst, share * d.range + 1e-4) << what;
  return d;
}

}  // namespace csc::test
