// Devices: the registry (the one creation path), the simulated devices built from YAML, and
// the time-stepping rule. Expected values come from the models' closed forms or from the
// model classes stepped by hand, never from the device under test.
#include <gtest/gtest.h>

#include <algorithm>

#include <cmath>
#include <functional>
#include <limits>
#include <numbers>
#include <string>

#include "config/section.hpp"
#include "config/value.hpp"
#include "device/registry.hpp"
#include "device/sim_devices.hpp"
#include "support/device_yaml.hpp"
#include "model/linear_joint.hpp"

using namespace csc;
using namespace csc::device;

namespace {

constexpr std::int64_t kMs = 1'000'000;

using test::expect_config_error;
using test::make_device;
using Made = test::MadeDevice;

template <class T>
T& as(Made& m) {
  auto* p = dynamic_cast<T*>(m.dev.get());
  EXPECT_NE(p, nullptr);
  return *p;
}

}  // namespace

// ---------------------------------------------------------------------------------------
// Registry

TEST(Registry, BuiltinsAreRegisteredOnce) {
  auto& r = DeviceRegistry::global();
  EXPECT_EQ(&r, &DeviceRegistry::global());
  std::vector<std::string> names;
  for (const auto& [t, s] : r.types()) {
    names.push_back(t);
    EXPECT_FALSE(s.empty()) << t;
  }
  for (const char* builtin : {"constant_force", "linear_joint_sim", "omni_sim", "pendulum_sim", "qube_servo2_sim"})
    EXPECT_NE(std::find(names.begin(), names.end(), builtin), names.end()) << builtin;
  EXPECT_TRUE(std::is_sorted(names.begin(), names.end()));
  EXPECT_TRUE(r.has("omni_sim"));
  EXPECT_FALSE(r.has("omni"));
}

TEST(Registry, UnknownTypeNamesTheKeyItsLineAndTheKnownTypes) {
  auto e = expect_config_error([] { make_device("trial: 1\ndevice:\n  type: qube_servo3\n  step_s: 0.001\n"); });
  EXPECT_EQ(e.key(), "device.type");
  EXPECT_EQ(e.mark().line, 3);
  EXPECT_EQ(e.mark().source, "dev.yaml");
  EXPECT_NE(e.problem().find("qube_servo3"), std::string::npos) << e.what();
  for (const char* t : {"constant_force", "linear_joint_sim", "omni_sim", "qube_servo2_sim"})
    EXPECT_NE(e.problem().find(t), std::string::npos) << e.what();
  auto m = expect_config_error([] { make_device("device:\n  step_s: 0.001\n"); });
  EXPECT_EQ(m.key(), "device.type");
  EXPECT_NE(m.problem().find("missing"), std::string::npos);
}

TEST(Registry, PluginsGoThroughTheSamePath) {
  DeviceRegistry r;  // a private registry, as a plugin loader would fill
  EXPECT_TRUE(r.types().empty());
  std::string seen_role;
  double seen_gain = 0;
  r.add("fake_driver",
        [&](const config::Section& cfg, const DeviceContext& ctx) -> std::unique_ptr<Device> {
          seen_role = ctx.role;
          seen_gain = cfg.number("gain", {"", 0, 10, false, "test key"});
          LinearJointSim::Params p;
          p.plant = {0, -1, 1};
          return std::make_unique<LinearJointSim>(p, ctx.period_ns);
        },
        "a test driver");
  EXPECT_THROW(r.add("fake_driver", make_omni_sim, "dup"), std::invalid_argument);
  EXPECT_THROW(r.add("empty", nullptr, "no factory"), std::invalid_argument);
  config::Value v = config::parse_text("device: {type: fake_driver, gain: 2.5}\n", "p.yaml");
  DeviceContext ctx;
  ctx.role = "slave";
  auto dev = r.create(config::Section(v, "", nullptr).section("device"), ctx);
  ASSERT_TRUE(dev);
  EXPECT_EQ(seen_role, "slave");
  EXPECT_EQ(seen_gain, 2.5);
  EXPECT_NO_THROW(config::check_unknown_keys(v));
  // The private registry does not know the builtins.
  config::Value w = config::parse_text("device: {type: omni_sim}\n", "p.yaml");
  auto e = expect_config_error([&] { r.create(config::Section(w, "", nullptr).section("device"), ctx); });
  EXPECT_NE(e.problem().find("known types: fake_driver"), std::string::npos) << e.what();
}

// ---------------------------------------------------------------------------------------
// Creating each builtin from YAML

TEST(Builtins, LinearJointSimFromYaml) {
  auto m = make_device(R"(device:
  type: linear_joint_sim
  plant: {a1: 0, a2: -6.25, b: 0.2729}
  initial: [0.05, 0]
  environment: {type: spring_damper, k_e: 10, b_e: 0.1}
  input_limit: 50
  position_unit: rad
  step_s: 0.001
)");
  const DeviceInfo& i = m.dev->info();
  EXPECT_EQ(i.type, "linear_joint_sim");
  EXPECT_EQ(i.dof, 1);
  EXPECT_EQ(i.unit, CommandUnit::Torque_Nm);
  EXPECT_EQ(i.command_limit[0], 50.0);
  EXPECT_TRUE(i.has_force_sensor);
  EXPECT_FALSE(i.has_button);
  EXPECT_EQ(i.position_unit, "rad");
  m.dev->start(0);
  DeviceState s;
  m.dev->read(0, s);
  EXPECT_EQ(s.position[0], 0.05);
  EXPECT_NEAR(s.force[0], 10 * 0.05, 1e-15);  // force channel = F_e = k_e x1
  // Without an environment the force channel is not meaningful.
  auto bare = make_device("device: {type: linear_joint_sim, plant: {a2: -1, b: 1}}\n");
  EXPECT_FALSE(bare.dev->info().has_force_sensor);
  EXPECT_EQ(bare.dev->info().command_limit[0], kLinearJointDefaultInputLimit);
  EXPECT_EQ(as<SimulatedDevice>(bare).step_ns(), kMs);  // default: the loop period
}

TEST(Builtins, LinearJointSimSpringEquilibriumThroughTheDevice) {
  auto m = make_device("device: {type: linear_joint_sim, plant: {a2: -7.1429, b: 0.2656},"
                " environment: {type: spring_damper, k_e: 10}}\n");
  m.dev->start(0);
  DeviceState s;
  const double u = 1.0;
  for (std::int64_t k = 1; k <= 80000; ++k) {  // slowest pole -0.39 1/s
    m.dev->write(k * kMs, &u);
    m.dev->read(k * kMs, s);
  }
  EXPECT_NEAR(s.position[0], u / 10.0, 1e-9);  // x1 = u / k_e
  EXPECT_NEAR(s.force[0], u, 1e-8);           // F_e = k_e x1
}

TEST(Builtins, PlantNominalUsesTheContextModel) {
  const std::string y = "device: {type: linear_joint_sim, plant: nominal}\n";
  auto e = expect_config_error([&] { make_device(y); });
  EXPECT_EQ(e.key(), "device.plant");
  EXPECT_EQ(e.mark().line, 1);
  const model::JointModel nominal{0.0, -7.1429, 0.2656};
  DeviceContext ctx;
  ctx.role = "master";
  ctx.nominal = &nominal;
  auto m = make_device(y, ctx);
  auto& sim = as<LinearJointSim>(m);
  EXPECT_EQ(sim.params().plant.a2, nominal.a2);
  EXPECT_EQ(sim.params().plant.b, nominal.b);
  auto bad = expect_config_error([&] { make_device("device: {type: linear_joint_sim, plant: nomnal}\n", ctx); });
  EXPECT_EQ(bad.key(), "device.plant");
}

TEST(Builtins, MissingRequiredKeysHaveALine) {
  auto e = expect_config_error([] { make_device("device:\n  type: linear_joint_sim\n  plant:\n    a2: -7\n"); });
  EXPECT_EQ(e.key(), "device.plant.b");
  EXPECT_EQ(e.mark().line, 4);  // the plant map
  EXPECT_NE(e.problem().find("missing"), std::string::npos);
  auto p = expect_config_error([] { make_device("device:\n  type: linear_joint_sim\n"); });
  EXPECT_EQ(p.key(), "device.plant");
  EXPECT_GT(p.mark().line, 0);
  auto f = expect_config_error([] { make_device("x: 0\ndevice:\n  type: constant_force\n"); });
  EXPECT_EQ(f.key(), "device.force_N");
  EXPECT_EQ(f.mark().line, 3);
  auto k = expect_config_error([] { make_device("device:\n  type: qube_servo2_sim\n  environment:\n    type: wall\n"); });
  EXPECT_EQ(k.key(), "device.environment.k_e");
  EXPECT_EQ(k.mark().line, 4);
  auto r = expect_config_error([] { make_device("device:\n  type: qube_servo2_sim\n  voltage_limit_V: 30\n"); });
  EXPECT_EQ(r.key(), "device.voltage_limit_V");
  EXPECT_EQ(r.mark().line, 3);
}

TEST(Builtins, EveryKeyIsReadSoTyposAreCaught) {
  // All keys given: check_unknown_keys passes, so each one was read by the factory.
  EXPECT_NO_THROW(make_device(R"(device:
  type: qube_servo2_sim
  actual: {a2: -8, b: 120}
  voltage_limit_V: 12
  encoder_counts_per_rev: 4096
  velocity_filter_rad_s: 50
  initial_rad: 0.05
  environment: {type: wall, k_e: 1, b_e: 0.1, x_wall: 0.2}
  step_s: 0.002
)"));
  EXPECT_NO_THROW(make_device(R"(device:
  type: omni_sim
  mass_kg: 0.12
  hand_stiffness_N_m: 250
  hand_damping_N_s_m: 4
  force_limit_N: 3.0
  range: [0.1, 0.2]
  workspace: [0.05, 0.25]
  initial_m: 0.12
  button_pressed: false
  intent: {type: sine, center_m: 0.15, amplitude_m: 0.04, frequency_Hz: 0.5, phase_rad: 0.1}
  step_s: 0.001
)"));
  EXPECT_NO_THROW(make_device("device: {type: constant_force, profile: {type: ramp, from_N: 0, to_N: 1, start_s: 1, "
                       "duration_s: 2}, step_s: 0.001}\n"));
  auto e = expect_config_error([] { make_device("device:\n  type: qube_servo2_sim\n  voltage_limit: 5\n"); });
  EXPECT_EQ(e.key(), "device.voltage_limit");
  EXPECT_EQ(e.mark().line, 3);
  EXPECT_NE(e.problem().find("voltage_limit_V"), std::string::npos) << e.what();
  // A key of the other environment kind is not read, hence refused.
  auto w = expect_config_error([] { make_device("device: {type: linear_joint_sim, plant: {a2: -1, b: 1}, "
                                  "environment: {type: spring_damper, k_e: 1, x_wall: 0.1}}\n"); });
  EXPECT_EQ(w.key(), "device.environment.x_wall");
}

TEST(Builtins, QubeServo2SimFromYaml) {
  auto m = make_device("device: {type: qube_servo2_sim, actual: {a2: -10, b: 100}, initial_rad: 0.05}\n");
  const DeviceInfo& i = m.dev->info();
  EXPECT_EQ(i.type, "qube_servo2_sim");
  EXPECT_EQ(i.unit, CommandUnit::Voltage_V);
  EXPECT_EQ(i.command_limit[0], 10.0);
  EXPECT_EQ(i.position_unit, "rad");
  EXPECT_FALSE(i.has_force_sensor);
  m.dev->start(0);
  DeviceState s;
  m.dev->read(0, s);
  const double res = 2 * std::numbers::pi / 2048;
  EXPECT_NEAR(s.position[0], std::floor(0.05 / res) * res, 1e-15);  // quantised initial angle
  const double v = 2.0;
  for (std::int64_t k = 1; k <= 3000; ++k) {
    m.dev->write(k * kMs, &v);
    m.dev->read(k * kMs, s);
  }
  // The ACTUAL parameters, not the nominal: b V / -a2 = 20 rad/s (nominal would be 44.8).
  EXPECT_NEAR(as<QubeServo2Sim>(m).qube().true_velocity(), 20.0, 1e-6);
  EXPECT_NEAR(s.velocity[0], 20.0, 0.05);
  EXPECT_NEAR(std::remainder(s.position[0], res), 0.0, 1e-9);
  // Saturation at the voltage limit, counted.
  const double big = 40.0;
  m.dev->write(0, &big);
  EXPECT_EQ(as<SimulatedDevice>(m).held_command(), 10.0);
  EXPECT_EQ(as<SimulatedDevice>(m).saturated_commands(), 1u);
}

TEST(Builtins, OmniSimFromYaml) {
  auto m = make_device(R"(device:
  type: omni_sim
  intent:
    type: steps
    steps: [[0, 0.12], [1.0, 0.18], [2.0, 0.5]]
)");
  const DeviceInfo& i = m.dev->info();
  EXPECT_EQ(i.type, "omni_sim");
  EXPECT_EQ(i.unit, CommandUnit::Force_N);
  EXPECT_DOUBLE_EQ(i.command_limit[0], 3.3);
  EXPECT_TRUE(i.has_button);
  EXPECT_FALSE(i.has_force_sensor);
  EXPECT_EQ(i.position_unit, "m");
  m.dev->start(0);
  DeviceState s;
  m.dev->read(0, s);
  EXPECT_TRUE(s.button);
  EXPECT_DOUBLE_EQ(s.position[0], 0.12);  // starts at the intent
  const double zero = 0;
  auto run_to = [&](double t) {
    for (std::int64_t k = as<SimulatedDevice>(m).plant_time_ns() / kMs + 1; k <= std::llround(t * 1e3); ++k) {
      m.dev->write(k * kMs, &zero);
      m.dev->read(k * kMs, s);
    }
  };
  run_to(0.99);
  EXPECT_NEAR(s.position[0], 0.12, 1e-6);
  run_to(1.99);
  EXPECT_NEAR(s.position[0], 0.18, 1e-6);
  run_to(3.0);
  EXPECT_NEAR(s.position[0], 0.2, 1e-6);  // 0.5 clamped to the range
  // Rendered force: deflection F / k_h, saturated at 3.3 N.
  const double f = 100;
  for (std::int64_t k = 3001; k <= 6000; ++k) {
    m.dev->write(k * kMs, &f);
    m.dev->read(k * kMs, s);
  }
  EXPECT_NEAR(s.position[0], 0.2 + 3.3 / 300.0, 1e-6);
  // Defaults: hold at the range centre, workspace centre ± 0.08.
  auto d = make_device("device: {type: omni_sim, button_pressed: false}\n");
  d.dev->start(0);
  d.dev->read(0, s);
  EXPECT_DOUBLE_EQ(s.position[0], 0.15);
  EXPECT_FALSE(s.button);
  EXPECT_DOUBLE_EQ(as<OmniSim>(d).hand().params().x_min_m, 0.07);
  EXPECT_DOUBLE_EQ(as<OmniSim>(d).hand().params().x_max_m, 0.23);
}

TEST(Builtins, OmniSimIntentErrorsHaveLines) {
  auto e = expect_config_error([] {
    make_device("device:\n  type: omni_sim\n  intent:\n    type: steps\n    steps:\n      - [0, 0.1]\n      - [0, 0.2]\n");
  });
  EXPECT_EQ(e.key(), "device.intent.steps[1]");
  EXPECT_EQ(e.mark().line, 7);
  auto r = expect_config_error([] { make_device("device:\n  type: omni_sim\n  range: [0.2, 0.1]\n"); });
  EXPECT_EQ(r.key(), "device.range");
  EXPECT_EQ(r.mark().line, 3);
  auto w = expect_config_error([] { make_device("device:\n  type: omni_sim\n  workspace: [0.12, 0.3]\n"); });
  EXPECT_EQ(w.key(), "device.range");
  auto s = expect_config_error([] { make_device("device:\n  type: omni_sim\n  intent: {type: sine, amplitude_m: 0.01}\n"); });
  EXPECT_EQ(s.key(), "device.intent.frequency_Hz");
  EXPECT_EQ(s.mark().line, 3);
}

TEST(Builtins, ConstantForceProfilesAndRecordedCommands) {
  auto c = make_device("device: {type: constant_force, force_N: 1.0}\n");
  const DeviceInfo& i = c.dev->info();
  EXPECT_EQ(i.type, "constant_force");
  EXPECT_TRUE(i.has_force_sensor);
  EXPECT_EQ(i.unit, CommandUnit::Force_N);
  c.dev->start(5 * kMs);
  DeviceState s;
  c.dev->read(5 * kMs, s);
  EXPECT_EQ(s.force[0], 1.0);
  const double reflected = 0.73;
  c.dev->write(6 * kMs, &reflected);
  c.dev->read(6 * kMs, s);
  EXPECT_EQ(s.position[0], 0.0);  // renders nothing
  auto& cf = as<ConstantForceDevice>(c);
  EXPECT_EQ(cf.last_command(), 0.73);
  EXPECT_EQ(cf.writes(), 1u);

  auto st = make_device("device: {type: constant_force, profile: {type: step, before_N: 0.2, after_N: 1, at_s: 0.01}}\n");
  st.dev->start(0);
  st.dev->read(9 * kMs, s);
  EXPECT_EQ(s.force[0], 0.2);
  st.dev->read(10 * kMs, s);
  EXPECT_EQ(s.force[0], 1.0);
  auto rp = make_device("device: {type: constant_force, profile: {type: ramp, to_N: 2, start_s: 0.01, duration_s: 0.02}}\n");
  rp.dev->start(0);
  rp.dev->read(20 * kMs, s);
  EXPECT_NEAR(s.force[0], 1.0, 1e-12);
  rp.dev->read(40 * kMs, s);
  EXPECT_EQ(s.force[0], 2.0);
  auto both = expect_config_error([] { make_device("device: {type: constant_force, force_N: 1, profile: {type: constant, force_N: 1}}\n"); });
  EXPECT_EQ(both.key(), "device.force_N");
}

// ---------------------------------------------------------------------------------------
// The time-stepping rule

TEST(TimeStepping, OneStepPerPeriodAndFiveAfterAFivePeriodStall) {
  auto m = make_device("device: {type: linear_joint_sim, plant: {a2: -7.1429, b: 0.2656}}\n");
  auto& sim = as<SimulatedDevice>(m);
  // Reference: the model stepped by hand with the same held inputs.
  model::LinearJoint ref(model::JointModel{0, -7.1429, 0.2656});
  const std::int64_t t0 = 123 * kMs;
  m.dev->start(t0);
  DeviceState s;
  m.dev->read(t0, s);
  EXPECT_EQ(sim.steps_taken(), 0u);
  double u = 0;
  for (int k = 1; k <= 10; ++k) {
    u = 0.1 * k;
    m.dev->write(t0 + (k - 1) * kMs, &u);  // written after the read of tick k-1
    ref.step(u, 1e-3);
    m.dev->read(t0 + k * kMs, s);
    EXPECT_EQ(sim.steps_taken(), static_cast<std::uint64_t>(k));
    EXPECT_EQ(s.t_ns, t0 + k * kMs);
  }
  EXPECT_EQ(s.position[0], ref.position());
  EXPECT_EQ(s.velocity[0], ref.velocity());
  // The clock stalls for 5 periods: 5 steps, the last command held over all of them.
  for (int k = 0; k < 5; ++k) ref.step(u, 1e-3);
  m.dev->read(t0 + 15 * kMs, s);
  EXPECT_EQ(sim.steps_taken(), 15u);
  EXPECT_EQ(s.position[0], ref.position());
  EXPECT_EQ(s.velocity[0], ref.velocity());
  // Reading again at the same time does nothing.
  m.dev->read(t0 + 15 * kMs, s);
  EXPECT_EQ(sim.steps_taken(), 15u);
}

TEST(TimeStepping, HalfAStepOfJitterStillGivesOneStepPerTick) {
  auto m = make_device("device: {type: linear_joint_sim, plant: {a2: -1, b: 1}}\n");
  auto& sim = as<SimulatedDevice>(m);
  m.dev->start(0);
  DeviceState s;
  const std::int64_t jitter[] = {-400'000, 300'000, -100'000, 450'000, -450'000, 0};
  for (int k = 1; k <= 6; ++k) {
    m.dev->read(k * kMs + jitter[k - 1], s);
    EXPECT_EQ(sim.steps_taken(), static_cast<std::uint64_t>(k)) << k;
  }
  // More than half a step early: not yet.
  m.dev->read(7 * kMs - 600'000, s);
  EXPECT_EQ(sim.steps_taken(), 6u);
}

TEST(TimeStepping, StepSmallerThanThePeriodSubsteps) {
  auto m = make_device("device: {type: qube_servo2_sim, step_s: 0.00025}\n");
  auto& sim = as<SimulatedDevice>(m);
  m.dev->start(0);
  DeviceState s;
  m.dev->read(kMs, s);
  EXPECT_EQ(sim.steps_taken(), 4u);
  EXPECT_EQ(as<QubeServo2Sim>(m).qube().sample_period_s(), 0.00025);
}

TEST(TimeStepping, HugeClockJumpIsDroppedAndReportedNotIntegrated) {
  auto m = make_device("device: {type: linear_joint_sim, plant: {a2: -1, b: 1}}\n");
  auto& sim = as<SimulatedDevice>(m);
  m.dev->start(0);
  DeviceState s;
  const std::int64_t jump = static_cast<std::int64_t>(SimulatedDevice::kMaxStepsPerRead + 500) * kMs;
  m.dev->read(jump, s);
  EXPECT_FALSE(s.ok);
  EXPECT_EQ(sim.steps_taken(), SimulatedDevice::kMaxStepsPerRead);
  EXPECT_EQ(sim.dropped_steps(), 500u);
  EXPECT_EQ(s.t_ns, jump);
  m.dev->read(jump + kMs, s);
  EXPECT_TRUE(s.ok);
}

TEST(Commands, SaturationNonFiniteAndZeroOutput) {
  auto m = make_device("device: {type: linear_joint_sim, plant: {a2: -1, b: 1}, input_limit: 2}\n");
  auto& sim = as<SimulatedDevice>(m);
  m.dev->start(0);
  double c = 5;
  m.dev->write(0, &c);
  EXPECT_EQ(sim.held_command(), 2.0);
  c = -5;
  m.dev->write(0, &c);
  EXPECT_EQ(sim.held_command(), -2.0);
  EXPECT_EQ(sim.saturated_commands(), 2u);
  c = 1.5;
  m.dev->write(0, &c);
  EXPECT_EQ(sim.held_command(), 1.5);
  for (double bad : {std::numeric_limits<double>::quiet_NaN(), std::numeric_limits<double>::infinity(),
                     -std::numeric_limits<double>::infinity()}) {
    m.dev->write(0, &bad);
    EXPECT_EQ(sim.held_command(), 0.0);
  }
  EXPECT_EQ(sim.nonfinite_commands(), 3u);
  c = 1.0;
  m.dev->write(0, &c);
  m.dev->zero_output();
  m.dev->zero_output();  // idempotent
  EXPECT_EQ(sim.held_command(), 0.0);
  DeviceState s;
  m.dev->read(100 * kMs, s);
  EXPECT_EQ(s.position[0], 0.0);  // nothing was applied over the steps
  EXPECT_EQ(s.velocity[0], 0.0);
  // start() resets counters and physics.
  m.dev->start(0);
  EXPECT_EQ(sim.nonfinite_commands(), 0u);
  EXPECT_EQ(sim.steps_taken(), 0u);
}

TEST(Commands, RealTimeCallsAreNoexcept) {
  auto m = make_device("device: {type: omni_sim}\n");
  Device& d = *m.dev;
  DeviceState s;
  const double c = 0;
  static_assert(noexcept(d.read(0, s)));
  static_assert(noexcept(d.write(0, &c)));
  static_assert(noexcept(d.zero_output()));
  static_assert(noexcept(d.info()));
  SUCCEED();
}

// ---------------------------------------------------------------------------------------
// Nonlinear joints and disturbances (the plants of Ch 3, 4, 7, 9)

TEST(PendulumSim, HangsAtRestAndOscillatesAtItsSmallAngleFrequency) {
  // J θ'' + m g l sin θ = 0 with b = 0: small oscillations at ω = sqrt(m g l / J).
  csc::config::Value v = csc::config::parse_text(
      "type: pendulum_sim\nJ_kgm2: 0.0132\nb_Nms: 0\nm_kg: 1\nl_m: 0.2\ninitial: [0.01, 0]\n", "p.yaml");
  csc::config::Section s(v, "", nullptr);
  DeviceContext ctx;
  ctx.period_ns = 100'000;
  auto dev = DeviceRegistry::global().create(s, ctx);
  dev->start(0);
  const double w = std::sqrt(1.0 * 9.81 * 0.2 / 0.0132);
  const double period_s = 2 * M_PI / w;
  DeviceState st;
  dev->read(static_cast<std::int64_t>(period_s * 1e9), st);
  EXPECT_NEAR(st.position[0], 0.01, 2e-5);  // back where it started after one period
  dev->read(static_cast<std::int64_t>(1.5 * period_s * 1e9), st);
  EXPECT_NEAR(st.position[0], -0.01, 2e-5);
  EXPECT_EQ(dev->info().type, "pendulum_sim");
}

TEST(JointSim, NonlinearTermsAndDisturbanceEnterTheAcceleration) {
  // At rest with x1 = 0.5: x2' = c_sin sin x1 + c_xsin x1 sin x1 + d.
  csc::config::Value v = csc::config::parse_text(
      "type: linear_joint_sim\nplant: {a1: 0, a2: 0, b: 1}\nnonlinear: {c_sin: -2, c_xsin: 3}\n"
      "disturbance: {type: step, value: 0.7, at_s: 0.0}\ninitial: [0.5, 0]\n",
      "j.yaml");
  csc::config::Section s(v, "", nullptr);
  DeviceContext ctx;
  ctx.period_ns = 10'000;
  auto dev = DeviceRegistry::global().create(s, ctx);
  dev->start(0);
  DeviceState st;
  dev->read(10'000, st);  // one 10 µs step: x2 ≈ a·h
  const double a = -2 * std::sin(0.5) + 3 * 0.5 * std::sin(0.5) + 0.7;
  EXPECT_NEAR(st.velocity[0] / 1e-5, a, 1e-3 * std::abs(a));
  csc::config::check_unknown_keys(v);
}

// ---------------------------------------------------------------------------------------
// Command watchdog (DeviceInfo::command_timeout_ns): a device nobody commands any more stops
// being driven by itself. Reference: the same model stepped by hand, with the command until
// the timeout and 0 after it; positive control: the same device written every period keeps
// its command (and one write re-arms the watchdog).
TEST(Watchdog, AnUncommandedSimulatedDeviceZeroesItsOutputAfterItsTimeout) {
  auto dflt = make_device("device: {type: qube_servo2_sim}\n");
  EXPECT_EQ(dflt.dev->info().command_timeout_ns, 100 * kMs) << "on by default: 0.1 s";

  auto m = make_device("device: {type: linear_joint_sim, plant: {a2: -7.1429, b: 0.2656}, command_timeout_s: 0.05}\n");
  auto& sim = as<SimulatedDevice>(m);
  EXPECT_EQ(m.dev->info().command_timeout_ns, 50 * kMs);
  model::LinearJoint ref(model::JointModel{0, -7.1429, 0.2656});
  const std::int64_t t0 = 7 * kMs;
  m.dev->start(t0);
  DeviceState s;
  const double u = 2.0;
  m.dev->write(t0, &u);  // the node's last command, then it dies
  for (int k = 1; k <= 200; ++k) {
    m.dev->read(t0 + k * kMs, s);  // step k-1 began at t0 + (k-1) ms
    ref.step(k - 1 < 50 ? u : 0.0, 1e-3);
    if (k == 50) EXPECT_EQ(sim.held_command(), u) << "still within the timeout";
  }
  EXPECT_EQ(sim.held_command(), 0.0);
  EXPECT_EQ(sim.watchdog_expiries(), 1u);
  EXPECT_DOUBLE_EQ(s.position[0], ref.position());
  EXPECT_DOUBLE_EQ(s.velocity[0], ref.velocity());
  EXPECT_LT(std::abs(s.velocity[0]), 0.5 * 2.0 * 0.2656 / 7.1429) << "the joint is coasting down, not driven";

  // Written every period: no expiry over the same 200 ms, the command held.
  auto c = make_device("device: {type: linear_joint_sim, plant: {a2: -7.1429, b: 0.2656}, command_timeout_s: 0.05}\n");
  auto& csim = as<SimulatedDevice>(c);
  c.dev->start(t0);
  for (int k = 1; k <= 200; ++k) {
    c.dev->write(t0 + (k - 1) * kMs, &u);
    c.dev->read(t0 + k * kMs, s);
  }
  EXPECT_EQ(csim.held_command(), u);
  EXPECT_EQ(csim.watchdog_expiries(), 0u);
  // After an expiry, one write re-arms it.
  m.dev->write(t0 + 200 * kMs, &u);
  m.dev->read(t0 + 201 * kMs, s);
  EXPECT_EQ(sim.held_command(), u);
  // 0 disables it.
  auto off = make_device("device: {type: linear_joint_sim, plant: {a2: -7.1429, b: 0.2656}, command_timeout_s: 0}\n");
  auto& osim = as<SimulatedDevice>(off);
  off.dev->start(t0);
  off.dev->write(t0, &u);
  off.dev->read(t0 + 1000 * kMs, s);
  EXPECT_EQ(osim.held_command(), u);
  EXPECT_EQ(osim.watchdog_expiries(), 0u);
}
