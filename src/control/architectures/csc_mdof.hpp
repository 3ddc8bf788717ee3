// csc-teleop — the multi-DOF composite state convergence architecture of thesis Ch 8
// ("csc_mdof"): two-link arms (Eq 8.1–8.4) whose Coriolis/centrifugal and gravity terms the
// laws cancel (Eq 8.9/8.10, with delay Eq 8.21/8.22), CSC gains per joint (Theorem 8.1,
// Eq 8.19) and the delay-independent LMI of Theorem 8.3 (Eq 8.24, DSDP).
//
//   operator ──F_m (2)──▶ master ──S_m, F_m (2 each)──▶ slave
//            ◀──F_r (2)──        ◀──────S_s (2)───────
//
// Every port carries one value per joint (width 2). The slave law cancels the contact torque
// with the MEASURED F_e: the slave device's force channel (DeviceState::force, one per joint;
// two_link_arm_sim provides it).
//
// Trial keys (`design:`); "per joint" keys take one number for every joint or a list of two:
//   master_arm, slave_arm: {m1_kg, m2_kg, l1_m, l2_m (l1_m), g_m_s2 (9.81)}  NOMINAL arms the
//       cancellation terms use (the same keys as the two_link_arm_sim device's `arm`; a YAML
//       anchor shares them). Sec 8.2: m1 = m2 = 2 kg, l = 1 m.
//   B_m, B_s          per joint: composite input gains of Eq 8.11/8.12 (design choices, not
//                     plant parameters; Sec 8.2 reproduced by B_m = 0.2, B_s = 1), rad/(s²·N·m)
//   environment: {k_e}  per joint nominal stiffness, N·m/rad (only through R_m = K_f K_e)
//   k_f               per joint force-feedback gain: R_m = K_f K_e
//   lambda_m, lambda_s  per joint composite constants (1), 1/s: q_s = Λ_s⁻¹ Λ_m q_m at rest
//   p, q              per joint poles: P = diag(p) (composite master), Q = diag(q) (error), 1/s
//   T_s               design one-way delay, s (default link delay; Theorem 8.3 is delay independent)
//   lmi: required | report   an infeasible Eq 8.24 is an error (required: the default when
//                     T_s > 0, as Remark 8.2 uses the LMI to admit the gains with delay) or a warning
//   gains: {K_m_1, K_m_2, K_s_1, K_s_2, R_s_1, R_s_2, G2_1, G2_2, R_m_1, R_m_2 (k_f k_e)}
//                     explicit gains (the report's names): Theorem 8.1 is then not solved
//
// Recorded columns (j = 1, 2 the joint; the first index keeps the Ch 6 meaning 1 = position,
// 2 = velocity): master x_m1_jj, x_m2_jj, s_m_jj, s_s_delayed_jj, F_m_jj, F_r_jj, u_m_jj;
// slave x_s1_jj, x_s2_jj, s_s_jj, s_m_delayed_jj, F_m_delayed_jj, F_e_jj, u_s_jj, e_s_jj.
#pragma once

#include <memory>
#include <type_traits>

#include <Eigen/Dense>

#include "control/architecture.hpp"
#include "control/architecture_kit.hpp"
#include "design/csc_mdof.hpp"
#include "design/delay_system.hpp"
#include "model/two_link_arm.hpp"

namespace csc::control {

std::unique_ptr<Architecture> make_csc_mdof_architecture();

using Vec2 = Eigen::Vector2d;

/// Master law, Eq (8.21) (Eq 8.9 at T = 0) on the nominal arm:
///   u_m = C_m q' + G_m + (M_m B_m − I) F_m + M_m (−Λ_m q' + K_m S_m + B_m R_m S_s(t − T))
/// which makes S_m' = K_m S_m + B_m R_m S_s(t − T) + B_m F_m (Eq 8.11) when the operator
/// torque F_m acts on the arm as in Eq 8.1. Real-time: noexcept, fixed-size, no allocation.
struct CscMdofMasterLaw {
  model::TwoLinkArmModel arm{};  ///< nominal master arm
  Vec2 lambda = Vec2::Ones();    ///< diag Λ_m, 1/s
  Vec2 K_m = Vec2::Zero();
  Vec2 B_m = Vec2::Zero();
  Vec2 R_m = Vec2::Zero();

  /// S_m = q' + Λ_m q (Eq 8.5).
  Vec2 composite(const Vec2& q, const Vec2& qd) const noexcept { return qd + lambda.cwiseProduct(q); }
  /// Eq (8.21), N·m.
  Vec2 input(const Vec2& q, const Vec2& qd, const Vec2& S_s_delayed, const Vec2& F_m) const noexcept {
    const Eigen::Matrix2d M = arm.inertia(q);
    const Vec2 v = -lambda.cwiseProduct(qd) + K_m.cwiseProduct(composite(q, qd)) +
                   B_m.cwiseProduct(R_m.cwiseProduct(S_s_delayed));
    return arm.coriolis(q, qd) * qd + arm.gravity(q) + M * B_m.cwiseProduct(F_m) - F_m + M * v;
  }
  /// Force-feedback channel F_r = R_m S_s(t − T) per joint (the operator renders −F_r). At
  /// rest F_r = R_m S_s = K_f Λ_s F_e.
  Vec2 reflected_force(const Vec2& S_s_delayed) const noexcept { return R_m.cwiseProduct(S_s_delayed); }
};

/// Slave law, Eq (8.22) (Eq 8.10 at T = 0) on the nominal arm with the measured F_e:
///   u_s = C_s q' + G_s + F_e + M_s (−Λ_s q' + K_s S_s + B_s R_s S_m(t − T) + B_s G2 F_m(t − T))
/// which makes S_s' = K_s S_s + B_s R_s S_m(t − T) + B_s G2 F_m(t − T) (Eq 8.12). The thesis
/// writes F_m undelayed in Eq 8.22 under its constant-force assumption; the slave can only
/// have F_m(t − T), which is what it receives.
struct CscMdofSlaveLaw {
  model::TwoLinkArmModel arm{};  ///< nominal slave arm
  Vec2 lambda = Vec2::Ones();    ///< diag Λ_s, 1/s
  Vec2 K_s = Vec2::Zero();
  Vec2 B_s = Vec2::Zero();
  Vec2 R_s = Vec2::Zero();
  Vec2 G2 = Vec2::Zero();

  /// S_s = q' + Λ_s q (Eq 8.6).
  Vec2 composite(const Vec2& q, const Vec2& qd) const noexcept { return qd + lambda.cwiseProduct(q); }
  /// Eq (8.22), N·m. `F_e` is the measured contact torque per joint.
  Vec2 input(const Vec2& q, const Vec2& qd, const Vec2& F_e, const Vec2& S_m_delayed, const Vec2& F_m_delayed) const noexcept {
    const Vec2 v = -lambda.cwiseProduct(qd) + K_s.cwiseProduct(composite(q, qd)) +
                   B_s.cwiseProduct(R_s.cwiseProduct(S_m_delayed)) + B_s.cwiseProduct(G2.cwiseProduct(F_m_delayed));
    return arm.coriolis(q, qd) * qd + arm.gravity(q) + F_e + arm.inertia(q) * v;
  }
};

/// The linear delayed loop the laws make on the arms they cancel, built by probing the law
/// objects (control/loop_analysis.hpp), x = [q_m, q_m', q_s, q_s'] (8 states):
///   x' = A0 x + A_ms x(t − T_ms) + A_sm x(t − T_sm) + B F_m + c
/// and its reduction to the composite coordinates Z = (S_m, S_m − S_s) of Eq 8.23.
struct CscMdofLoop {
  design::DelaySystem system;  ///< A0; delayed = {A_ms at T_ms, A_sm at T_sm}
  Eigen::MatrixXd B;           ///< 8 × 2: F_m (now at the master, delayed at the slave: constant)
  Eigen::VectorXd c;           ///< affine offset (0 when the cancellation is exact)
  double nonlinearity = 0.0;   ///< max |f(z) − (J z + c)| over random probes (0: exactly linear)
  design::CscMdofCompositeSystem composite;  ///< Z-system reduced from the loop
  double reduction_residual = 0.0;           ///< ‖C_Z A − Â C_Z‖ of that reduction (0: exact)
};

/// `env_k`, `env_b`: the environment the slave arm touches (its force is measured and cancelled).
CscMdofLoop build_csc_mdof_loop(const CscMdofMasterLaw& master, const CscMdofSlaveLaw& slave,
                                const model::TwoLinkArmModel& master_arm, const model::TwoLinkArmModel& slave_arm,
                                const Vec2& env_k, const Vec2& env_b, double T_ms, double T_sm);

class CscMdofArchitecture final : public Architecture {
 public:
  CSC_ARCHITECTURE_INTERFACE("csc_mdof");

  const design::CscMdofParams& params() const noexcept { return params_; }
  const design::CscMdofDesign& design() const noexcept { return design_; }
  const model::TwoLinkArmParams& master_arm() const noexcept { return master_arm_; }
  const model::TwoLinkArmParams& slave_arm() const noexcept { return slave_arm_; }
  CscMdofMasterLaw master_law() const noexcept;
  CscMdofSlaveLaw slave_law() const noexcept;

 private:
  design::CscMdofParams params_;
  model::TwoLinkArmParams master_arm_{}, slave_arm_{};
  bool lmi_required_ = true;
  GivenGains<design::CscMdofGains> given_;  ///< design.gains: used as they are, Theorem 8.1 not solved
  design::CscMdofDesign design_;
};

/// Master node law. Ports: in[0] operator force (2), in[1] slave composite (2); out[0] master
/// composite, out[1] operator force forwarded, out[2] reflected force (2 each). The device
/// command is u_m + F_m: the operator's torque of Eq 8.1, which a simulated master arm does
/// not receive physically (as Ch 6/7's laws add F_m to the command).
CSC_NODE_LAW(CscMdofMasterNodeLaw, CscMdofMasterLaw);

/// Slave node law. Ports: in[0] master composite, in[1] operator force (delayed, 2 each);
/// out[0] slave composite (2). F_e = the device's force channel.
CSC_NODE_LAW(CscMdofSlaveNodeLaw, CscMdofSlaveLaw);

}  // namespace csc::control
