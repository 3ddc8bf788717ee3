#include "device/sims/two_link_arm_sim.hpp"

#include <cmath>
#include <limits>
#include <string>
#include <vector>

#include "device/sim_devices.hpp"
#include "model/two_link_arm_keys.hpp"

namespace csc::device {

namespace {

constexpr double kInf = std::numeric_limits<double>::infinity();

DeviceInfo arm_info(const std::array<double, 2>& limit) {
  DeviceInfo i;
  i.type = "two_link_arm_sim";
  i.dof = 2;
  i.unit = CommandUnit::Torque_Nm;
  i.command_limit.fill(0.0);
  i.command_limit[0] = limit[0];
  i.command_limit[1] = limit[1];
  i.has_force_sensor = true;  // joint torque sensors: F_e per joint (0 in free motion)
  i.has_button = false;
  i.position_unit = "rad";
  return i;
}

// A number for both joints, or a list of one per joint.
std::array<double, 2> per_joint(const config::Section& s, const char* key, double fallback, const config::NumberSpec& spec) {
  if (!s.has(key)) {
    s.number_or(key, fallback, spec);  // records the key and its default in the schema
    return {fallback, fallback};
  }
  const std::vector<double> v = s.numbers(key, spec, 1, 2, true);
  return v.size() == 1 ? std::array<double, 2>{v[0], v[0]} : std::array<double, 2>{v[0], v[1]};
}

}  // namespace

TwoLinkArmSim::TwoLinkArmSim(const Params& p, std::int64_t step_ns)
    : SimulatedDevice(arm_info(p.torque_limit_Nm), step_ns), p_(p), arm_(p.arm, p.environment, p.initial) {}

void TwoLinkArmSim::reset_physics() { arm_.reset(p_.initial); }

void TwoLinkArmSim::advance(double, double h_s, const std::array<double, kMaxJoints>& command) noexcept {
  arm_.step(Eigen::Vector2d(command[0], command[1]), h_s);
}

void TwoLinkArmSim::measure(DeviceState& out) const noexcept {
  const auto& x = arm_.state();
  const Eigen::Vector2d F_e = arm_.environment_force();
  for (int j = 0; j < 2; ++j) {
    const auto J = static_cast<std::size_t>(j);
    out.position[J] = x(j);
    out.velocity[J] = x(2 + j);
    out.force[J] = F_e(j);
  }
  out.ok = x.allFinite();
}

std::unique_ptr<Device> make_two_link_arm_sim(const config::Section& cfg, const DeviceContext& ctx) {
  TwoLinkArmSim::Params p;
  p.arm = model::read_two_link_arm(cfg.section("arm", {"the simulated (actual) arm of Eq 8.1-8.4"}));
  if (cfg.has("initial")) {
    const auto x0 = cfg.numbers(
        "initial", {"rad, rad/s", -kInf, kInf, false, "initial state [q1, q2, q1', q2']; default all 0 (hanging down)"}, 4, 4);
    p.initial << x0[0], x0[1], x0[2], x0[3];
  }
  if (auto env = cfg.optional_section(
          "environment", {"environment torque per joint, acting as τ − F_e (Eq 8.1) and read by the force channel"})) {
    const std::string type =
        env->choice("type", {"spring_damper", "wall"},
                    {"spring_damper: F_e_j = k_e_j q_j + b_e_j q_j'; wall: the same only while q_j > x_wall_j"});
    if (!env->has("k_e")) env->fail("k_e", "missing; expected a stiffness (N·m/rad) or a list of one per joint");
    const auto k = per_joint(*env, "k_e", 0.0, {"N·m/rad", 0, kInf, false, "stiffness, one value or one per joint"});
    const auto b = per_joint(*env, "b_e", 0.0, {"N·m·s/rad", 0, kInf, false, "damping, one value or one per joint"});
    const auto xw = type == "wall" ? per_joint(*env, "x_wall", 0.0, {"rad", -kInf, kInf, false, "wall angle per joint"})
                                   : std::array<double, 2>{0.0, 0.0};
    for (std::size_t j = 0; j < 2; ++j)
      p.environment[j] = type == "wall" ? model::Environment(model::Wall{k[j], b[j], xw[j]})
                                        : model::Environment(model::SpringDamper{k[j], b[j]});
  }
  p.torque_limit_Nm = per_joint(cfg, "torque_limit_Nm", 1e6,
                                {"N·m", 0, kInf, true, "|τ_j| saturation; default 1e6: effectively none, but finite"});
  const std::int64_t step = read_step_ns(cfg, ctx);
  return std::make_unique<TwoLinkArmSim>(p, step);
}

void register_two_link_arm_sim(DeviceRegistry& r) {
  r.add("two_link_arm_sim", make_two_link_arm_sim,
        "two-link arm M(q) q'' + C(q, q') q' + G(q) = τ − F_e (Eq 8.1-8.4), 2 joints, optional environment per joint");
}

}  // namespace csc::device
