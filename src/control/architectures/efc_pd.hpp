// csc-teleop — EFC-PD: PD control on delayed positions with environment force compensation
// at the slave (thesis Sec 9.4, Eq 9.28/9.29; "efc_pd"), the baseline of Figs 9.8/9.9.
//
//   operator ──F_m──▶ master ──(y_m, ẏ_m)──▶ slave
//            ◀──F_r──        ◀──(y_s, ẏ_s)──
//
//   e_m = y_s(t − T) − y_m,   e_s = y_m(t − T) − y_s                      (Eq 9.28)
//   u_m = F_m + k_pm e_m + k_dm ė_m,   u_s = k_ps e_s + k_ds ė_s + τ_e,   (Eq 9.29)
//   τ_e = F_e (the measured environment force; `environment_compensation: false` drops it),
//   recorded as e_m_law, e_s_law (not the e_m = x_m1 − x_s1 of the ITAE, Eq 6.51/9.30),
//   F_r = −(k_pm e_m + k_dm ė_m) (the coupling force the operator feels; rendered as −F_r).
// ė uses the sender's velocity carried with its position (the derivative of the delayed
// position is the delayed velocity, so no differentiator is needed). The print's u_m has no
// operator force: the (virtual) master is driven through its input, as in every architecture
// here, so u_m adds F_m.
//
// With τ_e cancelling the environment exactly, the loop has an eigenvalue at s = 0 (a common
// displacement of both positions is an equilibrium): the report says "marginal" and gives no
// steady state; under a constant force the pair creeps slowly. That is the printed scheme.
// On the Eq (9.25) plants the master rests (nearly) where b_m (F_m + k_pm e_m) = a_m1 x_m sin x_m,
// so F_r = F_m − a_m1 x_m sin x_m / b_m, not F_m. Without τ_e the linear loop has a unique rest
// state: x_m − x_s = F_m / k_pm and F_e = (k_ps / k_pm) F_m (≈ 3e-5 F_m with Eq 9.31: the GA's
// k_ps = 0.0005 transmits almost no force unless τ_e supplies it).
//
// Design keys (`design:`): master, slave {a1 (0), a2, b} (analysis, `plant: nominal`),
// environment {k_e, b_e (0)} (analysis), T_s, environment_compensation (true),
// gains: {k_pm, k_dm, k_ps, k_ds} (Eq 9.31 prints the thesis' GA values).
#pragma once

#include <memory>
#include <type_traits>

#include <Eigen/Dense>

#include "control/architecture.hpp"
#include "control/architecture_kit.hpp"
#include "design/delay_system.hpp"
#include "design/efc.hpp"

namespace csc::control {

struct EfcPdLaw {
  design::EfcPdGains g{};
  double tau_e_gain = 1.0;  ///< 1: τ_e = F_e; 0: no compensation
  /// Eq (9.29) master, e_m = y_s(t − T) − y_m, ė_m = ẏ_s(t − T) − ẏ_m.
  double master_coupling(double e, double e_dot) const noexcept { return g.k_pm * e + g.k_dm * e_dot; }
  double master_input(double F_m, double e, double e_dot) const noexcept { return F_m + master_coupling(e, e_dot); }
  /// Eq (9.29) slave, e_s = y_m(t − T) − y_s.
  double slave_input(double e, double e_dot, double F_e) const noexcept {
    return g.k_ps * e + g.k_ds * e_dot + tau_e_gain * F_e;
  }
  double reflected_force(double e, double e_dot) const noexcept { return -master_coupling(e, e_dot); }
};
static_assert(std::is_trivially_copyable_v<EfcPdLaw>);

/// The linear delayed loop, state (x_m1, x_m2, x_s1, x_s2), probed from the law object.
struct EfcPdLoop {
  design::DelaySystem system;
  Eigen::VectorXd B, c;
};
EfcPdLoop build_efc_pd_loop(const EfcPdLaw& law, const model::JointModel& master_plant,
                            const model::JointModel& slave_plant, double k_e, double b_e, double T_ms, double T_sm);

class EfcPdArchitecture final : public Architecture {
 public:
  CSC_ARCHITECTURE_INTERFACE("efc_pd");

  const EfcPdLaw& law() const noexcept { return law_; }

 private:
  AnalysisPlants plants_;  ///< the analysis plants, environment and design delay
  EfcPdLaw law_{};
};

/// Ports: in[0] operator force, in[1] slave state (y_s, ẏ_s) delayed; out[0] master state,
/// out[1] reflected force.
CSC_NODE_LAW(EfcPdMasterNodeLaw, EfcPdLaw);

/// Ports: in[0] master state (y_m, ẏ_m) delayed; out[0] slave state.
CSC_NODE_LAW(EfcPdSlaveNodeLaw, EfcPdLaw);

std::unique_ptr<Architecture> make_efc_pd_architecture();

}  // namespace csc::control
