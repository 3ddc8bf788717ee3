// csc-teleop — gains of the disturbance-observer composite state convergence architecture for
// k masters × l slaves (thesis Ch 12, "An Improved Composite State Convergence Architecture
// with Disturbance Compensation for Multilateral Teleoperation Systems").
//
// Pure design code: no I/O, no global state; allocates; throws DesignError on bad input.
//
// Nominal plants (Eq 12.1/12.2), per node:  x1' = x2,  x2' = a1 x1 + a2 x2 + b u + f, with
// the lumped uncertainty f (plant mismatch, environment force, external disturbance) estimated
// by an extended state observer on the NOMINAL model (Eq 12.3/12.4, observer part):
//   x̂1' = x̂2 + l1 e1,  x̂2' = a1 x̂1 + a2 x̂2 + b u + l2 e1 + f̂,  f̂' = l3 e1,  e1 = x1 − x̂1,
// whose error polynomial is Eq (12.11)/(12.18):
//   s³ + (l1 − a2) s² + (l2 − a1 − a2 l1) s + l3.
// Laws (Eq 12.3/12.4), with the composites built from the estimates, ŝ = x̂2 + λ x̂1:
//   u_m^j = (−a1 x̂1 − (a2 + λ_m) x̂2 + k_m^j ŝ_m^j − f̂_m^j)/b_m^j + Σ_i r_mj^i s_s^i(t − T_mj^i) + F_m^j
//   u_s^j = (−a1 x̂1 − (a2 + λ_s) x̂2 + k_s^j ŝ_s^j − f̂_s^j)/b_s^j + Σ_i r_sj^i s_m^i(t − T_sj^i)
//           + Σ_i G_sj^i F_m^i(t − T_sj^i)
// With the observer errors at zero the composite loop (Eq 12.6/12.13) is the composite loop of
// Ch 11 (Eq 11.6/11.7), so the control conditions Eq (12.23), (12.24), (12.26), (12.27) are the
// k + l + 2kl conditions solved by design/csc_multilateral (the solver is reused, not copied);
// this file adds the observers (Eq 12.11/12.18, through design/eso_gains) and an independent
// evaluation of the conditions in the notation of Ch 12 (Eq 12.19–12.27, corrected, see the
// .cpp), which the tests compare with the Ch 11 evaluation.
//
// Misprints (details in the .cpp): Eq (12.4) puts Σ r s_m and Σ G F_m inside the 1/b_s
// bracket, Eq (12.13) and the printed gains (12.29) put them outside; Eq (12.15) writes
// s_m^j for the Taylor term ṡ_m^j; Eq (12.20), (12.22), (12.23), (12.24) use the k×k factor
// (I − b_rmT b_rsT)⁻¹ where the slave rows need the l×l (I − b_rsT b_rmT)⁻¹; a11 misses the
// factor α on (b_rm − b_rmT k_s) and a12 has a wrong sign; Eq (12.26)/(12.27) equate a matrix
// to the diagonal −p, −q, which cannot hold entry-wise: they are read as characteristic-
// polynomial conditions (per block, or their product as an option, as in Ch 11).
#pragma once

#include <vector>

#include <Eigen/Dense>

#include "design/csc_multilateral.hpp"
#include "design/design_error.hpp"
#include "model/joint_model.hpp"

namespace csc::design {

/// Observer-error polynomial s³ + w2 s² + w1 s + w0, given as (w2, w1, w0) (the order of
/// gains.yaml's observer_poly: [90, 2700, 27000] = (s + 30)³, Eq 12.30/12.34).
using ObserverPoly = Eigen::Vector3d;

struct CscMultilateralDobParams {
  /// Nominal plants (Eq 12.28 / 12.32), authority factors, k_e, k_f, per-link delays, poles
  /// p, q — exactly as in Ch 11 (design/csc_multilateral.hpp), masters and slaves each with
  /// their own a1, a2, b.
  CscMultilateralParams control;
  /// One polynomial per master / slave; one entry means "the same for every node".
  std::vector<ObserverPoly> observer_m, observer_s;
};

struct CscMultilateralDobDesign {
  CscMultilateralDesign control;       ///< every solution of Eq (12.23)/(12.24)/(12.26)/(12.27)
  std::vector<Eigen::Vector3d> L_m;    ///< (l_m1, l_m2, l_m3) per master, Eq (12.11)
  std::vector<Eigen::Vector3d> L_s;    ///< (l_s1, l_s2, l_s3) per slave, Eq (12.18)
  std::vector<ObserverPoly> observer_m, observer_s;  ///< the polynomials used (broadcast)
};

/// Control gains (all solutions, the choice rule, the LMI of Eq B.1, the delayed verdict)
/// by design_csc_multilateral on the nominal models, then the observer gains. The options are
/// those of Ch 11 (per-block / product pole conditions, discarded / Taylor delays, choice by
/// index or initial guess).
CscMultilateralDobDesign design_csc_multilateral_dob(const CscMultilateralDobParams& params,
                                                     const CscMultilateralOptions& options = {});

/// Observer gains (l1, l2, l3) placing the error polynomial of Eq (12.11) on the nominal
/// joint at s³ + w2 s² + w1 s + w0 (design/eso_gains with a = (a1, a2)). For a1 = 0:
/// l1 = w2 + a2, l2 = w1 + a2 l1, l3 = w0. Throws DesignError (non-Hurwitz polynomial, …).
Eigen::Vector3d csc_multilateral_dob_observer_gains(const model::JointModel& nominal, const ObserverPoly& poly);

/// The printed error polynomial of Eq (12.11)/(12.18) at gains L: (l1 − a2, l2 − a1 − a2 l1, l3).
ObserverPoly csc_multilateral_dob_observer_poly(const model::JointModel& nominal, const Eigen::Vector3d& L);

/// The control conditions in the notation of Ch 12, evaluated from Eq (12.19)–(12.27)
/// (corrected) at the given gains with the link delays times delay_scale:
///   b_rm = B_m R_m, b_rmT = T_m∘b_rm, b_rs = B_s R_s, b_rsT = T_s∘b_rs, b_sG = B_s G_s,
///   M_m = (I − b_rmT b_rsT)⁻¹ (k×k), M_s = (I − b_rsT b_rmT)⁻¹ (l×l).
struct CscMultilateralDobConditions {
  Eigen::MatrixXd c23;  ///< l×k left side of Eq (12.23) (= 0)
  Eigen::MatrixXd c24;  ///< l×k left side of Eq (12.24) (= 0)
  Eigen::MatrixXd a11;  ///< k×k, Eq (12.25)/(12.26)
  Eigen::MatrixXd a12;  ///< k×l
  Eigen::MatrixXd a22;  ///< l×l, Eq (12.25)/(12.27)
};
CscMultilateralDobConditions csc_multilateral_dob_conditions(const CscMultilateralParams& params,
                                                             const CscMultilateralGains& gains, double delay_scale);

/// The k + l + 2kl conditions from csc_multilateral_dob_conditions, scaled and ordered as
/// csc_multilateral_residuals does (Eq 12.23 row-major / ρ, Eq 12.24 / max|b|, then the pole
/// conditions on the characteristic polynomials of a11 and a22, coefficient of s^(n−j) / ρ^j).
Eigen::VectorXd csc_multilateral_dob_residuals(const CscMultilateralParams& params, const CscMultilateralGains& gains,
                                               PoleCondition condition, double delay_scale);

}  // namespace csc::design
