// csc-teleop — gains of the generalized composite state convergence (CSC) architecture for
// k masters × l slaves (thesis Ch 11), and its Lyapunov stability test (Appendix B).
//
// Pure design code: no I/O, no global state; allocates; throws DesignError on bad input.
//
// Plants (Eq 11.2), per node i:  x1' = x2,  x2' = a1 x1 + a2 x2 + b u;  composites (Eq 11.3)
// s = x2 + λ x1. Laws (Eq 11.4/11.5):
//   u_m^j = (−a1 x1 − (a2 + λ) x2 + k_m^j s_m^j)/b_m^j + Σ_i r_mj^i s_s^i(t − T_mj^i) + F_m^j
//   u_s^j = (−a1 x1 − (a2 + λ) x2 + k_s^j s_s^j)/b_s^j + Σ_i r_sj^i s_m^i(t − T_sj^i)
//           + Σ_i G_sj^i F_m^i(t − T_sj^i)
// with r_mj^i = k_fj^i k_e^i known. Closed composite loop (Eq 11.6/11.7), first-order Taylor
// delays (Eq 11.8) give E s' = A0 s + B0 F_m (Eq 11.12) with
//   E = [I, T_m∘(B_m R_m); T_s∘(B_s R_s), I],  A0 = [K_m, B_m R_m; B_s R_s, K_s],
//   B0 = [B_m; B_s G_s],
// and, with s_e = s_s − A s_m (Eq 11.14), the composite master-error system Ã, B̃
// (Eq 11.16/11.17). Design conditions (k + l + 2kl): Ã21 = 0, B̃2 = 0 (Eq 11.18) and the
// pole conditions (Eq 11.19): per block eig(Ã11) = −p, eig(Ã22) = −q (default) or the
// product |sI − Ã11||sI − Ã22| = |sI + P||sI + Q| (option).
//
// Everything is computed numerically from these matrices (E⁻¹ by LU, not the printed block
// formulas of Eq 11.13, whose second block row has sign misprints — see the .cpp).
//
// Sign convention: poles are given as positive numbers p, q meaning s = −p, s = −q (as in
// csc_bilateral and tests/reference/gains.yaml).
#pragma once

#include <cstdint>
#include <optional>
#include <string>
#include <vector>

#include <Eigen/Dense>

#include "design/design_error.hpp"
#include "design/lmi.hpp"
#include "model/joint_model.hpp"

namespace csc::design {

struct CscMultilateralParams {
  std::vector<model::JointModel> masters;  ///< k nominal master joints, Eq (11.2)
  std::vector<model::JointModel> slaves;   ///< l nominal slave joints, Eq (11.2)
  Eigen::VectorXd lambda_m;  ///< k composite constants λ_m^j [1/s] (laws, steady state only)
  Eigen::VectorXd lambda_s;  ///< l composite constants λ_s^j [1/s]
  Eigen::MatrixXd alpha;     ///< l×k authority matrix A, alpha(j, i) = α_sj^i (Eq 11.15)
  Eigen::VectorXd k_e;       ///< l environment stiffnesses k_e^j [N·m/rad]
  Eigen::MatrixXd k_f;       ///< k×l force-feedback gains, k_f(j, i) = k_fj^i (slave i → master j)
  Eigen::MatrixXd T_m;       ///< k×l delays [s], T_m(j, i) = T_mj^i: slave i → master j
  Eigen::MatrixXd T_s;       ///< l×k delays [s], T_s(j, i) = T_sj^i: master i → slave j
  Eigen::VectorXd p;         ///< k composite-master poles, s = −p_i, p_i > 0 [1/s]
  Eigen::VectorXd q;         ///< l composite-error poles, s = −q_j, q_j > 0 [1/s]

  int k() const { return static_cast<int>(masters.size()); }
  int l() const { return static_cast<int>(slaves.size()); }
};

struct CscMultilateralGains {
  Eigen::VectorXd k_m;  ///< k master composite feedbacks [1/s]
  Eigen::VectorXd k_s;  ///< l slave composite feedbacks [1/s]
  Eigen::MatrixXd r_s;  ///< l×k, r_s(j, i) = r_sj^i: master i's composite into slave j
  Eigen::MatrixXd G_s;  ///< l×k, G_s(j, i) = G_sj^i: operator i's force into slave j
  Eigen::MatrixXd r_m;  ///< k×l, r_m(j, i) = k_fj^i k_e^i (known, not solved for)
};

enum class PoleCondition {
  PerBlock,  ///< eig(Ã11) = −p and eig(Ã22) = −q (default)
  Product,   ///< |sI − Ã11||sI − Ã22| = |sI + P||sI + Q| (Eq 11.19 as printed)
};

enum class DelayModel {
  Discarded,  ///< design with T = 0, as the thesis does for Eq (11.20)/(11.21)
  Taylor,     ///< design with the per-link first-order Taylor delays of Eq (11.12)–(11.17)
};

struct CscMultilateralOptions {
  PoleCondition condition = PoleCondition::PerBlock;
  DelayModel delays = DelayModel::Discarded;
  /// Exhaustive search ("all real solutions", certified by homotopy continuation) when the
  /// number of pole assignments N = k!·l! (per block) or the number of ordered root
  /// distributions (k+l)! (product) is at most this; otherwise the documented search below.
  double exhaustive_limit = 1000;
  /// Beyond the exhaustive size: Newton starts per additive inverse eigenvalue problem
  /// (first-order seeds x = −σ(p) − diag V for the identity and random permutations σ).
  int search_starts = 48;
  /// Taylor design: delay-free solutions continued to the delayed conditions (smallest gain
  /// norm first; negative: all).
  int max_continued = 32;
  /// Taylor design: further random multi-starts of the root finder on the full system.
  int random_starts = 0;
  std::uint64_t seed = 1;  ///< all random choices are reproducible
  /// Pick solutions[choose_index] instead of the rule (out of range: DesignError).
  std::optional<int> choose_index;
  /// Refine this initial guess on the full system and choose the root it converges to
  /// (added to the solutions if new). r_m is ignored (recomputed). DesignError if it fails.
  std::optional<CscMultilateralGains> initial_guess;
  /// Lyapunov LMI (Eq B.1) for every solution when there are at most this many; the chosen
  /// solution always gets one.
  int lmi_all_max = 16;
  /// Rightmost roots of the true delayed composite loop for the chosen solution.
  bool true_delay_roots = true;
  LmiOptions lmi;
};

/// Stability of one gain set on the Taylor-delayed composite master-error system Ã of
/// Eq (11.17) evaluated at the parameters' link delays (what Appendix B does).
struct CscMultilateralStability {
  Eigen::MatrixXd At;                 ///< Ã (k+l)×(k+l), Eq (11.17)
  Eigen::VectorXcd eigenvalues;       ///< of Ã
  double spectral_abscissa = 0.0;     ///< max Re eig Ã
  bool hurwitz = false;               ///< spectral abscissa < −1e-9
  std::optional<LmiResult> lmi;       ///< Eq (B.1): P > 0, ÃᵀP + PÃ < 0 (when computed)
  std::string reason;                 ///< one line: the verdict and why
};

struct CscMultilateralSolution {
  CscMultilateralGains gains;
  double residual = 0.0;  ///< max scaled residual of the k + l + 2kl design conditions
  Eigen::VectorXd poles_m;  ///< the k poles (positive) assigned to Ã11 in the design model
  Eigen::VectorXd poles_s;  ///< the l poles assigned to Ã22
  double gain_norm = 0.0;   ///< Euclidean norm of (k_m, k_s, r_s, G_s)
  CscMultilateralStability stability;  ///< at the parameters' delays
};

struct CscMultilateralDesign {
  std::vector<CscMultilateralSolution> solutions;  ///< distinct real solutions, rule order
  std::size_t chosen = 0;                           ///< index into solutions
  std::string rule;                                 ///< how `chosen` was picked
  bool complete = false;  ///< true: every real solution of the design model is listed
  std::string search;     ///< the search that was run, and whether it is exhaustive
  std::vector<std::string> warnings;  ///< e.g. an authority row not summing to one
  /// True delayed composite loop (per-link delays, Eq 11.6/11.7) of the chosen solution:
  /// its rightmost characteristic roots (empty when not computed).
  std::vector<std::complex<double>> true_delay_roots;
  double true_delay_abscissa = 0.0;

  const CscMultilateralSolution& chosen_solution() const { return solutions.at(chosen); }
};

/// Solves the k + l + 2kl conditions. Structure used (delays discarded): B̃2 = 0 gives
/// G_s = B_s⁻¹ A B_m; Ã21 = 0 gives R_s = B_s⁻¹ (A K_m − K_s A + A B_m R_m A); the pole
/// conditions become two additive inverse eigenvalue problems eig(K_m + B_m R_m A) = −p,
/// eig(K_s − A B_m R_m) = −q, each solved completely by homotopy continuation (k! resp. l!
/// paths) within the exhaustive size, else by the documented Newton search. With Taylor
/// delays the delay-free solutions (at most max_continued, smallest gain norm first) are
/// continued in the delay scale 0 → 1 on the reduced system (K_m, K_s; R_s and G_s solved
/// exactly from Ã21 = 0, B̃2 = 0, which stay linear in them with delays), then the full
/// k + l + 2kl system is solved by the multi-start root finder seeded by the continued
/// solutions and by the delay-free ones whose continuation was lost. Choice rule: Taylor-delayed Ã Hurwitz (and LMI
/// feasible when computed) first, then the smallest gain norm. Throws DesignError on bad
/// parameters or when no real solution is found.
CscMultilateralDesign design_csc_multilateral(const CscMultilateralParams& params,
                                              const CscMultilateralOptions& options = {});

/// r_m(j, i) = k_f(j, i) k_e(i).
Eigen::MatrixXd csc_multilateral_r_m(const CscMultilateralParams& params);

/// The functions below take gains as returned by the design or given by a caller: sizes are
/// checked (DesignError), an empty r_m is filled in as k_f k_e.
///
/// The composite loop of Eq (11.12)–(11.17) with the link delays multiplied by delay_scale
/// (0: delays discarded). Throws DesignError when E is singular.
struct CscMultilateralLoop {
  Eigen::MatrixXd E, A0, B0;  ///< Eq (11.12)
  Eigen::MatrixXd A, B;       ///< Eq (11.13): E⁻¹A0, E⁻¹B0
  Eigen::MatrixXd At, Bt;     ///< Eq (11.16)/(11.17) after s_e = s_s − A s_m
};
CscMultilateralLoop csc_multilateral_loop(const CscMultilateralParams& params,
                                          const CscMultilateralGains& gains, double delay_scale);

/// The k + l + 2kl design conditions (Eq 11.18/11.19) at the given gains, scaled to be of
/// order one: Ã21 entries / ρ, B̃2 entries / max|b|, characteristic-polynomial coefficient
/// of s^(n−j) / ρ^j, with ρ = max(1, max p, max q). Order: Ã21 (row-major), B̃2 (row-major),
/// then the k + l pole conditions (per block: Ã11 then Ã22; product: k+l coefficients).
Eigen::VectorXd csc_multilateral_residuals(const CscMultilateralParams& params,
                                           const CscMultilateralGains& gains,
                                           PoleCondition condition, double delay_scale);

/// Stability of the Taylor-delayed Ã at the parameters' delays; with_lmi: also Eq (B.1).
CscMultilateralStability csc_multilateral_stability(const CscMultilateralParams& params,
                                                    const CscMultilateralGains& gains,
                                                    bool with_lmi, const LmiOptions& lmi = {});

/// Steady state of the composite loop for constant operator forces F_m (k), from Ã, B̃:
/// s_m, s_s (= A s_m when the design holds), positions x_m1 = s_m/λ_m, x_s1 = s_s/λ_s,
/// F_e = k_e x_s1 and the reflected force F_r^j = Σ_i r_mj^i s_s^i at each master.
struct CscMultilateralSteadyState {
  Eigen::VectorXd s_m, s_s, x_m1, x_s1, F_e, F_r;
};
CscMultilateralSteadyState csc_multilateral_steady_state(const CscMultilateralParams& params,
                                                         const CscMultilateralGains& gains,
                                                         const Eigen::VectorXd& F_m);

/// Additive inverse eigenvalue problem: every real x with eig(diag(x) + V) = `eigenvalues`
/// (real targets, any multiplicity) that the search finds. exhaustive: total homotopy from
/// diag(x) with random complex distinct eigenvalues (n! paths, exactly the generic number of
/// complex solutions, Friedland 1977); complete = all n! paths ended at distinct regular
/// points. Otherwise damped Newton from the first-order seeds x = σ(eig) − diag V (identity
/// then `starts` − 1 random permutations σ). Residual: scaled characteristic-polynomial
/// coefficients, every returned x below 1e-11.
struct AiepResult {
  std::vector<Eigen::VectorXd> real;  ///< distinct real solutions, by norm
  int paths = 0;                      ///< homotopy paths (or Newton starts) run
  int finite_endpoints = 0;           ///< distinct regular endpoints (complex included)
  bool complete = false;
};
AiepResult additive_inverse_eigenvalues(const Eigen::MatrixXd& V, const Eigen::VectorXd& eigenvalues,
                                        bool exhaustive, int starts, std::uint64_t seed);

}  // namespace csc::design
