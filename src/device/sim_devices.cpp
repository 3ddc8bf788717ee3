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
  auto env = cfg.optional_section(
      "environment", {"virtual environment acting on the plant as an opposing input, F_e(x, x'); absent: none"});
  if (!env) return {};
  const std::string type =
      env->choice("type", {"spring_damper", "wall"},
                  {"spring_damper: F_e = k_e x + b_e x' everywhere (the thesis environment); wall: F_e = k_e (x - "
                   "x_wall) + b_e x' only while x > x_wall (model mismatch for Eq 6.26)"});
  const double k_e = env->number("k_e", num(k_unit, 0, kInf, false, "environment stiffness"));
  const double b_e = env->number_or("b_e", 0.0, num(b_unit, 0, kInf, false, "environment damping"));
  if (type == "wall") {
    const double x_wall = env->number_or("x_wall", 0.0, num(x_unit, -kInf, kInf, false, "wall position"));
    return model::Wall{k_e, b_e, x_wall};
  }
  return model::SpringDamper{k_e, b_e};
}

std::int64_t read_step_ns(const config::Section& cfg, const DeviceContext& ctx) {
  const double fallback = static_cast<double>(ctx.period_ns) * 1e-9;
  if (!cfg.has("step_s") && ctx.period_ns <= 0)
    cfg.fail("step_s", "missing, and the loop period (" + std::to_string(ctx.period_ns) +
                           " ns) cannot serve as the default; give step_s");
  const double step_s = cfg.number_or(
      "step_s", fallback,
      num("s", 0, 1, true,
          "integration step and sample period of the simulated device; the physics advance in steps of this size "
          "inside read() (default: the loop period)"));
  const auto ns = static_cast<std::int64_t>(std::llround(step_s * 1e9));
  if (ns < 1) cfg.fail("step_s", "is below 1 ns");
  return ns;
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
  model::QubeServo2Params p;
  if (auto a = cfg.optional_section("actual", {"ACTUAL plant parameters simulated (the design uses the nominal "
                                               "a2 = -6.67, b = 149.34 of Eq 5.25/12.32); absent: nominal"})) {
    p.a2 = a->number_or("a2", model::kQubeServo2Nominal.a2, num("1/s", -kInf, kInf, false, "theta'' = a2 theta' + b (V - V_e)"));
    p.b = a->number_or("b", model::kQubeServo2Nominal.b, num("rad/s²/V", 0, kInf, true, "theta'' = a2 theta' + b (V - V_e)"));
  }
  p.voltage_limit_V = cfg.number_or(
      "voltage_limit_V", 10.0,
      num("V", 0, 15, true,
          "motor voltage saturation; Qube-Servo 2 amplifier: ±10 V recommended (QUARC courseware), ±15 V maximum"));
  p.encoder_counts_per_rev = cfg.integer_or(
      "encoder_counts_per_rev", 2048,
      num("counts/rev", 1, 1e9, false, "encoder resolution; Qube-Servo 2: 512 lines in quadrature = 2048"));
  p.velocity_filter_rad_s = cfg.number_or(
      "velocity_filter_rad_s", 30.0,
      num("rad/s", 0, 1e6, true, "cut-off ω_c of the velocity derivative filter ω_c s/(s + ω_c) (Sec 5.4: 30)"));
  p.initial_rad = cfg.number_or("initial_rad", 0.0, num("rad", -kInf, kInf, false, "disk angle at start"));
  p.environment = read_environment(cfg, "V/rad", "V·s/rad", "rad");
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

namespace {

std::pair<double, double> read_interval(const config::Section& cfg, const char* key, std::pair<double, double> fallback,
                                        const char* doc) {
  if (!cfg.has(key)) return fallback;
  const auto v = cfg.numbers(key, num("m", -kInf, kInf, false, doc), 2, 2);
  if (!(v[1] > v[0])) cfg.fail(key, "expected [low, high] with high > low");
  return {v[0], v[1]};
}

std::vector<std::array<double, 2>> read_steps(const config::Section& s) {
  s.document("steps", {"list of [t_s, x_m]", "s, m", "times >= 0, strictly increasing", "",
                       "piecewise-constant intent: x = x_k from t_k on (x_0 before t_0)"});
  const config::Value* v = s.raw("steps");
  const std::string path = s.key_path("steps");
  if (v == nullptr || v->is_null()) s.fail("steps", "missing; expected a list of [t_s, x_m] pairs");
  if (!v->is_sequence() || v->items.empty()) s.fail("steps", "expected a non-empty list of [t_s, x_m] pairs");
  std::vector<std::array<double, 2>> out;
  for (std::size_t i = 0; i < v->items.size(); ++i) {
    const config::Value& item = v->items[i];
    const std::string ip = path + "[" + std::to_string(i) + "]";
    std::array<double, 2> tx{};
    bool good = item.is_sequence() && item.items.size() == 2;
    for (std::size_t k = 0; good && k < 2; ++k)
      good = item.items[k].is_scalar() && !item.items[k].quoted && config::parse_finite_number(item.items[k].scalar, tx[k]);
    if (!good) throw config::ConfigError(item.mark, ip, "expected a pair [t_s, x_m] of finite numbers");
    if (tx[0] < 0) throw config::ConfigError(item.mark, ip, "time must be >= 0 s");
    if (!out.empty() && !(tx[0] > out.back()[0]))
      throw config::ConfigError(item.mark, ip, "times must increase strictly");
    out.push_back(tx);
  }
  return out;
}

// [[from_s, to_s], ...]: disjoint intervals in increasing order; absent: none.
std::vector<std::array<double, 2>> read_time_intervals(const config::Section& s, const char* key, const char* doc) {
  std::vector<std::array<double, 2>> out;
  s.document(key, {"list of [from_s, to_s]", "s", "0 <= from_s < to_s, increasing, disjoint", "[]", doc});
  if (!s.has(key)) return out;
  const config::Value* v = s.raw(key);
  const std::string path = s.key_path(key);
  if (!v->is_sequence()) s.fail(key, "expected a list of [from_s, to_s] pairs");
  for (std::size_t i = 0; i < v->items.size(); ++i) {
    const config::Value& item = v->items[i];
    const std::string ip = path + "[" + std::to_string(i) + "]";
    std::array<double, 2> iv{};
    bool good = item.is_sequence() && item.items.size() == 2;
    for (std::size_t k = 0; good && k < 2; ++k)
      good = item.items[k].is_scalar() && !item.items[k].quoted && config::parse_finite_number(item.items[k].scalar, iv[k]);
    if (!good) throw config::ConfigError(item.mark, ip, "expected a pair [from_s, to_s] of finite numbers");
    if (iv[0] < 0 || !(iv[1] > iv[0])) throw config::ConfigError(item.mark, ip, "expected 0 <= from_s < to_s");
    if (!out.empty() && !(iv[0] >= out.back()[1]))
      throw config::ConfigError(item.mark, ip, "intervals must not overlap and must be in increasing order");
    out.push_back(iv);
  }
  return out;
}

model::Intent read_intent(const config::Section& cfg, double lo, double hi) {
  const double center = 0.5 * (lo + hi);
  auto s = cfg.optional_section("intent", {"where the operator's hand wants the stylus, x_i(t) (m), clamped to "
                                           "`range`; absent: hold at the centre of the range"});
  if (!s) return model::Intent::hold(center).clamp_to(lo, hi);
  const std::string type = s->choice("type", {"hold", "ramp", "steps", "sine"}, {"intent trajectory"});
  model::Intent intent = model::Intent::hold(center);
  if (type == "hold") {
    intent = model::Intent::hold(s->number("x_m", num("m", -kInf, kInf, false, "held position")));
  } else if (type == "ramp") {
    const double from = s->number("from_m", num("m", -kInf, kInf, false, "ramp start position"));
    const double to = s->number("to_m", num("m", -kInf, kInf, false, "ramp end position"));
    const double start = s->number_or("start_s", 0.0, num("s", 0, kInf, false, "ramp start time"));
    const double dur = s->number("duration_s", num("s", 0, kInf, true, "ramp duration"));
    intent = model::Intent::ramp(from, to, start, dur);
  } else if (type == "steps") {
    intent = model::Intent::steps(read_steps(*s));
  } else {
    const double c = s->number_or("center_m", center, num("m", -kInf, kInf, false, "sine centre (default: range centre)"));
    const double a = s->number("amplitude_m", num("m", 0, kInf, false, "sine amplitude"));
    const double f = s->number("frequency_Hz", num("Hz", 0, 1000, true, "sine frequency"));
    const double ph = s->number_or("phase_rad", 0.0, num("rad", -kInf, kInf, false, "sine phase at t = 0"));
    intent = model::Intent::sine(c, a, f, ph);
  }
  return intent.clamp_to(lo, hi);
}

}  // namespace

std::unique_ptr<Device> make_omni_sim(const config::Section& cfg, const DeviceContext& ctx) {
  OmniSim::Params p;
  p.hand.mass_kg = cfg.number_or(
      "mass_kg", 0.1, num("kg", 0, 10, true, "device + hand effective mass (Touch apparent tip mass ≈ 45 g + hand)"));
  p.hand.hand_stiffness_N_m = cfg.number_or(
      "hand_stiffness_N_m", 300.0, num("N/m", 0, 1e5, false, "hand impedance stiffness k_h (pen grip: 50-800 N/m)"));
  p.hand.hand_damping_N_s_m = cfg.number_or(
      "hand_damping_N_s_m", 5.0, num("N·s/m", 0, 1e4, false, "hand impedance damping b_h (pen grip: 1-10 N·s/m)"));
  p.hand.force_limit_N = cfg.number_or(
      "force_limit_N", 3.3, num("N", 0, 100, true, "saturation of the rendered force (Touch peak force 3.3 N)"));
  const auto [lo, hi] = read_interval(cfg, "range", {0.1, 0.2},
                                      "[low, high] the intent is clamped to (Sec 3.4/6.3: x_op in [0.1, 0.2] m)");
  const double half = std::max(0.08, 0.5 * (hi - lo));
  const auto [xmin, xmax] = read_interval(
      cfg, "workspace", {0.5 * (lo + hi) - half, 0.5 * (lo + hi) + half},
      "[x_min, x_max] hard stops of the device position (default: range centre ± max(0.08, half the range); the "
      "Touch workspace is 160 mm wide)");
  if (lo < xmin || hi > xmax) cfg.fail("range", "must lie within the workspace [x_min, x_max]");
  p.hand.x_min_m = xmin;
  p.hand.x_max_m = xmax;
  model::Intent intent = read_intent(cfg, lo, hi);
  p.initial_m = cfg.number_or("initial_m", intent.position(0.0),
                              num("m", xmin, xmax, false, "device position at start (default: the intent at t = 0)"));
  p.button_pressed = cfg.boolean_or("button_pressed", true, {"state of the stylus (deadman) button"});
  p.button_released = read_time_intervals(cfg, "button_released",
                                          "[[from_s, to_s], ...] in which the operator lets go of the deadman button");
  p.clutch_held = read_time_intervals(cfg, "clutch_held", "[[from_s, to_s], ...] in which the operator holds the clutch button");
  const std::int64_t step = read_step_ns(cfg, ctx);
  return std::make_unique<OmniSim>(p, std::move(intent), step);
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
