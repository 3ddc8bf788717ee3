// csc-teleop — a simulated device behind the plugin C ABI: the in-tree drivers
// libcsc_device_omni_sim.so and libcsc_device_qube_servo2_sim.so wrap the very classes the
// builtin types use, so the same device runs either linked in or dlopen'ed (like
// ros2_control's mock components loaded through the plugin path of a real one).
#pragma once

#include <algorithm>
#include <memory>

#include "csc_teleop/device_plugin.hpp"
#include "device/simulated.hpp"

namespace csc::device {

/// The default watchdog of a simulated device, as the builtin types have (registry.cpp).
inline constexpr std::int64_t kSimCommandTimeoutNs = 100'000'000;

/// A simulated device as a plugin driver: every call forwards to the device.
class SimDriver final : public plugin::Driver {
 public:
  /// Owns `d`.
  explicit SimDriver(std::unique_ptr<SimulatedDevice> d) : d_(std::move(d)) {}
  /// Resets the physics to the configured initial state at `t0_ns`.
  void start(std::int64_t t0_ns) override { d_->start(t0_ns); }
  /// Integrates up to `now_ns` and copies the state into the C struct; false: not ok.
  bool read(std::int64_t now_ns, csc_device_state& out) noexcept override {
    DeviceState s;
    d_->read(now_ns, s);
    out.t_ns = s.t_ns;
    std::copy(s.position.begin(), s.position.end(), out.position);
    std::copy(s.velocity.begin(), s.velocity.end(), out.velocity);
    std::copy(s.force.begin(), s.force.end(), out.force);
    out.button = s.button ? 1 : 0;
    out.clutch = s.clutch ? 1 : 0;
    out.ok = s.ok ? 1 : 0;
    return s.ok;
  }
  /// Holds command[0..n) from `now_ns` on (the device saturates it).
  void write(std::int64_t now_ns, const double* command, int n) noexcept override {
    double u[kMaxJoints] = {0};
    std::copy(command, command + std::clamp(n, 0, kMaxJoints), u);
    d_->write(now_ns, u);
  }
  /// Holds 0.
  void zero_output() noexcept override { d_->zero_output(); }
  /// The simulated amplifier's watchdog (SimulatedDevice::set_command_timeout_ns).
  bool set_command_timeout(std::int64_t timeout_ns) override {
    d_->set_command_timeout_ns(timeout_ns);
    return true;
  }

 private:
  std::unique_ptr<SimulatedDevice> d_;
};

/// Describes `d` in `out` and wraps it (with the builtin types' default watchdog).
inline plugin::Driver* make_sim_driver(std::unique_ptr<SimulatedDevice> d, csc_device_info& out) {
  d->set_command_timeout_ns(kSimCommandTimeoutNs);
  const DeviceInfo& i = d->info();
  out.dof = i.dof;
  out.command_unit = i.unit == CommandUnit::Force_N     ? CSC_COMMAND_FORCE_N
                     : i.unit == CommandUnit::Voltage_V ? CSC_COMMAND_VOLTAGE_V
                                                        : CSC_COMMAND_TORQUE_NM;
  out.position_unit = i.position_unit == "m" ? CSC_POSITION_M : CSC_POSITION_RAD;
  out.has_force_sensor = i.has_force_sensor ? 1 : 0;
  out.has_button = i.has_button ? 1 : 0;
  out.has_clutch = i.has_clutch ? 1 : 0;
  std::copy(i.command_limit.begin(), i.command_limit.end(), out.command_limit);
  out.command_timeout_ns = i.command_timeout_ns;
  return new SimDriver(std::move(d));
}

}  // namespace csc::device
