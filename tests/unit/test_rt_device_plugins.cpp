// Device driver plugins (csc_teleop/device_plugin.h): the simulated Omni and Qube built as
// plugins move exactly as the builtin types (another build of the same classes, reached
// through dlopen and the C ABI); a third-party driver written in C and built outside the tree
// follows its closed form; every way of loading one wrongly is refused with the file, line and
// key. Serial (test_rt_): it builds the third-party project and spawns nodes.
#include <gtest/gtest.h>

#include <cmath>
#include <cstdlib>
#include <fstream>
#include <functional>
#include <string>

#include "config/section.hpp"
#include "config/value.hpp"
#include "device/plugin_device.hpp"
#include "device/registry.hpp"
#include "runtime/offline_sim.hpp"
#include "runtime/recording.hpp"
#include "runtime/trial.hpp"
#include "support/dds_trial.hpp"
#include "support/device_yaml.hpp"
#include "support/process.hpp"
#include "support/reference.hpp"

using namespace csc;
using namespace csc::device;
using namespace std::chrono_literals;

namespace {

constexpr std::int64_t kMs = 1'000'000;

const std::string kPluginDir = test::binary_path(CSC_DEVICE_PLUGIN_RELDIR);

// In-process loads find the in-tree plugins through $CSC_DEVICE_PLUGIN_PATH (a test
// executable does not sit where a node does); nodes find them next to their executable.
struct PluginPath {
  PluginPath() { ::setenv("CSC_DEVICE_PLUGIN_PATH", kPluginDir.c_str(), 1); }
  ~PluginPath() { ::unsetenv("CSC_DEVICE_PLUGIN_PATH"); }
};

using test::expect_config_error;
using test::make_device;
using Made = test::MadeDevice;

// Both devices step through the same commands: a sine, one saturated value, one NaN, then
// 200 ms without any write (the watchdog). Every state must agree exactly.
void expect_identical_runs(Device& a, Device& b, double amplitude) {
  ASSERT_EQ(a.info().type, b.info().type);
  EXPECT_EQ(a.info().dof, b.info().dof);
  EXPECT_EQ(a.info().unit, b.info().unit);
  EXPECT_EQ(a.info().command_limit, b.info().command_limit);
  EXPECT_EQ(a.info().has_force_sensor, b.info().has_force_sensor);
  EXPECT_EQ(a.info().has_button, b.info().has_button);
  EXPECT_EQ(a.info().has_clutch, b.info().has_clutch);
  EXPECT_EQ(a.info().position_unit, b.info().position_unit);
  EXPECT_EQ(a.info().command_timeout_ns, b.info().command_timeout_ns);
  a.connect();
  b.connect();
  a.start(0);
  b.start(0);
  double moved = 0;
  DeviceState sa, sb;
  a.read(0, sa);
  const double x0 = sa.position[0];
  int buttons = 0, clutches = 0;
  for (int k = 1; k <= 4000; ++k) {
    const std::int64_t t = k * kMs;
    a.read(t, sa);
    b.read(t, sb);
    ASSERT_EQ(sa.t_ns, sb.t_ns) << "k " << k;
    ASSERT_EQ(sa.position[0], sb.position[0]) << "k " << k;
    ASSERT_EQ(sa.velocity[0], sb.velocity[0]) << "k " << k;
    ASSERT_EQ(sa.force[0], sb.force[0]) << "k " << k;
    ASSERT_EQ(sa.button, sb.button) << "k " << k;
    ASSERT_EQ(sa.clutch, sb.clutch) << "k " << k;
    ASSERT_EQ(sa.ok, sb.ok) << "k " << k;
    buttons += sa.button ? 1 : 0;
    clutches += sa.clutch ? 1 : 0;
    moved = std::max(moved, std::abs(sa.position[0] - x0));
    if (k >= 3000 && k < 3200) continue;  // nobody writes: the watchdog zeroes the output
    double u = amplitude * std::sin(0.005 * k);
    if (k == 1000) u = 1e3;        // saturated
    if (k == 1500) u = std::nan("");  // replaced by 0
    a.write(t, &u);
    b.write(t, &u);
  }
  EXPECT_GT(moved, 0.0) << "the devices moved (a comparison of two resting devices proves nothing)";
  ::testing::Test::RecordProperty("buttons_held", buttons);
  ::testing::Test::RecordProperty("clutches_held", clutches);
}

// The third-party project (tests/plugins/third_party_spring), built once per run with its
// own CMake, against nothing but include/.
class ThirdParty : public ::testing::Test {
 protected:
  static void SetUpTestSuite() {
    dir_ = new test::TempDir("plugin_3rd");
    const std::string src = test::source_path("tests/plugins/third_party_spring");
    const std::string build = *dir_ / "build";
    const auto cfg = test::run({"/usr/bin/cmake", "-S", src, "-B", build, "-DCSC_TELEOP_INCLUDE_DIR=" + test::source_path("include")},
                               120s, *dir_ / "configure.out");
    ASSERT_EQ(cfg.exit_code, 0) << cfg.output;
    const auto b = test::run({"/usr/bin/cmake", "--build", build}, 120s, *dir_ / "build.out");
    ASSERT_EQ(b.exit_code, 0) << b.output;
    lib_dir_ = build;
    built_ = true;
  }
  // A failed build fails every test of the suite (not a silent skip).
  void SetUp() override { ASSERT_TRUE(built_) << "the third-party plugin project did not build (output above)"; }
  static void TearDownTestSuite() {
    delete dir_;
    dir_ = nullptr;
  }
  static std::string lib(const std::string& name) { return lib_dir_ + "/libcsc_device_" + name + ".so"; }
  static std::string spring(const std::string& extra = "") {
    return "device:\n  type: plugin\n  plugin: " + lib("spring_plant") +
           "\n  mass_kg: 0.5\n  spring: {stiffness_N_m: 200, damping_N_s_m: 2}\n" + extra;
  }
  static test::TempDir* dir_;
  static std::string lib_dir_;
  static bool built_;
};
test::TempDir* ThirdParty::dir_ = nullptr;
std::string ThirdParty::lib_dir_;
bool ThirdParty::built_ = false;

// x(t) of m x'' + b x' + k x = F from rest at 0 (underdamped).
double step_response(double m, double k, double b, double F, double t) {
  const double wn = std::sqrt(k / m), zeta = b / (2 * std::sqrt(k * m)), wd = wn * std::sqrt(1 - zeta * zeta);
  return F / k * (1 - std::exp(-zeta * wn * t) * (std::cos(wd * t) + zeta * wn / wd * std::sin(wd * t)));
}

}  // namespace

TEST(DevicePlugins, TheSimulatedOmniAsAPluginMovesExactlyAsTheBuiltin) {
  const PluginPath path;
  const std::string keys =
      "  range: [0.1, 0.2]\n"
      "  intent: {type: sine, center_m: 0.15, amplitude_m: 0.04, frequency_Hz: 0.5}\n"
      "  button_released: [[0.5, 1.0], [2.0, 2.5]]\n"
      "  clutch_held: [[1.2, 1.8]]\n";
  Made builtin = make_device("device:\n  type: omni_sim\n" + keys, {"operator", kMs, nullptr});
  Made plugin = make_device("device:\n  type: plugin\n  plugin: omni_sim\n" + keys, {"operator", kMs, nullptr});
  expect_identical_runs(*builtin.dev, *plugin.dev, 2.0);
}

TEST(DevicePlugins, TheSimulatedQubeAsAPluginMovesExactlyAsTheBuiltin) {
  const PluginPath path;
  const std::string keys =
      "  actual: {a2: -7.3, b: 138.0}\n"
      "  environment: {type: spring_damper, k_e: 1, b_e: 0.1}\n"
      "  voltage_limit_V: 8\n"
      "  command_timeout_s: 0.05\n";
  Made builtin = make_device("device:\n  type: qube_servo2_sim\n" + keys, {"slave", kMs, nullptr});
  Made plugin = make_device("device:\n  type: plugin\n  plugin: qube_servo2_sim\n" + keys, {"slave", kMs, nullptr});
  EXPECT_EQ(plugin.dev->info().command_timeout_ns, 50 * kMs);
  EXPECT_EQ(plugin.dev->info().command_limit[0], 8.0);
  expect_identical_runs(*builtin.dev, *plugin.dev, 3.0);
}

// The plugin's keys are checked by the host exactly as the builtin's: the same line, key
// path and message, the unknown-key check included.
TEST(DevicePlugins, APluginsKeysAreRefusedWithTheBuiltinsErrors) {
  const PluginPath path;
  for (const std::string type : {"type: omni_sim", "type: plugin\n  plugin: omni_sim"}) {
    SCOPED_TRACE(type);
    auto e = expect_config_error([&] { make_device("device:\n  " + type + "\n  mass_kg: -1\n"); });
    EXPECT_EQ(e.key(), "device.mass_kg");
    EXPECT_NE(e.problem().find("(0, 10]"), std::string::npos) << e.what();
    e = expect_config_error([&] { make_device("device:\n  " + type + "\n  clutch_held:\n    - [1, 2]\n    - [1.5, 3]\n"); });
    EXPECT_EQ(e.key(), "device.clutch_held[1]");
    EXPECT_EQ(e.mark().line, type.find('\n') == std::string::npos ? 5 : 6) << e.what();
    EXPECT_NE(e.problem().find("must not overlap"), std::string::npos) << e.what();
    e = expect_config_error([&] { make_device("device:\n  " + type + "\n  intent: {type: zigzag}\n"); });
    EXPECT_EQ(e.key(), "device.intent.type");
    e = expect_config_error([&] { make_device("device:\n  " + type + "\n  mas_kg: 0.2\n"); });
    EXPECT_NE(std::string(e.what()).find("mas_kg"), std::string::npos) << e.what();
  }
  EXPECT_NO_THROW(make_device("device:\n  type: plugin\n  plugin: omni_sim\n  mass_kg: 0.2\n")) << "positive control";
}

TEST(DevicePlugins, AMissingLibraryNamesWhatWasSearched) {
  const PluginPath path;
  auto e = expect_config_error([&] { make_device("device:\n  type: plugin\n  plugin: no_such_driver\n"); });
  EXPECT_EQ(e.key(), "device.plugin");
  EXPECT_EQ(e.mark().line, 3);
  EXPECT_NE(e.problem().find("no libcsc_device_no_such_driver.so in " + kPluginDir), std::string::npos) << e.what();
  e = expect_config_error([&] { make_device("device:\n  type: plugin\n  plugin: /nonexistent/libx.so\n"); });
  EXPECT_NE(e.problem().find("'/nonexistent/libx.so' does not exist"), std::string::npos) << e.what();
  e = expect_config_error([&] { make_device("device:\n  type: plugin\n  plugin: 'bad name;rm'\n"); });
  EXPECT_NE(e.problem().find("expected a driver name"), std::string::npos) << e.what();
  e = expect_config_error([&] { make_device("device:\n  type: plugin\n"); });
  EXPECT_EQ(e.key(), "device.plugin");
}

TEST_F(ThirdParty, ACDriverBuiltOutsideTheTreeFollowsItsClosedForm) {
  Made m = make_device(spring(), {"slave", kMs, nullptr});
  Device& d = *m.dev;
  EXPECT_EQ(d.info().type, "spring_plant");
  EXPECT_EQ(d.info().unit, CommandUnit::Force_N);
  EXPECT_EQ(d.info().position_unit, "m");
  EXPECT_EQ(d.info().command_limit[0], 5.0);
  EXPECT_EQ(d.info().command_timeout_ns, 50 * kMs) << "the driver's own default watchdog";
  d.connect();
  d.start(0);
  const double F = 1.0;
  DeviceState s;
  double worst = 0;
  for (int k = 1; k <= 10000; ++k) {
    d.write((k - 1) * kMs, &F);
    d.read(k * kMs, s);
    ASSERT_TRUE(s.ok);
    worst = std::max(worst, std::abs(s.position[0] - step_response(0.5, 200, 2, F, k * 1e-3)));
  }
  EXPECT_LT(worst, 1e-9) << "RK4 in 0.1 ms steps against the closed form";
  EXPECT_NEAR(s.position[0], F / 200, 1e-9) << "steady state x = F/k";
  // Saturation: 100 N asked, the host clamps at the 5 N limit → x = 5/k.
  const double big = 100;
  for (int k = 10001; k <= 20000; ++k) {
    d.write((k - 1) * kMs, &big);
    d.read(k * kMs, s);
  }
  EXPECT_NEAR(s.position[0], 5.0 / 200, 1e-9);
  // A NaN command reaches the driver as 0 (the host's guarantee): the mass returns to 0.
  const double nan = std::nan("");
  for (int k = 20001; k <= 30000; ++k) {
    d.write((k - 1) * kMs, &nan);
    d.read(k * kMs, s);
  }
  EXPECT_NEAR(s.position[0], 0.0, 1e-9);
}

TEST_F(ThirdParty, TheDriversWatchdogZeroesItsOutputWhenWritesStop) {
  for (const bool keep_writing : {true, false}) {
    Made m = make_device(spring("  command_timeout_s: 0.02\n"), {"slave", kMs, nullptr});
    Device& d = *m.dev;
    EXPECT_EQ(d.info().command_timeout_ns, 20 * kMs) << "set through set_command_timeout";
    d.start(0);
    const double F = 2.0;
    DeviceState s;
    for (int k = 1; k <= 5000; ++k) {
      if (keep_writing || k <= 1000) d.write((k - 1) * kMs, &F);
      d.read(k * kMs, s);
    }
    // Writing on: the step response (positive control). The last write at 0.999 s: from
    // 0.999 + 0.020 s the device takes the force as 0 — by linearity x = step(t) − step(t − t_off).
    const double t = 5.0, t_off = 1.019;
    if (keep_writing)
      EXPECT_NEAR(s.position[0], step_response(0.5, 200, 2, F, t), 1e-9);
    else
      EXPECT_NEAR(s.position[0], step_response(0.5, 200, 2, F, t) - step_response(0.5, 200, 2, F, t - t_off), 1e-9);
  }
}

TEST_F(ThirdParty, ADriverThatCannotOpenStopsWithItsOwnMessage) {
  Made m = make_device(spring("  fail_open: true\n  serial: SIM-0042\n"), {"slave", kMs, nullptr});
  try {
    m.dev->connect();
    ADD_FAILURE() << "connect did not throw";
  } catch (const DeviceOpenError& e) {
    EXPECT_NE(std::string(e.what()).find("open failed: no spring plant with serial SIM-0042 on the bus"),
              std::string::npos)
        << e.what();
  }
  Made ok = make_device(spring("  serial: SIM-0042\n"), {"slave", kMs, nullptr});
  EXPECT_NO_THROW(ok.dev->connect()) << "positive control";
}

TEST_F(ThirdParty, WrongABIsAndForeignLibrariesAreRefused) {
  auto e = expect_config_error([&] { make_device("device:\n  type: plugin\n  plugin: " + lib("spring_plant_abi99") + "\n"); });
  EXPECT_EQ(e.key(), "device.plugin");
  EXPECT_NE(e.problem().find("was built for device ABI version 99; this runtime loads version 1"), std::string::npos)
      << e.what();
  e = expect_config_error([&] { make_device("device:\n  type: plugin\n  plugin: " + lib("not_a_driver") + "\n"); });
  EXPECT_NE(e.problem().find("is not a csc-teleop device plugin: it does not export csc_device_plugin_abi_version"),
            std::string::npos)
      << e.what();
  // A text file is no shared library: dlopen's reason is passed on.
  const std::string junk = *dir_ / "libcsc_device_junk.so";
  std::ofstream(junk) << "not an ELF file\n";
  e = expect_config_error([&] { make_device("device:\n  type: plugin\n  plugin: " + junk + "\n"); });
  EXPECT_NE(e.problem().find("cannot load " + junk), std::string::npos) << e.what();
}

TEST_F(ThirdParty, TheDriversOwnChecksAndTheHostsReadsNameTheLine) {
  // The driver's own rule (no spring and no damper), reported at the key it names.
  auto e = expect_config_error([&] {
    make_device("device:\n  type: plugin\n  plugin: " + lib("spring_plant") +
         "\n  mass_kg: 0.5\n  spring:\n    stiffness_N_m: 0\n");
  });
  EXPECT_EQ(e.key(), "device.spring.stiffness_N_m");
  EXPECT_EQ(e.mark().line, 6);
  EXPECT_NE(e.problem().find("a free mass"), std::string::npos) << e.what();
  // A read the host refuses inside a nested map: type, key and line.
  e = expect_config_error([&] {
    make_device("device:\n  type: plugin\n  plugin: " + lib("spring_plant") +
         "\n  mass_kg: 0.5\n  spring: {stiffness_N_m: soft}\n");
  });
  EXPECT_EQ(e.key(), "device.spring.stiffness_N_m");
  EXPECT_EQ(e.mark().line, 5);
  e = expect_config_error([&] { make_device(spring("  command_unit: volts\n")); });
  EXPECT_EQ(e.key(), "device.command_unit");
  EXPECT_NE(e.problem().find("force_N, torque_Nm"), std::string::npos) << e.what();
  e = expect_config_error([&] { make_device(spring("  serial: " + std::string(100, 'S') + "\n")); });
  EXPECT_NE(e.problem().find("longer than the driver accepts (63 bytes)"), std::string::npos) << e.what();
}

// A whole Ch 6 trial (Omni operator, two Qube-Servos) with every device a plugin, on the
// offline simulator: the recordings equal the builtin run's exactly.
TEST(DevicePlugins, AWholeTrialWithPluginDevicesEqualsTheBuiltinTrial) {
  const PluginPath path;
  auto run = [](const std::vector<std::string>& o, const test::TempDir& dir) {
    auto trial = runtime::load_trial(test::source_path("config/ch6_qube.yaml"), o);
    const auto r = runtime::simulate(*trial, {dir.path(), 5.0, 0});
    EXPECT_TRUE(r.faults.empty());
    return runtime::read_recording(dir / "slave.csv");
  };
  test::TempDir d_builtin("plugin_trial_b"), d_plugin("plugin_trial_p");
  const auto a = run({}, d_builtin);
  const auto b = run({"nodes.operator.device.type=plugin", "nodes.operator.device.plugin=omni_sim",
                      "nodes.master.device.type=plugin", "nodes.master.device.plugin=qube_servo2_sim",
                      "nodes.slave.device.type=plugin", "nodes.slave.device.plugin=qube_servo2_sim"},
                     d_plugin);
  ASSERT_EQ(a.columns, b.columns);
  ASSERT_GT(a.rows(), 4000u);
  ASSERT_EQ(a.rows(), b.rows());
  const int x = a.column("x_s1");
  ASSERT_GE(x, 0);
  double range = 0;
  for (std::size_t c = 0; c < a.data.size(); ++c)
    for (std::size_t i = 0; i < a.rows(); ++i) {
      const double u = a.data[c][i], v = b.data[c][i];
      ASSERT_TRUE(u == v || (std::isnan(u) && std::isnan(v))) << a.columns[c] << " row " << i << ": " << u << " vs " << v;
    }
  for (double v : a.data[static_cast<std::size_t>(x)]) range = std::max(range, std::abs(v));
  EXPECT_GT(range, 0.01) << "the slave moved";
}

// A node finds the in-tree plugins next to its executable (no environment), and a driver that
// cannot open stops the node before the trial with exit code 7 and the driver's message.
TEST_F(ThirdParty, ANodeLoadsPluginsByNameAndStopsWithExit7WhenADriverCannotOpen) {
  ::unsetenv("CSC_DEVICE_PLUGIN_PATH");
  test::Leftovers guard;
  test::TempDir dir("plugin_node");
  const auto sim = test::run({test::binary_path("nodes/csc-sim"), test::source_path("config/ch6_qube.yaml"), "--duration",
                              "0.5", "--output", dir / "sim", "--set", "nodes.slave.device.type=plugin", "--set",
                              "nodes.slave.device.plugin=qube_servo2_sim"},
                             60s, dir / "sim.out");
  EXPECT_EQ(sim.exit_code, 0) << sim.output;
  const test::Isolation iso(31);
  const auto r = test::run(
      test::cat({test::binary_path("nodes/csc-slave"), test::source_path("config/ch6_delay.yaml"), "--output", dir / "run"},
                test::cat(iso.sets(), {"--set", "nodes.slave.device={type: plugin, plugin: " + lib("spring_plant") +
                                                    ", command_unit: torque_Nm, mass_kg: 1, spring: {stiffness_N_m: 5}, "
                                                    "fail_open: true, serial: RIG-7}"})),
      30s, dir / "slave.out");
  std::printf("%s", r.output.c_str());
  EXPECT_EQ(r.exit_code, 7) << "kExitDevice";
  EXPECT_NE(r.output.find("no spring plant with serial RIG-7 on the bus"), std::string::npos) << r.output;
  guard.expect_none();
}
