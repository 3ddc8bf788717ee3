// csc-teleop — the simulated devices, created through the registry (device/registry.hpp)
// exactly like a real driver. Each factory reads its own keys (units, ranges, docs) from
// the device section; `config::check_unknown_keys` rejects the rest afterwards.
//
// Keys common to the physical simulations:
//   step_s       integration step = sample period, s; default the loop period (ctx.period_ns)
//   environment  optional {type: spring_damper | wall, k_e, b_e (0), x_wall (0, wall only)}
//
// linear_joint_sim  (command Torque_Nm: the plant's normalised input u)
//   plant: {a1 (0), a2, b} | nominal   initial: [x1, x2] ([0, 0])   input_limit (1e6)
//   position_unit: rad | m (rad)       force channel = F_e (when an environment is present)
// qube_servo2_sim   (command Voltage_V)
//   actual: {a2 (-6.67), b (149.34)}   voltage_limit_V (10)   encoder_counts_per_rev (2048)
//   velocity_filter_rad_s (30)   initial_rad (0)   force channel = V_e (when an environment)
// omni_sim          (command Force_N, position m, button)
//   mass_kg (0.1)  hand_stiffness_N_m (300)  hand_damping_N_s_m (5)  force_limit_N (3.3)
//   range: [lo, hi] ([0.1, 0.2])  workspace: [x_min, x_max] (range centre ± max(0.08, half range))
//   initial_m (intent at t = 0)  button_pressed (true)
//   button_released: [[from_s, to_s], ...]  the deadman button is let go in these intervals
//   clutch_held: [[from_s, to_s], ...]      the clutch (second stylus button) is held in these
//   intent: {type: hold, x_m} | {type: ramp, from_m, to_m, start_s (0), duration_s}
//         | {type: steps, steps: [[t_s, x_m], ...]} | {type: sine, center_m (range centre),
//            amplitude_m, frequency_Hz, phase_rad (0)}      (default: hold at the range centre)
// constant_force    (command Force_N, recorded; force channel = the operator's force)
//   force_N  |  profile: {type: constant, force_N} | {type: step, before_N (0), after_N, at_s}
//                      | {type: ramp, from_N (0), to_N, start_s (0), duration_s}
#pragma once

#include <array>
#include <cstdint>
#include <memory>
#include <string>
#include <vector>

#include "config/section.hpp"
#include "device/registry.hpp"
#include "device/sim_params.hpp"
#include "device/simulated.hpp"
#include "model/environment.hpp"
#include "model/linear_joint.hpp"
#include "model/omni_hand.hpp"
#include "model/qube_servo2.hpp"

namespace csc::device {

/// Default |u| limit of linear_joint_sim: large but finite, so a diverging law still yields
/// finite states and the saturation counter shows it; the thesis plants have no limit.
inline constexpr double kLinearJointDefaultInputLimit = 1e6;
/// Limit on what constant_force accepts (it renders nothing; the limit only keeps records finite).
inline constexpr double kConstantForceCommandLimit = 1e6;

class LinearJointSim final : public SimulatedDevice {
 public:
  struct Params {
    std::string type = "linear_joint_sim";  ///< registry name reported in DeviceInfo
    model::JointModel plant{};
    model::JointNonlinearity nonlinearity{};
    model::JointDisturbance disturbance{};
    model::Environment environment{};
    std::array<double, 2> initial{};
    double input_limit = kLinearJointDefaultInputLimit;
    std::string position_unit = "rad";
  };
  LinearJointSim(const Params& p, std::int64_t step_ns);
  const model::LinearJoint& joint() const noexcept { return joint_; }
  const Params& params() const noexcept { return p_; }

 private:
  void reset_physics() override;
  void advance(double t_s, double h_s, const std::array<double, kMaxJoints>& command) noexcept override;
  void measure(DeviceState& out) const noexcept override;
  Params p_;
  model::LinearJoint joint_;
};

class QubeServo2Sim final : public SimulatedDevice {
 public:
  QubeServo2Sim(const model::QubeServo2Params& p, std::int64_t step_ns);
  const model::QubeServo2& qube() const noexcept { return qube_; }

 private:
  void reset_physics() override;
  void advance(double t_s, double h_s, const std::array<double, kMaxJoints>& command) noexcept override;
  void measure(DeviceState& out) const noexcept override;
  model::QubeServo2 qube_;
};

class OmniSim final : public SimulatedDevice {
 public:
  using Params = keys::OmniParams;
  OmniSim(const Params& p, model::Intent intent, std::int64_t step_ns);
  const model::OmniHand& hand() const noexcept { return hand_; }

 private:
  void reset_physics() override;
  void advance(double t_s, double h_s, const std::array<double, kMaxJoints>& command) noexcept override;
  void measure(DeviceState& out) const noexcept override;
  Params p_;
  model::OmniHand hand_;
};

/// The force an operator applies, F(t), t since start.
struct ForceProfile {
  enum class Kind : std::uint8_t { Constant, Step, Ramp };
  Kind kind = Kind::Constant;
  double value = 0.0;    ///< constant: force; step: before; ramp: from
  double value2 = 0.0;   ///< step: after; ramp: to
  double t1 = 0.0;       ///< step: at; ramp: start
  double duration = 1.0; ///< ramp only, > 0
  double force(double t_s) const noexcept;
};

class ConstantForceDevice final : public SimulatedDevice {
 public:
  ConstantForceDevice(const ForceProfile& profile, std::int64_t step_ns);
  const ForceProfile& profile() const noexcept { return profile_; }
  /// The last command written (after saturation), i.e. the force reflected to the operator.
  double last_command() const noexcept { return held_command(0); }

 private:
  void reset_physics() override;
  void advance(double t_s, double h_s, const std::array<double, kMaxJoints>& command) noexcept override;
  void measure(DeviceState& out) const noexcept override;
  ForceProfile profile_;
  double t_s_ = 0.0;
};

/// Factories (registered by register_builtin_devices).
std::unique_ptr<Device> make_linear_joint_sim(const config::Section& cfg, const DeviceContext& ctx);
std::unique_ptr<Device> make_pendulum_sim(const config::Section& cfg, const DeviceContext& ctx);
std::unique_ptr<Device> make_qube_servo2_sim(const config::Section& cfg, const DeviceContext& ctx);
std::unique_ptr<Device> make_omni_sim(const config::Section& cfg, const DeviceContext& ctx);
std::unique_ptr<Device> make_constant_force(const config::Section& cfg, const DeviceContext& ctx);

/// Reads the optional `environment` map of `cfg`. `k_unit`/`b_unit`/`x_unit` document the units.
model::Environment read_environment(const config::Section& cfg, const char* k_unit, const char* b_unit,
                                    const char* x_unit);
/// Reads `step_s` (default ctx.period_ns) and returns it in ns.
std::int64_t read_step_ns(const config::Section& cfg, const DeviceContext& ctx);

}  // namespace csc::device
