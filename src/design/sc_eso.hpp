// csc-teleop — gains of the state convergence architecture with extended state observers
// (thesis Ch 3, Sec 3.2: Eq 3.12-3.19). Pure functions, no I/O.
//
// Laws on the estimated states (Eq 3.12/3.13):
//   u_m = −x̂_m,n+1 / b_m + K_m x̂_m + R_m x̂_s(t − T) + F_m
//   u_s = −x̂_s,n+1 / b_s + K_s x̂_s + R_s x̂_m(t − T) + G_2 F_m(t − T)
// The observers cancel the lumped disturbance, so on the design model (Eq 3.21: a = 0, b = 1
// in Ch 3) the loop is the standard SC loop: Eq (3.18) and the first two rows of Eq (3.19)
// are the 3n + 1 conditions of design/sc_standard.hpp (observer errors and h ignored, as the
// thesis does), and the last two rows place each observer's error polynomial
// (design/eso_gains.hpp): 2n + 2 more, 5n + 3 in all. The observers' nominal models are the
// design models of the plants. Eq (3.19) prints the observer polynomials with degree n; the
// extended observer has n + 1 states, so they have degree n + 1 (s^{n+1} + r_n s^n + … + r_0),
// as Eq (3.23) (r_0, r_1, r_2 for n = 2) and the count 5n + 3 imply.
//
// The slave observer is fed u_s − F_e, the net input of the slave plant: K_s as printed in
// Eq 3.24 holds the environment terms [k_e, b_e] (Sec 3.1), so the environment force must
// stay outside the lumped disturbance the observer cancels (otherwise the slave settles
// away from the master: x_s ≠ x_m at rest).
#pragma once

#include <Eigen/Dense>

#include "design/eso_gains.hpp"
#include "design/sc_standard.hpp"

namespace csc::design {

struct ScEsoParams {
  ScStandardParams sc;           ///< design models (observer nominal models too), environment, T, p, q
  Eigen::VectorXd master_observer;  ///< w: s^{n+1} + w[n] s^n + … + w[0] (ascending), Eq 3.19
  Eigen::VectorXd slave_observer;   ///< r: likewise
};

struct ScEsoGains {
  ScGains sc;
  Eigen::VectorXd L_me;  ///< master observer gains (n + 1)
  Eigen::VectorXd L_se;  ///< slave observer gains (n + 1)
};

struct ScEsoDesign {
  ScStandardDesign sc;  ///< controller gains (3n + 1 conditions) with every root found
  Eigen::VectorXd L_me, L_se;
  ScEsoGains gains() const { return {sc.gains, L_me, L_se}; }
};

/// The observer nominal model of a design plant.
EsoNominal sc_eso_nominal(const PhasePlant& p);

/// Solves the 5n + 3 conditions. Throws DesignError (invalid parameters, no regular root,
/// non-Hurwitz observer polynomials).
ScEsoDesign design_sc_eso(const ScEsoParams& P);

/// All 5n + 3 residuals at `g`: sc_conditions (3n + 1), then the slave and master observer
/// polynomial coefficients minus r and w, each divided by max(1, |coefficient|).
Eigen::VectorXd sc_eso_conditions(const ScEsoParams& P, const ScEsoGains& g);

}  // namespace csc::design
