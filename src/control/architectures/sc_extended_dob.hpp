// csc-teleop — the disturbance-observer-based extended state convergence architecture for k
// masters × l slaves of thesis Ch 5 ("sc_extended_dob", Fig 5.1): design keys, the
// n(k+l) + (n+1)kl controller gains of design/sc_extended_dob and the observer gains
// (Eq 5.22), the report, and the nodes
//
//   operatorj ──F_hj──▶ masterj (ESO) ──x̂_mj, F_hj──▶ every slave i (ESO)  (delay T_sij)
//             ◀──F_rj──               ◀──────x̂_si────── every slave i        (delay T_mji)
//
// Node names operator1..k, master1..k, slave1..l; keyed topics, one per stream
// kind of a role (csc_scx_master_state…), one instance per writer node.
// Every node runs an ESO (control/eso.hpp) on its nominal model, fed with its control input,
// so the lumped disturbance d̂ holds the model mismatch, the nonlinear terms and, at a slave,
// the environment's reaction −b F_e (Ch 5 designs without an environment term). Laws
// (Eq 5.4/5.5), n = 2:
//   u_mj = K_mj x̂_mj − d̂_mj/b_mj + Σ_i R_mji x̂_si(t − T_mji) + F_hj
//   u_sj = K_sj x̂_sj − d̂_sj/b_sj + Σ_i R_sji x̂_mi(t − T_sji) + Σ_i G_sji F_hi(t − T_sji)
//   F_rj = Σ_i R_mji x̂_si(t − T_mji)   (force reflected to operator j; R_mji = k_fji [k_ei, b_ei])
//
// Design keys (`design:`; the letters of Ch 5):
//   masters: list of k {a1 [1/s²], a2 [1/s], b  (nominal, Eq 5.20), k_f: l numbers or one
//            (force-feedback gain slave i → this master), T_from_slaves_s: l or one (T_mji, s),
//            actual: {a1, a2, b} (optional: linearized actual plant for the stability report)}
//   slaves:  list of l {a1, a2, b, k_e [N·m/rad], b_e [N·m·s/rad] (0) (nominal environment:
//            R_mji = k_fji [k_ei, b_ei]; the report's loop has it), alpha: k numbers (α_ji,
//            Eq 5.15; Σ ≠ 1 warns), T_from_masters_s: k or one (T_sji, s), actual: {…}}
//   master_poly: 2k numbers, error_poly: 2l numbers (descending, after the leading 1, Eq 5.18)
//   observer: {poly: [3 numbers] (s^3 + c1 s^2 + c2 s + c3, default (s + 30)^3),
//              start_from_measurement: true}
//   condition: per_block (default) | product;  delay_model: discarded (default) | taylor
//   solution: {index: i} | {initial_guess: {gains as in design.gains}}
//   gains: {K_m<j>_x<c>, K_s<j>_x<c>, R_s<j><i>_x<c>, G_s<j><i> (slave j, master i),
//           R_m<j><i>_x<c> (default k_f [k_e, b_e]), L_m<j>e_<r>, L_s<j>e_<r> (default: solved)}
// The design delays T_from_* are the default link delays (links.masteri_to_slavej,
// links.slavei_to_masterj; any delay profile may be injected instead); operator links 0.
// Runtime limits (kMaxPorts = 16): k ≤ 8, l ≤ 15.
#pragma once

#include <array>
#include <memory>
#include <string>

#include "control/architecture.hpp"
#include "control/architecture_kit.hpp"
#include "control/eso.hpp"
#include "design/sc_extended_dob.hpp"

namespace csc::control {

inline constexpr int kScxMaxMasters = kMaxPorts / 2;
inline constexpr int kScxMaxSlaves = kMaxPorts - 1;

/// Master j, Eq (5.4), on the ESO estimates x̂ = (x̂1, x̂2, d̂).
struct ScxMasterLaw {
  std::array<double, 2> K{};
  double inv_b = 1.0;
  int l = 0;
  std::array<std::array<double, 2>, kScxMaxSlaves> R_m{};
  /// F_r = Σ_i R_mji x̂_si(t − T): x_s_delayed holds 2 values per slave.
  double reflected_force(const double* x_s_delayed) const noexcept {
    double f = 0.0;
    for (int i = 0; i < l; ++i)
      f += R_m[static_cast<std::size_t>(i)][0] * x_s_delayed[2 * i] + R_m[static_cast<std::size_t>(i)][1] * x_s_delayed[2 * i + 1];
    return f;
  }
  double input(const double* xhat, const double* x_s_delayed, double F_h) const noexcept {
    return K[0] * xhat[0] + K[1] * xhat[1] - inv_b * xhat[2] + reflected_force(x_s_delayed) + F_h;
  }
};

/// Slave j, Eq (5.5), on the ESO estimates.
struct ScxSlaveLaw {
  std::array<double, 2> K{};
  double inv_b = 1.0;
  int k = 0;
  std::array<std::array<double, 2>, kScxMaxMasters> R_s{};
  std::array<double, kScxMaxMasters> G_s{}, alpha{};
  double input(const double* xhat, const double* x_m_delayed, const double* F_h_delayed) const noexcept {
    double u = K[0] * xhat[0] + K[1] * xhat[1] - inv_b * xhat[2];
    for (std::size_t i = 0; i < static_cast<std::size_t>(k); ++i)
      u += R_s[i][0] * x_m_delayed[2 * i] + R_s[i][1] * x_m_delayed[2 * i + 1] + G_s[i] * F_h_delayed[i];
    return u;
  }
  /// The slave's position reference Σ_i α_ji x̂_mi1(t − T) (Sec 5.3: x_s,ref = α x_m).
  double reference(const double* x_m_delayed) const noexcept {
    double r = 0.0;
    for (std::size_t i = 0; i < static_cast<std::size_t>(k); ++i) r += alpha[i] * x_m_delayed[2 * i];
    return r;
  }
};

static_assert(std::is_trivially_copyable_v<ScxMasterLaw>);
static_assert(std::is_trivially_copyable_v<ScxSlaveLaw>);

/// Ports: in[0] operator force, in[1 + i] x̂ of slave i + 1 (2 values); out[0] x̂_m (2),
/// out[1] operator force forwarded, out[2] reflected force.
class ScxMasterNodeLaw final : public ObservedLawNode<ScxMasterLaw> {
 public:
  using ObservedLawNode::ObservedLawNode;
  CSC_NODE_LAW_INTERFACE;
};

/// Ports: in[2i] x̂ of master i + 1 (2 values), in[2i + 1] its operator force (delayed);
/// out[0] x̂_s (2).
class ScxSlaveNodeLaw final : public ObservedLawNode<ScxSlaveLaw> {
 public:
  using ObservedLawNode::ObservedLawNode;
  CSC_NODE_LAW_INTERFACE;
};

class ScExtendedDobArchitecture final : public Architecture {
 public:
  CSC_ARCHITECTURE_INTERFACE("sc_extended_dob");

  const design::ScExtendedDobParams& params() const noexcept { return params_; }
  const design::ScExtendedDobDesign& design() const noexcept { return design_; }
  const design::ScExtendedDobGains& gains() const { return design_.chosen_solution().gains; }
  /// Observer gains L_me (3) of master j / slave j (0-based).
  const Eigen::VectorXd& L_m(int j) const { return L_m_.at(static_cast<std::size_t>(j)); }
  const Eigen::VectorXd& L_s(int j) const { return L_s_.at(static_cast<std::size_t>(j)); }
  ScxMasterLaw master_law(int j) const;
  ScxSlaveLaw slave_law(int j) const;
  ExtendedStateObserver master_observer(int j) const;
  ExtendedStateObserver slave_observer(int j) const;

 private:
  /// design.masters / design.slaves: nominal and actual joints, k_f, k_e, b_e, α, delays.
  void read_nodes(const MultilateralNodes& nodes);
  /// design.observer, condition, delay_model, solution and gains (after read_nodes: R_m).
  void read_choices(const config::Section& d);

  design::ScExtendedDobParams params_;
  design::ScExtendedDobOptions options_;
  Eigen::VectorXd k_e_, b_e_;  ///< nominal environment per slave
  Eigen::MatrixXd k_f_;        ///< k×l
  Eigen::VectorXd observer_poly_;
  bool from_measurement_ = true;
  std::vector<model::JointModel> m_joint_, s_joint_, m_actual_, s_actual_;
  bool actual_given_ = false;
  GivenGains<design::ScExtendedDobGains> given_;  ///< design.gains: used as they are, conditions not solved
  bool solution_ignored_ = false;  ///< design.solution present but design.gains win
  std::vector<Eigen::VectorXd> given_L_m_, given_L_s_;  ///< empty vectors: solved
  design::ScExtendedDobDesign design_;
  std::vector<Eigen::VectorXd> L_m_, L_s_;
};

std::unique_ptr<Architecture> make_sc_extended_dob_architecture();

}  // namespace csc::control
