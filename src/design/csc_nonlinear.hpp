// csc-teleop — gains of the nonlinear composite state convergence (CSC) architecture of
// thesis Ch 7: pendulum plants (Eq 7.1) made linear by feedback linearization (Eq 7.7), then
// composite state convergence on the linearized plants (Theorem 7.2, T = 0; Theorem 7.3,
// T > 0). Pure functions: no I/O, no global state.
//
// Plants, Eq (7.1) — here b is VISCOUS FRICTION, not an input gain as in Ch 6:
//   J_m θ_m'' + b_m θ_m' + m_m g l_m sin θ_m = u_m,   u_m = u'_m + F_m
//   J_s θ_s'' + b_s θ_s' + m_s g l_s sin θ_s = u_s,   u_s = u'_s − F_e
// Feedback linearization, Eq (7.7): u = b x2 + m g l sin x1 + J v gives x1' = x2, x2' = v:
// the linearized plants have UNIT input gain, so r_m = k_f k_e enters the design directly.
// Composites s_m = x_m2 + λ_m x_m1, s_s = x_s2 + λ_s x_s1 (Eq 7.12); virtual inputs
// Eq (7.22)/(7.23) (Eq 7.14 at T = 0):
//   v_m = −λ_m x_m2 + k_m s_m + r_m s_s(t − T) + F_m
//   v_s = −λ_s x_s2 + k_s s_s + r_s s_m(t − T) + G2 F_m(t − T)
// so that (Eq 7.24)  s_m' = k_m s_m + r_m s_s(t − T) + F_m,
//                    s_s' = k_s s_s + r_s s_m(t − T) + G2 F_m(t − T).
// The composite error is s_e = s_s − s_m (Ch 7's sign, opposite to Ch 6's).
//
// The design conditions are NOT copied from the print. They are built numerically from the
// composite loop above (csc_nonlinear_composite_loop): the first-order Taylor model
// x(t − T) ≈ x − T x' (Eq 7.25) gives M s' = N s + b F_m, M = I + T (A_ms + A_sm); in
// slave–error coordinates [s_s, s_e] the error must evolve autonomously (entries (e, s_s) and
// (e, F_m) zero) and the remaining triangular system must have the poles −p (slave
// composite) and −q (error), Eq (7.17)/(7.28). Cleared of det M = 1 − T² r_m r_s:
//   (C1) G2 (1 + T r_m) − T r_s − 1 = 0                                  (= Eq 7.18)
//   (C2) k_s + (1 − T k_m) r_s − k_m + (T k_s − 1) r_m = 0               (= Eq 7.19)
//   (C3) k_s + r_s − T r_s r_m − T r_s k_m + p (1 − T² r_m r_s) = 0      (Eq 7.20 corrected)
//   (C4) k_m − r_s + T r_s k_m − T r_m r_s + q (1 − T² r_m r_s) = 0      (Eq 7.21 corrected)
// MISPRINTS in Theorem 7.3: (a) Eq (7.26) gives s_e the coefficient −(r_m − T r_m k_s); the
// Taylor model gives −(k_m − T r_m r_s). Hence a22 of Eq (7.28) and Eq (7.21) are wrong: the
// error pole is a22/det M with a22 = k_m − r_s + T r_s k_m − T r_m r_s, not
// r_s − T r_s k_m − r_m + T r_m k_s (which at T = 0 reads r_s − r_m = −q instead of Eq 7.11's
// k_m − r_s = −q). (b) Eq (7.20)/(7.21) drop the factor 1/(1 − T² r_s r_m) of Eq (7.28):
// the poles are a11/det M and a22/det M, so −p and −q must be multiplied by det M. With
// both corrections the conditions reduce to Eq (7.8)-(7.11) at T = 0.
//
// Exact elimination (used as the seed of the numeric search and as its cross-check): C4
// gives k_m = (r_s (1 + T r_m + q T² r_m) − q) / (1 + T r_s); C3 then gives k_s; C2 becomes
// a quadratic in r_s that always factors as (1 − T² r_m r_s)·(linear): the singular set
// det M = 0 (where the Taylor model is undefined) is always a root — discarded — and the
// one regular root is
//   r_s = (q − r_m − p (1 + T r_m)) / ((1 + T r_m)(1 + p T) + T r_m (1 + q T)),
// with k_m + r_m = −p (1 + T r_m) and G2 = (1 + T r_s)/(1 + T r_m).
#pragma once

#include <string>
#include <vector>

#include <Eigen/Dense>

#include "design/delay_system.hpp"
#include "design/design_error.hpp"

namespace csc::design {

/// One pendulum / single link of Eq (7.1): J θ'' + b θ' + m g l sin θ = u.
struct PendulumModel {
  double J = 1.0;   ///< inertia about the joint, kg·m² (Eq 7.29: 0.33 m l²)
  double b = 0.0;   ///< viscous friction, N·m·s/rad
  double m = 0.0;   ///< mass, kg
  double l = 0.0;   ///< distance of the centre of mass, m
  double g = 9.81;  ///< gravity, m/s²
  double mgl() const noexcept { return m * g * l; }
};

struct CscNonlinearParams {
  PendulumModel master;   ///< nominal master, Eq (7.1)
  PendulumModel slave;    ///< nominal slave, Eq (7.1)
  double k_e = 0.0;       ///< nominal environment stiffness, N·m/rad (law: compensation; r_m)
  double b_e = 0.0;       ///< nominal environment damping, N·m·s/rad (law only)
  double k_f = 1.0;       ///< force-feedback gain, r_m = k_f k_e
  double lambda_m = 1.0;  ///< master composite constant, 1/s (law only)
  double lambda_s = 1.0;  ///< slave composite constant, 1/s (law only)
  double T = 0.0;         ///< design one-way delay, s (0: Theorem 7.2)
  double p = 1.0;         ///< slave-composite pole s = −p, 1/s
  double q = 1.0;         ///< composite-error pole s = −q, 1/s
};

struct CscNonlinearGains {
  double G2 = 0.0;   ///< operator force into the slave
  double k_m = 0.0;  ///< master composite feedback, 1/s
  double k_s = 0.0;  ///< slave composite feedback, 1/s
  double r_s = 0.0;  ///< master composite into the slave, 1/s
  double r_m = 0.0;  ///< slave composite into the master, = k_f k_e (known, not solved for)
};

struct CscNonlinearDiscarded {
  CscNonlinearGains gains;
  std::string reason;
};

struct CscNonlinearDesign {
  CscNonlinearGains gains;                      ///< the chosen regular root
  std::vector<CscNonlinearGains> regular;       ///< every regular real root found
  std::vector<CscNonlinearDiscarded> discarded; ///< real roots rejected, with the reason
  std::string rule;                             ///< how `gains` was picked
  std::string search;                           ///< the root search that was run
};

/// The composite closed loop of Eq (7.24) in s = [s_m, s_s], built from the law structure:
///   s' = A0 s + A_ms s(t − T_ms) + A_sm s(t − T_sm) + B_now F_m + B_delayed F_m(t − T_ms).
struct CompositeLoop {
  DelaySystem system;  ///< delayed = {A_ms at T_ms, A_sm at T_sm}
  Eigen::Vector2d B_now = Eigen::Vector2d::Zero();
  Eigen::Vector2d B_delayed = Eigen::Vector2d::Zero();
};
CompositeLoop csc_nonlinear_composite_loop(const CscNonlinearGains& g, double T_ms, double T_sm);

/// First-order Taylor model of the composite loop with both delays T, in slave–error
/// coordinates z = [s_s, s_e] (Eq 7.28), cleared of its denominator:
///   det_M z' = A z + b F_m,   det_M = det(I + T (A_ms + A_sm)) = 1 − T² r_m r_s.
/// (A / det_M is the matrix of Eq 7.28 as it should read.)
struct SlaveErrorTaylor {
  Eigen::Matrix2d A = Eigen::Matrix2d::Zero();
  Eigen::Vector2d b = Eigen::Vector2d::Zero();
  double det_M = 1.0;
};
SlaveErrorTaylor csc_nonlinear_slave_error_taylor(const CscNonlinearGains& g, double T);

/// Residuals (C1)-(C4) of the header comment, from csc_nonlinear_slave_error_taylor:
///   [b_e, A_es, A_ss + p det_M, A_ee + q det_M]. r_m is taken from `g`.
Eigen::Vector4d csc_nonlinear_conditions(const CscNonlinearParams& P, const CscNonlinearGains& g);

/// Largest |residual| of csc_nonlinear_conditions relative to 1 + p + q + |r_m| + the gains'
/// magnitudes (1e-15: exact to rounding).
double csc_nonlinear_relative_residual(const CscNonlinearParams& P, const CscNonlinearGains& g);

/// The regular root of the exact elimination in the header comment. Throws DesignError when
/// a denominator vanishes (no regular solution of that form).
CscNonlinearGains csc_nonlinear_closed_form(const CscNonlinearParams& P);

/// Solves Theorem 7.2 (T = 0) / Theorem 7.3 corrected (T > 0): multi-start root search
/// (design::find_real_roots, seeded with the elimination's roots) on csc_nonlinear_conditions;
/// roots on det M = 0 are discarded; every regular root must have Taylor poles {−p, −q}.
/// Throws DesignError for invalid parameters (J ≤ 0, p or q ≤ 0, T < 0, λ ≤ 0, non-finite,
/// 1 + T r_m = 0) or when no regular real root exists.
CscNonlinearDesign design_csc_nonlinear(const CscNonlinearParams& P);

/// Pole p making the steady-state reflected force equal the operator force (F_r/F_m = 1):
/// p = r_m / (1 + T r_m) (the unit-input-gain form of Ch 6's b_m r_m / (1 + T b_m r_m)).
double csc_nonlinear_full_reflection_pole(double r_m, double T);

/// Steady state of the designed loop for constant F_m: s_m = s_s = F_m / (p (1 + T r_m)),
/// x_m1 = s/λ_m, x_s1 = s/λ_s (so x_s1 = (λ_m/λ_s) x_m1), F_r = r_m s_s, hence
/// F_r / F_m = r_m / (p (1 + T r_m)).
double csc_nonlinear_reflected_force_ratio(const CscNonlinearParams& P);

}  // namespace csc::design
