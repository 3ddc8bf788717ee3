// csc-teleop — tracking errors and the ITAE criterion of a bilateral run, from its
// recordings (thesis Eq 6.51 and Eq 9.30):
//
//     ITAE = ∫ t (|e_m(t)| + |e_f(t)|) dt,   e_m = x_m1 − x_s1,   e_f = F_m − F_e,
//
// t the trial time of the recordings (t = 0 at the start), over the whole recording. Used by
// csc-compare and reusable by a tuner. Offline code: allocates, throws.
#pragma once

#include <string>
#include <vector>

#include "runtime/recording.hpp"

namespace csc::runtime {

/// Which columns hold the signals (defaults: the recording convention of every architecture:
/// the master records x_m1 and F_m, the slave x_s1 and F_e).
struct ErrorColumns {
  std::string time = "t_s";
  std::string x_master = "x_m1";  ///< in the master's recording
  std::string f_master = "F_m";   ///< operator force, in the master's recording
  std::string x_slave = "x_s1";   ///< in the slave's recording
  std::string f_env = "F_e";      ///< environment force, in the slave's recording
};

/// Position and force errors on the master's sample times (the slave's signals linearly
/// interpolated there when its time column differs; master samples outside the slave's time
/// span are dropped).
struct TrackingErrors {
  std::vector<double> t;    ///< s
  std::vector<double> e_m;  ///< x_m1 − x_s1, rad (or m)
  std::vector<double> e_f;  ///< F_m − F_e, N (or N·m)
};

/// Throws std::runtime_error naming a missing column or a recording without samples.
TrackingErrors tracking_errors(const Recording& master, const Recording& slave, const ErrorColumns& columns = {});

/// ∫ t |e(t)| dt over [t.front(), t.back()] for e linear between the samples: exact for that
/// interpolant (each interval is split where e changes sign and integrated by Simpson's rule,
/// exact for the quadratic t·e). Throws std::invalid_argument when the sizes differ, t
/// decreases or a value is not finite. Fewer than two samples: 0.
double itae_integral(const std::vector<double>& t, const std::vector<double>& e);

/// The two terms of Eq (6.51) and their sum.
struct ItaeParts {
  double position = 0.0;  ///< ∫ t |e_m| dt, rad·s² (or m·s²)
  double force = 0.0;     ///< ∫ t |e_f| dt, N·s²
  double total() const noexcept { return position + force; }
};
ItaeParts itae_parts(const TrackingErrors& errors);

/// Eq (6.51)/(9.30) of a run: itae_parts(tracking_errors(master, slave, columns)).total().
double itae(const Recording& master, const Recording& slave, const ErrorColumns& columns = {});

}  // namespace csc::runtime
