// The installed package: `cmake --install` into a temporary prefix, then code outside the
// build uses it the three ways a user would — find_package(csc_teleop) (the example in
// examples/design_and_simulate), pkg-config csc_teleop (the same example compiled by hand),
// and pkg-config csc_teleop_device_plugin (the third-party C driver installed into the
// prefix's plugin directory, loaded BY NAME by the installed csc-sim). Values are checked
// against the published gains of Eq (6.47) and the steady state the thesis prints.
#include <gtest/gtest.h>

#include <cmath>
#include <cstdio>
#include <filesystem>
#include <regex>
#include <string>

#include "support/dds_trial.hpp"
#include "support/process.hpp"
#include "support/reference.hpp"

using namespace csc;
using namespace std::chrono_literals;

namespace {

// "name=value" in `text` after `prefix`, NaN if absent.
double value_after(const std::string& text, const std::string& prefix, const std::string& name) {
  const auto at = text.find(prefix);
  if (at == std::string::npos) return std::nan("");
  const std::regex re(name + "=([-+0-9.eE]+)");
  std::smatch m;
  const std::string rest = text.substr(at);
  if (!std::regex_search(rest, m, re)) return std::nan("");
  return std::stod(m[1].str());
}

// The example's output against Eq (6.47) and the thesis' final values (reference file).
void expect_published_values(const std::string& out) {
  const YAML::Node ref = test::reference_case("eq6.47")["gains"];
  for (const char* g : {"G2", "k_m", "k_s", "r_s"}) {
    const double want = ref[g].as<double>();
    EXPECT_NEAR(value_after(out, "designed:", g), want, 2e-3 * std::abs(want)) << g << "\n" << out;
  }
  const YAML::Node fin = test::reference_simulation("eq6.47")["final"];
  const double xm = value_after(out, "final:", "x_m1"), xs = value_after(out, "final:", "x_s1");
  EXPECT_NEAR(xm, fin["x_m1"].as<double>(), 5e-3 * fin["x_m1"].as<double>()) << out;
  EXPECT_NEAR(xs, fin["x_s1"].as<double>(), 5e-3 * fin["x_s1"].as<double>()) << out;
  EXPECT_NEAR(xs, xm, 1e-3 * xm) << "x_s = (λ_m/λ_s) x_m with λ_m = λ_s";
}

class Installed : public ::testing::Test {
 protected:
  static void SetUpTestSuite() {
    dir_ = new test::TempDir("install");
    prefix_ = *dir_ / "prefix";
    const auto r = test::run({"/usr/bin/cmake", "--install", CSC_BINARY_DIR, "--prefix", prefix_}, 300s, *dir_ / "install.out");
    installed_ = r.exit_code == 0;
    if (!installed_) std::printf("cmake --install failed (%d):\n%s\n", r.exit_code, r.output.c_str());
  }
  static void TearDownTestSuite() {
    delete dir_;
    dir_ = nullptr;
  }
  void SetUp() override { ASSERT_TRUE(installed_) << "cmake --install into " << prefix_ << " failed (output above)"; }
  static std::string pkg_config(const std::vector<std::string>& args, int& rc) {
    std::vector<std::string> argv = {"/usr/bin/env", "PKG_CONFIG_PATH=" + prefix_ + "/" + CSC_INSTALL_LIBDIR + "/pkgconfig",
                                     "pkg-config"};
    argv.insert(argv.end(), args.begin(), args.end());
    const auto r = test::run(argv, 30s, *dir_ / "pkg-config.out");
    rc = r.exit_code;
    std::string s = r.output;
    while (!s.empty() && (s.back() == '\n' || s.back() == ' ')) s.pop_back();
    return s;
  }
  static test::TempDir* dir_;
  static std::string prefix_;
  static bool installed_;
};
test::TempDir* Installed::dir_ = nullptr;
std::string Installed::prefix_;
bool Installed::installed_ = false;

}  // namespace

TEST_F(Installed, TheExampleBuiltWithFindPackageDesignsAndSimulates) {
  namespace fs = std::filesystem;
  // What a user gets: headers, the CMake package, pkg-config files, nodes, plugins, configs.
  for (const std::string& f : std::vector<std::string>{"include/csc_teleop/device_plugin.h", "include/csc_teleop/design/csc_bilateral.hpp",
        "include/csc_teleop/runtime/version.hpp", std::string(CSC_INSTALL_LIBDIR) + "/cmake/csc_teleop/csc_teleopConfig.cmake",
        std::string(CSC_INSTALL_LIBDIR) + "/pkgconfig/csc_teleop.pc", "bin/csc-launch", "bin/csc-sim", "bin/csc-node",
        std::string(CSC_DEVICE_PLUGIN_RELDIR) + "/libcsc_device_omni_sim.so", "share/csc_teleop/config/ch6_delay.yaml"})
    EXPECT_TRUE(fs::exists(prefix_ + "/" + f)) << f;
  EXPECT_FALSE(fs::exists(prefix_ + "/include/csc_teleop/transport/fastdds")) << "internal headers stay out";

  const std::string build = *dir_ / "example";
  const auto cfg = test::run({"/usr/bin/cmake", "-S", test::source_path("examples/design_and_simulate"), "-B", build,
                              "-DCMAKE_PREFIX_PATH=" + prefix_, "-DCMAKE_BUILD_TYPE=Release"},
                             120s, *dir_ / "example-configure.out");
  ASSERT_EQ(cfg.exit_code, 0) << cfg.output;
  const auto b = test::run({"/usr/bin/cmake", "--build", build}, 300s, *dir_ / "example-build.out");
  ASSERT_EQ(b.exit_code, 0) << b.output;
  // Nothing of the build tree is used: the example's compile lines name only the prefix.
  const std::string flags = test::text_of(build + "/CMakeFiles/design_and_simulate.dir/flags.make");
  EXPECT_EQ(flags.find(CSC_SOURCE_DIR "/src"), std::string::npos) << flags;
  EXPECT_NE(flags.find(prefix_ + "/include/csc_teleop"), std::string::npos) << flags;
  const auto run = test::run({build + "/design_and_simulate", prefix_ + "/share/csc_teleop/config/ch6_delay.yaml",
                              *dir_ / "example-run"},
                             120s, *dir_ / "example-run.out");
  std::printf("%s", run.output.c_str());
  ASSERT_EQ(run.exit_code, 0) << run.output;
  expect_published_values(run.output);
}

TEST_F(Installed, PkgConfigBuildsTheSameExampleAndADriverTheInstalledNodesLoadByName) {
  int rc = 0;
  const std::string cflags = pkg_config({"--cflags", "csc_teleop"}, rc);
  ASSERT_EQ(rc, 0) << cflags;
  const std::string libs = pkg_config({"--libs", "csc_teleop"}, rc);
  ASSERT_EQ(rc, 0) << libs;
  // By hand, the way a Makefile would: one command line from pkg-config's answer.
  const std::string exe = *dir_ / "example-pc";
  const std::string cmd = "c++ -O1 " + cflags + " " + test::source_path("examples/design_and_simulate/main.cpp") +
                          " -o " + exe + " " + libs;
  const auto cc = test::run({"/bin/sh", "-c", cmd}, 300s, *dir_ / "example-pc-build.out");
  ASSERT_EQ(cc.exit_code, 0) << cmd << "\n" << cc.output;
  const auto run = test::run({exe, prefix_ + "/share/csc_teleop/config/ch6_delay.yaml", *dir_ / "example-pc-run"}, 120s,
                             *dir_ / "example-pc-run.out");
  ASSERT_EQ(run.exit_code, 0) << run.output;
  expect_published_values(run.output);

  // A driver author: headers from pkg-config, the library into its plugindir.
  const std::string pcflags = pkg_config({"--cflags", "csc_teleop_device_plugin"}, rc);
  ASSERT_EQ(rc, 0);
  const std::string plugindir = pkg_config({"--variable=plugindir", "csc_teleop_device_plugin"}, rc);
  ASSERT_EQ(rc, 0);
  EXPECT_EQ(std::filesystem::path(plugindir).lexically_normal(),
            std::filesystem::path(prefix_ + "/" + CSC_DEVICE_PLUGIN_RELDIR).lexically_normal());
  const std::string dcmd = "cc -shared -fPIC -fvisibility=hidden " + pcflags + " " +
                           test::source_path("tests/plugins/third_party_spring/spring_plant.c") + " -o " + plugindir +
                           "/libcsc_device_spring_plant.so -lm";
  const auto dc = test::run({"/bin/sh", "-c", dcmd}, 120s, *dir_ / "driver-build.out");
  ASSERT_EQ(dc.exit_code, 0) << dcmd << "\n" << dc.output;
  // The installed csc-sim finds both the in-tree Omni and the new driver by name.
  const auto sim = test::run(
      {"/usr/bin/env", "-u", "CSC_DEVICE_PLUGIN_PATH", prefix_ + "/bin/csc-sim", prefix_ + "/share/csc_teleop/config/ch6_qube.yaml",
       "--duration", "1", "--output", *dir_ / "sim", "--set", "nodes.operator.device.type=plugin", "--set",
       "nodes.operator.device.plugin=omni_sim"},
      60s, *dir_ / "sim.out");
  EXPECT_EQ(sim.exit_code, 0) << sim.output;
  EXPECT_GT(test::lines_of(*dir_ / "sim/operator.csv"), 900u);
  const auto sim2 = test::run(
      {"/usr/bin/env", "-u", "CSC_DEVICE_PLUGIN_PATH", prefix_ + "/bin/csc-sim", prefix_ + "/share/csc_teleop/config/ch6_delay.yaml",
       "--duration", "1", "--output", *dir_ / "sim2", "--set",
       "nodes.slave.device={type: plugin, plugin: spring_plant, command_unit: torque_Nm, mass_kg: 4, spring: "
       "{stiffness_N_m: 50, damping_N_s_m: 25}}"},
      60s, *dir_ / "sim2.out");
  EXPECT_EQ(sim2.exit_code, 0) << sim2.output;
  EXPECT_GT(test::lines_of(*dir_ / "sim2/slave.csv"), 900u) << sim2.output;
}
