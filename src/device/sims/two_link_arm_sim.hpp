// csc-teleop — `two_link_arm_sim`: the two-link arm of thesis Ch 8 (Eq 8.1–8.4,
// model/two_link_arm.hpp) as a 2-joint simulated device, integrated with RK4 at `step_s`.
//
//   device:
//     type: two_link_arm_sim
//     arm: {m1_kg: 2, m2_kg: 2, l1_m: 1, l2_m: 1, g_m_s2: 9.81}   # l2_m defaults to l1_m
//     initial: [q1, q2, q1', q2']          # rad, rad/s; default all 0 (hanging down)
//     environment:                          # optional, per joint: F_e_j = k_e_j q_j + b_e_j q_j'
//       {type: spring_damper | wall, k_e: 10 | [k1, k2], b_e: 0 | [..], x_wall: 0 | [..]}
//     torque_limit_Nm: 1e6 | [..]            # |τ_j| saturation (default: effectively none)
//     step_s: 0.001                          # default: the loop period
//
// Command: joint torques τ (N·m), Torque_Nm, dof = 2. State: joint angles (rad) and rates.
// Force channel: the environment torque F_e_j of each joint (a joint torque sensor; it reads
// 0 in free motion), which the Ch 8 slave law cancels (Eq 8.10/8.22).
#pragma once

#include <array>
#include <cstdint>
#include <memory>

#include "device/registry.hpp"
#include "device/simulated.hpp"
#include "model/two_link_arm.hpp"

namespace csc::device {

class TwoLinkArmSim final : public SimulatedDevice {
 public:
  struct Params {
    model::TwoLinkArmParams arm{};
    std::array<model::Environment, 2> environment{};
    model::TwoLinkArm::State initial = model::TwoLinkArm::State::Zero();
    std::array<double, 2> torque_limit_Nm{1e6, 1e6};
  };
  TwoLinkArmSim(const Params& p, std::int64_t step_ns);
  const model::TwoLinkArm& arm() const noexcept { return arm_; }
  const Params& params() const noexcept { return p_; }

 private:
  void reset_physics() override;
  void advance(double t_s, double h_s, const std::array<double, kMaxJoints>& command) noexcept override;
  void measure(DeviceState& out) const noexcept override;
  Params p_;
  model::TwoLinkArm arm_;
};

std::unique_ptr<Device> make_two_link_arm_sim(const config::Section& cfg, const DeviceContext& ctx);

/// Registers "two_link_arm_sim".
void register_two_link_arm_sim(DeviceRegistry& r);

}  // namespace csc::device
