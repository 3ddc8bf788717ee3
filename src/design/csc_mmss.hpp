// csc-teleop — gains of the multi-master / single-slave (MM/SS) composite state convergence
// architecture of thesis Ch 10: k masters, one slave, 2k + 1 gains (k_s^1, r_s1^j, g_s1^j).
//
// Pure design code: no I/O, no global state; allocates; throws DesignError on bad input.
//
// Plants (Eq 10.1), composites (Eq 10.2) s_m^j = x_m2^j + λ_mj x_m1^j, s_s = x_s2 + λ_s x_s1.
// Laws (Eq 10.3, read as the closed loop Eq 10.4 says):
//   u_m^j = (−a_m1^j x_m1^j − (a_m2^j + λ_mj) x_m2^j)/b_m^j − g_mj r_mj s_s(t − T_mj) + F_m^j
//   u_s   = (−a_s1 x_s1 − (a_s2 + λ_s) x_s2 + k_s s_s)/b_s + Σ_j r_sj s_m^j(t − T_sj)
//           + Σ_j g_sj F_m^j(t − T_sj)
// (the printed overlines "−(a_m2 + λ x_m2)" mean −(a_m2 + λ) x_m2, and the slave's k_s s_s
// enters with a + sign: Eq 10.4 has ṡ_s = k_s s_s + …). r_mj = k_e carries the environment
// and g_mj scales the reflected force (known, Sec 10.1); the slave law also compensates the
// nominal environment as in Remark 6.3 / Eq (6.26), which does not change the design.
//
// There is NO master feedback k_m (unlike Ch 6 and Ch 11): the masters are pure integrators
// of F_m^j − g_mj r_mj s_s(t − T_mj). Hence k − 1 composite modes sit at s = 0 exactly (with
// and without delay: Σ_j w_j s_m^j is constant whenever Σ_j w_j b_m^j g_mj r_mj = 0 and the
// forces vanish), and a rest state exists only when F_m^j / (g_mj r_mj) is the same for every
// master (the thesis' "when applied forces are the same"); otherwise the masters drift.
//
// Design (Eq 10.5–10.12), built numerically: with the first-order Taylor model
// s(t − T) ≈ s − T ṡ and constant forces (Eq 10.5), x = (s_m^1 … s_m^k, s_s) obeys
//   E ẋ = A0 x + B0 F_m,
//   E  = [I, −d; β^T, 1],   d_j = b_m^j g_mj r_mj T_mj,   β_j = b_s r_sj T_sj,
//   A0 = [0, −b_m∘c; b_s r_s^T, k_s],  c_j = g_mj r_mj,   B0 = [diag b_m; b_s g_s^T],
// i.e. ẋ = Ã x + B̃ F_m with Ã = E⁻¹A0, B̃ = E⁻¹B0 (Eq 10.6). With s_e = w^T x,
// w = (−α, 1) (Eq 10.7), the composite error is autonomous with pole −q iff
//   w^T Ã = −q w^T   (k + 1 conditions: Eq 10.10 and the k of Eq 10.11)
//   w^T B̃ = 0        (k conditions: Eq 10.12)
// — 2k + 1 conditions in the 2k + 1 unknowns. The printed Eq 10.6/10.8–10.12 have index
// misprints (see csc_mmss.cpp); these matrices are the reference, solved by the multi-start
// root finder seeded by the exact elimination csc_mmss_elimination().
#pragma once

#include <complex>
#include <cstdint>
#include <optional>
#include <string>
#include <vector>

#include <Eigen/Dense>

#include "design/design_error.hpp"
#include "model/joint_model.hpp"

namespace csc::design {

struct CscMmssParams {
  std::vector<model::JointModel> masters;  ///< k nominal master joints, Eq (10.1)
  model::JointModel slave;                 ///< nominal slave joint, Eq (10.1)
  Eigen::VectorXd lambda_m;  ///< k composite constants λ_mj [1/s] (laws, steady state only)
  double lambda_s = 1.0;     ///< slave composite constant [1/s]
  Eigen::VectorXd alpha;     ///< k authority weights α_1j (Eq 10.7); Σ α = 1 is not required
  double k_e = 0.0;          ///< nominal environment stiffness [N·m/rad]; r_mj = k_e
  double b_e = 0.0;          ///< nominal environment damping (slave-law compensation only)
  Eigen::VectorXd g_m;       ///< k force-reflection gains g_mj^1 (Eq 10.3)
  Eigen::VectorXd T_m;       ///< k design delays [s], T_mj^1: slave → master j
  Eigen::VectorXd T_s;       ///< k design delays [s], T_s1^j: master j → slave
  double q = 1.0;            ///< composite-error pole, s = −q, q > 0 [1/s]

  int k() const { return static_cast<int>(masters.size()); }
};

struct CscMmssGains {
  double k_s = 0.0;     ///< slave composite feedback k_s^1 [1/s]
  Eigen::VectorXd r_s;  ///< k: r_s1^j, master j's composite into the slave
  Eigen::VectorXd g_s;  ///< k: g_s1^j, operator j's force into the slave
  Eigen::VectorXd r_m;  ///< k: r_mj^1 = k_e (known, not solved for)
  Eigen::VectorXd g_m;  ///< k: g_mj^1 (known, not solved for)
};

/// The Taylor-delayed composite loop above, delays multiplied by `delay_scale`. Throws
/// DesignError when E is singular (1 + Σ_j β_j d_j = 0).
struct CscMmssLoop {
  Eigen::MatrixXd E, A0, B0;  ///< (k+1)×(k+1), (k+1)×(k+1), (k+1)×k
  Eigen::MatrixXd A, B;       ///< Ã = E⁻¹A0, B̃ = E⁻¹B0 (Eq 10.6)
};
CscMmssLoop csc_mmss_loop(const CscMmssParams& params, const CscMmssGains& gains, double delay_scale = 1.0);

/// The 2k + 1 conditions at `gains`: (w^T Ã + q w^T)/max(1, q) (k + 1 entries: s_m^1 … s_m^k,
/// s_s) then (w^T B̃)/max|b| (k entries). Non-finite when E is singular.
Eigen::VectorXd csc_mmss_residuals(const CscMmssParams& params, const CscMmssGains& gains);

/// Exact elimination of the conditions (derivation in the .cpp): with
///   v = 1 − Σ_j α_j b_m^j g_mj r_mj T_mj (1 + q T_sj)
///   r_sj = q α_j / (b_s v),   g_sj = b_m^j α_j (1 + q T_sj) / (b_s v),
///   k_s  = −q − Σ_j α_j (1 + q T_sj)(1 + q T_mj) b_m^j g_mj r_mj / v.
/// Unique; throws DesignError when v = 0 (no solution: the Taylor factor cancels the loop).
/// At T = 0, k = 1 this is Theorem 6.1 with k_m = 0.
CscMmssGains csc_mmss_elimination(const CscMmssParams& params);

struct CscMmssOptions {
  int random_starts = 200;  ///< further multi-starts of the root finder beyond the seed
  std::uint64_t seed = 1;
  /// Refine this guess instead of the elimination seed (r_m, g_m ignored).
  std::optional<CscMmssGains> initial_guess;
};

struct CscMmssSolution {
  CscMmssGains gains;
  double residual = 0.0;  ///< max |condition| (scaled as in csc_mmss_residuals)
  int hits = 0;           ///< root-finder starts that converged to it
};

struct CscMmssDesign {
  std::vector<CscMmssSolution> solutions;  ///< every distinct real root found (norm order)
  std::size_t chosen = 0;
  std::string rule;
  std::string search;                      ///< what was searched
  /// Eigenvalues of Ã (Taylor model at the design delays): −q, the composite-mean pole and
  /// k − 1 zeros (the marginal modes).
  Eigen::VectorXcd taylor_poles;
  int marginal_modes = 0;       ///< eigenvalues of Ã with |s| < 1e-9 (k − 1)
  double mean_pole = 0.0;       ///< the remaining real eigenvalue (not −q, not 0) [1/s]
  double elimination_gap = 0.0; ///< max relative difference chosen root vs elimination
  std::vector<std::string> warnings;

  const CscMmssGains& gains() const { return solutions.at(chosen).gains; }
};

/// Solves the 2k + 1 conditions (Eq 10.10–10.12 as derived here). Throws DesignError on bad
/// parameters (k < 1, b = 0, q ≤ 0, T < 0, non-finite) or when no real root is found.
CscMmssDesign design_csc_mmss(const CscMmssParams& params, const CscMmssOptions& options = {});

/// Rest state for constant forces F_m (k), when it exists: F_m^j/(g_mj r_mj) equal for all
/// j (relative 1e-9). Then s_s = F_m^j/(g_mj r_mj), F_r^j = F_m^j, x_s1 = s_s/λ_s,
/// F_e = k_e x_s1 and Σ_j α_j s_m^j = s_s (the s_m^j individually are not determined: the
/// marginal modes keep whatever the transient left). nullopt when no rest state exists.
struct CscMmssRest {
  double s_s = 0, x_s1 = 0, F_e = 0;
  Eigen::VectorXd F_r;  ///< k reflected forces
};
std::optional<CscMmssRest> csc_mmss_rest(const CscMmssParams& params, const CscMmssGains& gains,
                                         const Eigen::VectorXd& F_m);

/// Validates the parameters (DesignError with the offending value).
void check_csc_mmss_params(const CscMmssParams& params);

}  // namespace csc::design
