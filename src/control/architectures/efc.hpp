// csc-teleop — the error-force-compensated three-channel scheme (thesis Sec 6.2, Eq 6.49/6.50;
// "efc"), the baseline of Fig 6.11. Velocities and the environment force cross the channel:
//
//   operator ──F_h──▶ master ──V_m──────▶ slave
//            ◀──F_r──        ◀──V_s, F_e──
//
//   u_m = (1 + C6) F_h − C_m V_m − C2 F_e(t − T) − C4 V_s(t − T)        (Eq 6.49)
//   u_s = −(1 + C5) F_e − C_s V_s + C1 V_m(t − T)
//   F_r = C2 F_e(t − T)  (the environment force the master applies against the operator)
//
// Discrete time: each compensator p + i/s + d s of Eq (6.50) acts on a velocity sample
// stream v_k (t_k from the law's clock, h = t_k − t_{k−1}), taken as linear between samples
// (first-order hold), for which both updates below are exact:
//   integrator 1/s : I_k = I_{k−1} + h (v_k + v_{k−1}) / 2          (trapezoidal rule; I_0 = 0)
//   derivative s   : realised as N s / (s + N) (N = derivative_filter_rad_s) with the filter
//                    state z' = N (v − z):  a = e^{−N h},
//                    z_k = a z_{k−1} + (1 − a) v_{k−1} + (v_k − v_{k−1}) (1 − (1 − a)/(N h)),
//                    D_k = N (v_k − z_k)   (z_0 = 0: zero history, as the design assumes;
//                    stable for every h and N)
//   output         : p v_k + i I_k + d D_k.
// I ≈ ∫ v is the position (from zero initial conditions): the stability analysis uses the
// positions for the integrator states (which removes the mode I − x at s = 0 that the
// redundant integrator would add) and the continuous filter N s/(s + N) for the derivative.
//
// Design keys (`design:`):
//   master, slave: {a1 (0), a2, b}   plant models (analysis, `plant: nominal`)
//   environment: {k_e, b_e (0)}      analysis only: the laws use the measured F_e
//   T_s                              design delay (default of the master–slave links)
//   xi_m, xi_s, omega_m_rad_s, omega_s_rad_s     Eq (6.50)
//   J_m, J_s                         inertias in input units (default 1/b of the plant)
//   C6 (0), C2 (1 + C6)              force feedthrough / feedback (Eq 6.49/6.50); C5 = −1
//   derivative_filter_rad_s (200)    N of the realised derivative
//   gains: {Cm_p, Cm_i, Cs_p, Cs_i, C1_p, C1_i, C1_d, C4_p, C4_i, C4_d, C2, C6}  (optional,
//       explicit compensator coefficients, e.g. from a tuner)
#pragma once

#include <memory>
#include <type_traits>

#include <Eigen/Dense>

#include "control/architecture.hpp"
#include "control/architecture_kit.hpp"
#include "design/delay_system.hpp"
#include "design/efc.hpp"

namespace csc::control {

/// One compensator p v + i ∫v + d (N s/(s + N)) v in discrete time (see the file comment).
struct EfcCompensator {
  design::VelocityCompensator c{};
  double N = 200.0;  ///< derivative filter, rad/s
  // state
  double I = 0.0, z = 0.0, v_prev = 0.0, t_prev = 0.0;
  bool started = false;

  EfcCompensator() = default;
  EfcCompensator(const design::VelocityCompensator& coeffs, double filter_rad_s) noexcept : c(coeffs), N(filter_rad_s) {}

  /// The continuous compensator's output for velocity v, integral I and filter state z.
  double output(double v, double integral, double filter) const noexcept {
    return c.p * v + c.i * integral + c.d * N * (v - filter);
  }
  /// Filter state derivative z' = N (v − z) (the integral's is I' = v).
  double filter_derivative(double v, double filter) const noexcept { return N * (v - filter); }

  /// Takes sample v at time t_s and returns the output (real-time safe).
  double update(double t_s, double v) noexcept;
};

static_assert(std::is_trivially_copyable_v<EfcCompensator>);

/// The static part of Eq (6.49) (compensator outputs in, inputs out).
struct EfcLaw {
  double C2 = 1.0, C5 = -1.0, C6 = 0.0;
  /// u_m = (1 + C6) F_h − [C_m V_m] − C2 F_e(t − T) − [C4 V_s(t − T)]
  double master_input(double F_h, double Cm_out, double F_e_delayed, double C4_out) const noexcept {
    return (1.0 + C6) * F_h - Cm_out - C2 * F_e_delayed - C4_out;
  }
  /// u_s = −(1 + C5) F_e − [C_s V_s] + [C1 V_m(t − T)]
  double slave_input(double F_e, double Cs_out, double C1_out) const noexcept {
    return -(1.0 + C5) * F_e - Cs_out + C1_out;
  }
  double reflected_force(double F_e_delayed) const noexcept { return C2 * F_e_delayed; }
};

/// The linear delayed loop of plants, compensators and laws (probed from the objects). State
/// (x_m1, x_m2, x_s1, x_s2, z_C4, z_C1): x' = A0 x + A_ms x(t − T_ms) + A_sm x(t − T_sm) + B F_h.
struct EfcLoop {
  design::DelaySystem system;
  Eigen::VectorXd B, c;
};
EfcLoop build_efc_loop(const EfcLaw& law, const EfcCompensator& Cm, const EfcCompensator& C4, const EfcCompensator& Cs,
                       const EfcCompensator& C1, const model::JointModel& master_plant, const model::JointModel& slave_plant,
                       double k_e, double b_e, double T_ms, double T_sm);

class EfcArchitecture final : public Architecture {
 public:
  CSC_ARCHITECTURE_INTERFACE("efc");

  const design::EfcGains& gains() const noexcept { return gains_; }
  double derivative_filter() const noexcept { return N_; }

 private:
  AnalysisPlants plants_;  ///< the analysis plants, environment and design delay
  double N_ = 200;
  design::EfcParams params_{};
  bool gains_given_ = false;
  design::EfcGains gains_{};
};

/// Ports: in[0] operator force F_h, in[1] slave velocity, in[2] slave environment force
/// (both delayed); out[0] master velocity, out[1] reflected force.
class EfcMasterNodeLaw final : public NodeLaw {
 public:
  EfcMasterNodeLaw(const EfcLaw& law, const EfcCompensator& Cm, const EfcCompensator& C4) : law_(law), Cm_(Cm), C4_(C4) {}
  std::vector<std::string> record_columns() const override;
  void step(LawStep& io) noexcept override;

 private:
  EfcLaw law_;
  EfcCompensator Cm_, C4_;
};

/// Ports: in[0] master velocity (delayed); out[0] slave velocity, out[1] environment force.
class EfcSlaveNodeLaw final : public NodeLaw {
 public:
  EfcSlaveNodeLaw(const EfcLaw& law, const EfcCompensator& Cs, const EfcCompensator& C1) : law_(law), Cs_(Cs), C1_(C1) {}
  std::vector<std::string> record_columns() const override;
  void step(LawStep& io) noexcept override;

 private:
  EfcLaw law_;
  EfcCompensator Cs_, C1_;
};

std::unique_ptr<Architecture> make_efc_architecture();

}  // namespace csc::control
