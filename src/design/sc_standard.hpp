// csc-teleop — gains of the standard state convergence (SC) architecture for n-th order
// plants, with and without a constant communication delay (thesis Sec 2.3, Sec 3.1,
// Eq 2.3-2.6). Pure functions: no I/O, no global state.
//
// Plants in phase-variable form (Eq 3.1/3.2), nominal models of the design:
//   master  x_m' = A_m x_m + B_m u_m
//   slave   x_s' = A_s x_s + B_s (u_s − F_e),   F_e = K_e x_s,  K_e = [k_e, b_e, 0, …]
// Laws (Sec 3.1, the laws of Eq 3.12/3.13 without the observer terms):
//   u_m = K_m x_m + R_m x_s(t − T) + F_m
//   u_s = K_s x_s + R_s x_m(t − T) + G_2 F_m(t − T)
// with R_m = k_f [k_e, b_e, 0, …] (known) and K_s = [k*_s1 + k_e, k*_s2 + b_e, …] holding the
// environment terms (Sec 3.1: the slave law counters the environment force). Unknowns:
// G_2, K_m, K_s, R_s — 3n + 1 of them.
//
// Design conditions (Eq 2.3 with the delayed entries of Eq 2.5): the delayed closed loop,
// built numerically from the law structure above, is replaced by its first-order Taylor model
// x(t − T) ≈ x − T x' (F_m constant), and written in slave/error coordinates
// x_e = x_s − x_m (Eq 3.16):
//   [x_s'; x_e'] = [Ã11 Ã12; Ã21 Ã22] [x_s; x_e] + [B̃1; B̃2] F_m
// The error must evolve autonomously, Ã21 = 0 (n conditions: the last row; the other rows
// vanish identically for phase-variable plants) and B̃2 = 0 (1 condition), and
//   det(sI − Ã11) = s^n + p_{n−1} s^{n−1} + … + p_0     (n conditions)
//   det(sI − Ã22) = s^n + q_{n−1} s^{n−1} + … + q_0     (n conditions).
// Our derivation of the inverse in Eq 2.6: S = (I − T² B_s R_s B_m R_m)⁻¹ multiplies the slave
// rows and M = (I − T² B_m R_m B_s R_s)⁻¹ the master rows; the print swaps S and M (only the
// swapped form reproduces Eq 3.24).
//
// Solution: the conditions are affine in every unknown once ρ = r_s,n (the last entry of R_s,
// the only one the products of unknowns go through, since B_z = b_z e_n) is fixed. The search
// scans ρ over a wide two-sided logarithmic grid, solves the affine system at each ρ, finds
// the sign changes of the one remaining condition, and polishes every candidate with Newton /
// Levenberg–Marquardt on all 3n + 1 conditions (design/root_finder); it also continues the
// T = 0 closed form in T and runs seeded random starts. Every distinct real root is listed.
#pragma once

#include <string>
#include <vector>

#include <Eigen/Dense>

#include "design/delay_system.hpp"
#include "design/design_error.hpp"

namespace csc::design {

/// An n-th order plant in phase-variable form (Eq 3.1/3.2):
///   x_i' = x_{i+1} (i < n),   x_n' = a[0] x_1 + a[1] x_2 + … + a[n−1] x_n + b u.
/// Signs as in Eq 6.1 (x2' = a1 x1 + a2 x2 + b u); Eq 3.2 prints the last row as
/// −a_z0 … −a_z(n−1), i.e. a[i] = −a_zi.
struct PhasePlant {
  Eigen::VectorXd a;  ///< last row of A, n entries
  double b = 1.0;     ///< input gain b_z0
  int order() const noexcept { return static_cast<int>(a.size()); }
  Eigen::MatrixXd A() const;  ///< n × n companion matrix
  Eigen::VectorXd B() const;  ///< b e_n
};

struct ScStandardParams {
  PhasePlant master;         ///< nominal master model
  PhasePlant slave;          ///< nominal slave model (same order)
  double k_e = 0.0;          ///< nominal environment stiffness (slave input unit per rad)
  double b_e = 0.0;          ///< nominal environment damping (input unit · s/rad); n ≥ 2
  double k_f = 1.0;          ///< force-feedback gain: R_m = k_f [k_e, b_e, 0, …]
  double T = 0.0;            ///< design (one-way) delay, s, ≥ 0
  Eigen::VectorXd p;         ///< slave polynomial s^n + p[n−1] s^{n−1} + … + p[0] (ascending)
  Eigen::VectorXd q;         ///< error polynomial s^n + q[n−1] s^{n−1} + … + q[0] (ascending)
};

struct ScGains {
  double G2 = 0.0;       ///< operator-force gain into the slave
  Eigen::VectorXd K_m;   ///< master state feedback (1 × n)
  Eigen::VectorXd K_s;   ///< slave state feedback, environment terms included (Sec 3.1)
  Eigen::VectorXd R_s;   ///< master state into the slave
  Eigen::VectorXd R_m;   ///< slave state into the master, k_f [k_e, b_e, 0, …] (known)
};

/// [k_e, b_e, 0, …] (n entries): the nominal environment row K_e (F_e = K_e x_s).
Eigen::VectorXd sc_environment_row(const ScStandardParams& P);
/// R_m = k_f K_e (Sec 3.1).
Eigen::VectorXd sc_force_feedback_row(const ScStandardParams& P);

/// Checks orders, finiteness, b ≠ 0, T ≥ 0, Hurwitz p and q; throws DesignError.
void validate_sc_params(const ScStandardParams& P);

/// The delayed closed loop of the laws above on the nominal plants and environment, state
/// [x_s; x_m] (the thesis' order): x' = A0 x + A_sm x(t − T) + A_ms x(t − T) + B F_m.
/// (design's own construction from the law structure; the runtime check probes the law
/// objects instead, control/architectures/sc_standard.cpp).
struct ScLoop {
  DelaySystem system;
  Eigen::VectorXd B;  ///< F_m input (F_m(t − T) at the slave: constant operator force)
};
ScLoop sc_loop(const ScStandardParams& P, const ScGains& g, double T_ms, double T_sm);

/// Taylor model in slave/error coordinates (Eq 3.16/3.17 without the observer blocks).
struct ScErrorSystem {
  Eigen::MatrixXd A11, A12, A21, A22;  ///< Ã blocks, n × n
  Eigen::VectorXd B1, B2;              ///< B̃ blocks
};
ScErrorSystem sc_error_system(const ScStandardParams& P, const ScGains& g);

/// det(sI − A) = s^n + c[n−1] s^{n−1} + … + c[0]: returns c (ascending), Faddeev–LeVerrier.
Eigen::VectorXd sc_char_poly(const Eigen::MatrixXd& A);

/// The 3n + 1 design conditions at `g` (zero at a solution), in this order: last row of Ã21
/// (n), last entry of B̃2 (1), char(Ã11) − p (n), char(Ã22) − q (n). Each polynomial
/// coefficient residual is divided by max(1, |p_i|) (resp. q_i).
Eigen::VectorXd sc_conditions(const ScStandardParams& P, const ScGains& g);

/// Unknown vector ⟷ gains: θ = [G2, K_m (n), K_s (n), R_s (n)].
Eigen::VectorXd sc_pack(const ScGains& g);
ScGains sc_unpack(const ScStandardParams& P, const Eigen::VectorXd& theta);

/// Closed form at T = 0 (the conditions are then linear, one solution):
///   G2 = b_m/b_s,  a_s − b_s K_e + b_s (K_s + R_s) = −p,  a_m + b_m K_m − b_s R_s = −q,
///   and Ã21 = 0: b_s (K_s − K_e + R_s) − b_m (K_m + R_m) + a_s − a_m = 0.
ScGains sc_standard_no_delay(const ScStandardParams& P);

/// A real root of the conditions that is not a design.
struct ScDiscarded {
  ScGains gains;
  std::string reason;
};

struct ScStandardDesign {
  ScGains gains;                      ///< the chosen regular root
  std::vector<ScGains> regular;       ///< every regular real root found
  std::vector<double> regular_abscissa;  ///< spectral abscissa of each one's true delayed
                                         ///< nominal loop (1/s), same order as `regular`
  std::vector<ScDiscarded> discarded;
  std::string rule;                   ///< how `gains` was picked
  std::string search;                 ///< what search was run
};

/// Solves the 3n + 1 conditions (T = 0: closed form; T > 0: the search described above).
/// Choice among several regular roots: a truly stable one (rightmost root of the nominal
/// delayed loop in the left half-plane) before others, then the smallest Euclidean norm of θ.
/// Throws DesignError on invalid parameters or when no regular real root exists.
ScStandardDesign design_sc_standard(const ScStandardParams& P);

/// det(I − T² B_s R_s B_m R_m) = 1 − T² b_s b_m r_s,n r_m,n: zero on the singular set where
/// the Taylor model of Eq 2.5 is undefined.
double sc_taylor_determinant(const ScStandardParams& P, const ScGains& g);

}  // namespace csc::design
