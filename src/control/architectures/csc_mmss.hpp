// csc-teleop — the multi-master / single-slave composite state convergence architecture of
// thesis Ch 10 ("csc_mmss"): k operators drive k masters, one slave follows the weighted
// composite Σ_j α_j s_m^j, every master reflects g_mj r_mj s_s(t − T_mj).
//
//   operatorj ──F_m^j──▶ masterj ──s_m^j, F_m^j──▶ slave        (j = 1 … k)
//             ◀──F_r^j──         ◀──────s_s──────
//
// Nodes: operator1..k, master1..k, slave (in this order). Topics are keyed by the writer node,
// one per stream kind of a role: csc_mmss_operator_force, csc_mmss_master_reflected_force,
// csc_mmss_master_composite, csc_mmss_master_force (instances operator<j> / master<j>),
// csc_mmss_slave_composite; each input port selects its peer's instance. Links: operator<j>_to_master<j>,
// master<j>_to_operator<j> (default 0), master<j>_to_slave (default T_s[j]),
// slave_to_master<j> (default T_m[j]).
//
// Laws (Eq 10.3, see design/csc_mmss.hpp): masters have no k_m term, so k − 1 composite modes
// are marginal (s = 0) and a rest state exists only under equal forces F_m^j/(g_mj r_mj):
// analyse() says "marginal", and the trial runs with that warning.
//
// Design keys (`design:`):
//   masters: [{a1, a2, b}, …]   k nominal master joints (Eq 10.1), 1 ≤ k ≤ 8 (slave ports)
//   slave: {a1, a2, b}           nominal slave joint
//   environment: {k_e, b_e}      nominal F_e = k_e x_s1 + b_e x_s2, compensated in the slave law
//                                (Eq 6.26); r_mj = k_e
//   g_m: [..] | scalar           force-reflection gains g_mj^1 (Eq 10.3; the thesis: 1)
//   alpha: [..]                  authority weights α_1j (Eq 10.7; Σ = 1 expected: warning)
//   lambda_m: [..] | scalar, lambda_s   composites s = x' + λ x (default 1)
//   T_m: [..]                    design delays slave → master j, s (Eq 10.13: T_mj^1)
//   T_s: [..]                    design delays master j → slave, s (Eq 10.13: T_s1^j)
//   q                            composite-error pole s = −q (not stated in Ch 10)
//   gains: {k_s, r_s: [..], g_s: [..]}   explicit gains: the conditions are then not solved
//                                (or r_s1 … r_sk, g_s1 … g_sk one by one: the report's names)
#pragma once

#include <array>
#include <memory>
#include <type_traits>

#include "control/architecture.hpp"
#include "control/architecture_kit.hpp"
#include "design/csc_mmss.hpp"
#include "design/delay_system.hpp"

namespace csc::control {

std::unique_ptr<Architecture> make_csc_mmss_architecture();

/// Most masters: the slave has two inputs per master and at most kMaxPorts inputs.
inline constexpr int kMmssMaxMasters = kMaxPorts / 2;

/// Master j, Eq (10.3):
///   u_m = (−a_m1 x1 − (a_m2 + λ_m) x2)/b_m − g_m r_m s_s(t − T_m) + F_m
/// so that ṡ_m = −b_m g_m r_m s_s(t − T_m) + b_m F_m (Eq 10.4) on the nominal plant.
struct MmssMasterLaw {
  model::JointModel nominal{};
  double lambda = 1.0;
  double c = 0.0;      ///< g_mj r_mj
  double inv_b = 1.0;

  double composite(double x1, double x2) const noexcept { return x2 + lambda * x1; }  // Eq (10.2)
  double input(double x1, double x2, double s_s_delayed, double F_m) const noexcept {
    return inv_b * (-nominal.a1 * x1 - (nominal.a2 + lambda) * x2) - c * s_s_delayed + F_m;
  }
  /// F_r^j = g_mj r_mj s_s(t − T_mj); at rest F_r^j = F_m^j (equal forces).
  double reflected_force(double s_s_delayed) const noexcept { return c * s_s_delayed; }
};

/// The slave, Eq (10.3) with the nominal environment compensated as in Eq (6.26):
///   u_s = ((−a_s1 + b_s k_e) x1 − (a_s2 − b_s b_e + λ_s) x2 + k_s s_s)/b_s
///         + Σ_j r_sj s_m^j(t − T_sj) + Σ_j g_sj F_m^j(t − T_sj)
struct MmssSlaveLaw {
  model::JointModel nominal{};
  double lambda = 1.0;
  double k_s = 0.0;
  double k_e = 0.0, b_e = 0.0;  ///< nominal environment (compensated)
  double inv_b = 1.0;
  int k = 0;
  std::array<double, kMmssMaxMasters> r_s{}, g_s{}, alpha{};

  double composite(double x1, double x2) const noexcept { return x2 + lambda * x1; }  // Eq (10.2)
  /// `s_m_delayed[j]` = s_m^j(t − T_sj), `F_delayed[j]` = F_m^j(t − T_sj).
  double input(double x1, double x2, const double* s_m_delayed, const double* F_delayed) const noexcept {
    const double b = nominal.b;
    double u = inv_b * ((-nominal.a1 + b * k_e) * x1 - (nominal.a2 - b * b_e + lambda) * x2 + k_s * composite(x1, x2));
    for (int j = 0; j < k; ++j)
      u += r_s[static_cast<std::size_t>(j)] * s_m_delayed[j] + g_s[static_cast<std::size_t>(j)] * F_delayed[j];
    return u;
  }
  /// The slave's view of the composite error s_s − Σ_j α_j s_m^j(t − T_sj) (Eq 10.7).
  double composite_error(double s_s, const double* s_m_delayed) const noexcept {
    double e = s_s;
    for (int j = 0; j < k; ++j) e -= alpha[static_cast<std::size_t>(j)] * s_m_delayed[j];
    return e;
  }
};
static_assert(std::is_trivially_copyable_v<MmssMasterLaw>);
static_assert(std::is_trivially_copyable_v<MmssSlaveLaw>);

/// The laws of a design (0-based master index j).
MmssMasterLaw make_mmss_master_law(const design::CscMmssParams& params, const design::CscMmssGains& gains, int j);
MmssSlaveLaw make_mmss_slave_law(const design::CscMmssParams& params, const design::CscMmssGains& gains);

/// The full-state delayed loop built by probing the law objects with the nominal plants and
/// the nominal environment F_e = k_e x_s1 + b_e x_s2: state (x_m1^1, x_m2^1, …, x_m1^k, x_m2^k,
/// x_s1, x_s2), delays T_m (slave → master j) and T_s (master j → slave); B (n×k) maps the
/// constant operator forces (F_m^j(t − T_sj) = F_m^j).
struct MmssLoop {
  design::DelaySystem system;
  Eigen::MatrixXd B;
};
MmssLoop build_mmss_loop(const std::vector<MmssMasterLaw>& masters, const MmssSlaveLaw& slave,
                         const design::CscMmssParams& params, const Eigen::VectorXd& T_m, const Eigen::VectorXd& T_s);

class CscMmssArchitecture final : public Architecture {
 public:
  CSC_ARCHITECTURE_INTERFACE("csc_mmss");

  const design::CscMmssParams& params() const noexcept { return params_; }
  const design::CscMmssGains& gains() const noexcept { return gains_; }
  const design::CscMmssDesign& design() const noexcept { return design_; }

 private:
  design::CscMmssParams params_;
  GivenGains<design::CscMmssGains> given_;  ///< design.gains: used as they are, conditions not solved
  design::CscMmssDesign design_;
  design::CscMmssGains gains_;
};

/// Master node. Ports: in[0] operator force, in[1] slave composite; out[0] master composite,
/// out[1] operator force forwarded, out[2] reflected force.
CSC_NODE_LAW(MmssMasterNodeLaw, MmssMasterLaw);

/// Slave node. Ports: in[2j] master j's composite, in[2j+1] master j's force (delayed);
/// out[0] slave composite.
CSC_NODE_LAW(MmssSlaveNodeLaw, MmssSlaveLaw);

}  // namespace csc::control
