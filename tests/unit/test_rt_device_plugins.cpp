// Device driver plugins (csc_teleop/device_plugin.h): the simulated Omni and Qube built as
// plugins move exactly as the builtin types (another build of the same classes, reached
// through dlopen and the C ABI); a third-party driver written in C and built outside the tree
// follows its closed form (built for ABI version 1 too); every way of loading one wrongly is
// refused with the file, line and key; the vendor drivers (OpenHaptics, Quanser HIL) run
// against fake vendor libraries that record their calls, their servo loops pacing a node.
// Serial (test_rt_): it builds the third-party project, runs vendor threads and spawns nodes.
#include <gtest/gtest.h>
#include <yaml-cpp/yaml.h>

#include <algorithm>
#include <cmath>
#include <cstdlib>
#include <fstream>
#include <functional>
#include <map>
#include <optional>
#include <set>
#include <sstream>
#include <string>
#include <vector>

#include "config/section.hpp"
#include "config/value.hpp"
#include "device/plugin_device.hpp"
#include "device/registry.hpp"
#include "runtime/clock.hpp"
#include "runtime/offline_sim.hpp"
#include "runtime/recording.hpp"
#include "runtime/trial.hpp"
#include "support/dds_trial.hpp"
#include "support/device_yaml.hpp"
#include "support/process.hpp"
#include "support/reference.hpp"
#include "support/time_scale.hpp"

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

// Prepends `dirs` to $CSC_DEVICE_PLUGIN_PATH while it lives: a library that a trial file names
// by path loads only from a driver directory (device/library_trust.hpp), and these tests' own
// libraries (the third-party build, the fake vendor libraries) are built elsewhere.
class TrustedDirs {
 public:
  explicit TrustedDirs(const std::string& dirs) {
    const char* old = std::getenv("CSC_DEVICE_PLUGIN_PATH");
    had_ = old != nullptr;
    if (had_) old_ = old;
    ::setenv("CSC_DEVICE_PLUGIN_PATH", (dirs + (had_ ? ":" + old_ : std::string())).c_str(), 1);
  }
  ~TrustedDirs() {
    if (had_) ::setenv("CSC_DEVICE_PLUGIN_PATH", old_.c_str(), 1);
    else ::unsetenv("CSC_DEVICE_PLUGIN_PATH");
  }
  TrustedDirs(const TrustedDirs&) = delete;
  TrustedDirs& operator=(const TrustedDirs&) = delete;

 private:
  bool had_ = false;
  std::string old_;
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
  void SetUp() override {
    ASSERT_TRUE(built_) << "the third-party plugin project did not build (output above)";
    trusted_.emplace(lib_dir_);
  }
  void TearDown() override { trusted_.reset(); }
  static void TearDownTestSuite() {
    delete dir_;
    dir_ = nullptr;
  }
  static std::string lib(const std::string& name) { return lib_dir_ + "/libcsc_device_" + name + ".so"; }
  static std::string spring(const std::string& extra = "", const std::string& library = "spring_plant") {
    return "device:\n  type: plugin\n  plugin: " + lib(library) +
           "\n  mass_kg: 0.5\n  spring: {stiffness_N_m: 200, damping_N_s_m: 2}\n" + extra;
  }
  static test::TempDir* dir_;
  static std::string lib_dir_;
  static bool built_;
  std::optional<TrustedDirs> trusted_;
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

// A driver built against version 1 of the header (a table without wait_servo_tick, its
// shorter struct_size) still loads under version 2 and moves exactly as the version-2 build of
// the same source; neither has a servo clock.
TEST_F(ThirdParty, AVersion1DriverStillLoadsAndRunsAsItsVersion2Build) {
  Made v1 = make_device(spring("", "spring_plant_abi1"), {"slave", kMs, nullptr});
  Made v2 = make_device(spring(), {"slave", kMs, nullptr});
  EXPECT_EQ(v1.dev->servo_period_ns(), 0);
  EXPECT_EQ(v2.dev->servo_period_ns(), 0);
  ServoTick tick;
  EXPECT_EQ(v1.dev->wait_servo_tick(0, tick), TickWait::Fault) << "no servo clock to wait for";
  v1.dev->start(0);
  v2.dev->start(0);
  DeviceState a, b;
  for (int k = 1; k <= 2000; ++k) {
    const double F = std::sin(k * 1e-3 * 7.0);
    v1.dev->write((k - 1) * kMs, &F);
    v2.dev->write((k - 1) * kMs, &F);
    v1.dev->read(k * kMs, a);
    v2.dev->read(k * kMs, b);
    ASSERT_TRUE(a.ok);
    ASSERT_EQ(a.position[0], b.position[0]) << "step " << k;
  }
  EXPECT_GT(std::abs(a.position[0]), 1e-4) << "positive control: the plant moved";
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
  test::expect_open_error(*m.dev, "fail_open", {"open failed: no spring plant with serial SIM-0042 on the bus"});
  Made ok = make_device(spring("  serial: SIM-0042\n"), {"slave", kMs, nullptr});
  EXPECT_NO_THROW(ok.dev->connect()) << "positive control";
}

TEST_F(ThirdParty, WrongABIsAndForeignLibrariesAreRefused) {
  auto e = expect_config_error([&] { make_device("device:\n  type: plugin\n  plugin: " + lib("spring_plant_abi99") + "\n"); });
  EXPECT_EQ(e.key(), "device.plugin");
  EXPECT_NE(e.problem().find("was built for device ABI version 99; this runtime loads versions 1 to 2"), std::string::npos)
      << e.what();
  e = expect_config_error([&] { make_device("device:\n  type: plugin\n  plugin: " + lib("not_a_driver") + "\n"); });
  EXPECT_NE(e.problem().find("is not a csc-teleop device plugin: it does not export csc_device_plugin_abi_version"),
            std::string::npos)
      << e.what();
  // A text file is no shared library: dlopen's reason is passed on.
  const std::string junk = lib_dir_ + "/libcsc_device_junk.so";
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

// A trial file names code: a driver given by path loads only from a driver directory, once
// symbolic links and '..' are resolved. The opt-in for another directory is the user's
// environment ($CSC_DEVICE_PLUGIN_PATH), in-process and for the tools alike.
TEST_F(ThirdParty, ADriverPathOutsideTheDriverDirectoriesIsRefusedUnlessTheUsersEnvironmentTrustsIt) {
  trusted_.reset();
  const TrustedDirs only_in_tree(kPluginDir);
  auto e = expect_config_error([&] { make_device(spring()); });
  EXPECT_EQ(e.key(), "device.plugin");
  EXPECT_EQ(e.mark().line, 3);
  EXPECT_NE(e.problem().find("'" + lib("spring_plant") + "' is outside the driver directories (" + kPluginDir),
            std::string::npos)
      << e.what();
  EXPECT_NE(e.problem().find("add it to $CSC_DEVICE_PLUGIN_PATH"), std::string::npos) << e.what();
  // A symbolic link in a driver directory to the library elsewhere, and a '..' out of one.
  test::TempDir links("plugin_links");
  std::filesystem::create_symlink(lib("spring_plant"), links / "libcsc_device_linked.so");
  {
    const TrustedDirs with_links(links.path());
    e = expect_config_error([&] { make_device("device:\n  type: plugin\n  plugin: " + links / "libcsc_device_linked.so" + "\n"); });
    EXPECT_NE(e.problem().find("is outside the driver directories"), std::string::npos) << e.what();
    e = expect_config_error([&] {
      make_device("device:\n  type: plugin\n  plugin: " + links.path() + "/../" +
                  std::filesystem::relative(lib("spring_plant"), std::filesystem::path(links.path()).parent_path()).string() + "\n");
    });
    EXPECT_NE(e.problem().find("is outside the driver directories"), std::string::npos) << e.what();
  }
  {
    const TrustedDirs trusted(lib_dir_);
    EXPECT_NO_THROW(make_device(spring())) << "positive control: the user trusts its directory";
  }
  // The tools: refused (exit 2, before anything runs) without the environment, run with it.
  test::TempDir dir("plugin_policy");
  const std::vector<std::string> sim = {test::binary_path("nodes/csc-sim"), test::source_path("config/ch6_delay.yaml"),
                                        "--duration", "0.2", "--no-plot", "--output", dir / "sim", "--set",
                                        "nodes.slave.device={type: plugin, plugin: " + lib("spring_plant") +
                                            ", command_unit: torque_Nm, mass_kg: 1, spring: {stiffness_N_m: 5}}"};
  const auto refused = test::run(sim, 60s, dir / "refused.out");
  EXPECT_EQ(refused.exit_code, 2) << refused.output;
  EXPECT_NE(refused.output.find("key 'nodes.slave.device.plugin'"), std::string::npos) << refused.output;
  EXPECT_NE(refused.output.find("is outside the driver directories"), std::string::npos) << refused.output;
  EXPECT_FALSE(std::filesystem::exists(dir / "sim")) << "nothing ran";
  const TrustedDirs trusted(lib_dir_);
  const auto ran = test::run(sim, 60s, dir / "ran.out");
  EXPECT_EQ(ran.exit_code, 0) << ran.output;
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
  const TrustedDirs trusted(lib_dir_);  // the spring plant by path, from its build directory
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

// ---------------------------------------------------------------------------------------
// Vendor drivers against fake vendor libraries (tests/fake_vendor): libHD.so for the
// geomagic_touch driver, libhil.so for quanser_qube_servo2. Each fake records the calls it
// receives in $CSC_FAKE_VENDOR_LOG.

namespace {

const std::string kFakeVendorDir = test::binary_path("tests/fake_vendor");

// The environment of one fake-vendor run: the log file and the fake's fault switches, unset
// again afterwards (a test process may run several devices).
class FakeVendor {
 public:
  explicit FakeVendor(const std::string& name) : dir_(name), log_(dir_ / "vendor.log"), trusted_(kFakeVendorDir) {
    ::setenv("CSC_FAKE_VENDOR_LOG", log_.c_str(), 1);
  }
  ~FakeVendor() {
    for (const char* v : {"CSC_FAKE_VENDOR_LOG", "CSC_FAKE_HD_FAIL", "CSC_FAKE_HD_STALL_AFTER", "CSC_FAKE_HD_BUTTONS",
                          "CSC_FAKE_HIL_FAIL"})
      ::unsetenv(v);
  }
  const std::string& log() const { return log_; }
  const test::TempDir& dir() const { return dir_; }
  // The recorded calls, without the per-frame / per-write lines starting with `skip`.
  std::vector<std::string> calls(const std::vector<std::string>& skip = {"frame ", "hil_write_analog "}) const {
    std::vector<std::string> out;
    std::ifstream in(log_);
    for (std::string l; std::getline(in, l);) {
      bool drop = false;
      for (const auto& p : skip) drop = drop || l.rfind(p, 0) == 0;
      if (!drop) out.push_back(l);
    }
    return out;
  }
  // The lines starting with `prefix`, split at spaces after it.
  std::vector<std::vector<std::string>> lines(const std::string& prefix) const {
    std::vector<std::vector<std::string>> out;
    std::ifstream in(log_);
    for (std::string l; std::getline(in, l);) {
      if (l.rfind(prefix, 0) != 0) continue;
      std::istringstream ss(l.substr(prefix.size()));
      std::vector<std::string> w;
      for (std::string x; ss >> x;) w.push_back(x);
      out.push_back(w);
    }
    return out;
  }

 private:
  test::TempDir dir_;
  std::string log_;
  TrustedDirs trusted_;  // the fake libraries are given by path (`library:`)
};

std::string touch_yaml(const std::string& extra = "") {
  return "device:\n  type: plugin\n  plugin: geomagic_touch\n  library: " + kFakeVendorDir + "/libHD.so\n" + extra;
}
std::string qube_yaml(const std::string& extra = "") {
  return "device:\n  type: plugin\n  plugin: quanser_qube_servo2\n  library: " + kFakeVendorDir + "/libhil.so\n" + extra;
}

// The fake stylus: x = 20 mm · sin(2π · 0.5 Hz · k / 1 kHz) at frame k (fake_hd.c).
double fake_stylus_mm(std::uint64_t k) { return 20.0 * std::sin(2 * M_PI * 0.5 * (static_cast<double>(k) / 1000.0)); }

bool has_call(const std::vector<std::string>& calls, const std::string& c) {
  return std::find(calls.begin(), calls.end(), c) != calls.end();
}

}  // namespace

// The Touch on OpenHaptics: the documented start-up order, the scheduler callback as the servo
// clock (its ticks 1 ms apart, the state of frame k the fake stylus at k), the commanded force
// written on the configured axis in the next frames (saturated), zero force once the node stops
// commanding for the watchdog's time, and the shutdown order with a last zero-force frame.
TEST(VendorDrivers, TheTouchRunsOnOpenHapticsSchedulerInTheDocumentedOrder) {
  const PluginPath path;
  FakeVendor fake("touch_order");
  Made m = make_device(touch_yaml("  axis: y\n  invert: true\n  offset_m: 0.15\n  command_timeout_s: 0.02\n"),
                       {"operator", kMs, nullptr});
  Device& d = *m.dev;
  EXPECT_EQ(d.info().type, "geomagic_touch");
  EXPECT_EQ(d.info().unit, CommandUnit::Force_N);
  EXPECT_EQ(d.info().position_unit, "m");
  EXPECT_TRUE(d.info().has_button);
  EXPECT_EQ(d.info().command_limit[0], 3.3);
  EXPECT_EQ(d.info().command_timeout_ns, 20 * kMs);
  EXPECT_EQ(d.servo_period_ns(), kMs) << "the scheduler runs at the node's rate";
  EXPECT_TRUE(fake.calls().empty()) << "creating the device (checking a trial file) touches no vendor library";
  d.connect();
  d.start(runtime::monotonic_ns());
  EXPECT_EQ(fake.calls(), (std::vector<std::string>{"hdInitDevice default", "hdMakeCurrentDevice 1", "hdGetDoublev 0x2603",
                                                    "hdEnable 0x4000", "hdSetSchedulerRate 1000",
                                                    "hdScheduleAsynchronous 65535", "hdStartScheduler"}));
  // 300 servo ticks: indices consecutive (the loop keeps up), 1 ms apart on average.
  ServoTick first{}, tick{};
  DeviceState s;
  double worst_mm = 0;
  for (int i = 0; i < 300; ++i) {
    ASSERT_EQ(d.wait_servo_tick(runtime::monotonic_ns() + 500 * kMs, tick), TickWait::Tick) << "tick " << i;
    if (i == 0) first = tick;
    d.read(tick.t_ns, s);
    ASSERT_TRUE(s.ok);
    EXPECT_TRUE(s.button) << "button 1 held: the deadman";
    EXPECT_FALSE(s.clutch);
    // The joint is −y (invert) + 0.15 m; the fake's y stays 0 while x moves — axis y reads 0.
    worst_mm = std::max(worst_mm, std::abs(s.position[0] - 0.15) * 1e3);
    const double F = 1.25;
    d.write(tick.t_ns, &F);
  }
  EXPECT_LT(worst_mm, 1e-9) << "axis y of the fake stylus is still";
  // Indices count the vendor's callbacks: consecutive unless this VM stalled the test thread
  // for a period (a missed tick shows as a jump, never as a repeat).
  const std::uint64_t span = tick.index - first.index;
  EXPECT_GE(span, 299u);
  EXPECT_LE(span, 300u + static_cast<std::uint64_t>(30 * test::time_scale()))
      << "ticks missed only to VM stalls of the test thread (seen: 20 ms; longer when instrumented)";
  const double mean_period_ms = static_cast<double>(tick.t_ns - first.t_ns) / static_cast<double>(span) / 1e6;
  std::printf("touch servo clock: 300 ticks over %llu callbacks, mean period %.4f ms\n",
              static_cast<unsigned long long>(span), mean_period_ms);
  EXPECT_NEAR(mean_period_ms, 1.0, 0.05);
  // The force reached the device on y, negated (invert): frames after the first write hold −1.25 N.
  std::size_t pushed = 0;
  for (const auto& w : fake.lines("frame ")) {
    ASSERT_EQ(w.size(), 4u);
    if (std::stod(w[2]) == -1.25) {
      ++pushed;
      EXPECT_EQ(std::stod(w[1]), 0.0);
      EXPECT_EQ(std::stod(w[3]), 0.0);
    }
  }
  EXPECT_GE(pushed, 290u) << "the commanded force in (nearly) every frame";
  // Saturation at 3.3 N (the host clamps, the driver again).
  const double big = 50;
  d.write(runtime::monotonic_ns(), &big);
  for (int i = 0; i < 3; ++i) d.wait_servo_tick(runtime::monotonic_ns() + 500 * kMs, tick);
  EXPECT_EQ(std::stod(fake.lines("frame ").back()[2]), -3.3);
  // The watchdog: no write for 20 ms → zero force in the following frames.
  const std::int64_t silent_from = runtime::monotonic_ns();
  while (runtime::monotonic_ns() - silent_from < 40 * kMs) d.wait_servo_tick(runtime::monotonic_ns() + 500 * kMs, tick);
  EXPECT_EQ(std::stod(fake.lines("frame ").back()[2]), 0.0) << "the driver's watchdog zeroed the force";
  d.read(tick.t_ns, s);
  EXPECT_TRUE(s.ok) << "an expired watchdog is no device fault";
  // Shutdown: zero force, then the scheduler stops, the callback goes, the device is disabled.
  const std::size_t before = fake.calls().size();
  m.dev.reset();
  const auto calls = fake.calls();
  ASSERT_EQ(calls.size(), before + 3);
  EXPECT_EQ(std::vector<std::string>(calls.end() - 3, calls.end()),
            (std::vector<std::string>{"hdStopScheduler", "hdUnschedule 7", "hdDisableDevice 1"}));
  EXPECT_EQ(std::stod(fake.lines("frame ").back()[2]), 0.0);
}

// Axis x follows the fake stylus exactly: frame k's state is 20 mm · sin(2π 0.5 k / 1000).
TEST(VendorDrivers, TheTouchReadsTheStylusOfTheTickItReturns) {
  const PluginPath path;
  FakeVendor fake("touch_stylus");
  ::setenv("CSC_FAKE_HD_BUTTONS", "2", 1);  // only button 2: the clutch, no deadman
  Made m = make_device(touch_yaml("  offset_m: 0.15\n"), {"operator", kMs, nullptr});
  m.dev->connect();
  m.dev->start(runtime::monotonic_ns());
  ServoTick tick;
  DeviceState s;
  double worst = 0, lo = 1e9, hi = -1e9;
  for (int i = 0; i < 600; ++i) {
    ASSERT_EQ(m.dev->wait_servo_tick(runtime::monotonic_ns() + 500 * kMs, tick), TickWait::Tick);
    m.dev->read(tick.t_ns, s);
    // The read right after the tick sees that tick's frame unless the next one came meanwhile.
    const double a = 0.15 + fake_stylus_mm(tick.index) * 1e-3, b = 0.15 + fake_stylus_mm(tick.index + 1) * 1e-3;
    worst = std::max(worst, std::min(std::abs(s.position[0] - a), std::abs(s.position[0] - b)));
    lo = std::min(lo, s.position[0]);
    hi = std::max(hi, s.position[0]);
    EXPECT_FALSE(s.button);
    EXPECT_TRUE(s.clutch);
  }
  EXPECT_LT(worst, 1e-12);
  EXPECT_GT(hi - lo, 0.01) << "positive control: the stylus moved over 0.6 s";
}

// Without the vendor library, with a device that fails to initialise, with a force limit the
// device cannot give, with a servo loop that stops: each a clear message, never a crash.
TEST(VendorDrivers, TheTouchsFailuresAreClear) {
  const PluginPath path;
  {
    FakeVendor fake("touch_absent");
    // The default library name: no OpenHaptics on this machine (and not on the linker's path).
    Made m = make_device("device:\n  type: plugin\n  plugin: geomagic_touch\n", {"operator", kMs, nullptr});
    test::expect_open_error(*m.dev, "without libHD.so",
                            {"cannot load the OpenHaptics HD library 'libHD.so'", "install OpenHaptics"});
    // A library that is no HD library: the missing function is named.
    Made w = make_device(touch_yaml().replace(touch_yaml().find("libHD.so"), 8, "libhil.so"), {"operator", kMs, nullptr});
    test::expect_open_error(*w.dev, "libhil.so as HD", {"has no function hdInitDevice"});
  }
  {
    FakeVendor fake("touch_init");
    ::setenv("CSC_FAKE_HD_FAIL", "init", 1);
    Made m = make_device(touch_yaml(), {"operator", kMs, nullptr});
    test::expect_open_error(*m.dev, "a failing hdInitDevice",
                            {"hdInitDevice(default device) failed: fake HD: communication with the device failed (HD "
                             "error 0x0201, internal 42)"});
    EXPECT_EQ(fake.calls(), std::vector<std::string>{"hdInitDevice default"}) << "nothing after the failed init";
  }
  {
    FakeVendor fake("touch_limit");
    Made m = make_device(touch_yaml("  force_limit_N: 5\n"), {"operator", kMs, nullptr});
    test::expect_open_error(*m.dev, "a force limit above the device's",
                            {"force_limit_N 5.000000 N exceeds the device's nominal maximum force 3.300000 N"});
  }
  {
    FakeVendor fake("touch_stall");
    ::setenv("CSC_FAKE_HD_STALL_AFTER", "50", 1);
    Made m = make_device(touch_yaml(), {"operator", kMs, nullptr});
    m.dev->connect();
    m.dev->start(runtime::monotonic_ns());
    ServoTick tick;
    int ticks = 0;
    TickWait r = TickWait::Tick;
    // A wide timeout: a VM stall of the fake's scheduler thread must not pass for the stall.
    while (ticks < 200 && (r = m.dev->wait_servo_tick(runtime::monotonic_ns() + 200 * kMs, tick)) == TickWait::Tick) ++ticks;
    EXPECT_EQ(r, TickWait::Timeout);
    EXPECT_EQ(ticks, 50) << "every tick until the servo loop stalled";
  }
  // A period the HD scheduler cannot run at (whole Hz only): refused with the key's line.
  const TrustedDirs trusted(kFakeVendorDir);
  auto e = expect_config_error([&] { make_device(touch_yaml(), {"operator", 3'000'000 / 7, nullptr}); });
  EXPECT_NE(e.problem().find("no whole number of scheduler ticks per second"), std::string::npos) << e.what();
}

// The vendor library is code too: named by path, it loads only from a driver directory
// (refused at load, naming the key), unless the user's environment trusts its directory.
TEST(VendorDrivers, AVendorLibraryPathOutsideTheDriverDirectoriesIsRefusedAtLoad) {
  const PluginPath path;
  for (const auto& [yaml_text, role_name] : {std::pair{touch_yaml(), "operator"}, std::pair{qube_yaml(), "slave"}}) {
    // Plain variables: clang 14 cannot capture structured bindings in a lambda (C++20 P1091).
    const auto& yaml = yaml_text;
    const char* role = role_name;
    SCOPED_TRACE(role);
    auto e = expect_config_error([&] { make_device(yaml, {role, kMs, nullptr}); });
    EXPECT_EQ(e.key(), "device.library");
    EXPECT_EQ(e.mark().line, 4);
    EXPECT_NE(e.problem().find("is outside the driver directories"), std::string::npos) << e.what();
    const TrustedDirs trusted(kFakeVendorDir);
    EXPECT_NO_THROW(make_device(yaml, {role, kMs, nullptr})) << "positive control";
  }
}

// The Qube-Servo 2 on the HIL API: open zeroes the encoder and the motor, arms the board's
// watchdog (0 V, amplifier off on expiry), start enables the amplifier; counts → rad by 2048
// per revolution, the tachometer → rad/s; the board's watchdog expiring is a device fault;
// close leaves 0 V, the amplifier off, the watchdog stopped and the card closed, in order.
TEST(VendorDrivers, TheQubeRunsOnTheHilApiWithTheBoardsWatchdog) {
  const PluginPath path;
  FakeVendor fake("qube_hil");
  Made m = make_device(qube_yaml("  voltage_limit_V: 5\n  command_timeout_s: 0.05\n"), {"slave", kMs, nullptr});
  Device& d = *m.dev;
  EXPECT_EQ(d.info().unit, CommandUnit::Voltage_V);
  EXPECT_EQ(d.info().command_limit[0], 5.0);
  EXPECT_EQ(d.servo_period_ns(), 0) << "no HIL task asked for: the node's timer paces it";
  EXPECT_TRUE(fake.calls().empty());
  d.connect();
  d.start(runtime::monotonic_ns());
  EXPECT_EQ(fake.calls(), (std::vector<std::string>{
                              "hil_open qube_servo2_usb 0", "hil_set_encoder_counts 0 0",
                              "hil_watchdog_set_analog_expiration_state 0 0",
                              "hil_watchdog_set_digital_expiration_state 0 0", "hil_watchdog_start 0.05",
                              "hil_write_digital 0 1"}));
  // 2 V for 0.3 s (a write every ms): the fake motor turns at 200 counts/s.
  const double V = 2.0;
  const std::int64_t from = runtime::monotonic_ns();
  DeviceState s;
  while (runtime::monotonic_ns() - from < 300 * kMs) {
    d.write(runtime::monotonic_ns(), &V);
    runtime::sleep_until_ns(runtime::monotonic_ns() + kMs);
  }
  d.read(runtime::monotonic_ns(), s);
  ASSERT_TRUE(s.ok);
  const double rad_per_count = 2 * M_PI / 2048;
  EXPECT_DOUBLE_EQ(s.velocity[0], 200 * rad_per_count) << "the tachometer, counts/s → rad/s";
  const double elapsed_s = static_cast<double>(runtime::monotonic_ns() - from) * 1e-9;
  EXPECT_NEAR(s.position[0], 200 * elapsed_s * rad_per_count, 3 * rad_per_count) << "the encoder, counts → rad";
  // Saturation at 5 V; every analog write the fake saw is within it.
  const double big = 12;
  d.write(runtime::monotonic_ns(), &big);
  double vmax = 0;
  for (const auto& w : fake.lines("hil_write_analog ")) vmax = std::max(vmax, std::abs(std::stod(w[1])));
  EXPECT_EQ(vmax, 5.0);
  // The node stops writing: the board's watchdog expires (0 V, amplifier off), the next write's
  // reload finds it expired and the driver reports a fault.
  runtime::sleep_until_ns(runtime::monotonic_ns() + 80 * kMs);
  d.write(runtime::monotonic_ns(), &V);
  d.read(runtime::monotonic_ns(), s);
  EXPECT_FALSE(s.ok) << "the board's watchdog expired";
  EXPECT_TRUE(has_call(fake.calls(), "watchdog_expired"));
  const std::size_t before = fake.calls().size();
  m.dev.reset();
  const auto calls = fake.calls({"frame "});
  EXPECT_EQ(std::vector<std::string>(calls.end() - 5, calls.end()),
            (std::vector<std::string>{"hil_write_analog 0 0", "hil_write_digital 0 0", "hil_watchdog_stop",
                                      "hil_watchdog_clear", "hil_close"}));
  EXPECT_GT(fake.calls().size(), before);
}

// clock_task: a HIL reader task on the board's clock paces the node — each wait_servo_tick is
// one task sample 1 ms after the last; the task is started at the node's rate and stopped and
// deleted at close. Without the library or the board: clear errors.
TEST(VendorDrivers, TheQubesHilTaskIsItsServoClockAndItsFailuresAreClear) {
  const PluginPath path;
  {
    FakeVendor fake("qube_task");
    Made m = make_device(qube_yaml("  clock_task: true\n"), {"slave", kMs, nullptr});
    EXPECT_EQ(m.dev->servo_period_ns(), kMs);
    m.dev->connect();
    m.dev->start(runtime::monotonic_ns());
    const auto calls = fake.calls();
    EXPECT_TRUE(has_call(calls, "hil_task_create_reader encoder 0 other 14000"));
    EXPECT_TRUE(has_call(calls, "hil_task_set_buffer_overflow_mode 1"));
    EXPECT_TRUE(has_call(calls, "hil_task_start 0 1000 -1"));
    ServoTick first{}, tick{};
    for (int i = 0; i < 200; ++i) {
      ASSERT_EQ(m.dev->wait_servo_tick(0, tick), TickWait::Tick);
      if (i == 0) first = tick;
      const double V = 1.0;
      m.dev->write(tick.t_ns, &V);
    }
    EXPECT_EQ(tick.index - first.index, 199u);
    const double mean_ms = static_cast<double>(tick.t_ns - first.t_ns) / 199.0 / 1e6;
    std::printf("qube HIL task clock: 200 samples, mean period %.4f ms\n", mean_ms);
    EXPECT_NEAR(mean_ms, 1.0, 0.05);
    DeviceState s;
    m.dev->read(0, s);
    EXPECT_TRUE(s.ok);
    EXPECT_DOUBLE_EQ(s.velocity[0], 100 * 2 * M_PI / 2048) << "the task's tachometer sample";
    m.dev.reset();
    const auto end = fake.calls();
    EXPECT_TRUE(has_call(end, "hil_task_stop"));
    EXPECT_TRUE(has_call(end, "hil_task_delete"));
    EXPECT_EQ(end.back(), "hil_close");
  }
  {
    FakeVendor fake("qube_absent");
    Made m = make_device("device:\n  type: plugin\n  plugin: quanser_qube_servo2\n", {"slave", kMs, nullptr});
    test::expect_open_error(*m.dev, "without libhil.so", {"cannot load the Quanser HIL library 'libhil.so'"});
  }
  {
    FakeVendor fake("qube_open");
    ::setenv("CSC_FAKE_HIL_FAIL", "open", 1);
    Made m = make_device(qube_yaml("  card_identifier: \"3\"\n"), {"slave", kMs, nullptr});
    test::expect_open_error(
        *m.dev, "a failing hil_open",
        {"hil_open(qube_servo2_usb, 3) failed: fake HIL: no board of that type and identifier (HIL error -1234)"});
  }
}

// A whole Ch 6 Qube trial over DDS with the operator's device the Touch on (fake) OpenHaptics,
// found by its default name libHD.so through LD_LIBRARY_PATH, and `loop_clock: device`: the
// scheduler callback paces the operator node. Its loop runs at the vendor's 1 kHz, the stylus
// positions reach the recording, the forces the node commanded reach the vendor's frames, and
// the device is shut down in order. Then the vendor's servo loop dies mid-run: the node stops
// safely (exit 5) saying so, and still shuts the device down.
TEST(VendorDrivers, TheTouchsSchedulerPacesAnOperatorNodeInADdsTrial) {
  ::unsetenv("CSC_DEVICE_PLUGIN_PATH");
  ::setenv("LD_LIBRARY_PATH", kFakeVendorDir.c_str(), 1);  // the nodes' dynamic linker finds the fake libHD.so
  test::Leftovers guard;
  const test::Isolation iso(37);
  auto run = [&](FakeVendor& fake, const std::string& out) {
    const auto sets = test::cat(
        iso.sets(), {"--set", "trial.duration_s=3", "--set",
                     "nodes.operator.device={type: plugin, plugin: geomagic_touch, offset_m: 0.15}", "--set",
                     "nodes.operator.loop_clock=device", "--set", "runtime.ready_timeout_s=30"});
    std::map<std::string, int> codes;
    std::map<std::string, pid_t> pids;
    for (const std::string role : {"operator", "master", "slave"})
      pids[role] = test::spawn_tagged(
          test::cat({test::binary_path("nodes/csc-" + role), test::source_path("config/ch6_qube.yaml"), "--output",
                     fake.dir() / out},
                    sets),
          fake.dir() / (out + "." + role + ".out"));
    for (auto& [role, pid] : pids) codes[role] = test::wait_or_kill(pid, 60s);
    return codes;
  };
  {
    FakeVendor fake("touch_node");
    const auto codes = run(fake, "run");
    const std::string olog = test::text_of(fake.dir() / "run.operator.out");
    std::printf("--- operator ---\n%s", olog.c_str());
    ASSERT_EQ(codes.at("operator"), 0) << olog;
    EXPECT_EQ(codes.at("master"), 0);
    EXPECT_EQ(codes.at("slave"), 0);
    const YAML::Node os = YAML::LoadFile(fake.dir() / "run/operator.summary.yaml");
    EXPECT_EQ(os["loop"]["clock"].as<std::string>(), "device");
    const auto ticks = os["loop"]["ticks"].as<long>();
    const double rate = os["loop"]["rate_hz"].as<double>();
    std::printf("servo-paced operator: %ld ticks, %.3f Hz, wake latency p50 %.1f us p99 %.1f us, missed %ld\n", ticks,
                rate, os["loop"]["period_error_us"]["p50"].as<double>(), os["loop"]["period_error_us"]["p99"].as<double>(),
                os["loop"]["missed_deadlines"].as<long>());
    EXPECT_GT(ticks, 2900);
    // 3 s at 1 kHz: 3001 deadlines with the timer; a device tick may come up to half a period
    // before t0 and count as the first.
    EXPECT_LE(ticks, 3002);
    EXPECT_NEAR(rate, 1000.0, 20.0);
    // The stylus reached the recording: within offset ± 20 mm, and it moved over most of that.
    const auto rec = runtime::read_recording(fake.dir() / "run/operator.csv");
    const int x = rec.column("x_op"), render = rec.column("F_render");
    ASSERT_GE(x, 0);
    ASSERT_GE(render, 0);
    double lo = 1e9, hi = -1e9;
    for (double v : rec.data[static_cast<std::size_t>(x)]) {
      ASSERT_LE(std::abs(v - 0.15), 0.020 + 1e-12);
      lo = std::min(lo, v);
      hi = std::max(hi, v);
    }
    EXPECT_GT(hi - lo, 0.035) << "the stylus' ±20 mm over 3 s";
    // Every force the node commanded (clamped at 3.3 N) was written in an HD frame, on x (the
    // recording holds 9 significant digits, the vendor log 17).
    std::set<double> written;
    for (const auto& w : fake.lines("frame ")) written.insert(std::stod(w[1]));
    auto was_written = [&](double c) {
      const double tol = 1e-8 * std::max(1e-3, std::abs(c));
      const auto it = written.lower_bound(c - tol);
      return it != written.end() && *it <= c + tol;
    };
    std::size_t found = 0, nonzero = 0;
    const auto& F = rec.data[static_cast<std::size_t>(render)];
    for (double f : F) {
      const double c = std::clamp(f, -3.3, 3.3);
      if (c != 0) ++nonzero;
      if (was_written(c)) ++found;
    }
    std::printf("operator commands found in the vendor's frames: %zu of %zu (%zu nonzero)\n", found, F.size(), nonzero);
    EXPECT_GT(nonzero, F.size() / 2) << "positive control: the master reflected a force";
    EXPECT_GE(found, F.size() - 2) << "the last command may end with the trial";
    const auto calls = fake.calls();
    ASSERT_GE(calls.size(), 10u);
    EXPECT_EQ(std::vector<std::string>(calls.begin(), calls.begin() + 7),
              (std::vector<std::string>{"hdInitDevice default", "hdMakeCurrentDevice 1", "hdGetDoublev 0x2603",
                                        "hdEnable 0x4000", "hdSetSchedulerRate 1000", "hdScheduleAsynchronous 65535",
                                        "hdStartScheduler"}));
    EXPECT_EQ(std::vector<std::string>(calls.end() - 3, calls.end()),
              (std::vector<std::string>{"hdStopScheduler", "hdUnschedule 7", "hdDisableDevice 1"}));
    EXPECT_EQ(std::stod(fake.lines("frame ").back()[1]), 0.0) << "the last frame wrote zero force";
  }
  {
    FakeVendor fake("touch_node_stall");
    ::setenv("CSC_FAKE_HD_STALL_AFTER", "1500", 1);  // inherited by the operator node
    const auto codes = run(fake, "stall");
    const std::string olog = test::text_of(fake.dir() / "stall.operator.out");
    std::printf("--- operator (servo loop stalls) ---\n%s", olog.c_str());
    EXPECT_EQ(codes.at("operator"), 5) << "kExitSafeStop";
    EXPECT_NE(olog.find("device servo clock: no tick for 0.050 s (servo_timeout_s)"), std::string::npos) << olog;
    const auto calls = fake.calls();
    ASSERT_GE(calls.size(), 3u);
    EXPECT_EQ(std::vector<std::string>(calls.end() - 3, calls.end()),
              (std::vector<std::string>{"hdStopScheduler", "hdUnschedule 7", "hdDisableDevice 1"}));
  }
  ::unsetenv("LD_LIBRARY_PATH");
  guard.expect_none();
}

// loop_clock: device is checked when the trial loads (every process that loads it): the
// device must have a servo loop at the trial's period, the overrun policy must not replay
// ticks, the servo timeout must exceed a period.
TEST(VendorDrivers, ALoopClockTheDeviceCannotGiveIsRefusedAtLoad) {
  const PluginPath path;
  const std::string trial = test::source_path("config/ch6_qube.yaml");
  const std::vector<std::string> touch = {"nodes.operator.device={type: plugin, plugin: geomagic_touch}",
                                          "nodes.operator.loop_clock=device"};
  auto refused = [&](std::vector<std::string> o) -> std::string {
    try {
      runtime::load_trial(trial, o);
    } catch (const config::ConfigError& e) {
      return std::string(e.key()) + ": " + e.problem();
    }
    return "";
  };
  EXPECT_NE(refused({"nodes.operator.loop_clock=device"}).find(
                "nodes.operator.loop_clock: the device (type omni_sim) has no servo loop of its own"),
            std::string::npos);
  EXPECT_NE(refused(test::cat(touch, {"runtime.overrun_policy=catch_up"})).find("cannot replay the device's servo ticks"),
            std::string::npos);
  EXPECT_NE(refused(test::cat(touch, {"nodes.operator.servo_timeout_s=0.001"})).find(
                "nodes.operator.servo_timeout_s: must exceed the period"),
            std::string::npos);
  EXPECT_NE(refused({"nodes.master.device={type: plugin, plugin: quanser_qube_servo2}", "nodes.master.loop_clock=device"})
                .find("has no servo loop of its own"),
            std::string::npos)
      << "the Qube without clock_task";
  // Positive controls: the same devices with a servo loop load (no vendor library needed).
  EXPECT_EQ(refused(touch), "");
  EXPECT_EQ(refused({"nodes.master.device={type: plugin, plugin: quanser_qube_servo2, clock_task: true}",
                     "nodes.master.loop_clock=device"}),
            "");
  EXPECT_EQ(refused({}), "");
}
