#include "device/sim_devices.hpp"

#include <algorithm>
#include <cmath>
#include <limits>
#include <string>
#include <utility>
#include <vector>

#include "config/value.hpp"

namespace csc::device {

namespace {

constexpr double kInf = std::numeric_limits<double>::infinity();

config::NumberSpec num(const char* unit, double min, double max, bool min_exclusive, const char* doc) {
  return config::NumberSpec{unit, min, max, min_exclusive, doc};
}

DeviceInfo make_info(const char* type, CommandUnit unit, double limit, bool force, bool button, std::string pos_unit,
                     bool clutch = false) {
  DeviceInfo i;
  i.type = type;
  i.dof = 1;
  i.unit = unit;
  i.command_limit.fill(0.0);
  i.command_limit[0] = limit;
  i.has_force_sensor = force;
  i.has_button = button;
  i.has_clutch = clutch;
  i.position_unit = std::move(pos_unit);
  return i;
}

}  // namespace

// ---------------------------------------------------------------------------------------
// Shared keys

model::Environment read_environment(const config::Section& cfg, const char* k_unit, const char* b_unit,
                                    const char* x_unit) {
  return keys::read_environment(cfg, k_unit, b_unit, x_unit);
}

std::int64_t read_step_ns(const config::Section& cfg, const DeviceContext& ctx) {
  return keys::read_step_ns(cfg, ctx.period_ns);
}

// ---------------------------------------------------------------------------------------
// linear_joint_sim

LinearJointSim::LinearJointSim(const Params& p, std::int64_t step_ns)
    : SimulatedDevice(make_info(p.type.c_str(), CommandUnit::Torque_Nm, p.input_limit, p.environment.present(), false,
                                p.position_unit),
                      step_ns),
      p_(p),
      joint_(p.plant, p.environment, p.initial, p.nonlinearity, p.disturbance) {}

void LinearJointSim::reset_physics() { joint_.reset(p_.initial, 0.0); }

void LinearJointSim::advance(double, double h_s, const std::array<double, kMaxJoints>& command) noexcept {
  // The joint keeps its own time (reset to 0 at start), which the disturbance d(t) follows.
  joint_.step(command[0], h_s);
}

void LinearJointSim::measure(DeviceState& out) const noexcept {
  out.position[0] = joint_.position();
  out.velocity[0] = joint_.velocity();
  out.force[0] = joint_.environment_force();
  out.ok = std::isfinite(out.position[0]) && std::isfinite(out.velocity[0]);
}

namespace {

model::JointDisturbance read_disturbance(const config::Section& cfg) {
  model::JointDisturbance d;
  auto s = cfg.optional_section("disturbance", {"external disturbance d(t) added to x2' (rad/s²), e.g. to test observers"});
  if (!s) return d;
  const std::string type = s->choice("type", {"constant", "step", "sine"}, {"shape of d(t)"});
  if (type == "constant") {
    d.kind = model::JointDisturbance::Kind::Constant;
    d.value = s->number("value", num("rad/s²", -kInf, kInf, false, "d(t) = value"));
  } else if (type == "step") {
    d.kind = model::JointDisturbance::Kind::Step;
    d.value = s->number("value", num("rad/s²", -kInf, kInf, false, "d(t) = value for t ≥ at_s"));
    d.at_s = s->number("at_s", num("s", 0, kInf, false, "step time"));
  } else {
    d.kind = model::JointDisturbance::Kind::Sine;
    d.value = s->number("amplitude", num("rad/s²", 0, kInf, false, "d(t) = offset + amplitude sin(2π f t + φ)"));
    d.frequency_hz = s->number("frequency_Hz", num("Hz", 0, 1000, false, "sine frequency"));
    d.phase_rad = s->number_or("phase_rad", 0.0, num("rad", -kInf, kInf, false, "phase"));
    d.offset = s->number_or("offset", 0.0, num("rad/s²", -kInf, kInf, false, "constant part"));
  }
  return d;
}

// Keys both joint devices share.
std::unique_ptr<Device> finish_joint_sim(LinearJointSim::Params p, const config::Section& cfg, const DeviceContext& ctx) {
  if (cfg.has("initial")) {
    const auto x0 = cfg.numbers("initial", num("", -kInf, kInf, false, "initial state [x1 (rad or m), x2 (per s)]; default [0, 0]"), 2, 2);
    p.initial = {x0[0], x0[1]};
  }
  p.disturbance = read_disturbance(cfg);
  p.environment = read_environment(cfg, "input/rad (N·m/rad, N/m)", "input·s/rad (N·m·s/rad)", "rad (or m)");
  p.input_limit = cfg.number_or(
      "input_limit", kLinearJointDefaultInputLimit,
      num("input unit", 0, kInf, true,
          "|u| saturation; default 1e6: effectively none (the thesis plants have none) but finite"));
  p.position_unit = cfg.choice_or("position_unit", "rad", {"rad", "m"}, {"unit of x1 as reported"});
  const std::int64_t step = read_step_ns(cfg, ctx);
  return std::make_unique<LinearJointSim>(p, step);
}

}  // namespace

std::unique_ptr<Device> make_pendulum_sim(const config::Section& cfg, const DeviceContext& ctx) {
  // J θ'' + b θ' + m g l sin θ = u − F_e (Eq 7.1; a single link, Eq 4.13-4.15 with B for b).
  LinearJointSim::Params p;
  p.type = "pendulum_sim";
  const double J = cfg.number("J_kgm2", num("kg·m²", 0, kInf, true, "inertia about the joint"));
  const double b = cfg.number("b_Nms", num("N·m·s/rad", 0, kInf, false, "viscous friction"));
  const double m = cfg.number("m_kg", num("kg", 0, kInf, false, "mass"));
  const double l = cfg.number("l_m", num("m", 0, kInf, false, "distance of the centre of mass"));
  const double g = cfg.number_or("g_m_s2", 9.81, num("m/s²", 0, 100, false, "gravity"));
  p.plant = {0.0, -b / J, 1.0 / J};
  p.nonlinearity.c_sin = -m * g * l / J;
  return finish_joint_sim(p, cfg, ctx);
}

std::unique_ptr<Device> make_linear_joint_sim(const config::Section& cfg, const DeviceContext& ctx) {
  LinearJointSim::Params p;
  const config::Value* plant = cfg.raw("plant");
  if (plant == nullptr || plant->is_null())
    cfg.fail("plant", "missing; expected a map {a1, a2, b} or 'nominal'");
  if (plant->is_scalar()) {
    cfg.choice("plant", {"nominal"},
               {"the simulated plant: 'nominal' (the role's design model) or a map {a1, a2, b} (Eq 6.1/6.2)"});
    if (ctx.nominal == nullptr)
      cfg.fail("plant", "is 'nominal' but no nominal model is known for role '" + ctx.role +
                            "'; give the plant as {a1, a2, b}");
    p.plant = *ctx.nominal;
  } else {
    const config::Section s = cfg.section(
        "plant", {"the simulated plant: 'nominal' (the role's design model) or a map {a1, a2, b} (Eq 6.1/6.2)"});
    p.plant.a1 = s.number_or("a1", 0.0, num("1/s²", -kInf, kInf, false, "x2' = a1 x1 + a2 x2 + b u"));
    p.plant.a2 = s.number("a2", num("1/s", -kInf, kInf, false, "x2' = a1 x1 + a2 x2 + b u"));
    p.plant.b = s.number("b", num("(rad/s²)/input", 0, kInf, true, "input gain, x2' = a1 x1 + a2 x2 + b u"));
  }
  if (auto nl = cfg.optional_section("nonlinear", {"terms beyond Eq 6.1: c_sin sin x1 + c_xsin x1 sin x1 in x2'"})) {
    p.nonlinearity.c_sin = nl->number_or("c_sin", 0.0, num("1/s²", -kInf, kInf, false, "coefficient of sin x1 (Eq 3.20: −a1)"));
    p.nonlinearity.c_xsin =
        nl->number_or("c_xsin", 0.0, num("1/s²", -kInf, kInf, false, "coefficient of x1 sin x1 (Eq 9.25: −a1)"));
  }
  return finish_joint_sim(p, cfg, ctx);
}

// ---------------------------------------------------------------------------------------
// qube_servo2_sim

QubeServo2Sim::QubeServo2Sim(const model::QubeServo2Params& p, std::int64_t step_ns)
    : SimulatedDevice(make_info("qube_servo2_sim", CommandUnit::Voltage_V, p.voltage_limit_V,
                                p.environment.present(), false, "rad"),
                      step_ns),
      qube_(p, static_cast<double>(step_ns) * 1e-9) {}

void QubeServo2Sim::reset_physics() { qube_.reset(); }

void QubeServo2Sim::advance(double, double, const std::array<double, kMaxJoints>& command) noexcept {
  qube_.step(command[0]);  // one sample period = one step
}

void QubeServo2Sim::measure(DeviceState& out) const noexcept {
  out.position[0] = qube_.measured_position();
  out.velocity[0] = qube_.measured_velocity();
  out.force[0] = qube_.environment_voltage();
  out.ok = std::isfinite(qube_.true_position()) && std::isfinite(qube_.true_velocity());
}

std::unique_ptr<Device> make_qube_servo2_sim(const config::Section& cfg, const DeviceContext& ctx) {
  const model::QubeServo2Params p = keys::read_qube_servo2(cfg);
  const std::int64_t step = read_step_ns(cfg, ctx);
  return std::make_unique<QubeServo2Sim>(p, step);
}

// ---------------------------------------------------------------------------------------
// omni_sim

OmniSim::OmniSim(const Params& p, model::Intent intent, std::int64_t step_ns)
    : SimulatedDevice(make_info("omni_sim", CommandUnit::Force_N, p.hand.force_limit_N, false, true, "m", true), step_ns),
      p_(p),
      hand_(p.hand, std::move(intent)) {
  hand_.reset(p_.initial_m, 0.0, 0.0);
}

namespace {
bool within(const std::vector<std::array<double, 2>>& intervals, double t_s) noexcept {
  for (const auto& iv : intervals)
    if (t_s >= iv[0] && t_s < iv[1]) return true;
  return false;
}
}  // namespace

void OmniSim::reset_physics() { hand_.reset(p_.initial_m, 0.0, 0.0); }

void OmniSim::advance(double, double h_s, const std::array<double, kMaxJoints>& command) noexcept {
  hand_.step(command[0], h_s);
}

void OmniSim::measure(DeviceState& out) const noexcept {
  out.position[0] = hand_.position();
  out.velocity[0] = hand_.velocity();
  const double t = elapsed_s();
  out.button = p_.button_pressed && !within(p_.button_released, t);
  out.clutch = within(p_.clutch_held, t);
  out.ok = std::isfinite(out.position[0]) && std::isfinite(out.velocity[0]);
}

std::unique_ptr<Device> make_omni_sim(const config::Section& cfg, const DeviceContext& ctx) {
  keys::OmniKeys k = keys::read_omni(cfg);
  const std::int64_t step = read_step_ns(cfg, ctx);
  return std::make_unique<OmniSim>(k.params, std::move(k.intent), step);
}

// ---------------------------------------------------------------------------------------
// constant_force

double ForceProfile::force(double t) const noexcept {
  switch (kind) {
    case Kind::Constant: return value;
    case Kind::Step: return t < t1 ? value : value2;
    case Kind::Ramp:
      if (t <= t1) return value;
      if (t >= t1 + duration) return value2;
      return value + (value2 - value) * (t - t1) / duration;
  }
  return value;
}

ConstantForceDevice::ConstantForceDevice(const ForceProfile& profile, std::int64_t step_ns)
    : SimulatedDevice(make_info("constant_force", CommandUnit::Force_N, kConstantForceCommandLimit, true, false, "m"),
                      step_ns),
      profile_(profile) {}

void ConstantForceDevice::reset_physics() { t_s_ = 0.0; }

void ConstantForceDevice::advance(double t_s, double h_s, const std::array<double, kMaxJoints>&) noexcept {
  t_s_ = t_s + h_s;
}

void ConstantForceDevice::measure(DeviceState& out) const noexcept { out.force[0] = profile_.force(t_s_); }

std::unique_ptr<Device> make_constant_force(const config::Section& cfg, const DeviceContext& ctx) {
  ForceProfile f;
  const char* unit = "N (or N·m)";
  auto prof = cfg.optional_section("profile", {"force profile F(t), t since start; absent: the constant force_N"});
  if (!prof) {
    f.kind = ForceProfile::Kind::Constant;
    f.value = cfg.number("force_N", num(unit, -kInf, kInf, false, "constant operator force (or use `profile`)"));
  } else {
    if (cfg.has("force_N")) cfg.fail("force_N", "give either force_N or profile, not both");
    const std::string type = prof->choice("type", {"constant", "step", "ramp"}, {"force profile"});
    if (type == "constant") {
      f.kind = ForceProfile::Kind::Constant;
      f.value = prof->number("force_N", num(unit, -kInf, kInf, false, "constant force"));
    } else if (type == "step") {
      f.kind = ForceProfile::Kind::Step;
      f.value = prof->number_or("before_N", 0.0, num(unit, -kInf, kInf, false, "force before the step"));
      f.value2 = prof->number("after_N", num(unit, -kInf, kInf, false, "force from the step on"));
      f.t1 = prof->number("at_s", num("s", 0, kInf, false, "step time"));
    } else {
      f.kind = ForceProfile::Kind::Ramp;
      f.value = prof->number_or("from_N", 0.0, num(unit, -kInf, kInf, false, "force before the ramp"));
      f.value2 = prof->number("to_N", num(unit, -kInf, kInf, false, "force after the ramp"));
      f.t1 = prof->number_or("start_s", 0.0, num("s", 0, kInf, false, "ramp start time"));
      f.duration = prof->number("duration_s", num("s", 0, kInf, true, "ramp duration"));
    }
  }
  const std::int64_t step = read_step_ns(cfg, ctx);
  return std::make_unique<ConstantForceDevice>(f, step);
}

}  // namespace csc::device
