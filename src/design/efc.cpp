// csc-teleop — compensators of the error-force-compensated scheme (Eq 6.50), EFC-PD gains.
#include "design/efc.hpp"

#include <cmath>
#include <sstream>

namespace csc::design {
namespace {

std::string fmt(double v) {
  std::ostringstream os;
  os.precision(10);
  os << v;
  return os.str();
}

void require(bool ok, const std::string& what) {
  if (!ok) throw DesignError(what);
}

}  // namespace

EfcGains efc_gains(const EfcParams& P) {
  for (double v : {P.J_m, P.J_s, P.xi_m, P.xi_s, P.omega_m, P.omega_s, P.C6, P.C2})
    require(std::isfinite(v), "efc: all parameters must be finite numbers");
  require(P.J_m > 0 && P.J_s > 0, "efc: inertias J_m, J_s must be > 0 (got " + fmt(P.J_m) + ", " + fmt(P.J_s) + ")");
  require(P.xi_m >= 0 && P.xi_s >= 0, "efc: damping ratios must be >= 0");
  require(P.omega_m >= 0 && P.omega_s >= 0, "efc: natural frequencies must be >= 0");
  require(P.C2 != 0.0, "efc: C2 must be non-zero (Eq 6.50: C2 = 1 + C6 ≠ 0)");
  EfcGains g;
  // Eq (6.50)
  g.C_m = {2.0 * P.xi_m * P.omega_m * P.J_m, P.omega_m * P.omega_m * P.J_m, 0.0};
  g.C_s = {2.0 * P.xi_s * P.omega_s * P.J_s, P.omega_s * P.omega_s * P.J_s, 0.0};
  g.C1 = {2.0 * P.xi_s * P.omega_s * P.J_s, P.omega_s * P.omega_s * P.J_s, P.J_s};
  g.C4 = {-2.0 * P.xi_m * P.omega_m * P.J_m, -P.omega_m * P.omega_m * P.J_m, -P.J_m};
  g.C5 = -1.0;
  g.C6 = P.C6;
  g.C2 = P.C2;
  return g;
}

std::vector<std::string> efc_warnings(const EfcParams& P) {
  std::vector<std::string> w;
  if (std::abs(P.C2 - (1.0 + P.C6)) > 1e-12 * (1.0 + std::abs(P.C2)))
    w.push_back("C2 = " + fmt(P.C2) + " differs from 1 + C6 = " + fmt(1.0 + P.C6) + " (the condition of Eq 6.50)");
  return w;
}

void validate_efc_pd(const EfcPdGains& g) {
  for (double v : {g.k_pm, g.k_dm, g.k_ps, g.k_ds}) require(std::isfinite(v), "efc_pd: gains must be finite numbers");
}

}  // namespace csc::design
