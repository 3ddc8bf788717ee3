// csc-teleop — `constant_force_nd`: an operator pushing every joint of a multi-joint master
// with its own force profile (the thesis' constant-force operator of Sec 8.2, one force per
// joint). The n-joint counterpart of `constant_force`; it renders nothing and records the
// commands (the reflected forces) it receives.
//
//   device:
//     type: constant_force_nd
//     force_N: [1.0, 1.0]                 # one constant per joint (dof = list length), or
//     profiles:                           # one profile per joint, as constant_force's `profile`
//       - {type: constant, force_N: 1}
//       - {type: step, before_N: 0, after_N: 1, at_s: 2}
//       - {type: ramp, from_N: 0, to_N: 1, start_s: 0, duration_s: 3}
//     step_s: 0.001                       # default: the loop period
//
// Force channel: the operator's force per joint (use `force: {from: sensor}` in the operator
// node). Command: Force_N per joint, limited to kConstantForceCommandLimit.
#pragma once

#include <array>
#include <cstdint>
#include <memory>

#include "device/registry.hpp"
#include "device/sim_devices.hpp"

namespace csc::device {

class ConstantForceNdDevice final : public SimulatedDevice {
 public:
  ConstantForceNdDevice(const std::array<ForceProfile, kMaxJoints>& profiles, int dof, std::int64_t step_ns);
  const ForceProfile& profile(int j) const noexcept { return profiles_[static_cast<std::size_t>(j)]; }

 private:
  void reset_physics() override;
  void advance(double t_s, double h_s, const std::array<double, kMaxJoints>& command) noexcept override;
  void measure(DeviceState& out) const noexcept override;
  std::array<ForceProfile, kMaxJoints> profiles_{};
  int dof_;
  double t_s_ = 0.0;
};

std::unique_ptr<Device> make_constant_force_nd(const config::Section& cfg, const DeviceContext& ctx);

/// Registers "constant_force_nd".
void register_constant_force_nd(DeviceRegistry& r);

}  // namespace csc::device
