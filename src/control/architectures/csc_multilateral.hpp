// csc-teleop — the generalized composite state convergence architecture for k masters × l
// slaves of thesis Ch 11 as a selectable architecture ("csc_multilateral"): design keys, the
// k + l + 2kl gains of design/csc_multilateral, the report, and the nodes
//
//   operatorj ──F_m^j──▶ masterj ──s_m^j, F_m^j──▶ every slave i   (delay T_si^j)
//             ◀──F_r^j──         ◀────s_s^i─────── every slave i   (delay T_mj^i)
//
// Node names: operator1..k, master1..k, slave1..l (roles operator, master, slave; operatorj
// drives masterj only). Topics are keyed: one per stream kind of a
// role (csc_ml_master_composite, …) with one instance per writer node (master1, master2, …);
// each input port selects its peer's instance (Eq 11.4/11.5 sum over those ports).
//
// Design keys (`design:`; the letters of Ch 11, not those of other chapters):
//   masters: list of k maps {a1 [1/s²], a2 [1/s], b, lambda [1/s] (default 1),
//            k_f: l numbers or one (k_fj^i, force-feedback gain slave i → this master j;
//                 r_mj^i = k_fj^i k_e^i), T_from_slaves_s: l numbers or one (T_mj^i, s)}
//   slaves:  list of l maps {a1, a2, b, lambda, k_e [N·m/rad] (environment stiffness,
//            compensated in the slave law as Eq 6.26 does), b_e [N·m·s/rad] (default 0),
//            alpha: k numbers or one (authority factors α_sj^i, Eq 11.1/11.15; Σ ≠ 1 warns),
//            T_from_masters_s: k numbers or one (T_sj^i, s)}
//   p: k composite-master poles, q: l composite-error poles (positive: s = −p, s = −q)
//   condition: per_block (default) | product          (Eq 11.19, see design/csc_multilateral.hpp)
//   delay_model: discarded (default, as the thesis) | taylor   (Eq 11.8–11.17 in the design)
//   solution: {index: i} or {initial_guess: {gains as in design.gains}}   (default: the rule)
//   gains: {k_m1.., k_s1.., r_s<j>_<i>, G_s<j>_<i> (slave j, master i), r_m<j>_<i> (master j,
//           slave i; default k_f k_e)} — explicit gains, the conditions are then not solved
//           (and design.solution is ignored, with a warning).
// The design delays T_from_* are the default injected link delays (links.masteri_to_slavej,
// links.slavei_to_masterj); operator links default to 0.
//
// Runtime limits (ports per node, control::kMaxPorts = 16): k ≤ 8 (a slave has 2k inputs),
// l ≤ 15 (a master has 1 + l inputs).
#pragma once

#include <array>
#include <memory>
#include <string>

#include "control/architecture.hpp"
#include "control/architecture_kit.hpp"
#include "design/csc_multilateral.hpp"

namespace csc::control {

inline constexpr int kMlMaxMasters = kMaxPorts / 2;  // a slave takes s_m^i and F_m^i from each
inline constexpr int kMlMaxSlaves = kMaxPorts - 1;   // a master takes F_m and s_s^i from each

/// Master j, Eq (11.4):
///   u_m = (1/b_m)(−a_m1 x1 − (a_m2 + λ_m) x2 + k_m s_m) + Σ_i r_m^i s_s^i(t − T_m^i) + F_m
/// which makes s_m' = k_m s_m + b_m Σ_i r_m^i s_s^i(t − T_m^i) + b_m F_m (Eq 11.6).
struct CscMlMasterLaw {
  model::JointModel nominal{};
  double lambda = 1.0, k_m = 0.0, inv_b = 1.0;
  int l = 0;
  std::array<double, kMlMaxSlaves> r_m{};  ///< r_mj^i = k_fj^i k_e^i

  double composite(double x1, double x2) const noexcept { return x2 + lambda * x1; }  // Eq (11.3)
  /// F_r = Σ_i r_m^i s_s^i(t − T_m^i): the force channel to the operator (renders −F_r). At
  /// rest s_s^i = λ_s^i x_s^i, so F_r = Σ_i k_f^i λ_s^i F_e^i (Fig 11.5: 0.1 Σ F_e).
  double reflected_force(const double* s_s_delayed) const noexcept {
    double f = 0.0;
    for (int i = 0; i < l; ++i) f += r_m[static_cast<std::size_t>(i)] * s_s_delayed[i];
    return f;
  }
  double input(double x1, double x2, const double* s_s_delayed, double F_m) const noexcept {
    return inv_b * (-nominal.a1 * x1 - (nominal.a2 + lambda) * x2 + k_m * composite(x1, x2)) +
           reflected_force(s_s_delayed) + F_m;
  }
};

/// Slave j, Eq (11.5) with the environment compensation of Eq (6.26) (nominal k_e, b_e):
///   u_s = (1/b_s)((−a_s1 + b_s k_e) x1 − (a_s2 − b_s b_e + λ_s) x2 + k_s s_s)
///         + Σ_i r_s^i s_m^i(t − T_s^i) + Σ_i G_s^i F_m^i(t − T_s^i)
/// which makes s_s' = k_s s_s + b_s Σ r_s^i s_m^i(t − T) + b_s Σ G_s^i F_m^i(t − T) (Eq 11.7)
/// on the nominal plant against the nominal environment F_e = k_e x1 + b_e x2 (Ch 11 states
/// the plants without F_e; with this compensation its closed loop is exactly Eq 11.7).
struct CscMlSlaveLaw {
  model::JointModel nominal{};
  double lambda = 1.0, k_s = 0.0, inv_b = 1.0, k_e = 0.0, b_e = 0.0;
  int k = 0;
  std::array<double, kMlMaxMasters> r_s{}, G_s{}, alpha{};

  double composite(double x1, double x2) const noexcept { return x2 + lambda * x1; }  // Eq (11.3)
  /// The composite reference this slave tracks, s_s,ref = Σ_i α^i s_m^i (Sec 11.3), from the
  /// delayed composites it receives.
  double reference(const double* s_m_delayed) const noexcept {
    double s = 0.0;
    for (int i = 0; i < k; ++i) s += alpha[static_cast<std::size_t>(i)] * s_m_delayed[i];
    return s;
  }
  double input(double x1, double x2, const double* s_m_delayed, const double* F_m_delayed) const noexcept {
    const double b = nominal.b;
    double u = inv_b * ((-nominal.a1 + b * k_e) * x1 - (nominal.a2 - b * b_e + lambda) * x2 + k_s * composite(x1, x2));
    for (int i = 0; i < k; ++i)
      u += r_s[static_cast<std::size_t>(i)] * s_m_delayed[i] + G_s[static_cast<std::size_t>(i)] * F_m_delayed[i];
    return u;
  }
};

/// Ports: in[0] operator force, in[1 + i] composite of slave i + 1; out[0] composite,
/// out[1] operator force forwarded to the slaves, out[2] reflected force to the operator.
CSC_NODE_LAW(CscMlMasterNodeLaw, CscMlMasterLaw);

/// Ports: in[2i] composite of master i + 1, in[2i + 1] its operator force (both delayed);
/// out[0] composite. Records the composite reference Σ α s_m and the position reference
/// x_ref it implies (x_ref' + λ_s x_ref = s_s,ref, integrated exactly over each period: at
/// rest x_ref = λ_s⁻¹ Σ α λ_m x_m, Sec 11.2) and the tracking errors.
class CscMlSlaveNodeLaw final : public NodeLaw {
 public:
  explicit CscMlSlaveNodeLaw(const CscMlSlaveLaw& law) : law_(law) {}
  std::vector<std::string> record_columns() const override;
  void step(LawStep& io) noexcept override;

 private:
  CscMlSlaveLaw law_;
  double x_ref_ = 0.0, s_ref_prev_ = 0.0, t_prev_ = 0.0;
  bool started_ = false;
};

/// The fields the master laws of Ch 11 (Eq 11.4) and Ch 12 (Eq 12.3) share, for master j
/// (0-based): its nominal model, λ_m, k_m, 1/b and r_m^j of every slave.
template <class Law>
Law ml_master_law(const design::CscMultilateralParams& P, const design::CscMultilateralGains& g, int j) {
  Law m;
  m.nominal = P.masters[static_cast<std::size_t>(j)];
  m.lambda = P.lambda_m(j);
  m.k_m = g.k_m(j);
  m.inv_b = 1.0 / m.nominal.b;
  m.l = P.l();
  for (int i = 0; i < P.l(); ++i) m.r_m[static_cast<std::size_t>(i)] = g.r_m(j, i);
  return m;
}

/// The fields the slave laws of Ch 11 (Eq 11.5) and Ch 12 (Eq 12.4) share, for slave j:
/// its nominal model, λ_s, k_s, 1/b and r_s^j, G_s^j, α_j of every master.
template <class Law>
Law ml_slave_law(const design::CscMultilateralParams& P, const design::CscMultilateralGains& g, int j) {
  Law s;
  s.nominal = P.slaves[static_cast<std::size_t>(j)];
  s.lambda = P.lambda_s(j);
  s.k_s = g.k_s(j);
  s.inv_b = 1.0 / s.nominal.b;
  s.k = P.k();
  for (int i = 0; i < P.k(); ++i) {
    s.r_s[static_cast<std::size_t>(i)] = g.r_s(j, i);
    s.G_s[static_cast<std::size_t>(i)] = g.G_s(j, i);
    s.alpha[static_cast<std::size_t>(i)] = P.alpha(j, i);
  }
  return s;
}

class CscMultilateralArchitecture final : public Architecture {
 public:
  CSC_ARCHITECTURE_INTERFACE("csc_multilateral");

  const design::CscMultilateralParams& params() const noexcept { return params_; }
  const design::CscMultilateralDesign& design() const noexcept { return design_; }
  const design::CscMultilateralGains& gains() const { return design_.chosen_solution().gains; }
  /// The runtime laws of master j / slave j (0-based) for the chosen gains.
  CscMlMasterLaw master_law(int j) const;
  CscMlSlaveLaw slave_law(int j) const;

 private:
  design::CscMultilateralParams params_;
  design::CscMultilateralOptions options_;
  Eigen::VectorXd b_e_;  ///< nominal environment damping per slave (compensated)
  GivenGains<design::CscMultilateralGains> given_;  ///< design.gains: used as they are, conditions not solved
  bool solution_ignored_ = false;  ///< design.solution present but design.gains win
  design::CscMultilateralDesign design_;
};

std::unique_ptr<Architecture> make_csc_multilateral_architecture();

}  // namespace csc::control
