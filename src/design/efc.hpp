// csc-teleop — the baselines the thesis compares its CSC architectures against. Pure
// functions: no I/O, no global state.
//
// 1. Error-force-compensated three-channel scheme ("efc", thesis Sec 6.2, Eq 6.49/6.50,
//    after its refs [53], [38]). Velocities V_m, V_s and the environment force F_e cross the
//    channel; with F_h the operator force (our F_m):
//      u_m = (1 + C6) F_h − C_m V_m − C2 F_e(t − T) − C4 V_s(t − T)
//      u_s = −(1 + C5) F_e − C_s V_s + C1 V_m(t − T)
//    C_m = (2 ξ_m ω_m + ω_m²/s) J_m,           C_s = (2 ξ_s ω_s + ω_s²/s) J_s,
//    C1  = (2 ξ_s ω_s + ω_s²/s + s) J_s,       C4  = −(2 ξ_m ω_m + ω_m²/s + s) J_m,
//    C5 = −1, C2 = 1 + C6 ≠ 0.
//    J_z is the inertia of the plant x2' = a2 x2 + b u in input units: J_z = 1/b_z unless
//    given. Each compensator is p + i/s + d·s acting on a velocity; the design just evaluates
//    these coefficients (the thesis tunes ξ, ω, C6 by a genetic algorithm, Fig 6.11).
//    The pure derivative s of C1/C4 acting on a received velocity would make the delayed loop
//    of neutral type (accelerations of the other side fed back through the delay, with unit
//    loop gain when J = 1/b: roots accumulating on the imaginary axis); it is realised as
//    N s / (s + N) with a configurable N (control/architectures/efc.hpp says how the whole
//    compensator is discretised).
//
// 2. EFC-PD on delayed positions ("efc_pd", thesis Sec 9.4, Eq 9.28/9.29):
//      e_m = y_s(t − T) − y_m,  e_s = y_m(t − T) − y_s,
//      u_m = k_pm e_m + k_dm ė_m,  u_s = k_ps e_s + k_ds ė_s + τ_e,
//    τ_e = F_e (environment force compensation at the slave; the slave plant feels −F_e).
//    The thesis' GA gains are Eq (9.31). The print has no operator force in u_m; as in every
//    architecture here the (virtual) master is driven through its input, so the law adds
//    F_m (control/architectures/efc_pd.hpp).
#pragma once

#include <string>
#include <vector>

#include "design/design_error.hpp"

namespace csc::design {

/// p V + i ∫V + d V' (velocity in, input units out): one compensator of Eq (6.50).
struct VelocityCompensator {
  double p = 0.0;  ///< proportional on velocity (= derivative gain on position)
  double i = 0.0;  ///< on ∫V (= proportional gain on position), the 1/s term
  double d = 0.0;  ///< on V' (acceleration), the s term of C1 and C4
};

struct EfcParams {
  double J_m = 1.0, J_s = 1.0;         ///< inertias in input units (1/b by default)
  double xi_m = 0.0, xi_s = 0.0;       ///< damping ratios
  double omega_m = 0.0, omega_s = 0.0; ///< natural frequencies [rad/s]
  double C6 = 0.0;                     ///< operator-force feedthrough (1 + C6) F_h
  double C2 = 1.0;                     ///< environment-force feedback at the master (1 + C6 for transparency)
};

struct EfcGains {
  VelocityCompensator C_m, C_s, C1, C4;
  double C2 = 1.0, C5 = -1.0, C6 = 0.0;
};

/// Eq (6.50). Throws DesignError for non-finite values, J ≤ 0, ξ < 0, ω < 0 or C2 = 0.
EfcGains efc_gains(const EfcParams& params);

/// Deviations of the parameters from the conditions Eq (6.50) states (C2 = 1 + C6), as
/// sentences for the report (empty when none).
std::vector<std::string> efc_warnings(const EfcParams& params);

struct EfcPdGains {
  double k_pm = 0.0, k_dm = 0.0;  ///< master PD on e_m = y_s(t − T) − y_m
  double k_ps = 0.0, k_ds = 0.0;  ///< slave PD on e_s = y_m(t − T) − y_s
};

/// Checks the gains are finite (throws DesignError otherwise).
void validate_efc_pd(const EfcPdGains& g);

}  // namespace csc::design
