// csc-teleop — strict linear matrix inequalities (LMIs) solved with DSDP (Benson & Ye's
// dual-scaling interior-point SDP solver, Debian libdsdp-dev).
//
// Problem: find symmetric matrices X_1..X_k with
//   X_i > 0 (every variable)   and   F_j(X) < 0 (every constraint),
// where each F_j is a LINEAR map to symmetric matrices (e.g. A'P + PA). Strict homogeneous
// LMIs are scale invariant, so we solve the normalised semidefinite program
//   maximise t  subject to  F_j(X)/s ⪯ −t I,  X_i ⪰ t I,  Σ_i tr X_i = 1
// (s > 0: the largest entry of the F_j at the unit directions, so the data are of order one).
// Its optimum t* is positive exactly when the strict LMIs are feasible, negative when they are
// robustly infeasible, and 0 on the boundary (e.g. a marginally stable A): t* is the margin.
// The returned certificate is checked independently with Eigen's symmetric eigenvalue
// solver: feasible means t* > tolerance AND min eig X_i > 0 AND max eig F_j(X) < 0 at X.
//
// Offline design code: pure functions (no I/O; DSDP's monitor stays off), allocate freely,
// throw DesignError on malformed problems (sizes, non-linear maps) or solver breakdown.
#pragma once

#include <functional>
#include <string>
#include <vector>

#include <Eigen/Dense>

#include "design/design_error.hpp"

namespace csc::design {

/// A linear map of the variables to a symmetric matrix of size `size`.
using LmiMap = std::function<Eigen::MatrixXd(const std::vector<Eigen::MatrixXd>& X)>;

struct LmiConstraint {
  std::string name;  ///< for messages, e.g. "Eq 8.24"
  int size = 0;      ///< rows = cols of F(X)
  LmiMap F;          ///< F(X) < 0 is required; F must be linear (F(0) = 0)
};

struct LmiProblem {
  std::vector<std::string> variable_names;  ///< e.g. {"L1", "L2"}
  std::vector<int> variable_sizes;          ///< each X_i is n_i × n_i symmetric, X_i > 0
  std::vector<LmiConstraint> constraints;
};

struct LmiOptions {
  double tolerance = 1e-8;   ///< feasible only if the margin t* exceeds this
  int max_iterations = 500;  ///< DSDP iterations
  double gap_tolerance = 1e-9;  ///< DSDP relative duality gap
};

struct LmiResult {
  bool feasible = false;
  /// t* of the normalised program above; ≤ tolerance: infeasible.
  double margin = 0.0;
  std::vector<Eigen::MatrixXd> X;     ///< the certificate (the best point when infeasible)
  std::vector<double> min_eig_X;      ///< per variable, computed with Eigen at X
  std::vector<double> max_eig_F;      ///< per constraint, computed with Eigen at X
  int iterations = 0;
  std::string solver_status;          ///< DSDP's termination reason and solution type
  std::string reason;                 ///< one line: why (in)feasible, with the numbers
};

/// Solves the strict LMI feasibility problem. Throws DesignError on malformed input (a
/// non-positive size, a map whose output has the wrong size or is not symmetric, F(0) ≠ 0) or
/// when DSDP fails to run.
LmiResult solve_lmi(const LmiProblem& problem, const LmiOptions& options = {});

/// Lyapunov: P > 0 with AᵀP + PA < 0 (feasible iff A is Hurwitz). X = {P}.
LmiResult lyapunov_lmi(const Eigen::MatrixXd& A, const LmiOptions& options = {});

/// One report sentence on a Lyapunov result, `label` naming the LMI (e.g. "Eq B.1"):
/// "Lyapunov certificate (label) P = [..; ..], margin t* = …" when feasible, else
/// "No Lyapunov certificate (label): <reason>".
std::string lyapunov_certificate_text(const LmiResult& r, const std::string& label);

/// Delay-independent stability of x' = A x + Σ_k A_k x(t − τ_k) for all τ_k ≥ 0 by the
/// Krasovskii functional V = xᵀL1x + Σ_k ∫_{t−τ_k}^t xᵀL2_k x (Theorem 8.3, Eq 8.24, for
/// one delay; its standard extension to several): L1 > 0, L2_k > 0 and
///   [ AᵀL1 + L1A + Σ L2_k   L1A_1   …   L1A_K ]
///   [ A_1ᵀL1               −L2_1          0   ]  < 0.
///   [   ⋮                          ⋱          ]
///   [ A_KᵀL1                 0      …  −L2_K  ]
/// X = {L1, L2_1, …, L2_K}. Sufficient, not necessary, for delay-independent stability.
LmiResult delay_independent_lmi(const Eigen::MatrixXd& A, const std::vector<Eigen::MatrixXd>& Ad,
                                const LmiOptions& options = {});

/// The block matrix above for given L1 and L2_k (to check a certificate, e.g. a printed one).
Eigen::MatrixXd krasovskii_matrix(const Eigen::MatrixXd& A, const std::vector<Eigen::MatrixXd>& Ad,
                                  const Eigen::MatrixXd& L1, const std::vector<Eigen::MatrixXd>& L2);

}  // namespace csc::design
