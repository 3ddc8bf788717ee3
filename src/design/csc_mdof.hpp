// csc-teleop — gains and delay-independent stability certificate of the multi-DOF composite
// state convergence (CSC) architecture, thesis Ch 8 (two-link arms, Sec 8.1).
//
// With the Coriolis/gravity cancellation of the laws (Eq 8.9/8.10, 8.21/8.22) every joint j
// of the master and the slave becomes a first-order composite system
//   s_mj' = k_mj s_mj + b_mj r_mj s_sj(t − T_sm) + b_mj F_mj               (Eq 8.11)
//   s_sj' = k_sj s_sj + b_sj r_sj s_mj(t − T_ms) + b_sj G2_j F_mj(t − T_ms) (Eq 8.12)
// with s = q' + λ q (Eq 8.5/8.6) and all gain matrices diagonal (K_m = diag(k_m), …).
//
// Theorem 8.1 (Eq 8.19) per joint, derived here (not copied): in Z = (s_m, s_e = s_m − s_s) the
// T = 0 loop is Z' = Tz A_S Tz⁻¹ Z + Tz B_S F_m; require the error to be autonomous and unforced
// and the poles at −p, −q:
//   A_Z(2,1) = k_m + b_m r_m − k_s − b_s r_s = 0,   B_Z(2) = b_m − b_s G2 = 0,
//   A_Z(1,1) = k_m + b_m r_m = −p,                  A_Z(2,2) = k_s − b_m r_m = −q.
// The conditions are affine in (k_m, k_s, r_s, G2): they are built numerically from the loop
// structure and solved by exact elimination, giving Eq 8.19:
//   K_m = −P − B_m R_m,  K_s = −Q + B_m R_m,  R_s = B_s⁻¹(−P + Q − B_m R_m),  G2 = B_s⁻¹ B_m.
//
// Theorem 8.3 (Eq 8.24): L1 > 0, L2 > 0 with [[AᵀL1 + L1A + L2, L1A_d], [A_dᵀL1, −L2]] < 0 on the
// augmented loop Z' = A Z + A_d Z(t − T) of Eq 8.23, solved with DSDP (design/lmi.hpp).
// MISPRINT: Eq 8.23 prints A = diag(K_m, K_s). From s_e' = s_m' − s_s' the error row carries
// K_m s_m − K_s s_s = (K_m − K_s) s_m + K_s s_e, so A = [[K_m, 0], [K_m − K_s, K_s]] (A_d as
// printed). Here A and A_d come from the similarity transform, so they are right by construction.
//
// Pure functions: no I/O, no global state. Throw DesignError on invalid parameters.
#pragma once

#include <string>
#include <vector>

#include <Eigen/Dense>

#include "design/design_error.hpp"
#include "design/lmi.hpp"

namespace csc::design {

/// Per-joint parameters (the diagonals of the thesis' matrices), one entry per joint.
struct CscMdofParams {
  Eigen::VectorXd B_m;       ///< composite master input gain, diag(B_m) of Eq 8.11 [rad/(s²·N·m)]
  Eigen::VectorXd B_s;       ///< composite slave input gain, diag(B_s) of Eq 8.12, non-zero
  Eigen::VectorXd k_e;       ///< nominal environment stiffness per joint [N·m/rad]
  Eigen::VectorXd k_f;       ///< force-feedback gain per joint; R_m = K_f K_e
  Eigen::VectorXd lambda_m;  ///< master composite constants Λ_m (law only) [1/s]
  Eigen::VectorXd lambda_s;  ///< slave composite constants Λ_s (law only) [1/s]
  Eigen::VectorXd p;         ///< P = diag(p) > 0: composite-master poles −p [1/s]
  Eigen::VectorXd q;         ///< Q = diag(q) > 0: composite-error poles −q [1/s]
  double T = 0.0;            ///< design one-way delay [s] (Theorem 8.3 is delay independent)

  int joints() const noexcept { return static_cast<int>(p.size()); }
  /// R_m = K_f K_e (Sec 8.1).
  Eigen::VectorXd R_m() const { return k_f.cwiseProduct(k_e); }
};

/// The diagonals of K_m, K_s, R_s, G2 (solved) and R_m (= K_f K_e, known).
struct CscMdofGains {
  Eigen::VectorXd K_m, K_s, R_s, G2, R_m;
};

/// Z = (s_m1..s_mn, s_e1..s_en), s_e = s_m − s_s (Eq 8.13), F_m = 0:
///   Z' = A Z + A_sm Z(t − T_sm) + A_ms Z(t − T_ms);  with one delay A_d = A_sm + A_ms (Eq 8.23).
/// A_sm carries s_s into the master, A_ms carries s_m into the slave.
struct CscMdofCompositeSystem {
  Eigen::MatrixXd A, A_sm, A_ms;
  Eigen::MatrixXd A_d() const { return A_sm + A_ms; }
};

/// Residuals of the Theorem 8.1 conditions per joint (rows: joints; columns: A_Z(1,1) + p,
/// A_Z(2,2) + q, A_Z(2,1), B_Z(2)), from the composite loop built with `g`.
Eigen::MatrixXd csc_mdof_residuals(const CscMdofParams& params, const CscMdofGains& g);

/// The augmented composite system of `g` (Eq 8.23 corrected, and its split by link).
CscMdofCompositeSystem csc_mdof_composite_system(const CscMdofParams& params, const CscMdofGains& g);

/// Theorem 8.3 / Eq 8.24 on `sys`: with `split_delays` the two-delay form (L2 per link,
/// for T_ms ≠ T_sm), else the printed one-delay form with A_d = A_sm + A_ms.
LmiResult csc_mdof_lmi(const CscMdofCompositeSystem& sys, bool split_delays = false, const LmiOptions& options = {});

struct CscMdofDesign {
  CscMdofGains gains;
  std::string rule;             ///< how the gains were found
  CscMdofCompositeSystem system;  ///< Eq 8.23 (corrected) with the gains
  LmiResult lmi;                ///< Theorem 8.3 (Eq 8.24), one delay
};

/// Theorem 8.1 per joint by exact elimination (a unique solution), then Theorem 8.3. An
/// infeasible LMI is not an error here (`lmi.feasible` says so; the architecture decides).
/// Throws DesignError for invalid parameters (sizes differ, no joint, B_s = 0, p, q, λ ≤ 0,
/// non-finite values, T < 0) or a singular elimination.
CscMdofDesign design_csc_mdof(const CscMdofParams& params);

/// The LMI certificate for given gains (e.g. explicit `design.gains`).
CscMdofDesign analyse_csc_mdof_gains(const CscMdofParams& params, const CscMdofGains& gains);

/// Steady state per joint for a constant unit F_m on that joint (every delayed signal at rest,
/// so independent of T): the columns (s_m, s_s) solving
///   [k_m  b_m r_m; b_s r_s  k_s] (s_m, s_s) = −(b_m, b_s G2).
/// With Eq 8.19 both equal −(k_m + b_m r_m)⁻¹ b_m = b_m / p (Eq 8.15); q = s / λ (Theorem 8.2).
Eigen::MatrixXd csc_mdof_steady_composites(const CscMdofParams& params, const CscMdofGains& g);

/// Checks sizes, signs and finiteness (throws DesignError).
void validate(const CscMdofParams& params);

}  // namespace csc::design
