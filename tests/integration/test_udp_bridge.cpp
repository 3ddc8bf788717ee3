// The udp_bridge device in a real trial: operator, master and slave as three processes over
// Fast DDS on loopback, the slave's plant (the Ch 6 virtual plant with its spring) run by
// csc-udp-peer in a fourth process behind UDP packets — the way a QUARC/Simulink rig with
// stream blocks would be attached. The slave follows csc-sim of the same trial; then the slave
// node is SIGKILLed and the plant, which lives on in the peer, zeroes its input by its own
// watchdog within the timeout (a killed node cannot command zero).
#include <gtest/gtest.h>
#include <signal.h>
#include <yaml-cpp/yaml.h>

#include <cmath>
#include <fstream>
#include <iterator>
#include <thread>

#include "runtime/offline_sim.hpp"
#include "runtime/recording.hpp"
#include "runtime/trial.hpp"
#include "support/dds_trial.hpp"
#include "support/process.hpp"
#include "support/reference.hpp"

using namespace csc;
using namespace std::chrono_literals;

namespace {

const std::string kTrial = test::source_path("config/ch6_delay.yaml");
// The same trial with the slave's device replaced by the bridge (what the nodes load).
const std::string kBridged = test::source_path("config/ch6_delay_udp_slave.yaml");

std::string exe(const std::string& name) { return test::binary_path("nodes/" + name); }



}  // namespace

TEST(UdpBridgeTrial, ASlaveBehindUdpFollowsTheOfflineSimulationAndItsPlantStopsWhenTheNodeDies) {
  test::Leftovers guard;
  test::TempDir dir("udp_trial");
  const test::Isolation iso(23);
  const int peer_port = 31000 + static_cast<int>(::getpid() % 10000) * 2, node_port = peer_port + 1;
  const std::string peer_addr = "127.0.0.1:" + std::to_string(peer_port), node_addr = "127.0.0.1:" + std::to_string(node_port);
  constexpr double kDuration = 12;  // s; the slave node is killed at ~6 s
  const std::vector<std::string> duration = {"--set", "trial.duration_s=" + std::to_string(static_cast<int>(kDuration))};

  // The plant in its own process: the slave's device of the unchanged trial file.
  const pid_t peer = test::spawn_tagged(
      test::cat({exe("csc-udp-peer"), kTrial, "slave", "--listen", peer_addr, "--send-to", node_addr, "--summary",
                 dir / "peer.yaml", "--command-timeout", "0.1"},
                duration),
      dir / "peer.out");
  // Every node loads the same trial (one fingerprint): the slave's device is the bridge.
  const auto sets = test::cat(test::cat(iso.sets(), duration),
                              {"--set", "nodes.slave.device.local=" + node_addr, "--set",
                               "nodes.slave.device.remote=" + peer_addr, "--set", "nodes.slave.device.timeout_s=0.2",
                               "--set", "runtime.ready_timeout_s=30"});
  auto node = [&](const std::string& role) {
    return test::cat({exe("csc-" + role), kBridged, "--output", dir / "run"}, sets);
  };
  const pid_t op = test::spawn_tagged(node("operator"), dir / "operator.out");
  const pid_t master = test::spawn_tagged(node("master"), dir / "master.out");
  const pid_t slave = test::spawn_tagged(node("slave"), dir / "slave.out");

  bool ran = false;
  for (int i = 0; i < 600 && !ran; ++i) {
    std::this_thread::sleep_for(100ms);
    ran = test::lines_of(dir / "run/slave.csv") > 6000;
  }
  ASSERT_TRUE(ran) << "the trial never ran: " << test::text_of(dir / "slave.out") << test::text_of(dir / "peer.out");
  kill(slave, SIGKILL);
  EXPECT_EQ(test::wait_or_kill(slave, 10s), 128 + SIGKILL);
  std::this_thread::sleep_for(1000ms);  // the peer's watchdog acts meanwhile
  kill(peer, SIGTERM);
  EXPECT_EQ(test::wait_or_kill(peer, 10s), 0);
  test::wait_or_kill(master, 30s);  // in their safe state since the slave died: exit 5
  test::wait_or_kill(op, 30s);
  const std::string plog = test::text_of(dir / "peer.out");
  std::printf("--- peer ---\n%s--- slave ---\n%s", plog.c_str(), test::text_of(dir / "slave.out").c_str());
  guard.expect_none();

  // (1) Before the kill the slave follows csc-sim of the unchanged trial: the plant is the
  // same model, one UDP hop away (state and command each ≤ about one period late).
  auto sim_trial = runtime::load_trial(kTrial, {"trial.duration_s=6"});
  test::TempDir sim_dir("udp_trial_sim");
  ASSERT_TRUE(runtime::simulate(*sim_trial, {sim_dir.path(), -1, 0}).faults.empty());
  const auto sim = runtime::read_recording(sim_dir / "slave.csv");
  const auto dds = runtime::read_recording(dir / "run/slave.csv");
  double worst = 0, lo = 1e300, hi = -1e300;
  for (double t = 0.5; t < 5.5; t += 0.01) {
    const double s = sim.at("x_s1", t), d = dds.at("x_s1", t);
    ASSERT_TRUE(std::isfinite(s) && std::isfinite(d)) << "t = " << t;
    worst = std::max(worst, std::abs(s - d));
    lo = std::min(lo, s);
    hi = std::max(hi, s);
  }
  const double range = hi - lo, tol = 0.02 * range;
  std::printf("udp_bridge slave x_s1: largest deviation from csc-sim %.3g over 0.5-5.5 s (range %.3g, bound %.3g)\n",
              worst, range, tol);
  EXPECT_GT(range, 0.01) << "the slave moved (positive control of the comparison)";
  EXPECT_LE(worst, tol);

  // (2) The plant's own watchdog: after the node died, the peer zeroed the output once, after
  // a silence of the command timeout (0.1 s; + one peer period, + VM stalls: ≤ 60 ms more).
  const YAML::Node ps = YAML::LoadFile(dir / "peer.yaml");
  std::printf("peer summary: commands %d, stale %d, malformed %d, watchdog expiries %d\n", ps["commands"].as<int>(),
              ps["stale"].as<int>(), ps["malformed"].as<int>(), ps["watchdog_expiries"].as<int>());
  EXPECT_GT(ps["commands"].as<int>(), 5000);
  EXPECT_EQ(ps["malformed"].as<int>(), 0);
  ASSERT_EQ(ps["watchdog_expiries"].as<int>(), 1);
  const double silence_ms = ps["last_expiry"]["silence_ms"].as<double>();
  EXPECT_GT(silence_ms, 100.0);
  EXPECT_LT(silence_ms, 160.0);
  const double killed_at = ps["last_expiry"]["at_s"].as<double>() - silence_ms * 1e-3;
  EXPECT_GT(killed_at, 5.0) << "the expiry follows the kill, not the start";
  EXPECT_NE(plog.find("watchdog: no command for"), std::string::npos);
  // The master saw its slave go: safe state (the operator's side of the story is Restart's).
  const YAML::Node ms = YAML::LoadFile(dir / "run/master.summary.yaml");
  EXPECT_EQ(ms["fault"].as<std::string>(), "peer lost") << ms["message"].as<std::string>();
}

TEST(UdpBridgeTrial, ANodeWhosePeerIsAbsentExitsWithTheDeviceErrorBeforeTheTrial) {
  test::Leftovers guard;
  test::TempDir dir("udp_absent");
  const test::Isolation iso(24);
  const int port = 33000 + static_cast<int>(::getpid() % 10000) * 2;
  const auto r = test::run(
      test::cat({exe("csc-slave"), kTrial, "--output", dir / "run"},
                test::cat(iso.sets(), {"--set",
                                       "nodes.slave.device={type: udp_bridge, local: '127.0.0.1:" + std::to_string(port) +
                                           "', remote: '127.0.0.1:" + std::to_string(port + 1) +
                                           "', command_limit: 5, connect_timeout_s: 0.5}"})),
      30s, dir / "slave.out");
  std::printf("%s", r.output.c_str());
  EXPECT_EQ(r.exit_code, 7) << "kExitDevice";
  EXPECT_NE(r.output.find("no valid state packet on 127.0.0.1:" + std::to_string(port)), std::string::npos) << r.output;
  guard.expect_none();
}
