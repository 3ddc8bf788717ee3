// csc-teleop — gains of the disturbance-observer TS-fuzzy state convergence architecture
// ("sc_fuzzy_ndob"), thesis Ch 4, Sec 4.3: Eq (4.17)–(4.28), Tables 4.1–4.3.
//
// Plants (Eq 4.13, nominal parameters J_n, B_n, m_n, l_n in the design):
//   J θ'' + B θ' + m g l sin θ = u            (master without, slave with the environment)
// Laws (Eq 4.17/4.19) with the PDC implemental gains d_ij (Eq 4.21) and the NDOB estimate δ̂:
//   u_m = J_mn Σ_i h_i(z_m) Σ_j d_mij x_mj + Σ_j r_mj x_sj(t − T) + F_m − J_mn δ̂_m
//   u_s = J_sn Σ_i h_i(z_s) Σ_j d_sij x_sj + Σ_j r_sj x_mj(t − T) + g2 F_m(t − T) − J_sn δ̂_s
//         (+ the nominal environment k_e x_s1 + b_e x_s2, see control/architectures/sc_fuzzy_ndob.hpp)
// With d_ij = c_j + a_ij (a_i1 = m_n g l_n z_i / J_n, a_i2 = B_n / J_n; Eq 4.21) the TS model of
// Eq (4.14)/(4.15) turns into the time-invariant closed loop the design works on, δ_e = δ − δ̂:
//   x_m2' = c_m1 x_m1 + c_m2 x_m2 + (r_m1 x_s1(t−T) + r_m2 x_s2(t−T) + F_m) / J_mn + δ_e,m
//   x_s2' = c_s1 x_s1 + c_s2 x_s2 + (r_s1 x_m1(t−T) + r_s2 x_m2(t−T) + g2 F_m(t−T)) / J_sn + δ_e,s
//
// Design conditions. We DERIVE them numerically rather than copy Eq (4.22)–(4.28): the loop
// above is built as a delay system, the delay replaced by its first-order Taylor model
// x(t − T) ≈ x − T x' (as the thesis does), the result written in the coordinates
// (x_s, e = x_m − x_s) of the method of state convergence, and we require
//   - e not driven by F_m                          (Eq 4.22)
//   - e not driven by x_s (autonomous error)       (Eq 4.23, 4.24)
//   - slave block polynomial s² + p2 s + p1         (Eq 4.25, 4.26)
//   - error block polynomial s² + q2 s + q1         (Eq 4.27, 4.28)
// seven conditions for c_m1, c_m2, c_s1, c_s2, r_s1, r_s2, g2 (R_m = k_f [k_e, b_e] is known).
// The thesis' "p1 = q1 = p2 = q2 = −10" are the poles; in Eq (4.25)–(4.28) p1, p2, q1, q2 are
// the polynomial coefficients (s² + 20 s + 100 → p2 = 20, p1 = 100), which is what we use.
//
// MISPRINT. Cleared of the denominator D = J_mn J_sn − T² r_m2 r_s2, our Eq (4.22)–(4.24) and
// (4.26)–(4.28) are the printed ones, but Eq (4.25) lacks a term: the derived condition is
//   J_mn (r_s1 + J_sn c_s1 − T r_s2 c_m1) − T r_m1 r_s2 + p1 D = 0.
// Both agree at r_s2 = 0 (so the printed gains Eq 4.29 satisfy both). The printed system
// admits a second real root (Eq 4.29's parameters: g2 ≈ −2133, r_s2 ≈ −3582) which is not a
// root of the derived conditions — its Taylor closed loop does not have the desired
// polynomials — and is reported as discarded with that reason. The derived conditions reduce,
// for D ≠ 0, to one equation linear in r_s2, so their regular real root is unique whenever
// that equation's coefficient is not zero.
//
// Pure functions: no I/O, no global state. Throws DesignError.
#pragma once

#include <string>
#include <vector>

#include <Eigen/Dense>

#include "design/delay_system.hpp"
#include "design/design_error.hpp"
#include "model/fuzzy_ts_link.hpp"

namespace csc::design {

struct ScFuzzyNdobParams {
  model::FuzzyLinkParams master;  ///< nominal master link (Table 4.1, nominal column)
  model::FuzzyLinkParams slave;   ///< nominal slave link
  double z_min = 0.827;           ///< scheduling sector (Eq 4.16): z at |x1| = π/3
  double z_max = 1.0;             ///< z at x1 = 0
  double k_e = 0.0;               ///< nominal environment stiffness, N·m/rad
  double b_e = 0.0;               ///< nominal environment damping, N·m·s/rad
  double k_f = 1.0;               ///< force-feedback gain: R_m = [k_f k_e, k_f b_e] (Table 4.2)
  double T = 0.0;                 ///< design (one-way) delay, s
  double p1 = 100.0, p2 = 20.0;   ///< slave polynomial s² + p2 s + p1 (Eq 4.25/4.26)
  double q1 = 100.0, q2 = 20.0;   ///< error polynomial s² + q2 s + q1 (Eq 4.27/4.28)
  bool ndob = true;               ///< NDOB on (Sec 4.4 "switched on"); law only
  double lambda_m = -50.0;        ///< master NDOB constant λ_m < 0, 1/s (law only)
  double lambda_s = -50.0;        ///< slave NDOB constant λ_s < 0, 1/s (law only)
};

struct ScFuzzyNdobGains {
  double c_m1 = 0, c_m2 = 0;  ///< master closed-loop coefficients (1/s², 1/s), Eq (4.21)
  double c_s1 = 0, c_s2 = 0;  ///< slave closed-loop coefficients
  double r_s1 = 0, r_s2 = 0;  ///< R_s: master state into the slave (N·m/rad, N·m·s/rad)
  double g2 = 0;              ///< G_2: operator force into the slave
  double r_m1 = 0, r_m2 = 0;  ///< R_m = k_f [k_e, b_e]: slave state into the master (known)
};

/// PDC implemental gains d[rule][state] (rule 0: z = z_max, rule 1: z = z_min), Eq (4.21)/(4.30).
struct FuzzyImplementalGains {
  double d_m[2][2] = {{0, 0}, {0, 0}};
  double d_s[2][2] = {{0, 0}, {0, 0}};
};

struct ScFuzzyNdobDiscarded {
  ScFuzzyNdobGains gains;
  std::string reason;
};

struct ScFuzzyNdobDesign {
  ScFuzzyNdobGains gains;                       ///< the chosen regular root
  FuzzyImplementalGains implemental;            ///< d = c + a for `gains` (Eq 4.21)
  std::vector<ScFuzzyNdobGains> regular;        ///< every regular real root found
  std::vector<ScFuzzyNdobDiscarded> discarded;  ///< real roots rejected, with the reason
  std::vector<ScFuzzyNdobGains> printed_roots;  ///< real roots of the printed Eq (4.22)–(4.28)
  std::string rule;                             ///< how `gains` was chosen
  std::string search;                           ///< the root search that was run
};

/// Solves the derived conditions (see above) and, for comparison, the printed ones; returns
/// every real root found. Roots are searched by Levenberg–Marquardt (design/root_finder)
/// from seeds that are exact in all unknowns but r_s2 (the conditions are affine in the
/// other six for a fixed r_s2: each seed solves them by least squares on a grid of r_s2)
/// plus seeded random starts. Throws DesignError on invalid parameters (J ≤ 0, T < 0,
/// non-Hurwitz polynomials, λ ≥ 0, z_min ≥ z_max, non-finite values) or when no regular real
/// root exists.
ScFuzzyNdobDesign design_sc_fuzzy_ndob(const ScFuzzyNdobParams& params);

/// d_ij = c_j + a_ij with a_i1 = m_n g l_n z_i / J_n (z_1 = z_max, z_2 = z_min), a_i2 = B_n / J_n
/// (Eq 4.21; the print's "c = d − a"). Reproduces Eq (4.30) with g = 9.81.
FuzzyImplementalGains fuzzy_implemental_gains(const ScFuzzyNdobParams& params, const ScFuzzyNdobGains& g) noexcept;

/// The time-invariant closed loop the design assumes (NDOB error δ_e = 0), x = [x_m1, x_m2,
/// x_s1, x_s2]:  x' = A0 x + A_ms x(t − T_ms) + A_sm x(t − T_sm) + B F_m  (F_m constant).
struct ScFuzzyDesignLoop {
  DelaySystem system;  ///< delayed = {A_ms at T_ms, A_sm at T_sm}
  Eigen::Vector4d B = Eigen::Vector4d::Zero();
};
ScFuzzyDesignLoop sc_fuzzy_design_loop(const ScFuzzyNdobParams& params, const ScFuzzyNdobGains& g, double T_ms,
                                       double T_sm);

/// What the Taylor model of the design loop realises, in the coordinates (x_s, e = x_m − x_s).
struct ScFuzzyTaylorForm {
  double slave_p1 = 0, slave_p2 = 0;  ///< slave block polynomial s² + p2 s + p1
  double error_q1 = 0, error_q2 = 0;  ///< error block polynomial s² + q2 s + q1
  double e_from_xs1 = 0, e_from_xs2 = 0;  ///< coupling x_s → e2' (0 for state convergence)
  double e_from_F = 0;                    ///< F_m → e2' (0: Eq 4.22)
  double D = 0;                           ///< J_mn J_sn − T² r_m2 r_s2
};
/// Throws DesignError when the Taylor model is singular (D ≈ 0).
ScFuzzyTaylorForm sc_fuzzy_taylor_form(const ScFuzzyNdobParams& params, const ScFuzzyNdobGains& g);

/// Residuals of the derived conditions in the order of Eq (4.22)…(4.28), scaled to be
/// dimensionless (F term × J_mn; the others / (1 + |p1| + |p2| + |q1| + |q2|)).
Eigen::VectorXd sc_fuzzy_conditions(const ScFuzzyNdobParams& params, const ScFuzzyNdobGains& g);
/// The printed Eq (4.22)–(4.28) literally (Eq 4.22 / J_sn; the others / (J_mn J_sn (1 + |p|+|q|))).
Eigen::VectorXd sc_fuzzy_printed_conditions(const ScFuzzyNdobParams& params, const ScFuzzyNdobGains& g) noexcept;

/// J_mn J_sn − T² r_m2 r_s2, the denominator of the Taylor model (Eq 4.25–4.28).
double sc_fuzzy_denominator(const ScFuzzyNdobParams& params, const ScFuzzyNdobGains& g) noexcept;

}  // namespace csc::design
