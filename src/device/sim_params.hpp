// csc-teleop — the keys of the simulated devices, read by one generic reader.
//
// `Cfg` is either config::Section (the builtin devices, linked into every node) or
// csc::plugin::Config (the same devices built as dlopen'ed plugins, reading through the C
// ABI of csc_teleop/device_plugin.h): both spell the same getters, so a key, its unit, range,
// default and documentation exist once whichever way the device is loaded.
#pragma once

#include <algorithm>
#include <array>
#include <cmath>
#include <cstdint>
#include <limits>
#include <string>
#include <utility>
#include <vector>

#include "model/environment.hpp"
#include "model/omni_hand.hpp"
#include "model/qube_servo2.hpp"

namespace csc::device::keys {

inline constexpr double kInf = std::numeric_limits<double>::infinity();

/// The optional `environment` map of `cfg`. `k_unit`/`b_unit`/`x_unit` document the units.
template <class Cfg>
model::Environment read_environment(const Cfg& cfg, const char* k_unit, const char* b_unit, const char* x_unit) {
  using N = typename Cfg::number_spec;
  auto env = cfg.optional_section(
      "environment", {"virtual environment acting on the plant as an opposing input, F_e(x, x'); absent: none"});
  if (!env) return {};
  const std::string type =
      env->choice("type", {"spring_damper", "wall"},
                  {"spring_damper: F_e = k_e x + b_e x' everywhere (the thesis environment); wall: F_e = k_e (x - "
                   "x_wall) + b_e x' only while x > x_wall (model mismatch for Eq 6.26)"});
  const double k_e = env->number("k_e", N{k_unit, 0, kInf, false, "environment stiffness"});
  const double b_e = env->number_or("b_e", 0.0, N{b_unit, 0, kInf, false, "environment damping"});
  if (type == "wall") {
    const double x_wall = env->number_or("x_wall", 0.0, N{x_unit, -kInf, kInf, false, "wall position"});
    return model::Wall{k_e, b_e, x_wall};
  }
  return model::SpringDamper{k_e, b_e};
}

/// `step_s` (default: the loop period `period_ns`), in ns.
template <class Cfg>
std::int64_t read_step_ns(const Cfg& cfg, std::int64_t period_ns) {
  using N = typename Cfg::number_spec;
  const double fallback = static_cast<double>(period_ns) * 1e-9;
  if (!cfg.has("step_s") && period_ns <= 0)
    cfg.fail("step_s", "missing, and the loop period (" + std::to_string(period_ns) +
                           " ns) cannot serve as the default; give step_s");
  const double step_s = cfg.number_or(
      "step_s", fallback,
      N{"s", 0, 1, true,
        "integration step and sample period of the simulated device; the physics advance in steps of this size "
        "inside read() (default: the loop period)"});
  const auto ns = static_cast<std::int64_t>(std::llround(step_s * 1e9));
  if (ns < 1) cfg.fail("step_s", "is below 1 ns");
  return ns;
}

/// qube_servo2_sim's keys (Eq 5.25/12.32, Sec 5.4).
template <class Cfg>
model::QubeServo2Params read_qube_servo2(const Cfg& cfg) {
  using N = typename Cfg::number_spec;
  model::QubeServo2Params p;
  if (auto a = cfg.optional_section("actual", {"ACTUAL plant parameters simulated (the design uses the nominal "
                                               "a2 = -6.67, b = 149.34 of Eq 5.25/12.32); absent: nominal"})) {
    p.a2 = a->number_or("a2", model::kQubeServo2Nominal.a2, N{"1/s", -kInf, kInf, false, "theta'' = a2 theta' + b (V - V_e)"});
    p.b = a->number_or("b", model::kQubeServo2Nominal.b, N{"rad/s²/V", 0, kInf, true, "theta'' = a2 theta' + b (V - V_e)"});
  }
  p.voltage_limit_V = cfg.number_or(
      "voltage_limit_V", 10.0,
      N{"V", 0, 15, true,
        "motor voltage saturation; Qube-Servo 2 amplifier: ±10 V recommended (QUARC courseware), ±15 V maximum"});
  p.encoder_counts_per_rev = cfg.integer_or(
      "encoder_counts_per_rev", 2048,
      N{"counts/rev", 1, 1e9, false, "encoder resolution; Qube-Servo 2: 512 lines in quadrature = 2048"});
  p.velocity_filter_rad_s = cfg.number_or(
      "velocity_filter_rad_s", 30.0,
      N{"rad/s", 0, 1e6, true, "cut-off ω_c of the velocity derivative filter ω_c s/(s + ω_c) (Sec 5.4: 30)"});
  p.initial_rad = cfg.number_or("initial_rad", 0.0, N{"rad", -kInf, kInf, false, "disk angle at start"});
  p.environment = read_environment(cfg, "V/rad", "V·s/rad", "rad");
  return p;
}

/// [low, high] with high > low, or `fallback` when absent.
template <class Cfg>
std::pair<double, double> read_interval(const Cfg& cfg, const char* key, std::pair<double, double> fallback,
                                        const char* doc) {
  using N = typename Cfg::number_spec;
  if (!cfg.has(key)) return fallback;
  const auto v = cfg.numbers(key, N{"m", -kInf, kInf, false, doc}, 2, 2);
  if (!(v[1] > v[0])) cfg.fail(key, "expected [low, high] with high > low");
  return {v[0], v[1]};
}

/// [[t_s, x_m], ...], times ≥ 0 and strictly increasing (a piecewise-constant intent).
template <class Cfg>
std::vector<std::array<double, 2>> read_steps(const Cfg& s) {
  const auto rows = s.rows("steps", 2,
                           {"[t_s, x_m]", "s, m", "times >= 0, strictly increasing",
                            "piecewise-constant intent: x = x_k from t_k on (x_0 before t_0)"},
                           true);
  std::vector<std::array<double, 2>> out;
  for (std::size_t i = 0; i < rows.size(); ++i) {
    if (rows[i][0] < 0) s.fail_row("steps", i, "time must be >= 0 s");
    if (!out.empty() && !(rows[i][0] > out.back()[0])) s.fail_row("steps", i, "times must increase strictly");
    out.push_back({rows[i][0], rows[i][1]});
  }
  return out;
}

/// [[from_s, to_s], ...]: disjoint intervals in increasing order; absent: none.
template <class Cfg>
std::vector<std::array<double, 2>> read_time_intervals(const Cfg& s, const char* key, const char* doc) {
  const auto rows = s.rows(key, 2, {"[from_s, to_s]", "s", "0 <= from_s < to_s, increasing, disjoint", doc}, false);
  std::vector<std::array<double, 2>> out;
  for (std::size_t i = 0; i < rows.size(); ++i) {
    if (rows[i][0] < 0 || !(rows[i][1] > rows[i][0])) s.fail_row(key, i, "expected 0 <= from_s < to_s");
    if (!out.empty() && !(rows[i][0] >= out.back()[1]))
      s.fail_row(key, i, "intervals must not overlap and must be in increasing order");
    out.push_back({rows[i][0], rows[i][1]});
  }
  return out;
}

/// The hand's intent x_i(t), clamped to [lo, hi] (Sec 3.4 / 6.3).
template <class Cfg>
model::Intent read_intent(const Cfg& cfg, double lo, double hi) {
  using N = typename Cfg::number_spec;
  const double center = 0.5 * (lo + hi);
  auto s = cfg.optional_section("intent", {"where the operator's hand wants the stylus, x_i(t) (m), clamped to "
                                           "`range`; absent: hold at the centre of the range"});
  if (!s) return model::Intent::hold(center).clamp_to(lo, hi);
  const std::string type = s->choice("type", {"hold", "ramp", "steps", "sine"}, {"intent trajectory"});
  model::Intent intent = model::Intent::hold(center);
  if (type == "hold") {
    intent = model::Intent::hold(s->number("x_m", N{"m", -kInf, kInf, false, "held position"}));
  } else if (type == "ramp") {
    const double from = s->number("from_m", N{"m", -kInf, kInf, false, "ramp start position"});
    const double to = s->number("to_m", N{"m", -kInf, kInf, false, "ramp end position"});
    const double start = s->number_or("start_s", 0.0, N{"s", 0, kInf, false, "ramp start time"});
    const double dur = s->number("duration_s", N{"s", 0, kInf, true, "ramp duration"});
    intent = model::Intent::ramp(from, to, start, dur);
  } else if (type == "steps") {
    intent = model::Intent::steps(read_steps(*s));
  } else {
    const double c = s->number_or("center_m", center, N{"m", -kInf, kInf, false, "sine centre (default: range centre)"});
    const double a = s->number("amplitude_m", N{"m", 0, kInf, false, "sine amplitude"});
    const double f = s->number("frequency_Hz", N{"Hz", 0, 1000, true, "sine frequency"});
    const double ph = s->number_or("phase_rad", 0.0, N{"rad", -kInf, kInf, false, "sine phase at t = 0"});
    intent = model::Intent::sine(c, a, f, ph);
  }
  return intent.clamp_to(lo, hi);
}

/// omni_sim's parameters besides the intent (OmniSim::Params).
struct OmniParams {
  model::OmniHandParams hand{};
  double initial_m = 0.15;
  bool button_pressed = true;
  /// Intervals [from, to) of plant time (s since start) in which the deadman button is let
  /// go / the clutch is held (scripted operator, for tests and rehearsals).
  std::vector<std::array<double, 2>> button_released, clutch_held;
};

/// omni_sim's keys: the hand, the scripted buttons and the intent.
struct OmniKeys {
  OmniParams params;
  model::Intent intent = model::Intent::hold(0.15);
};

template <class Cfg>
OmniKeys read_omni(const Cfg& cfg) {
  using N = typename Cfg::number_spec;
  OmniKeys keys;
  OmniParams& k = keys.params;
  k.hand.mass_kg = cfg.number_or(
      "mass_kg", 0.1, N{"kg", 0, 10, true, "device + hand effective mass (Touch apparent tip mass ≈ 45 g + hand)"});
  k.hand.hand_stiffness_N_m = cfg.number_or(
      "hand_stiffness_N_m", 300.0, N{"N/m", 0, 1e5, false, "hand impedance stiffness k_h (pen grip: 50-800 N/m)"});
  k.hand.hand_damping_N_s_m = cfg.number_or(
      "hand_damping_N_s_m", 5.0, N{"N·s/m", 0, 1e4, false, "hand impedance damping b_h (pen grip: 1-10 N·s/m)"});
  k.hand.force_limit_N = cfg.number_or(
      "force_limit_N", 3.3, N{"N", 0, 100, true, "saturation of the rendered force (Touch peak force 3.3 N)"});
  const auto [lo, hi] = read_interval(cfg, "range", {0.1, 0.2},
                                      "[low, high] the intent is clamped to (Sec 3.4/6.3: x_op in [0.1, 0.2] m)");
  const double half = std::max(0.08, 0.5 * (hi - lo));
  const auto [xmin, xmax] = read_interval(
      cfg, "workspace", {0.5 * (lo + hi) - half, 0.5 * (lo + hi) + half},
      "[x_min, x_max] hard stops of the device position (default: range centre ± max(0.08, half the range); the "
      "Touch workspace is 160 mm wide)");
  if (lo < xmin || hi > xmax) cfg.fail("range", "must lie within the workspace [x_min, x_max]");
  k.hand.x_min_m = xmin;
  k.hand.x_max_m = xmax;
  keys.intent = read_intent(cfg, lo, hi);
  k.initial_m = cfg.number_or("initial_m", keys.intent.position(0.0),
                              N{"m", xmin, xmax, false, "device position at start (default: the intent at t = 0)"});
  k.button_pressed = cfg.boolean_or("button_pressed", true, {"state of the stylus (deadman) button"});
  k.button_released = read_time_intervals(cfg, "button_released",
                                          "[[from_s, to_s], ...] in which the operator lets go of the deadman button");
  k.clutch_held =
      read_time_intervals(cfg, "clutch_held", "[[from_s, to_s], ...] in which the operator holds the clutch button");
  return keys;
}

}  // namespace csc::device::keys
