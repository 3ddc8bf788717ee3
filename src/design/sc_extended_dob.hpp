// csc-teleop — gains of the disturbance-observer-based extended state convergence architecture
// for k masters × l slaves of order n (thesis Ch 5, Eq 5.1–5.18; n = 2 in the thesis).
//
// Pure design code: no I/O, no global state; allocates; throws DesignError on bad input.
//
// Plants (Eq 5.1), phase-variable nominal models per node z = m_i, s_j:
//   x' = A_z x + B_z u + d_z,  A_z = companion(a_z), B_z = b_z e_n,
// with the lumped disturbance d_z estimated by one ESO per node (Eq 5.2/5.3, observer gains
// from design/eso_gains.hpp: the eq5.22 case). Laws (Eq 5.4/5.5) on the estimates:
//   u_mk = K_mk x̂_mk − d̂_mk/b_mk + Σ_i R_mki x̂_si(t − T_mki) + F_hk
//   u_sl = K_sl x̂_sl − d̂_sl/b_sl + Σ_i R_sli x̂_mi(t − T_sli) + Σ_i G_sli F_hi(t − T_sli)
// (K_ze = [K_z, −1/b_z]: its last element cancels the estimated disturbance). With exact
// estimates the closed loop is Eq (5.6)/(5.7); the first-order Taylor delays give Eq (5.11):
//   E x' = A0 x + B0 F_h,  x = [x_m1 … x_mk, x_s1 … x_sl] (n(k+l)),
//   E  = [I, T_m∘(B_m R_m); T_s∘(B_s R_s), I]   (Hadamard product with the per-link delays,
//        each delay T_mki / T_sli multiplying the n×n block of its link),
//   A0 = [A_m + B_m K_m, B_m R_m; B_s R_s, A_s + B_s K_s],  B0 = [B_m; B_s G_s].
// With x_e = x_s − A x_m (Eq 5.14, A = [α_li I_n], Eq 5.15) the master-error system is
// Ã, B̃ of Eq (5.16)/(5.17). Design conditions (Eq 5.18), n(k+l) + (n+1)kl of them:
//   Ã21 = 0: only the last row of each n×n block is not identically zero → n·kl conditions;
//   B̃2 = 0: likewise kl conditions;
//   poles, per block (default, as the notes of gains.yaml eq5.21 read the print):
//     |sI − Ã11| = master polynomial (degree nk), |sI − Ã22| = error polynomial (degree nl);
//   or the product |sI − Ã11||sI − Ã22| = master · error polynomial (Eq 5.18 as printed).
// Unknowns: K_m (k×n), K_s (l×n), R_s (l links × k, n each), G_s (l×k). R_m is known
// (force feedback R_mkl = k_fkl [k_el, b_el, 0…], eq5.21: [1 0]).
//
// Everything is computed numerically from E, A0, B0 (E⁻¹ by LU). The printed block formulas of
// Eq (5.13) have the sign misprints of Eq (11.13) in their second block row (see the .cpp).
#pragma once

#include <cstdint>
#include <optional>
#include <string>
#include <vector>

#include <Eigen/Dense>

#include "design/design_error.hpp"
#include "design/sc_standard.hpp"

namespace csc::design {

struct ScExtendedDobParams {
  std::vector<PhasePlant> masters;  ///< k nominal master models (same order n for all nodes)
  std::vector<PhasePlant> slaves;   ///< l nominal slave models
  Eigen::MatrixXd alpha;  ///< l×k authority factors, alpha(j, i) = α_ji (slave j, master i), Eq (5.15)
  /// k×(n l) force feedback: row j, columns n i … n i + n − 1 = R_mji (slave i into master j).
  Eigen::MatrixXd R_m;
  Eigen::MatrixXd T_m;  ///< k×l delays [s], T_m(j, i) = T_mji: slave i → master j
  Eigen::MatrixXd T_s;  ///< l×k delays [s], T_s(j, i) = T_sji: master i → slave j
  /// Master polynomial s^{nk} + c_1 s^{nk−1} + … + c_{nk}: (c_1 … c_{nk}) as printed (descending).
  Eigen::VectorXd master_poly;
  /// Error polynomial s^{nl} + … : nl coefficients, descending (as printed).
  Eigen::VectorXd error_poly;

  int k() const { return static_cast<int>(masters.size()); }
  int l() const { return static_cast<int>(slaves.size()); }
  int n() const { return masters.empty() ? 0 : masters.front().order(); }
};

struct ScExtendedDobGains {
  Eigen::MatrixXd K_m;  ///< k×n, row j = K_mj (state feedback of master j, Eq 5.4)
  Eigen::MatrixXd K_s;  ///< l×n, row j = K_sj
  Eigen::MatrixXd R_s;  ///< l×(n k), row j, columns n i … = R_sji (master i's state into slave j)
  Eigen::MatrixXd G_s;  ///< l×k, G_s(j, i) = G_sji (operator i's force into slave j)
  Eigen::MatrixXd R_m;  ///< k×(n l), known (copied from the parameters)
};

enum class ScxPoleCondition { PerBlock, Product };
enum class ScxDelayModel { Discarded, Taylor };

struct ScExtendedDobOptions {
  ScxPoleCondition condition = ScxPoleCondition::PerBlock;
  ScxDelayModel delays = ScxDelayModel::Discarded;
  /// Total-degree homotopy ("all solutions") for a pole block of m nodes when its Bézout
  /// number Π_{j=1..nm} min(j, m) is at most this (n = 2: m ≤ 3); else the documented search.
  double exhaustive_limit = 1000;
  /// Beyond the exhaustive size: damped Newton starts per block (random, seeded).
  int search_starts = 64;
  std::uint64_t seed = 1;
  std::optional<int> choose_index;                 ///< pick solutions[i] instead of the rule
  std::optional<ScExtendedDobGains> initial_guess;  ///< refine and choose (R_m ignored)
};

struct ScExtendedDobSolution {
  ScExtendedDobGains gains;
  double residual = 0.0;  ///< max scaled residual of the n(k+l) + (n+1)kl conditions
  Eigen::VectorXcd taylor_eigenvalues;  ///< of Ã at the parameters' link delays
  double taylor_abscissa = 0.0;
  bool hurwitz = false;     ///< Taylor-delayed Ã Hurwitz (abscissa < −1e-9)
  double gain_norm = 0.0;   ///< Euclidean norm of (K_m, K_s, R_s, G_s)
};

struct ScExtendedDobDesign {
  std::vector<ScExtendedDobSolution> solutions;  ///< distinct real solutions, in rule order
  std::size_t chosen = 0;
  std::string rule;
  bool complete = false;  ///< every real solution of the design model is listed
  std::string search;     ///< what was run
  std::vector<std::string> warnings;
  const ScExtendedDobSolution& chosen_solution() const { return solutions.at(chosen); }
};

/// Solves the conditions. Structure used: for given K_m, K_s the conditions Ã21 = 0, B̃2 = 0
/// are linear in R_s and G_s (also with Taylor delays) and are solved exactly
/// (delay-free: G_s = B_s⁺ A B_m, B_s R_s = A Ã11 − (A_s + B_s K_s) A); Ã11 depends on K_m
/// only, so the master pole condition is a decentralized pole-placement problem in K_m
/// (characteristic coefficients multi-affine in the k rows of K_m), solved completely by a
/// total-degree homotopy (γ trick) within the exhaustive size; delay-free Ã22 = A_s + B_s K_s
/// − A B_m R_m is the same problem in K_s. With Taylor delays Ã22 also depends on K_m through
/// R_s: the delay-free K_s solutions are continued in the delay scale 0 → 1 and every
/// candidate is polished on the full n(k+l) + (n+1)kl system by the root finder
/// (design/root_finder.hpp). Choice rule: Taylor-delayed Ã Hurwitz at the link delays first,
/// then the smallest gain norm.
ScExtendedDobDesign design_sc_extended_dob(const ScExtendedDobParams& params, const ScExtendedDobOptions& options = {});

/// The loop of Eq (5.11)–(5.17) with the link delays multiplied by delay_scale (0: discarded).
struct ScExtendedDobLoop {
  Eigen::MatrixXd E, A0, B0;  ///< Eq (5.11)
  Eigen::MatrixXd A, B;       ///< Eq (5.12)/(5.13): E⁻¹A0, E⁻¹B0
  Eigen::MatrixXd At, Bt;     ///< Eq (5.16)/(5.17)
};
ScExtendedDobLoop sc_extended_dob_loop(const ScExtendedDobParams& params, const ScExtendedDobGains& gains,
                                       double delay_scale);

/// The n(k+l) + (n+1)kl conditions at the given gains, scaled to order one (Ã21 last rows,
/// B̃2 last rows, then the pole conditions as characteristic coefficients / ρ^j).
Eigen::VectorXd sc_extended_dob_residuals(const ScExtendedDobParams& params, const ScExtendedDobGains& gains,
                                          ScxPoleCondition condition, double delay_scale);

/// Real solutions K (m×n) of |sI − N⁻¹(M0 + B K)| = s^{nm} + target_1 s^{nm−1} + … where B
/// K = blockdiag(b_i e_n K_i) (decentralized pole placement: the characteristic coefficients
/// are multi-affine in the m rows of K). exhaustive: total-degree homotopy with the γ trick
/// (Bézout number Π min(j, m) of paths); complete = every path converged to a regular point or
/// diverged. Else: damped Newton from `starts` seeded random points.
struct PolePlacementResult {
  std::vector<Eigen::MatrixXd> real;  ///< distinct real solutions, by norm
  int paths = 0;
  int finite_endpoints = 0;  ///< distinct regular endpoints, complex included
  int diverged = 0;
  bool complete = false;
};
PolePlacementResult decentralized_pole_placement(const Eigen::MatrixXd& N, const Eigen::MatrixXd& M0,
                                                 const Eigen::VectorXd& b, int n, const Eigen::VectorXd& target,
                                                 bool exhaustive, int starts, std::uint64_t seed);

/// Observer gains of one node (Eq 5.3): ESO on the nominal a, b with error polynomial
/// s^{n+1} + c_1 s^n + … + c_{n+1} (descending, as printed: (s + 30)^3 → 90, 2700, 27000).
Eigen::VectorXd sc_extended_dob_observer_gains(const PhasePlant& nominal, const Eigen::VectorXd& observer_poly);

}  // namespace csc::design
