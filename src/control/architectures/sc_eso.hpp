// csc-teleop — state convergence with extended state observers ("sc_eso", thesis Ch 3,
// Fig 3.2): each side runs an n-th order ESO (control/eso.hpp) on its design model; the laws
// Eq (3.12)/(3.13) act on the estimated states and cancel the estimated lumped disturbance.
// The master sends its ESTIMATED state x̂_m and F_m, the slave its estimated state x̂_s.
//
//   operator ──F_m──▶ master (ESO) ──x̂_m, F_m──▶ slave (ESO)
//            ◀──F_r──              ◀────x̂_s─────
//
//   u_m = −x̂_m,n+1 / b_m + K_m x̂_m + R_m x̂_s(t − T) + F_m                     (Eq 3.12)
//   u_s = −x̂_s,n+1 / b_s + K_s x̂_s + R_s x̂_m(t − T) + G_2 F_m(t − T)           (Eq 3.13)
//   F_r = R_m x̂_s(t − T)
// The master observer is fed u_m, the slave observer u_s − F_e (the slave plant's net input;
// `observer.slave_input: sensor` takes F_e from the device's force channel, `model` uses the
// nominal k_e x̂_s1 + b_e x̂_s2). Gains: design/sc_eso.hpp (5n + 3 conditions).
//
// Design keys: those of sc_standard (the plants are the DESIGN models, e.g. Eq 3.21:
// {a: [0, 0], b: 1}; they are the observers' nominal models too), plus
//   observer: {master_poly | master_poles, slave_poly | slave_poles   (degree n + 1: Eq 3.19 w, r)
//              slave_input: sensor | model (sensor)
//              start_from_measurement: true  (x̂_1(0) = y(0), the rest 0; false: all 0)}
//   analysis_plants: {master: {a, b}, slave: {a, b}}  the (linearized) ACTUAL plants the
//              stability report analyses the observer loop on (default: the design models)
//   gains: {G2, K_m, K_s, R_s, R_m?, L_me?, L_se?}  explicit gains (not solved)
#pragma once

#include "control/architectures/sc_standard.hpp"
#include "control/eso.hpp"
#include "design/sc_eso.hpp"

namespace csc::control {

std::unique_ptr<Architecture> make_sc_eso_architecture();

/// Eq (3.12) on the observer's estimates x̂ (n + 1 values).
struct ScEsoMasterLaw {
  ScMasterLaw sc;
  double inv_b = 1.0;  ///< 1 / b_m (design model)
  double input(const double* xhat, const double* x_s_delayed, double F_m) const noexcept {
    return -inv_b * xhat[sc.n] + sc.input(xhat, x_s_delayed, F_m);
  }
  /// What the master observer is fed: the plant input.
  double observer_input(double u_m) const noexcept { return u_m; }
};

/// Eq (3.13) on the observer's estimates x̂ (n + 1 values).
struct ScEsoSlaveLaw {
  ScSlaveLaw sc;
  double inv_b = 1.0;  ///< 1 / b_s (design model)
  ScRow K_e{};         ///< nominal environment row [k_e, b_e, 0…] (slave_input: model)
  bool force_from_sensor = true;
  double input(const double* xhat, const double* x_m_delayed, double F_m_delayed) const noexcept {
    return -inv_b * xhat[sc.n] + sc.input(xhat, x_m_delayed, F_m_delayed);
  }
  /// What the slave observer is fed: u_s − F_e (measured, or the nominal model on x̂).
  double observer_input(double u_s, const double* xhat, double F_e_measured) const noexcept {
    if (force_from_sensor) return u_s - F_e_measured;
    double f = 0.0;
    for (int i = 0; i < sc.n; ++i) f += K_e[static_cast<std::size_t>(i)] * xhat[i];
    return u_s - f;
  }
};

static_assert(std::is_trivially_copyable_v<ScEsoMasterLaw>);
static_assert(std::is_trivially_copyable_v<ScEsoSlaveLaw>);

class ScEsoArchitecture final : public Architecture {
 public:
  CSC_ARCHITECTURE_INTERFACE("sc_eso");

  const design::ScEsoParams& params() const noexcept { return params_; }
  const design::ScEsoGains& gains() const noexcept { return gains_; }
  const design::ScStandardDesign& controller_design() const noexcept { return sc_design_; }
  ScEsoMasterLaw master_law() const;
  ScEsoSlaveLaw slave_law() const;
  /// Observers with the design gains; h = 0: advance() only.
  ExtendedStateObserver master_observer(double h = 0.0) const;
  ExtendedStateObserver slave_observer(double h = 0.0) const;

 private:
  design::ScEsoParams params_;
  design::PhasePlant analysis_master_, analysis_slave_;
  bool analysis_given_ = false;
  bool slave_from_sensor_ = true;
  bool start_from_measurement_ = true;
  /// design.gains: the controller's used as they are; L_me, L_se empty: from the polynomials.
  GivenGains<design::ScEsoGains> given_;
  design::ScStandardDesign sc_design_;
  design::ScEsoGains gains_;
  model::JointModel master_joint_{}, slave_joint_{};
};

/// Ports: in[0] operator force, in[1] slave estimated state (n); out[0] master estimated state
/// (n), out[1] operator force forwarded, out[2] reflected force.
class ScEsoMasterNodeLaw final : public ObservedLawNode<ScEsoMasterLaw> {
 public:
  using ObservedLawNode::ObservedLawNode;
  CSC_NODE_LAW_INTERFACE;
};

/// Ports: in[0] master estimated state (n), in[1] operator force (both delayed); out[0]
/// slave estimated state (n).
class ScEsoSlaveNodeLaw final : public ObservedLawNode<ScEsoSlaveLaw> {
 public:
  using ObservedLawNode::ObservedLawNode;
  CSC_NODE_LAW_INTERFACE;
};

}  // namespace csc::control
