// csc-teleop — gains of the disturbance-observer three-channel composite state convergence
// architecture of thesis Ch 9 ("csc_dob"). Pure functions: no I/O, no global state.
//
// Plants (Eq 9.3):  x_z1' = x_z2,  x_z2' = d_z(t) + b_z u_z,  z = m (master), s (slave),
// d_z the lumped uncertainty (the whole right-hand side except b_z u_z: f_z of Eq 9.25, the
// environment force on the slave, modelling errors). Extended state observers (Eq 9.4-9.6)
// estimate x_z1, x_z2 and d_z from the position alone; composites are formed from the
// estimates, s_z = x̂_z2 + λ_z x̂_z1, and the laws (Eq 9.9/9.10)
//   u_m = (1/b_m)(−d̂_m − λ_m x̂_m2 + k_m s_m) + r_m s_s(t − T) + F_m
//   u_s = (1/b_s)(−d̂_s − λ_s x̂_s2 + k_s s_s) + r_s s_m(t − T) + G2 F_m(t − T)
// make, on the observer model with zero observer error (Eq 9.11/9.12),
//   s_m' = k_m s_m + b_m r_m s_s(t − T) + b_m F_m
//   s_s' = k_s s_s + b_s r_s s_m(t − T) + b_s G2 F_m(t − T).
//
// The conditions (Eq 9.19/9.20) are derived here NUMERICALLY from that law structure: the
// composite loop's matrices are assembled, the first-order Taylor model of the delay
// x(t − T) ≈ x − T x' is formed as (I + T R)⁻¹ (K + R) (Eq 9.13-9.16), transformed to
// (s_s, s_e = s_s − s_m) (Eq 9.17/9.18), and Ã21 = 0, B̃2 = 0, Ã11 = −p, Ã22 = −q are solved
// with the multi-start root finder (design/root_finder.hpp). The observer gains come from
// Eq 9.21, |sI − (A_z − L_z C_z)| = s³ + c2 s² + c1 s + c0, again numerically (the
// coefficients are affine in L_z; solved as a linear system).
//
// Findings against the print:
//  - Eq (9.5) prints B_z = [0 0 b_z]ᵀ; the input enters x_z2' (Eq 9.3), so B_z = [0 b_z 0]ᵀ
//    (with the print, Eq 9.11 would not follow).
//  - Eq (9.19)/(9.20) are the conditions of Theorem 6.2 (Eq 6.28-6.31) in another order: the
//    2×2 Taylor matrix has equal row sums under Ã21 = 0, so its eigenvalues are the row sum
//    (= −p, the composite-slave pole here, the composite-master pole in Ch 6) and the trace
//    minus it (= −q). The gains are therefore those of csc_bilateral with the same b_m, b_s,
//    r_m, T, p, q (a test checks this against that exact elimination); the spurious root
//    k_m = k_s = 1/T on the singular set 1 − T² b_m r_m b_s r_s = 0 appears here too and
//    is discarded.
//  - Eq (9.23) prints a garbled coefficient; the steady state it implies,
//    s_m = s_s = b_m F_m / (p (1 + T b_m r_m)), is what Eq (9.24) uses: F_r / F_m =
//    b_m r_m / (p (1 + T b_m r_m)), so full reflection needs p = b_m r_m / (1 + T b_m r_m)
//    (and k_f λ_s = 1), the same as csc_bilateral's full_reflection_pole.
#pragma once

#include <array>
#include <string>
#include <vector>

#include <Eigen/Dense>

#include "design/design_error.hpp"
#include "model/joint_model.hpp"

namespace csc::design {

/// s³ + c[0] s² + c[1] s + c[2]: the desired observer polynomial of Eq (9.21), written as in
/// Eq (9.26): (r2, r1, r0) for the slave, (w2, w1, w0) for the master.
using ObserverPolynomial = std::array<double, 3>;

struct CscDobParams {
  /// Plant models x2' = a1 x1 + a2 x2 + b u. Only b enters the laws and observers (the
  /// nominal input gain b_z of Eq 9.3); a1, a2 are the linear part of f_z used by the
  /// stability analysis (Eq 9.25 linearised at rest: −a_z1 x sin x has zero slope at 0).
  model::JointModel master;
  model::JointModel slave;
  double k_e = 0.0;         ///< nominal environment stiffness [N·m/rad]; r_m = k_f k_e
  double b_e = 0.0;         ///< nominal environment damping [N·m·s/rad] (analysis only)
  double k_f = 1.0;         ///< force-feedback gain
  double lambda_m = 1.0;    ///< s_m = x̂_m2 + λ_m x̂_m1 [1/s]
  double lambda_s = 1.0;    ///< s_s = x̂_s2 + λ_s x̂_s1 [1/s]
  double T = 0.0;           ///< design (one-way) delay [s]
  double p = 1.0;           ///< composite-slave pole s = −p (Eq 9.20) [1/s]
  double q = 1.0;           ///< composite-error pole s = −q (Eq 9.20) [1/s]
  ObserverPolynomial master_observer{90, 2700, 27000};  ///< (w2, w1, w0), Eq (9.21)
  ObserverPolynomial slave_observer{90, 2700, 27000};   ///< (r2, r1, r0), Eq (9.21)
};

struct CscDobGains {
  double G2 = 0.0;   ///< operator force into the slave
  double k_m = 0.0;  ///< master composite feedback [1/s]
  double k_s = 0.0;  ///< slave composite feedback [1/s]
  double r_s = 0.0;  ///< master composite into the slave
  double r_m = 0.0;  ///< slave composite into the master, = k_f k_e (not solved for)
  std::array<double, 3> L_m{};  ///< master observer gains (l_m1, l_m2, l_m3), Eq (9.6)
  std::array<double, 3> L_s{};  ///< slave observer gains (l_s1, l_s2, l_s3)
};

struct CscDobDiscarded {
  CscDobGains gains;
  std::string reason;
};

struct CscDobDesign {
  CscDobGains gains;                    ///< the chosen regular root
  std::vector<CscDobGains> regular;     ///< every regular real root found
  std::vector<CscDobDiscarded> discarded;
  std::string rule;                     ///< how `gains` was chosen
  std::string search;                   ///< the root search that was run
};

/// The composite loop of Eq (9.11)/(9.12) with zero observer error, state (s_s, s_m) as in
/// Eq (9.13)/(9.14):  s' = K s + R s(t − T) + Bf F_m  (F_m constant, so F_m(t − T) = F_m).
struct CscDobCompositeLoop {
  Eigen::Matrix2d K = Eigen::Matrix2d::Zero();  ///< undelayed
  Eigen::Matrix2d R = Eigen::Matrix2d::Zero();  ///< through the channel (delay T)
  Eigen::Vector2d Bf = Eigen::Vector2d::Zero();
};
CscDobCompositeLoop csc_dob_composite_loop(const CscDobParams& params, const CscDobGains& g) noexcept;

/// Its Taylor model s' = A s + B F_m, A = (I + T R)⁻¹ (K + R), B = (I + T R)⁻¹ Bf
/// (Eq 9.13-9.15), and the transformed Ã, B̃ of Eq (9.18) in (s_s, s_e = s_s − s_m).
struct CscDobTaylor {
  Eigen::Matrix2d A, At;
  Eigen::Vector2d B, Bt;
  double det = 1.0;  ///< det(I + T R) = 1 − T² b_m r_m b_s r_s (the thesis' 1/D)
};
/// Throws DesignError on the singular set det(I + T R) = 0.
CscDobTaylor csc_dob_taylor(const CscDobParams& params, const CscDobGains& g);

/// Residuals of Eq (9.19)/(9.20): (Ã21, B̃2, Ã11 + p, Ã22 + q); all zero for a design.
Eigen::Vector4d csc_dob_residuals(const CscDobParams& params, const CscDobGains& g);

/// Observer gains L with |sI − (A − L C)| = s³ + c0 s² + c1 s + c2 for the ESO model of
/// Eq (9.5) (A the 3×3 chain of integrators, C = [1 0 0]), by solving the affine map L →
/// coefficients (Eq 9.21). For the chain L = (c0, c1, c2). Throws DesignError if the
/// polynomial has a root with Re ≥ 0 or the map is singular.
std::array<double, 3> csc_dob_observer_gains(const ObserverPolynomial& poly);

/// Solves Eq (9.19)-(9.21). With several regular roots the one of smallest Euclidean norm of
/// (G2, k_m, k_s, r_s) is chosen. Throws DesignError on bad parameters (b = 0, p, q ≤ 0,
/// λ ≤ 0, T < 0, non-Hurwitz observer polynomials) or when no regular real root is found.
CscDobDesign design_csc_dob(const CscDobParams& params);

/// Steady-state F_r / F_m = b_m r_m / (p (1 + T b_m r_m)) (Eq 9.24), F_r = r_m s_s(t − T).
double csc_dob_reflected_force_ratio(const CscDobParams& params);

}  // namespace csc::design
