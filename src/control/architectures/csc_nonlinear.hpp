// csc-teleop — the nonlinear composite state convergence architecture of thesis Ch 7
// ("csc_nonlinear"): pendulum master and slave (Eq 7.1) feedback-linearized (Eq 7.7), CSC on
// the linearized plants (Theorem 7.2, T = 0; Theorem 7.3 with the corrections documented in
// design/csc_nonlinear.hpp, T > 0), motion scaling x_s = (λ_m/λ_s) x_m at rest.
//
//   operator ──F_m──▶ master ──s_m, F_m──▶ slave
//            ◀──F_r──        ◀────s_s─────
//
// Trial keys (`design:`):
//   master, slave: {J_kgm2, b_Nms, m_kg, l_m, g_m_s2 (9.81)}  nominal pendulums (Eq 7.1),
//       the same names as the pendulum_sim device; b is VISCOUS FRICTION here (Ch 6's b is
//       an input gain). Eq (7.29): J = 0.33 m l².
//   environment: {k_e, b_e (0), compensation: nominal | measured (nominal)}  the slave law
//       adds F_e to its command (Eq 7.1: u_s = u'_s − F_e): `nominal` adds k_e x_s1 + b_e x_s2,
//       `measured` the device's force channel (the device must have one; pendulum_sim with
//       an environment does). r_m = k_f k_e uses the nominal k_e.
//   k_f, lambda_m (1), lambda_s (1), T_s, p (or `full_reflection`: p = r_m/(1 + T r_m)), q.
//   gains: {G2, k_m, k_s, r_s, r_m (k_f k_e)}  explicit gains: the conditions are not solved.
//   zoh_compensation (true)  sampled-data form of Eq (7.7) (see below) — OUR ADDITION, not
//       in the thesis; false runs Eq (7.7) literally with the sampled state.
//
// Sampled-data note. The laws run at the loop rate with the command held over the period h
// (zero-order hold); Eq (7.7) is continuous. The master of Eq (7.29) is stiff: its friction
// pole a = b_m/J_m = 10/0.0132 = 758 1/s is comparable to 1/h at 1 kHz. Cancelling b x2 and
// m g l sin x1 with the values sampled at the start of the period then fails within it: the
// velocity gains only (1 − e^{−ah})/(ah) = 0.70 of h·v, and the stale gravity term acts as an
// extra damping (m g l/J)·h/2 = 0.074 1/s. The literal law is 13 % off Fig 7.2 at t = 0.5 s
// (1.3 % at 10 kHz). With zoh_compensation the command is chosen so that one held period of
// the nominal pendulum reproduces the double integrator x2(t + h) = x2 + h v to first order:
//   u = b x2 + m g l sin(x1 + τ x2) + J κ v  (+ F̂_e(x1 + τ x2, x2) at the slave),
//   κ = ah / (1 − e^{−ah}),  τ = h − 1/a + h e^{−ah} / (1 − e^{−ah})   (a = (b + b_e)/J),
// τ being the mean time of the period weighted by e^{−a(h−t)} (τ → h/2 as a → 0). κ → 1 and
// τ → 0 as h → 0: the design and the stability report are those of the continuous loop.
// What no held command can undo: an UNMODELLED torque d (actual ≠ nominal pendulum) also
// acts only through the within-period friction, moving x2 by d h/(J κ) per period instead of
// d h/J; the sampled stiff master therefore rests where J κ v = d, not J v = d as in the
// continuous loop (with the literal law its rest point is the continuous one but every
// transient is 30 % slow). tests/unit/test_csc_nonlinear_sim.cpp checks both.

#pragma once

#include <cmath>
#include <cstdint>
#include <memory>
#include <type_traits>

#include <Eigen/Dense>

#include "control/architecture.hpp"
#include "control/architecture_kit.hpp"
#include "design/csc_nonlinear.hpp"

namespace csc::control {

std::unique_ptr<Architecture> make_csc_nonlinear_architecture();

/// κ and τ of the sampled-data note for a hold of h s; {1, 0} is the continuous law.
struct ZohCorrection {
  double kappa = 1.0;  ///< input-gain correction
  double tau = 0.0;    ///< s: the state is predicted τ ahead for the cancelled terms
};
/// a ≥ 0 (1/s), h ≥ 0 (s).
inline ZohCorrection zoh_correction(double a, double h) noexcept {
  if (!(h > 0.0)) return {};
  const double x = a * h;
  if (!(x > 1e-6)) return {1.0 + 0.5 * x, 0.5 * h * (1.0 + x / 6.0)};  // series, |error| ~ x²
  const double em = -std::expm1(-x);  // 1 − e^{−x}
  return {x / em, h - 1.0 / a + h * std::exp(-x) / em};
}

/// Master law, Eq (7.7) with the virtual input of Eq (7.22) (Eq 7.14 at T = 0):
///   v_m = −λ_m x_m2 + k_m s_m + r_m s_s(t − T) + F_m
///   u_m = b_m x_m2 + m_m g l_m sin x_m1 + J_m v_m          (nominal b, m, l, J)
/// which makes s_m' = k_m s_m + r_m s_s(t − T) + F_m (Eq 7.24) on the nominal pendulum. The
/// operator force reaches the master only through v_m: the simulated master receives no
/// physical operator torque, so the device command is the whole u_m (= u'_m + F_m of Eq 7.1).
struct CscNonlinearMasterLaw {
  design::PendulumModel nominal{};
  double mgl = 0.0;     ///< m g l of the nominal model, N·m
  double lambda = 1.0;  ///< λ_m, 1/s
  double k_m = 0.0;
  double r_m = 0.0;

  /// s_m = x_m2 + λ_m x_m1 (Eq 7.12)
  double composite(double x1, double x2) const noexcept { return x2 + lambda * x1; }
  /// Eq (7.22), rad/s².
  double virtual_input(double x1, double x2, double s_s_delayed, double F_m) const noexcept {
    return -lambda * x2 + k_m * composite(x1, x2) + r_m * s_s_delayed + F_m;
  }
  /// Eq (7.7): the torque command, N·m; `z` = zoh(h) (default: the continuous law).
  double input(double x1, double x2, double s_s_delayed, double F_m, ZohCorrection z = {}) const noexcept {
    return nominal.b * x2 + mgl * std::sin(x1 + z.tau * x2) +
           nominal.J * z.kappa * virtual_input(x1, x2, s_s_delayed, F_m);
  }
  /// The sampled-data correction for a hold of h s (a = b_m/J_m).
  ZohCorrection zoh(double h) const noexcept { return zoh_correction(nominal.b / nominal.J, h); }
  /// Force-feedback channel F_r = r_m s_s(t − T) (the operator renders −F_r). At rest
  /// F_r = k_f λ_s F_e and F_r/F_m = r_m / (p (1 + T r_m)).
  double reflected_force(double s_s_delayed) const noexcept { return r_m * s_s_delayed; }
};

enum class EnvironmentCompensation : std::uint8_t { Nominal, Measured };

/// Slave law, Eq (7.7) with the virtual input of Eq (7.23):
///   v_s = −λ_s x_s2 + k_s s_s + r_s s_m(t − T) + G2 F_m(t − T)
///   u_s = b_s x_s2 + m_s g l_s sin x_s1 + J_s v_s,   command u'_s = u_s + F̂_e
/// (Eq 7.1: u_s = u'_s − F_e), F̂_e = k_e x_s1 + b_e x_s2 (nominal) or the measured force.
struct CscNonlinearSlaveLaw {
  design::PendulumModel nominal{};
  double mgl = 0.0;
  double lambda = 1.0;  ///< λ_s, 1/s
  double k_s = 0.0;
  double r_s = 0.0;
  double G2 = 0.0;
  double k_e = 0.0;     ///< nominal environment (compensation = Nominal)
  double b_e = 0.0;
  EnvironmentCompensation compensation = EnvironmentCompensation::Nominal;

  /// s_s = x_s2 + λ_s x_s1 (Eq 7.12)
  double composite(double x1, double x2) const noexcept { return x2 + lambda * x1; }
  /// Eq (7.23), rad/s².
  double virtual_input(double x1, double x2, double s_m_delayed, double F_m_delayed) const noexcept {
    return -lambda * x2 + k_s * composite(x1, x2) + r_s * s_m_delayed + G2 * F_m_delayed;
  }
  /// The environment force the law compensates, N·m (`x1` as predicted by the caller).
  double compensated_force(double x1, double x2, double F_e_measured) const noexcept {
    return compensation == EnvironmentCompensation::Measured ? F_e_measured : k_e * x1 + b_e * x2;
  }
  /// Eq (7.7) plus the environment: the actuator torque u'_s, N·m; `z` = zoh(h).
  double input(double x1, double x2, double s_m_delayed, double F_m_delayed, double F_e_measured,
               ZohCorrection z = {}) const noexcept {
    const double x1p = x1 + z.tau * x2;
    return nominal.b * x2 + mgl * std::sin(x1p) + nominal.J * z.kappa * virtual_input(x1, x2, s_m_delayed, F_m_delayed) +
           compensated_force(x1p, x2, F_e_measured);
  }
  /// The sampled-data correction, a = (b_s + b_e)/J_s (the environment damping is cancelled
  /// with the sampled x2 too).
  ZohCorrection zoh(double h) const noexcept { return zoh_correction((nominal.b + b_e) / nominal.J, h); }
};

static_assert(std::is_trivially_copyable_v<CscNonlinearMasterLaw>);
static_assert(std::is_trivially_copyable_v<CscNonlinearSlaveLaw>);

CscNonlinearMasterLaw make_csc_nonlinear_master_law(const design::CscNonlinearParams& P,
                                                    const design::CscNonlinearGains& g) noexcept;
CscNonlinearSlaveLaw make_csc_nonlinear_slave_law(const design::CscNonlinearParams& P, const design::CscNonlinearGains& g,
                                                  EnvironmentCompensation c) noexcept;

/// The closed loop the two laws produce on the NOMINAL pendulums they cancel and the nominal
/// environment (with `Measured` compensation the sensor is taken to read that environment),
/// built by probing the law objects (probe_affine; exact there because the cancellation makes
/// the loop linear). x = [x_m1, x_m2, x_s1, x_s2]:
///   x' = A0 x + A_ms x(t − T_ms) + A_sm x(t − T_sm) + B F_m + c
/// (F_m constant, so F_m(t − T_ms) = F_m lives in B). With other plants the loop is
/// nonlinear and not covered by this model.
struct CscNonlinearLoop {
  design::DelaySystem system;  ///< delayed = {A_ms at T_ms, A_sm at T_sm}
  Eigen::Vector4d B = Eigen::Vector4d::Zero();
  Eigen::Vector4d c = Eigen::Vector4d::Zero();
};
CscNonlinearLoop build_csc_nonlinear_loop(const CscNonlinearMasterLaw& master, const CscNonlinearSlaveLaw& slave,
                                          double T_ms, double T_sm);

class CscNonlinearArchitecture final : public Architecture {
 public:
  CSC_ARCHITECTURE_INTERFACE("csc_nonlinear");

  const design::CscNonlinearParams& params() const noexcept { return params_; }
  const design::CscNonlinearDesign& design() const noexcept { return design_; }
  EnvironmentCompensation compensation() const noexcept { return compensation_; }

 private:
  design::CscNonlinearParams params_;
  EnvironmentCompensation compensation_ = EnvironmentCompensation::Nominal;
  bool p_full_reflection_ = false;
  bool zoh_compensation_ = true;
  GivenGains<design::CscNonlinearGains> given_;  ///< design.gains: used as they are, conditions not solved
  design::CscNonlinearDesign design_;
};

/// The hold period h a node law predicts for its command: the last interval between its
/// ticks (the loop period; 0 before the second tick, where κ = 1).
struct HoldPeriod {
  double last_t = -1.0;
  double h = 0.0;
  double update(double t_s) noexcept {
    if (last_t >= 0.0 && t_s > last_t) h = t_s - last_t;
    last_t = t_s;
    return h;
  }
};

/// Master node law. Ports: in[0] operator force, in[1] slave composite (delayed);
/// out[0] master composite, out[1] operator force forwarded, out[2] reflected force.
class CscNonlinearMasterNodeLaw final : public NodeLaw {
 public:
  CscNonlinearMasterNodeLaw(const CscNonlinearMasterLaw& law, bool zoh) : law_(law), zoh_(zoh) {}
  std::vector<std::string> record_columns() const override;
  void step(LawStep& io) noexcept override;

 private:
  CscNonlinearMasterLaw law_;
  bool zoh_;
  HoldPeriod hold_;
};

/// Slave node law. Ports: in[0] master composite, in[1] operator force (both delayed);
/// out[0] slave composite.
class CscNonlinearSlaveNodeLaw final : public NodeLaw {
 public:
  CscNonlinearSlaveNodeLaw(const CscNonlinearSlaveLaw& law, bool zoh) : law_(law), zoh_(zoh) {}
  std::vector<std::string> record_columns() const override;
  void step(LawStep& io) noexcept override;

 private:
  CscNonlinearSlaveLaw law_;
  bool zoh_;
  HoldPeriod hold_;
};

}  // namespace csc::control
