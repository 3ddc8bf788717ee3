// The first real trial: operator, master and slave as three processes over Fast DDS on
// loopback, started by csc-launch, compared with csc-sim on the same file. Also: the traffic
// stays on loopback, the injected delay is what arrives, Ctrl-C and a killed peer end safely,
// nodes with different parameters refuse to pair, and nothing is left behind.
#include <gtest/gtest.h>
#include <yaml-cpp/yaml.h>

#include <algorithm>
#include <cmath>
#include <fcntl.h>

#include <filesystem>
#include <fstream>
#include <iterator>
#include <map>

#include "runtime/recording.hpp"
#include "support/dds_trial.hpp"
#include "support/packet_counter.hpp"
#include "support/process.hpp"
#include "support/reference.hpp"

using namespace csc;
using namespace std::chrono_literals;

namespace {

const std::string kTrial = test::source_path("config/ch6_omni.yaml");

std::string exe(const std::string& name) { return test::binary_path("nodes/" + name); }

// The Ch 6 trial with T = 0.2 s designed and injected both ways.
std::vector<std::string> with_delay_02(std::vector<std::string> a) {
  for (const char* s : {"design.T_s=0.2", "links.master_to_slave.delay.T_s=0.2", "links.slave_to_master.delay.T_s=0.2"}) {
    a.push_back("--set");
    a.push_back(s);
  }
  return a;
}

double median(std::vector<double> v) {
  if (v.empty()) return std::nan("");
  std::sort(v.begin(), v.end());
  return v[v.size() / 2];
}

}  // namespace

TEST(DdsTrial, ThreeProcessesOverFastDdsMatchTheOfflineSimulation) {
  test::Leftovers guard;
  test::TempDir dir("dds-trial");
  const test::Isolation iso(1);
  const auto sets = test::cat(with_delay_02(iso.sets()), {"--set", "trial.duration_s=12"});

  test::RtpsPacketCounter on_lo("lo", iso.domain);
  std::vector<std::unique_ptr<test::RtpsPacketCounter>> elsewhere;
  for (const auto& i : test::RtpsPacketCounter::other_interfaces())
    elsewhere.push_back(std::make_unique<test::RtpsPacketCounter>(i, iso.domain));

  const auto launch = test::run(
      test::cat({exe("csc-launch"), kTrial, "--output", dir / "dds", "--no-live", "--json", dir / "launch.json"}, sets), 150s,
      dir / "launch.out");
  std::printf("%s\n", launch.output.c_str());
  ASSERT_FALSE(launch.timed_out);
  ASSERT_EQ(launch.exit_code, 0) << launch.output;
  guard.expect_none();

  // Loopback only: the trial's RTPS traffic is seen on lo (so the capture works) and nowhere else.
  ASSERT_TRUE(on_lo.ok()) << "cannot open a raw socket on lo (needs root)";
  EXPECT_GT(on_lo.count(), 1000u);
  for (const auto& c : elsewhere) {
    if (!c->ok()) continue;
    EXPECT_EQ(c->count(), 0u) << "RTPS packets of domain " << iso.domain << " on " << c->interface_name();
  }
  std::printf("RTPS packets: lo %llu", static_cast<unsigned long long>(on_lo.count()));
  for (const auto& c : elsewhere) std::printf(", %s %llu", c->interface_name().c_str(), static_cast<unsigned long long>(c->count()));
  std::printf("\n");

  const auto sim = test::run(
      test::cat({exe("csc-sim"), kTrial, "--output", dir / "sim", "--no-plot", "--json", dir / "sim.json"}, sets), 60s,
      dir / "sim.out");
  ASSERT_EQ(sim.exit_code, 0) << sim.output;

  // Machine-readable summaries: valid JSON (Python's parser, another implementation), the
  // same numbers as the YAML summaries and the recordings.
  for (const char* j : {"launch.json", "sim.json"}) {
    const auto v = test::run({"/usr/bin/python3", "-m", "json.tool", dir / j}, 30s, dir / (std::string(j) + ".check"));
    EXPECT_EQ(v.exit_code, 0) << j << ": " << v.output;
  }
  {
    const YAML::Node lj = YAML::LoadFile(dir / "launch.json");
    EXPECT_EQ(lj["exit_code"].as<int>(), 0);
    EXPECT_EQ(lj["trial"].as<std::string>(), "ch6_omni");
    ASSERT_EQ(lj["processes"].size(), 3u);
    for (const auto& p : lj["processes"]) EXPECT_EQ(p["exit_code"].as<int>(), 0) << p["name"].as<std::string>();
    const YAML::Node ss = YAML::LoadFile(dir / "dds/slave.summary.yaml");
    EXPECT_EQ(lj["nodes"]["slave"]["summary"]["loop"]["ticks"].as<std::string>(), ss["loop"]["ticks"].as<std::string>());
    EXPECT_NEAR(lj["nodes"]["slave"]["final"]["x_s1"].as<double>(),
                runtime::read_recording(dir / "dds/slave.csv").final_mean("x_s1", 1.0), 1e-12);
    const YAML::Node sj = YAML::LoadFile(dir / "sim.json");
    EXPECT_EQ(sj["exit_code"].as<int>(), 0);
    EXPECT_EQ(sj["faults"].size(), 0u);
    EXPECT_EQ(sj["simulation"]["periods"].as<long>(), 12000);
    EXPECT_NEAR(sj["nodes"]["slave"]["final"]["x_s1"].as<double>(),
                runtime::read_recording(dir / "sim/slave.csv").final_mean("x_s1", 1.0), 1e-12);
  }

  // (a) x_s1 within 2 % of its final value of the offline simulation, along the whole run.
  const auto dds_slave = runtime::read_recording(dir / "dds/slave.csv");
  const auto sim_slave = runtime::read_recording(dir / "sim/slave.csv");
  const double final_sim = std::abs(sim_slave.final_mean("x_s1", 1.0));
  ASSERT_GT(final_sim, 0.01);
  double worst = 0, worst_t = 0;
  for (double t = 0.0; t <= 11.9; t += 0.01) {
    const double d = std::abs(dds_slave.at("x_s1", t) - sim_slave.at("x_s1", t));
    if (d > worst) worst = d, worst_t = t;
  }
  std::printf("x_s1: largest deviation from csc-sim %.3g rad at t = %.2f s (%.3f %% of the final value %.4g)\n", worst,
              worst_t, 100 * worst / final_sim, final_sim);
  EXPECT_LE(worst, 0.02 * final_sim);

  // (b) delay of received composites from stamps: visible age − network latency = injected
  // 200 ms, to within 2 ms (the rest is the wait for the receiver's next period, < 1 ms).
  for (const auto& [csv, col] : {std::pair{"dds/slave.csv", "master_composite"}, std::pair{"dds/master.csv", "slave_composite"}}) {
    const auto r = runtime::read_recording(dir / csv);
    const auto& d = r.data[static_cast<std::size_t>(r.column(std::string(col) + "_delay_ms"))];
    const auto& l = r.data[static_cast<std::size_t>(r.column(std::string(col) + "_latency_ms"))];
    const auto& t = r.data[static_cast<std::size_t>(r.column("t_s"))];
    std::vector<double> excess;
    for (std::size_t i = 0; i < d.size(); ++i)
      if (t[i] > 1.0 && std::isfinite(d[i]) && std::isfinite(l[i])) excess.push_back(d[i] - l[i] - 200.0);
    const double m = median(excess);
    std::printf("%s: median(visible age - latency - 200 ms) = %.3f ms over %zu periods\n", col, m, excess.size());
    EXPECT_GT(excess.size(), 10000u);
    EXPECT_NEAR(m, 0.0, 2.0) << col;
  }

  // (c) overruns are reported; only a gross failure (> 5 % of periods) fails the test.
  for (const char* n : {"operator", "master", "slave"}) {
    const YAML::Node s = YAML::LoadFile(dir / (std::string("dds/") + n + ".summary.yaml"));
    const double frac = s["loop"]["overrun_fraction"].as<double>();
    std::printf("%s: %s ticks, rate %.2f Hz, period error p99 %.1f us max %.0f us, overruns %.3f %%, stalls > 1 ms: %s\n", n,
                s["loop"]["ticks"].as<std::string>().c_str(), s["loop"]["rate_hz"].as<double>(),
                s["loop"]["period_error_us"]["p99"].as<double>(), s["loop"]["period_error_us"]["max"].as<double>(),
                100 * frac, s["loop"]["stalls_over_1ms"].as<std::string>().c_str());
    EXPECT_LT(frac, 0.05) << n;
    EXPECT_EQ(s["exit_code"].as<int>(), 0);
  }
}

TEST(DdsTrial, CtrlCStopsEveryNodeWithRecordingsFlushed) {
  test::Leftovers guard;
  test::TempDir dir("dds-sigint");
  const test::Isolation iso(2);
  // Start the launcher, interrupt it after the loops have run for a while.
  const pid_t pid = test::spawn_tagged(test::cat({exe("csc-launch"), kTrial, "--output", dir / "dds", "--no-live"}, iso.sets()),
                                       dir / "launch.out");
  // Wait until the slave has recorded for 2 s (bounded: 60 s).
  bool running = false;
  for (int i = 0; i < 600 && !running; ++i) {
    std::this_thread::sleep_for(100ms);
    std::ifstream f(dir / "dds/slave.csv");
    std::size_t lines = 0;
    std::string l;
    while (std::getline(f, l)) ++lines;
    running = lines > 2000;
  }
  ASSERT_TRUE(running) << "the trial never ran";
  kill(pid, SIGINT);
  const int code = test::wait_or_kill(pid, 20s);
  ASSERT_NE(code, -1) << "csc-launch did not stop within 20 s of SIGINT";
  EXPECT_EQ(code, 6) << "interrupted trials exit with 6";
  guard.expect_none();
  for (const char* n : {"operator", "master", "slave"}) {
    const auto r = runtime::read_recording(dir / (std::string("dds/") + n + ".csv"));  // complete, parseable
    EXPECT_GT(r.rows(), 2000u) << n;
    const YAML::Node s = YAML::LoadFile(dir / (std::string("dds/") + n + ".summary.yaml"));
    EXPECT_EQ(s["exit_code"].as<int>(), 6) << n;
    EXPECT_EQ(s["recording"]["dropped"].as<int>(), 0) << n;
    EXPECT_EQ(s["recording"]["rows"].as<std::size_t>(), r.rows()) << n;
    EXPECT_TRUE(s["device_zeroed"].as<bool>()) << n;
  }
}

TEST(DdsTrial, KilledSlaveMakesTheMasterRampToZeroAndReportIt) {
  test::Leftovers guard;
  test::TempDir dir("dds-kill");
  const test::Isolation iso(3);
  const pid_t pid = test::spawn_tagged(
      test::cat({exe("csc-launch"), kTrial, "--output", dir / "dds", "--no-live", "--set", "trial.duration_s=8"}, iso.sets()),
      dir / "launch.out");
  // Kill the slave (SIGKILL: no chance to say goodbye) once the trial has run 3 s.
  pid_t slave = -1;
  for (int i = 0; i < 600 && slave < 0; ++i) {
    std::this_thread::sleep_for(100ms);
    std::ifstream f(dir / "dds/slave.csv");
    std::size_t lines = 0;
    std::string l;
    while (std::getline(f, l)) ++lines;
    if (lines < 3000) continue;
    for (pid_t p : test::our_csc_processes()) {
      std::ifstream comm("/proc/" + std::to_string(p) + "/comm");
      std::string c;
      std::getline(comm, c);
      if (c == "csc-slave") slave = p;
    }
  }
  ASSERT_GT(slave, 0) << "no running slave found";
  kill(slave, SIGKILL);
  const int code = test::wait_or_kill(pid, 60s);
  ASSERT_NE(code, -1) << "csc-launch did not end";
  EXPECT_NE(code, 0) << "a trial that lost a node must not exit 0";
  guard.expect_none();

  const YAML::Node s = YAML::LoadFile(dir / "dds/master.summary.yaml");
  EXPECT_EQ(s["exit_code"].as<int>(), 5);
  EXPECT_EQ(s["fault"].as<std::string>(), "peer lost");
  EXPECT_NE(s["message"].as<std::string>().find("slave"), std::string::npos);
  // The master's command: ramps from its last value to zero within timeout + ramp, no step.
  const auto m = runtime::read_recording(dir / "dds/master.csv");
  const auto& gain = m.data[static_cast<std::size_t>(m.column("safety_gain"))];
  const auto& t = m.data[static_cast<std::size_t>(m.column("t_s"))];
  std::size_t first_low = gain.size();
  for (std::size_t i = 0; i < gain.size(); ++i)
    if (gain[i] < 1.0) {
      first_low = i;
      break;
    }
  ASSERT_LT(first_low, gain.size()) << "the master never left full gain";
  std::size_t zero = gain.size();
  for (std::size_t i = first_low; i < gain.size(); ++i) {
    EXPECT_LE(gain[i], gain[i - 1] + 1e-12) << "gain must only decrease";
    if (gain[i] == 0.0 && zero == gain.size()) zero = i;
  }
  ASSERT_LT(zero, gain.size()) << "the command never reached zero";
  const double ramp_s = t[zero] - t[first_low];
  std::printf("master: safe state at t = %.3f s, command zero after %.3f s more\n", t[first_low], ramp_s);
  EXPECT_NEAR(ramp_s, 0.2, 0.02);  // safety.ramp_down_s of the trial
  // The slave's rows end before the master entered the safe state (no arrivals for 100 ms).
  const auto sl = runtime::read_recording(dir / "dds/slave.csv");
  const double slave_end = sl.data[static_cast<std::size_t>(sl.column("t_s"))].back();
  EXPECT_NEAR(t[first_low] - slave_end, 0.1, 0.06);
}

TEST(DdsTrial, NodesWithDifferentParametersRefuseToPair) {
  test::Leftovers guard;
  test::TempDir dir("dds-fp");
  const test::Isolation iso(4);
  const auto common = test::cat(iso.sets(), {"--set", "runtime.ready_timeout_s=15", "--output", dir.path()});
  // Two node processes by hand: the slave was given another pole.
  std::vector<pid_t> kids;
  std::vector<std::vector<std::string>> cmds = {test::cat({exe("csc-master"), kTrial}, common),
                                                test::cat({exe("csc-slave"), kTrial, "--set", "design.q=7"}, common)};
  std::vector<test::ProcessResult> res(2);
  std::vector<std::thread> th;
  for (std::size_t i = 0; i < 2; ++i)
    th.emplace_back([&, i] { res[i] = test::run(cmds[i], 40s, dir / ("node" + std::to_string(i) + ".out")); });
  for (auto& x : th) x.join();
  for (std::size_t i = 0; i < 2; ++i) {
    EXPECT_FALSE(res[i].timed_out);
    EXPECT_EQ(res[i].exit_code, 3) << res[i].output;
    EXPECT_NE(res[i].output.find("different trial configuration"), std::string::npos) << res[i].output;
  }
  guard.expect_none();
}

TEST(DdsTrial, TheLeftoverCheckSeesAProcessThisRunStarted) {
  // Positive control for the cleanup checks above: a lone master (waiting for peers that
  // never come) is found as ours, and is gone after the kill.
  test::TempDir dir("dds-left");
  const test::Isolation iso(5);
  const pid_t pid = test::spawn_tagged(
      test::cat({exe("csc-master"), kTrial, "--output", dir.path(), "--set", "runtime.ready_timeout_s=30"}, iso.sets()),
      dir / "master.out");
  bool seen = false;
  for (int i = 0; i < 50 && !seen; ++i) {
    std::this_thread::sleep_for(100ms);
    for (pid_t p : test::our_csc_processes()) seen = seen || p == pid;
  }
  EXPECT_TRUE(seen);
  test::kill_our_csc_processes();
  waitpid(pid, nullptr, 0);
  EXPECT_TRUE(test::our_csc_processes().empty());
}

// The same trial with the slave on Cyclone DDS and the others on Fast DDS (network: per node):
// the two stacks interoperate on the same types and topics, and the result is csc-sim's. That
// the peers really are the other vendor is asserted from discovery data in test_dds_cyclone
// (MixedVendors); here each node's log names the stack it runs.
TEST(DdsTrial, SlaveOnCycloneDdsOthersOnFastDdsMatchTheOfflineSimulation) {
  test::Leftovers guard;
  test::TempDir dir("dds-mixed");
  const test::Isolation iso(6);
  const auto sets = test::cat(with_delay_02(iso.sets()),
                        {"--set", "trial.duration_s=8", "--set", "nodes.slave.network.backend=cyclonedds"});
  const auto launch = test::run(test::cat({exe("csc-launch"), kTrial, "--output", dir / "dds", "--no-live"}, sets), 120s,
                                dir / "launch.out");
  std::printf("%s\n", launch.output.c_str());
  ASSERT_FALSE(launch.timed_out);
  ASSERT_EQ(launch.exit_code, 0) << launch.output;
  guard.expect_none();
  const auto log_of = [&](const char* n) {
    std::ifstream f(dir / (std::string("dds/") + n + ".log"));
    return std::string(std::istreambuf_iterator<char>(f), {});
  };
  EXPECT_NE(log_of("slave").find("cyclonedds domain="), std::string::npos) << log_of("slave");
  EXPECT_NE(log_of("master").find("fastdds domain="), std::string::npos) << log_of("master");

  const auto sim = test::run(test::cat({exe("csc-sim"), kTrial, "--output", dir / "sim", "--no-plot"}, sets), 60s, dir / "sim.out");
  ASSERT_EQ(sim.exit_code, 0) << sim.output;
  const auto dds_slave = runtime::read_recording(dir / "dds/slave.csv");
  const auto sim_slave = runtime::read_recording(dir / "sim/slave.csv");
  const double final_sim = std::abs(sim_slave.final_mean("x_s1", 1.0));
  ASSERT_GT(final_sim, 0.01);
  double worst = 0;
  for (double t = 0.0; t <= 7.9; t += 0.01)
    worst = std::max(worst, std::abs(dds_slave.at("x_s1", t) - sim_slave.at("x_s1", t)));
  std::printf("mixed vendors: x_s1 largest deviation from csc-sim %.3f %% of the final value\n", 100 * worst / final_sim);
  EXPECT_LE(worst, 0.02 * final_sim);
}

namespace {
// Two trials (ids iso_a, iso_b) at once on one DDS domain; returns, per trial, the samples its
// nodes rejected for carrying another trial's fingerprint, and the launchers' exit codes.
struct TwoTrials {
  std::uint64_t foreign[2] = {0, 0};
  int exit_code[2] = {-1, -1};
};
TwoTrials run_two_trials(const test::TempDir& dir, int domain, const std::string& partition_a,
                         const std::string& partition_b) {
  TwoTrials out;
  const std::string ids[2] = {"iso_a", "iso_b"};
  const std::string parts[2] = {partition_a, partition_b};
  pid_t pids[2];
  for (int k = 0; k < 2; ++k)
    pids[k] = test::spawn_tagged({exe("csc-launch"), kTrial, "--output", dir / ids[k], "--no-live", "--set",
                                  "trial.id=" + ids[k], "--set", "trial.duration_s=5", "--set",
                                  "network.domain=" + std::to_string(domain), "--set", "network.partition=" + parts[k]},
                                 dir / (ids[k] + ".out"));
  for (int k = 0; k < 2; ++k) {
    out.exit_code[k] = test::wait_or_kill(pids[k], 90s);
    for (const char* n : {"operator", "master", "slave"}) {
      const auto path = dir / (ids[k] + "/" + n + ".summary.yaml");
      if (!std::filesystem::exists(path)) continue;
      for (const auto& in : YAML::LoadFile(path)["inputs"]) out.foreign[k] += in.second["rejected_fingerprint"].as<std::uint64_t>();
    }
  }
  return out;
}
}  // namespace

// Isolation: two trials on the same domain in different partitions never see each other's
// samples. Positive control: in one partition they do see each other — their nodes meet
// same-named peers of another trial and refuse to pair (exit 3), or reject the other trial's
// samples by fingerprint — so the first half cannot pass for lack of traffic.
TEST(DdsTrial, TwoTrialsOnOneDomainAreIsolatedByPartition) {
  test::Leftovers guard;
  const test::Isolation iso(7);
  {
    test::TempDir dir("dds-iso");
    const auto r = run_two_trials(dir, iso.domain, iso.partition + "-a", iso.partition + "-b");
    for (int k = 0; k < 2; ++k) {
      EXPECT_EQ(r.exit_code[k], 0) << "trial " << k;
      EXPECT_EQ(r.foreign[k], 0u) << "trial " << k << " received samples of the other trial";
    }
    std::printf("separate partitions: foreign samples %llu / %llu\n", static_cast<unsigned long long>(r.foreign[0]),
                static_cast<unsigned long long>(r.foreign[1]));
  }
  guard.expect_none();
  {
    test::TempDir dir("dds-iso-off");
    const auto r = run_two_trials(dir, iso.domain, iso.partition, iso.partition);
    std::printf("one partition (isolation off): foreign samples %llu / %llu, exits %d / %d\n",
                static_cast<unsigned long long>(r.foreign[0]), static_cast<unsigned long long>(r.foreign[1]),
                r.exit_code[0], r.exit_code[1]);
    const bool refused = r.exit_code[0] == 3 || r.exit_code[1] == 3;
    EXPECT_TRUE(refused || r.foreign[0] + r.foreign[1] > 1000u)
        << "with isolation off the trials should have seen each other";
  }
  guard.expect_none();
}

// The delay guard's re-design over DDS (safety.delay_guard.action redesign): Ch 6 designed for
// T = 0.3 s whose links step to 0.5 s. (1) Both at t = 3 s: the master's and the slave's guards
// trip at about 3.6 s; the master (the trial's coordinator) makes its measurement the plan and
// broadcasts it, the slave's request is ignored while it is pending; all three nodes apply it
// (master and slave re-design their gains for the measured 0.5 s, the operator has none to
// re-design), master and slave switch at one trial time, the trial ends clean (exit 0) and
// follows the offline simulation of the same file. (2) The slave's link first (the master's
// 0.4 s later): the slave's guard alone trips, its request reaches the coordinator, whose plan
// (the slave's measurement) every node applies — the master before its own guard could trip.
TEST(DdsTrial, ATrippedDelayGuardReDesignsTheGainsOnEveryNodeAtOneTime) {
  test::Leftovers guard;
  test::TempDir dir("dds-redesign");
  const test::Isolation iso(41);
  const std::string trial = test::source_path("config/ch6_delay.yaml");
  auto sets_for = [&](const std::string& slave_to_master_step_s) {
    return test::cat(iso.sets(),
                     {"--set", "trial.duration_s=9", "--set", "design.T_s=0.3", "--set",
                      "links.master_to_slave.delay={type: piecewise, interpolation: step, points: [[0, 0.3], [3, 0.5]]}",
                      "--set",
                      "links.slave_to_master.delay={type: piecewise, interpolation: step, points: [[0, 0.3], [" +
                          slave_to_master_step_s + ", 0.5]]}",
                      "--set", "safety.delay_guard={band_s: 0.05, hold_s: 0.1, action: redesign}"});
  };
  // Runs the trial into `out`; checks one common re-design; returns the summaries.
  auto run = [&](const std::vector<std::string>& sets, const std::string& out) {
    std::map<std::string, YAML::Node> s;
    const auto launch = test::run(test::cat({exe("csc-launch"), trial, "--output", dir / out, "--no-live"}, sets), 150s,
                                  dir / (out + ".out"));
    std::printf("%s\n", launch.output.c_str());
    EXPECT_FALSE(launch.timed_out);
    EXPECT_EQ(launch.exit_code, 0) << launch.output;
    for (const char* n : {"operator", "master", "slave"}) {
      s[n] = YAML::LoadFile(dir / (out + "/" + n + ".summary.yaml"));
      const YAML::Node r = s[n]["delay_redesigns"];
      std::printf("%s: %d re-design(s), T = %.6f s, switched at t = %.6f s; %s\n", n, r["count"].as<int>(),
                  r["delay_s"].as<double>(), r["at_s"].as<double>(), s[n]["message"].as<std::string>().c_str());
      EXPECT_EQ(r["count"].as<int>(), 1) << n;
      // The tripped node's measurement: the injected 0.5 s, seen at the next period (+ network).
      EXPECT_GE(r["delay_s"].as<double>(), 0.4999) << n;
      EXPECT_LE(r["delay_s"].as<double>(), 0.505) << n;
      EXPECT_EQ(s[n]["exit_code"].as<int>(), 0) << n;
    }
    const double at_m = s["master"]["delay_redesigns"]["at_s"].as<double>(),
                 at_s = s["slave"]["delay_redesigns"]["at_s"].as<double>();
    EXPECT_NEAR(at_m, at_s, 0.0025) << "one switch time (± a period and the start's skew)";
    EXPECT_GT(at_m, 4.0);
    EXPECT_LT(at_m, 4.8);
    EXPECT_EQ(s["master"]["delay_redesigns"]["delay_s"].as<double>(), s["slave"]["delay_redesigns"]["delay_s"].as<double>())
        << "one plan: the same delay on both sides";
    return s;
  };
  const auto sets = sets_for("3");
  run(sets, "dds");
  // The node logs csc-launch keeps (<output>/<process>.log) say whose measurement became the plan.
  EXPECT_NE(test::text_of(dir / "dds/master.log").find("measured by master"), std::string::npos) << "the coordinator's own plan";
  EXPECT_NE(test::text_of(dir / "dds/slave.log").find("gains re-designed for T = 500"), std::string::npos);
  // The offline simulation of the same file re-designs the same way; x_s1 follows it.
  const auto sim = test::run(test::cat({exe("csc-sim"), trial, "--output", dir / "sim", "--no-plot"}, sets), 60s,
                             dir / "sim.out");
  ASSERT_EQ(sim.exit_code, 0) << sim.output;
  EXPECT_NE(sim.output.find("gains re-designed for T = 500.0 ms"), std::string::npos) << sim.output;
  const auto dds = runtime::read_recording(dir / "dds/slave.csv");
  const auto off = runtime::read_recording(dir / "sim/slave.csv");
  const double final_sim = std::abs(off.final_mean("x_s1", 0.5));
  double worst = 0;
  for (double t = 0.5; t < 8.5; t += 0.01) worst = std::max(worst, std::abs(dds.at("x_s1", t) - off.at("x_s1", t)));
  std::printf("re-designed trial: x_s1 largest deviation from csc-sim %.3g rad (final %.4g)\n", worst, final_sim);
  EXPECT_GT(final_sim, 0.01) << "the slave moved";
  EXPECT_LE(worst, 0.03 * final_sim);

  run(sets_for("3.4"), "request");
  const std::string log = test::text_of(dir / "request/master.log");
  EXPECT_NE(log.find("measured by slave"), std::string::npos) << "the slave's request became the plan: " << log;
  guard.expect_none();
}
