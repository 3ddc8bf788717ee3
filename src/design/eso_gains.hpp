// csc-teleop — extended state observers (ESO) of n-th order plants: gains by pole placement
// and the discrete update the runtime observer (control/eso.hpp) runs at the loop period.
// Thesis Ch 3, Eq (3.4)-(3.11), (3.19); reused by Ch 9. Pure functions, offline.
//
// Nominal model in phase-variable form, the lumped disturbance d as the extra state (Eq 3.4):
//   x_i' = x_{i+1}  (i < n),   x_n' = a[0] x_1 + … + a[n−1] x_n + d + b u,   d' = h,
//   y = x_1.
// (Ch 3 designs with a = 0, b = 1, Eq 3.21; then d = f of Eq 3.20. With a ≠ 0 this is the
// observer of Ch 5/9/12 on the nominal a2: gains.yaml case eq5.22.)
// Observer (Eq 3.9):  x̂' = A_e x̂ + B_e u + L (y − C_e x̂),  error e' = (A_e − L C_e) e + E h.
#pragma once

#include <Eigen/Dense>

#include "design/design_error.hpp"

namespace csc::design {

struct EsoNominal {
  Eigen::VectorXd a;  ///< last row of the plant's A, n entries (Eq 6.1 signs)
  double b = 1.0;     ///< nominal input gain
  int order() const noexcept { return static_cast<int>(a.size()); }
};

/// A_e ((n+1) × (n+1)), B_e = b e_n, C_e = e_1ᵀ of Eq (3.6)/(3.8) with the nominal a.
Eigen::MatrixXd eso_extended_A(const EsoNominal& m);
Eigen::VectorXd eso_extended_B(const EsoNominal& m);

/// det(sI − (A_e − L C_e)) as ascending coefficients c[0..n] of s^{n+1} + c[n] s^n + … + c[0].
Eigen::VectorXd eso_error_poly(const EsoNominal& m, const Eigen::VectorXd& L);

/// Gains L (n + 1) placing the observer-error polynomial at s^{n+1} + c[n] s^n + … + c[0]
/// (Eq 3.19, rows 3 and 4: the n + 1 conditions of one observer). The coefficients are affine
/// in L, so the map is probed at L = 0 and the unit vectors and the linear system solved.
/// Throws DesignError on a bad size, non-finite values or a polynomial that is not Hurwitz.
Eigen::VectorXd eso_gains(const EsoNominal& m, const Eigen::VectorXd& c);

/// The observer with the inputs u and y held over one period h (zero-order hold), exact:
///   x̂[k+1] = Φ x̂[k] + Γ_u u[k] + Γ_y y[k],   Φ = exp((A_e − L C_e) h),
///   [Γ_u Γ_y] = ∫₀ʰ exp((A_e − L C_e) τ) dτ [B_e L].
struct EsoDiscrete {
  Eigen::MatrixXd Phi;
  Eigen::VectorXd Gu, Gy;
};
EsoDiscrete eso_discretize(const EsoNominal& m, const Eigen::VectorXd& L, double h);

}  // namespace csc::design
