// A trial across two "hosts": network namespaces joined by a veth pair, with the operator and
// the master in one and the slave in the other, talking real UDP over the veth with unicast
// discovery (no multicast), each node confined to its own address by its per-node `network:`.
// The samples must cross the veth (its packet counters), and the result must be csc-sim's on
// the same file. Host B's clock is an hour ahead (a time namespace, as two machines' monotonic
// clocks differ by their boot times): the trial needs no synchronized clocks, and each side's
// clock-offset estimate must find the hour. Namespaces and processes are removed even when the
// test fails.
#include <gtest/gtest.h>
#include <yaml-cpp/yaml.h>

#include <algorithm>
#include <cmath>
#include <filesystem>
#include <fstream>
#include <iterator>

#include "runtime/recording.hpp"
#include "support/dds_trial.hpp"
#include "support/follows_sim.hpp"
#include "support/process.hpp"
#include "support/reference.hpp"

using namespace csc;
using namespace std::chrono_literals;

namespace {

const std::string kTrial = test::source_path("config/ch6_omni.yaml");
constexpr double kDuration_s = 8.0;
constexpr int kHostBClockAhead_s = 3600;  ///< host B's CLOCK_MONOTONIC minus host A's

std::string exe(const std::string& name) { return test::binary_path("nodes/" + name); }

void expect_slave_follows_sim(const std::string& dds_csv, const std::string& sim_csv, const char* what) {
  test::expect_slave_follows_sim(dds_csv, sim_csv, kDuration_s, what);
}

/// Runs a command to completion (bounded); its exit code.
int sh(const std::vector<std::string>& argv, const std::string& log, std::string* output = nullptr) {
  const auto r = test::run(argv, 20s, log);
  if (output) *output = r.output;
  return r.exit_code;
}

/// Two namespaces "<base>a" (10.77.<n>.1 on veth "<base>a") and "<base>b" (10.77.<n>.2),
/// each with lo up; deleted (with the veth) on destruction.
class VethPair {
 public:
  explicit VethPair(const std::string& log_dir) : log_(log_dir + "/netns.log") {
    const int n = static_cast<int>(getpid() % 200) + 20;
    base_ = "csc" + std::to_string(getpid() % 100000);
    addr_[0] = "10.77." + std::to_string(n) + ".1";
    addr_[1] = "10.77." + std::to_string(n) + ".2";
    const std::string ip = "/bin/ip";
    const std::vector<std::vector<std::string>> steps = {
        {ip, "netns", "add", ns(0)},
        {ip, "netns", "add", ns(1)},
        {ip, "link", "add", dev(0), "type", "veth", "peer", "name", dev(1)},
        {ip, "link", "set", dev(0), "netns", ns(0)},
        {ip, "link", "set", dev(1), "netns", ns(1)},
        {ip, "-n", ns(0), "addr", "add", addr_[0] + "/24", "dev", dev(0)},
        {ip, "-n", ns(1), "addr", "add", addr_[1] + "/24", "dev", dev(1)},
        {ip, "-n", ns(0), "link", "set", dev(0), "up"},
        {ip, "-n", ns(1), "link", "set", dev(1), "up"},
        {ip, "-n", ns(0), "link", "set", "lo", "up"},
        {ip, "-n", ns(1), "link", "set", "lo", "up"},
    };
    for (const auto& s : steps) {
      std::string out;
      if (sh(s, log_, &out) != 0) {
        error_ = "`" + s[1] + " " + s[2] + " " + s[3] + " ...` failed: " + out;
        return;
      }
    }
    ok_ = true;
  }
  ~VethPair() {
    for (int i = 0; i < 2; ++i) sh({"/bin/ip", "netns", "del", ns(i)}, log_);  // takes the veth with it
  }
  bool ok() const { return ok_; }
  const std::string& error() const { return error_; }
  std::string ns(int i) const { return base_ + (i ? "b" : "a"); }
  std::string dev(int i) const { return base_ + (i ? "b" : "a"); }
  const std::string& addr(int i) const { return addr_[i]; }
  /// Packets received by the veth end in namespace i.
  std::uint64_t rx_packets(int i) const {
    std::string out;
    if (sh({"/bin/ip", "netns", "exec", ns(i), "cat", "/sys/class/net/" + dev(i) + "/statistics/rx_packets"}, log_, &out) != 0)
      return 0;
    return std::stoull(out);
  }


 private:
  std::string log_, base_, addr_[2], error_;
  bool ok_ = false;
};

}  // namespace

TEST(MultiHost, NodesInTwoNamespacesOverVethMatchTheOfflineSimulation) {
  test::Leftovers guard;
  test::TempDir dir("multihost");
  std::string ns_names[2];
  {
    VethPair net(dir.path());
    ASSERT_TRUE(net.ok()) << "cannot build the namespaces (needs root and veth): " << net.error();
    ns_names[0] = net.ns(0), ns_names[1] = net.ns(1);
    const test::Isolation iso(9);
    // Host A (operator, master) and host B (slave): each node lists its own address and the
    // other host as its unicast discovery peer; nothing is on loopback but same-host traffic.
    std::vector<std::string> sets = test::cat(
        iso.sets(), {"--set", "trial.duration_s=" + std::to_string(kDuration_s), "--set", "runtime.ready_timeout_s=30"});
    for (const char* n : {"operator", "master"})
      sets = test::cat(sets, {"--set", std::string("nodes.") + n + ".network.interfaces=[" + net.addr(0) + "]", "--set",
                              std::string("nodes.") + n + ".network.peers=[" + net.addr(1) + "]"});
    sets = test::cat(sets, {"--set", "nodes.slave.network.interfaces=[" + net.addr(1) + "]", "--set",
                            "nodes.slave.network.peers=[" + net.addr(0) + "]"});

    const std::uint64_t rx0[2] = {net.rx_packets(0), net.rx_packets(1)};
    struct Node {
      const char* name;
      int host;
      pid_t pid = -1;
    } nodes[] = {{"operator", 0}, {"master", 0}, {"slave", 1}};
    // Host B runs in its own time namespace: CLOCK_MONOTONIC kHostBClockAhead_s ahead of host A's.
    const std::vector<std::string> clock_b = {"/usr/bin/unshare",  "--time", "--monotonic", std::to_string(kHostBClockAhead_s),
                                              "--boottime",        std::to_string(kHostBClockAhead_s), "--fork", "--kill-child"};
    for (auto& n : nodes)
      n.pid = test::spawn_tagged(
          test::cat(test::cat({"/bin/ip", "netns", "exec", net.ns(n.host)}, n.host ? clock_b : std::vector<std::string>{}),
                    test::cat({exe(std::string("csc-") + n.name), kTrial, "--node", n.name, "--output", dir / "dds"}, sets)),
          dir / (std::string(n.name) + ".out"));
    for (auto& n : nodes) {
      const int code = test::wait_or_kill(n.pid, 90s);
      std::ifstream f(dir / (std::string(n.name) + ".out"));
      const std::string out((std::istreambuf_iterator<char>(f)), {});
      EXPECT_EQ(code, 0) << n.name << ":\n" << out;
    }
    const std::uint64_t rx[2] = {net.rx_packets(0) - rx0[0], net.rx_packets(1) - rx0[1]};
    std::printf("veth packets received: host A %llu, host B %llu\n", static_cast<unsigned long long>(rx[0]),
                static_cast<unsigned long long>(rx[1]));
    // 1 kHz for 8 s: the slave receives two streams, the master one; discovery on top.
    EXPECT_GT(rx[1], static_cast<std::uint64_t>(1000 * kDuration_s)) << "the master's samples did not cross the veth";
    EXPECT_GT(rx[0], static_cast<std::uint64_t>(500 * kDuration_s)) << "the slave's samples did not cross the veth";
    guard.expect_none();

    const auto sim = test::run(test::cat({exe("csc-sim"), kTrial, "--output", dir / "sim", "--no-plot"}, sets), 60s, dir / "sim.out");
    ASSERT_EQ(sim.exit_code, 0) << sim.output;
    expect_slave_follows_sim(dir / "dds/slave.csv", dir / "sim/slave.csv", "two hosts");
    // The slave measured its link to the other host by round trips (echoed stamps).
    const YAML::Node s = YAML::LoadFile(dir / "dds/slave.summary.yaml");
    const double rtt = s["inputs"]["master_composite"]["rtt_ms"]["p50"].as<double>();
    std::printf("slave: round trip to the master p50 %.3f ms\n", rtt);
    EXPECT_TRUE(std::isfinite(rtt) && rtt > 0 && rtt < 50) << rtt;

    // Each side found the other's clock an hour off, to within half its best round trip (and
    // 1 ms for the time the namespaces' offsets were read); latencies were corrected by it.
    const auto offset_check = [&](const char* node, const char* input, double expected_ms) {
      const YAML::Node in = YAML::LoadFile(dir / (std::string("dds/") + node + ".summary.yaml"))["inputs"][input];
      ASSERT_TRUE(in["clock_offset_ms"].IsMap()) << node << " " << input << ": no clock offset estimate";
      const double est = in["clock_offset_ms"]["estimate"].as<double>(), unc = in["clock_offset_ms"]["uncertainty"].as<double>();
      const double lat = in["latency_ms"]["p50"].as<double>();
      std::printf("%s <- %s: clock offset %.3f ms ± %.3f (expected %.0f), corrected latency p50 %.3f ms\n", node, input, est, unc,
                  expected_ms, lat);
      EXPECT_NEAR(est, expected_ms, unc + 1.0) << node << " " << input;
      EXPECT_FALSE(in["clock_offset_ms"]["shared_clock"].as<bool>()) << node << " " << input;
      EXPECT_GE(lat, 0.0);
      EXPECT_LT(lat, 20.0) << node << " " << input << ": the latency was not corrected by the offset";
    };
    offset_check("slave", "master_composite", 1e3 * kHostBClockAhead_s);
    offset_check("master", "slave_composite", -1e3 * kHostBClockAhead_s);
    // On one host (operator and master share host A's clock) the offset is indistinguishable from 0.
    const YAML::Node op = YAML::LoadFile(dir / "dds/master.summary.yaml")["inputs"]["operator_force"]["clock_offset_ms"];
    ASSERT_TRUE(op.IsMap()) << "master <- operator_force: no clock offset estimate";
    std::printf("master <- operator_force (same host): clock offset %.4f ms ± %.4f\n", op["estimate"].as<double>(),
                op["uncertainty"].as<double>());
    EXPECT_TRUE(op["shared_clock"].as<bool>()) << "operator -> master on one host";
  }
  // The namespaces are gone (the guard above ran first).
  std::string out;
  sh({"/bin/ip", "netns", "list"}, dir / "after.log", &out);
  EXPECT_EQ(out.find(ns_names[0]), std::string::npos) << out;
  EXPECT_EQ(out.find(ns_names[1]), std::string::npos) << out;
}

// The same two hosts, run as users run them: one csc-launch per machine with --host, starting
// only that host's nodes (host A's operator and master in one process sharing a participant,
// runtime.processes: per_host), each launcher's summary covering the other host's node from its
// status. The slave's recording (on host B) still matches csc-sim.
TEST(MultiHost, OneLauncherPerHostStartsOnlyItsNodes) {
  test::Leftovers guard;
  test::TempDir dir("multihost-launch");
  VethPair net(dir.path());
  ASSERT_TRUE(net.ok()) << "cannot build the namespaces (needs root and veth): " << net.error();
  const test::Isolation iso(11);
  std::vector<std::string> sets =
      test::cat(iso.sets(), {"--set", "trial.duration_s=" + std::to_string(kDuration_s), "--set", "runtime.ready_timeout_s=30",
                             "--set", "runtime.processes=per_host"});
  for (const char* n : {"operator", "master"})
    sets = test::cat(sets, {"--set", std::string("nodes.") + n + ".host=a", "--set",
                            std::string("nodes.") + n + ".network.interfaces=[" + net.addr(0) + "]", "--set",
                            std::string("nodes.") + n + ".network.peers=[" + net.addr(1) + "]"});
  sets = test::cat(sets, {"--set", "nodes.slave.host=b", "--set", "nodes.slave.network.interfaces=[" + net.addr(1) + "]", "--set",
                          "nodes.slave.network.peers=[" + net.addr(0) + "]"});

  const std::uint64_t rx0 = net.rx_packets(1);
  pid_t pid[2];
  for (int h = 0; h < 2; ++h)
    pid[h] = test::spawn_tagged(test::cat({"/bin/ip", "netns", "exec", net.ns(h), exe("csc-launch"), kTrial, "--host",
                                           h ? "b" : "a", "--output", dir / (h ? "b" : "a"), "--no-live"},
                                          sets),
                                dir / (h ? "b.out" : "a.out"));
  std::string out[2];
  for (int h = 0; h < 2; ++h) {
    const int code = test::wait_or_kill(pid[h], 120s);
    std::ifstream f(dir / (h ? "b.out" : "a.out"));
    out[h] = std::string((std::istreambuf_iterator<char>(f)), {});
    std::printf("--- launcher on host %c:\n%s\n", h ? 'b' : 'a', out[h].c_str());
    EXPECT_EQ(code, 0) << "launcher " << h;
  }
  guard.expect_none();
  EXPECT_GT(net.rx_packets(1) - rx0, static_cast<std::uint64_t>(1000 * kDuration_s)) << "the master's samples did not cross the veth";
  // Each launcher started its own nodes only: host A one process for operator and master.
  EXPECT_NE(out[0].find("2 nodes in 1 processes on host a"), std::string::npos);
  EXPECT_NE(out[1].find("1 nodes in 1 processes on host b"), std::string::npos);
  EXPECT_TRUE(std::filesystem::exists(dir / "a/master.summary.yaml") && std::filesystem::exists(dir / "a/operator.csv"));
  EXPECT_FALSE(std::filesystem::exists(dir / "a/slave.csv")) << "host A ran the slave";
  EXPECT_TRUE(std::filesystem::exists(dir / "b/slave.summary.yaml"));
  EXPECT_FALSE(std::filesystem::exists(dir / "b/master.csv")) << "host B ran the master";
  // ... and its summary covers the other host's nodes from their last status.
  EXPECT_NE(out[0].find("(on host b, last status: done"), std::string::npos) << "host A's summary lacks the slave";
  EXPECT_NE(out[1].find("(on host a, last status: done"), std::string::npos) << "host B's summary lacks the master";
  for (const char* n : {"master", "slave"}) {
    const YAML::Node s = YAML::LoadFile(dir / (std::string(n[0] == 'm' ? "a/" : "b/") + n + ".summary.yaml"));
    EXPECT_EQ(s["exit_code"].as<int>(), 0) << n;
  }

  const auto sim = test::run(test::cat({exe("csc-sim"), kTrial, "--output", dir / "sim", "--no-plot"}, sets), 60s, dir / "sim.out");
  ASSERT_EQ(sim.exit_code, 0) << sim.output;
  expect_slave_follows_sim(dir / "b/slave.csv", dir / "sim/slave.csv", "launchers on two hosts");
}
