// csc-teleop — the disturbance-observer composite state convergence architecture for k masters
// × l slaves of thesis Ch 12 as a selectable architecture ("csc_multilateral_dob"): the Ch 11
// design keys and solver (control/architectures/csc_multilateral, design/csc_multilateral),
// the observers of Eq (12.3)/(12.4) (control/eso.hpp on the nominal (a1, a2, b), gains from
// design/csc_multilateral_dob), the report, and the nodes
//
//   operatorj ──F_m^j──▶ masterj ──ŝ_m^j, F_m^j──▶ every slave i   (delay T_si^j)
//             ◀──F_r^j──         ◀────ŝ_s^i─────── every slave i   (delay T_mj^i)
//
// Node names operator1..k, master1..k, slave1..l; keyed topics, one per stream
// kind of a role (csc_mldob_master_composite…), one instance per writer node.
//
// Design keys: every key of csc_multilateral (masters: [{a1, a2, b, lambda, k_f,
// T_from_slaves_s}], slaves: [{a1, a2, b, lambda, k_e, alpha, T_from_masters_s}], p, q,
// condition, delay_model, solution, gains) — a1, a2, b are the NOMINAL models (Eq 12.28/12.32)
// the design, the laws and the observers use — plus
//   observer_poly: [w2, w1, w0]  observer-error polynomial s³ + w2 s² + w1 s + w0 of every
//                  node (Eq 12.11/12.18; (s + 30)³ = [90, 2700, 27000], Eq 12.30/12.34);
//                  masters[j].observer_poly / slaves[j].observer_poly override it per node
//   masters[j].analysis_plant / slaves[j].analysis_plant: {a1, a2, b}  the ACTUAL plant the
//                  stability report analyses (default: the nominal model) — give the simulated
//                  device's parameters, e.g. Eq (12.31)
//   gains: additionally L_m<j>_<i>, L_s<j>_<i> (i = 1..3: l1, l2, l3 of node j), optional;
//          absent ones come from observer_poly.
// Environment: the slave laws do NOT compensate F_e (unlike Ch 11's Eq 6.26 term): the
// environment force −b_s F_e is part of the lumped uncertainty f_s the observer estimates and
// the law cancels (Eq 12.2 has no F_e term); k_e enters only r_m = k_f k_e and the report's
// loop (slaves[j].b_e: the analysed environment damping).
//
// Runtime limits as Ch 11: k ≤ 8, l ≤ 15.
#pragma once

#include <array>
#include <memory>
#include <optional>
#include <string>
#include <vector>

#include "control/architecture.hpp"
#include "control/architectures/csc_multilateral.hpp"
#include "control/eso.hpp"
#include "design/csc_multilateral_dob.hpp"

namespace csc::control {

/// Master j, Eq (12.3), on the estimates x̂ = (x̂1, x̂2, f̂):
///   u_m = (1/b_m)(−a_m1 x̂1 − (a_m2 + λ_m) x̂2 + k_m ŝ_m − f̂_m) + Σ_i r_m^i s_s^i(t − T_m^i) + F_m
struct CscMlDobMasterLaw {
  model::JointModel nominal{};
  double lambda = 1.0, k_m = 0.0, inv_b = 1.0;
  int l = 0;
  std::array<double, kMlMaxSlaves> r_m{};

  /// ŝ_m = x̂2 + λ_m x̂1 (Eq 12.5 from the estimates, Sec 12.1: what is transmitted).
  double composite(const double* xh) const noexcept { return xh[1] + lambda * xh[0]; }
  double reflected_force(const double* s_s_delayed) const noexcept {
    double f = 0.0;
    for (int i = 0; i < l; ++i) f += r_m[static_cast<std::size_t>(i)] * s_s_delayed[i];
    return f;
  }
  double input(const double* xh, const double* s_s_delayed, double F_m) const noexcept {
    return inv_b * (-nominal.a1 * xh[0] - (nominal.a2 + lambda) * xh[1] + k_m * composite(xh) - xh[2]) +
           reflected_force(s_s_delayed) + F_m;
  }
};

/// Slave j, Eq (12.4) with the coupling terms outside the 1/b_s bracket (as Eq 12.13 and the
/// printed gains Eq 12.29 require; the print of Eq 12.4 puts them inside):
///   u_s = (1/b_s)(−a_s1 x̂1 − (a_s2 + λ_s) x̂2 + k_s ŝ_s − f̂_s) + Σ_i r_s^i s_m^i(t − T_s^i)
///         + Σ_i G_s^i F_m^i(t − T_s^i)
struct CscMlDobSlaveLaw {
  model::JointModel nominal{};
  double lambda = 1.0, k_s = 0.0, inv_b = 1.0;
  int k = 0;
  std::array<double, kMlMaxMasters> r_s{}, G_s{}, alpha{};

  double composite(const double* xh) const noexcept { return xh[1] + lambda * xh[0]; }
  double reference(const double* s_m_delayed) const noexcept {
    double s = 0.0;
    for (int i = 0; i < k; ++i) s += alpha[static_cast<std::size_t>(i)] * s_m_delayed[i];
    return s;
  }
  double input(const double* xh, const double* s_m_delayed, const double* F_m_delayed) const noexcept {
    double u = inv_b * (-nominal.a1 * xh[0] - (nominal.a2 + lambda) * xh[1] + k_s * composite(xh) - xh[2]);
    for (int i = 0; i < k; ++i)
      u += r_s[static_cast<std::size_t>(i)] * s_m_delayed[i] + G_s[static_cast<std::size_t>(i)] * F_m_delayed[i];
    return u;
  }
};

/// Observer per period (as sc_eso): at t_k the estimates are advanced over [t_{k−1}, t_k] with
/// u_{k−1} and y_{k−1} held (zero-order hold), then u_k is computed from them; the first period
/// starts from x̂ = (y_0, 0, 0).
class CscMlDobMasterNodeLaw final : public ObservedLawNode<CscMlDobMasterLaw> {
 public:
  using ObservedLawNode::ObservedLawNode;
  CSC_NODE_LAW_INTERFACE;
};

class CscMlDobSlaveNodeLaw final : public NodeLaw {
 public:
  CscMlDobSlaveNodeLaw(const CscMlDobSlaveLaw& law, const ExtendedStateObserver& obs) : law_(law), obs_(obs) {}
  std::vector<std::string> record_columns() const override;
  void step(LawStep& io) noexcept override;

 private:
  CscMlDobSlaveLaw law_;
  ExtendedStateObserver obs_;
  double u_prev_ = 0.0, y_prev_ = 0.0, t_prev_ = 0.0;
  double x_ref_ = 0.0, s_ref_prev_ = 0.0;
  bool started_ = false;
};

class CscMultilateralDobArchitecture final : public Architecture {
 public:
  CSC_ARCHITECTURE_INTERFACE("csc_multilateral_dob");

  const design::CscMultilateralParams& params() const noexcept { return control_.params(); }
  const design::CscMultilateralDesign& design() const noexcept { return control_.design(); }
  const design::CscMultilateralGains& gains() const { return control_.gains(); }
  /// Observer gains (l1, l2, l3) of master j / slave j (0-based) in use.
  const Eigen::Vector3d& L_m(int j) const { return L_m_.at(static_cast<std::size_t>(j)); }
  const Eigen::Vector3d& L_s(int j) const { return L_s_.at(static_cast<std::size_t>(j)); }
  CscMlDobMasterLaw master_law(int j) const;
  CscMlDobSlaveLaw slave_law(int j) const;
  ExtendedStateObserver master_observer(int j) const;
  ExtendedStateObserver slave_observer(int j) const;

 private:
  /// The observers' polynomials, analysis plants and gains, into the report.
  void report_observers(DesignReport& r) const;

  CscMultilateralArchitecture control_;  ///< Ch 11 keys, solver, choice and report parts
  std::vector<design::ObserverPoly> poly_m_, poly_s_;
  std::vector<std::array<std::optional<double>, 3>> given_L_m_, given_L_s_;
  std::vector<Eigen::Vector3d> L_m_, L_s_;
  std::vector<model::JointModel> analysis_m_, analysis_s_;
  std::vector<bool> analysis_given_m_, analysis_given_s_;
  Eigen::VectorXd b_e_;
};

std::unique_ptr<Architecture> make_csc_multilateral_dob_architecture();

}  // namespace csc::control
