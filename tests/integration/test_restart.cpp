// Restarts and emergency stops over Fast DDS on loopback: operator, master and slave as three
// processes. Restart: the slave is SIGKILLed mid-trial and started again. The master ramps to zero (safe state), recognises
// the new incarnation, and re-engages it without a jump; the new slave process joins the
// running trial (no Ready/Start) on the trial's clock, and tracks the master again by the end.
#include <gtest/gtest.h>
#include <yaml-cpp/yaml.h>

#include <algorithm>
#include <cmath>
#include <filesystem>
#include <fstream>
#include <iterator>
#include <map>
#include <thread>

#include "runtime/recording.hpp"
#include "support/dds_trial.hpp"
#include "support/process.hpp"
#include "support/reference.hpp"

using namespace csc;
using namespace std::chrono_literals;

namespace {

// Ch 6 with T = 0.5 s both ways and a constant 1 N operator force: a unique steady state
// (x_s1 = x_m1 = 0.02045 rad) reached in ~6 s, so the slave's recovery is measurable.
const std::string kTrial = test::source_path("config/ch6_delay.yaml");
constexpr double kDuration = 20;        // s
constexpr double kPeriod = 1e-3;        // s (trial.rate_hz 1000)
constexpr double kTimeout = 0.1, kRampDown = 0.2, kRampIn = 1.0;  // safety, s (set below)
constexpr double kLimit = 5.0;          // master's device input limit, N·m (set below)

std::string exe(const std::string& name) { return test::binary_path("nodes/" + name); }



const std::vector<double>& col(const runtime::Recording& r, const std::string& name) {
  const int c = r.column(name);
  if (c < 0) throw std::runtime_error(r.path + ": no column " + name);
  return r.data[static_cast<std::size_t>(c)];
}

}  // namespace

TEST(Restart, KilledSlaveRestartsJoinsAndIsReengagedWithoutAJump) {
  test::Leftovers guard;  // kills every csc process of this run and removes its shm files, even on failure
  test::TempDir dir("restart");
  const test::Isolation iso(11);
  // The safety and limit values of the constants above.
  const auto sets = test::cat(
      iso.sets(), {"--set", "trial.duration_s=" + std::to_string(static_cast<int>(kDuration)), "--set",
                   "safety.peer_timeout_s=0.1", "--set",
                   "safety.ramp_down_s=0.2", "--set", "safety.reengage_ramp_s=1.0", "--set", "safety.reengage_hold_s=0.25",
                   "--set", "nodes.master.device.input_limit=5", "--set", "runtime.ready_timeout_s=30"});
  auto node = [&](const std::string& role, const std::string& out) {
    return test::cat({exe("csc-" + role), kTrial, "--output", out}, sets);
  };
  const pid_t op = test::spawn_tagged(node("operator", dir / "run"), dir / "operator.out");
  const pid_t master = test::spawn_tagged(node("master", dir / "run"), dir / "master.out");
  const pid_t slave = test::spawn_tagged(node("slave", dir / "run"), dir / "slave.out");

  // Kill the slave (no goodbye) once it has run 5 s (converged); bounded wait.
  bool ran = false;
  for (int i = 0; i < 600 && !ran; ++i) {
    std::this_thread::sleep_for(100ms);
    ran = test::lines_of(dir / "run/slave.csv") > 5000;
  }
  ASSERT_TRUE(ran) << "the trial never ran: " << test::text_of(dir / "master.out");
  kill(slave, SIGKILL);
  EXPECT_EQ(test::wait_or_kill(slave, 10s), 128 + SIGKILL);
  // Leave the master in its safe state for a while, then start the slave again: a new process,
  // a new incarnation id; it must join the running trial without any Start command.
  std::this_thread::sleep_for(1500ms);
  const pid_t slave2 = test::spawn_tagged(node("slave", dir / "restarted"), dir / "slave2.out");

  const int master_code = test::wait_or_kill(master, 60s);
  const int slave2_code = test::wait_or_kill(slave2, 30s);
  const int op_code = test::wait_or_kill(op, 30s);
  const std::string mlog = test::text_of(dir / "master.out"), s2log = test::text_of(dir / "slave2.out");
  std::printf("--- master ---\n%s--- restarted slave ---\n%s", mlog.c_str(), s2log.c_str());
  EXPECT_EQ(master_code, 0) << "a master that re-engaged its peer and finished cleanly exits 0";
  EXPECT_EQ(slave2_code, 0);
  EXPECT_EQ(op_code, 0);
  EXPECT_NE(s2log.find("joining it"), std::string::npos) << "the restarted slave did not join the running trial";
  guard.expect_none();

  // Summaries: the master saw one restart on its slave input, one loss, one re-engagement.
  const YAML::Node ms = YAML::LoadFile(dir / "run/master.summary.yaml");
  EXPECT_EQ(ms["exit_code"].as<int>(), 0);
  EXPECT_EQ(ms["fault"].as<std::string>(), "none");
  EXPECT_EQ(ms["inputs"]["slave_composite"]["restarts"].as<int>(), 1);
  EXPECT_EQ(ms["inputs"]["slave_composite"]["peer_losses"].as<int>(), 1);
  EXPECT_EQ(ms["inputs"]["operator_force"]["restarts"].as<int>(), 0);
  EXPECT_EQ(ms["engagement"]["peer_losses"].as<int>(), 1);
  EXPECT_EQ(ms["engagement"]["reengagements"].as<int>(), 1);
  EXPECT_NE(ms["message"].as<std::string>().find("re-engaged"), std::string::npos) << ms["message"].as<std::string>();
  const YAML::Node ss = YAML::LoadFile(dir / "restarted/slave.summary.yaml");
  EXPECT_TRUE(ss["engagement"]["joined_running_trial"].as<bool>());
  EXPECT_EQ(ss["exit_code"].as<int>(), 0);

  const auto m = runtime::read_recording(dir / "run/master.csv");
  const auto old_slave = runtime::read_recording(dir / "run/slave.csv");
  const auto new_slave = runtime::read_recording(dir / "restarted/slave.csv");
  const auto& t = col(m, "t_s");
  const auto& gain = col(m, "safety_gain");
  const auto& cmd = col(m, "command_1");
  const auto& u_law = col(m, "u_m");  // the law's command before the safety layer
  ASSERT_GT(t.size(), 15000u);

  // (1) Loss: from the old slave's last row, the master's command reaches zero within
  // peer_timeout + ramp_down (+ 80 ms: rows the killed slave had not flushed — its recorder
  // writes every 20 ms — and scheduling jitter), the ramp itself taking ramp_down_s,
  // monotonically, each step at most L·period/ramp_down (a ramp of a command within ±L).
  const double slave_end = col(old_slave, "t_s").back();
  std::size_t low = t.size(), zero = t.size();
  for (std::size_t i = 1; i < t.size(); ++i)
    if (t[i] > slave_end && gain[i] < 1.0) {
      low = i;
      break;
    }
  ASSERT_LT(low, t.size()) << "the master never entered its safe state";
  for (std::size_t i = low; i < t.size() && zero == t.size(); ++i)
    if (cmd[i] == 0.0 && gain[i] == 0.0) zero = i;
  ASSERT_LT(zero, t.size()) << "the master's command never reached zero";
  double max_down_step = 0;
  for (std::size_t i = low; i <= zero; ++i) {
    EXPECT_LE(std::abs(cmd[i]), std::abs(cmd[i - 1]) + 1e-12) << "the ramp-down must not grow, t = " << t[i];
    max_down_step = std::max(max_down_step, std::abs(cmd[i] - cmd[i - 1]));
  }
  std::printf("loss: slave's last row t = %.3f s, master safe at %.3f s, command zero at %.3f s; largest step %.3g\n",
              slave_end, t[low], t[zero], max_down_step);
  EXPECT_LE(t[zero] - slave_end, kTimeout + kRampDown + 0.08);
  EXPECT_NEAR(t[zero] - t[low], kRampDown, 0.01);
  EXPECT_LE(max_down_step, kLimit * kPeriod / kRampDown + 1e-9);

  // (2) Re-engagement: the gain ramps 0 → 1 over reengage_ramp_s, after the new slave started.
  std::size_t up = t.size(), full = t.size();
  for (std::size_t i = zero; i < t.size(); ++i)
    if (gain[i] > 0.0) {
      up = i;
      break;
    }
  ASSERT_LT(up, t.size()) << "the master never re-engaged";
  for (std::size_t i = up; i < t.size(); ++i)
    if (gain[i] == 1.0) {
      full = i;
      break;
    }
  ASSERT_LT(full, t.size());
  const double slave2_start = col(new_slave, "t_s").front();
  std::printf("re-engagement: new slave's first row t = %.3f s, ramp-in %.3f .. %.3f s\n", slave2_start, t[up], t[full]);
  EXPECT_GT(t[up], slave2_start) << "re-engaged before the restarted slave ran";
  EXPECT_NEAR(t[full] - t[up], kRampIn, 0.01);
  // Bumpless, row by row: cmd = g·u with g = (t − t_up−1)/ramp, so
  //   Δcmd_i = g_i Δu_i + Δg_i u_i−1,  |Δcmd_i| ≤ |Δu_i| + |u_i−1|·Δt_i/ramp   (0 ≤ g ≤ 1),
  // u being the law's own column (before the safety layer); Δt_i covers skipped deadlines.
  // The bound is tight (equality when g → 1 and the terms align), so it gets 0.1 % + 1e-8 for
  // the CSV's 9 significant digits. A switched coupling would instead step by |u(t_up)| at once.
  double max_step = 0, max_bound = 0, worst_ratio = 0;
  int violations = 0;
  for (std::size_t i = up; i <= full; ++i) {
    const double step = std::abs(cmd[i] - cmd[i - 1]);
    const double bound =
        (std::abs(u_law[i] - u_law[i - 1]) + std::abs(u_law[i - 1]) * (t[i] - t[i - 1]) / kRampIn) * 1.001 + 1e-8;
    if (step > bound && violations++ < 5) ADD_FAILURE() << "step " << step << " > bound " << bound << " at t = " << t[i];
    max_step = std::max(max_step, step);
    max_bound = std::max(max_bound, bound);
    worst_ratio = std::max(worst_ratio, step / bound);
  }
  const double switched = std::abs(u_law[up]);
  std::printf("ramp-in: largest command step %.4g (per-row bound up to %.4g, worst step/bound %.3f); a switch would step "
              "%.4g; device limit %.1f\n",
              max_step, max_bound, worst_ratio, switched, kLimit);
  EXPECT_EQ(violations, 0);
  EXPECT_LE(max_step, kLimit * kPeriod / kRampIn * 2) << "small against the device limit too";
  EXPECT_GT(switched, 10 * max_step) << "positive control: switching the coupling on would have been a jump";

  // (3) Tracking again by the end: x_s1 ≈ (λ_m/λ_s) x_m1 (λ_m = λ_s = 1), within 3 % over the
  // last second, and at the steady state the offline simulation of the same file reaches
  // without any restart (the loop's equilibrium for 1 N is unique), within 5 %.
  const auto sim = test::run(test::cat({exe("csc-sim"), kTrial, "--output", dir / "sim", "--no-plot"}, sets), 60s,
                             dir / "sim.out");
  ASSERT_EQ(sim.exit_code, 0) << sim.output;
  const double xs_sim = runtime::read_recording(dir / "sim/slave.csv").final_mean("x_s1", 1.0);
  const double xm = m.final_mean("x_m1", 1.0), xs = new_slave.final_mean("x_s1", 1.0);
  std::printf("end: x_m1 %.5f rad, x_s1 %.5f rad (ratio %.4f); csc-sim x_s1 %.5f rad\n", xm, xs, xs / xm, xs_sim);
  ASSERT_GT(std::abs(xm), 1e-3);
  EXPECT_NEAR(xs, 1.0 * xm, 0.03 * std::abs(xm));
  EXPECT_NEAR(xs, xs_sim, 0.05 * std::abs(xs_sim));
  EXPECT_NEAR(col(new_slave, "t_s").back(), t.back(), 0.05) << "the joined slave ends with the trial";
}

// Emergency stop over DDS: csc-estop sent mid-trial reaches every node (three processes
// started by csc-launch); each zeroes its device at once — its last recorded period has command
// 0 and safety gain 0 — flushes its recording, writes its summary and exits with code 5; the
// nodes stop within a few periods of each other, long before the trial's end; no csc process
// and no shared-memory file of this run is left.
TEST(EStop, EveryNodeZeroesItsDeviceFlushesAndExits) {
  test::Leftovers guard;
  test::TempDir dir("estop");
  const test::Isolation iso(13);
  const auto sets = test::cat(iso.sets(), {"--set", "trial.duration_s=20", "--set", "runtime.ready_timeout_s=30"});
  const pid_t launch = test::spawn_tagged(
      test::cat({exe("csc-launch"), kTrial, "--output", dir / "run", "--no-live"}, sets), dir / "launch.out");
  bool ran = false;
  for (int i = 0; i < 600 && !ran; ++i) {
    std::this_thread::sleep_for(100ms);
    ran = test::lines_of(dir / "run/master.csv") > 2500 && test::lines_of(dir / "run/slave.csv") > 2500;
  }
  ASSERT_TRUE(ran) << "the trial never ran: " << test::text_of(dir / "launch.out");

  const auto t_send = std::chrono::steady_clock::now();
  const auto estop = test::run(test::cat({exe("csc-estop"), kTrial, "--reason", "test"}, sets), 30s, dir / "estop.out");
  const int launch_code = test::wait_or_kill(launch, 30s);
  const double launch_done_s = std::chrono::duration<double>(std::chrono::steady_clock::now() - t_send).count();
  const std::string launch_out = test::text_of(dir / "launch.out");
  std::printf("--- csc-estop ---\n%s--- csc-launch ---\n%s", estop.output.c_str(), launch_out.c_str());
  EXPECT_EQ(estop.exit_code, 0) << "every node acknowledges";
  EXPECT_NE(estop.output.find("3 of 3 nodes acknowledged"), std::string::npos);
  EXPECT_EQ(launch_code, 5) << "nodes ended in the safe state";
  EXPECT_LT(launch_done_s, 10.0) << "every process exits soon after the stop (the trial had ~17 s left)";
  EXPECT_GT(launch_done_s, 1.0) << "stopped nodes keep reporting for 1.5 s so that a late csc-estop sees them";
  guard.expect_none();

  std::vector<double> stop_t;
  for (const char* n : {"operator", "master", "slave"}) {
    const YAML::Node s = YAML::LoadFile(dir / (std::string("run/") + n + ".summary.yaml"));
    EXPECT_EQ(s["exit_code"].as<int>(), 5) << n;
    const std::string msg = s["message"].as<std::string>();
    EXPECT_EQ(msg.rfind("emergency stop from csc-estop (test", 0), 0u) << n << ": " << msg;
    EXPECT_NE(msg.find(" at t = "), std::string::npos) << n << ": stopped in the loop: " << msg;
    EXPECT_TRUE(s["device_zeroed"].as<bool>()) << n;
    EXPECT_EQ(s["recording"]["dropped"].as<int>(), 0) << n;
    const auto rec = runtime::read_recording(dir / (std::string("run/") + n + ".csv"));
    const auto& t = col(rec, "t_s");
    const auto& cmd = col(rec, "command_1");
    const auto& gain = col(rec, "safety_gain");
    ASSERT_GT(t.size(), 2500u) << n;
    EXPECT_EQ(t.size(), s["recording"]["rows"].as<std::size_t>()) << n << ": every row written is in the file (flushed)";
    EXPECT_EQ(cmd.back(), 0.0) << n << ": the last period commands zero";
    EXPECT_EQ(gain.back(), 0.0) << n;
    EXPECT_LT(t.back(), 15.0) << n << ": stopped long before the trial's end";
    stop_t.push_back(t.back());
    if (std::string(n) != "operator") {
      double driven = 0;  // positive control: the device was driven before the stop
      for (std::size_t i = 0; i + 1 < cmd.size(); ++i) driven = std::max(driven, std::abs(cmd[i]));
      EXPECT_GT(driven, 1e-3) << n << ": the device was never driven, so 'zeroed' would prove nothing";
    }
  }
  const double spread = *std::max_element(stop_t.begin(), stop_t.end()) - *std::min_element(stop_t.begin(), stop_t.end());
  std::printf("e-stop: nodes' last rows at t = %.3f / %.3f / %.3f s (spread %.1f ms); launcher done %.2f s after csc-estop "
              "started\n",
              stop_t[0], stop_t[1], stop_t[2], spread * 1e3, launch_done_s);
  EXPECT_LT(spread, 0.1) << "nodes relay the command: every node stops within a few periods (without the relay: 0.55 s once)";
}

// The loop watchdog over DDS: busy work injected into the slave's loop from t = 1 s (every
// tick 1.5 ms longer than its 1 ms period) makes every tick overrun; after 20 in a row
// (runtime.max_consecutive_overruns) the slave zeroes its device, records that period and exits
// 5; its master sees the peer lost and ramps to zero. Before the injection the slave ran
// normally (positive control: no overrun streak near the limit).
TEST(LoopWatchdog, ABusySlaveStopsSafelyAfterNConsecutiveOverruns) {
  test::Leftovers guard;
  test::TempDir dir("watchdog");
  const test::Isolation iso(14);
  const auto sets = test::cat(iso.sets(), {"--set", "trial.duration_s=4", "--set", "runtime.max_consecutive_overruns=20",
                                           "--set", "nodes.slave.inject_busy.from_s=1.0", "--set",
                                           "nodes.slave.inject_busy.extra_us=1500"});
  const auto launch = test::run(test::cat({exe("csc-launch"), kTrial, "--output", dir / "run", "--no-live"}, sets), 90s,
                                dir / "launch.out");
  std::printf("%s", launch.output.c_str());
  EXPECT_EQ(launch.exit_code, 5);
  guard.expect_none();

  const YAML::Node s = YAML::LoadFile(dir / "run/slave.summary.yaml");
  EXPECT_EQ(s["exit_code"].as<int>(), 5);
  const std::string msg = s["message"].as<std::string>();
  EXPECT_NE(msg.find("loop watchdog: 20 overruns in a row (runtime.max_consecutive_overruns 20)"), std::string::npos) << msg;
  EXPECT_EQ(s["loop"]["max_consecutive_overruns"].as<int>(), 20);
  EXPECT_EQ(s["loop"]["watchdog_consecutive_overruns"].as<int>(), 20);
  const auto rec = runtime::read_recording(dir / "run/slave.csv");
  const auto& t = col(rec, "t_s");
  const auto& cmd = col(rec, "command_1");
  ASSERT_GT(t.size(), 900u) << "the slave ran normally until the injection";
  EXPECT_EQ(cmd.back(), 0.0) << "the last period commands zero";
  EXPECT_EQ(col(rec, "safety_gain").back(), 0.0);
  double driven = 0;
  for (std::size_t i = 0; i + 1 < cmd.size(); ++i) driven = std::max(driven, std::abs(cmd[i]));
  EXPECT_GT(driven, 1e-3) << "positive control: the device was driven before the stop";
  // 20 ticks of ≥ 1.5 ms each after t = 1 s: the stop comes 30 ms later, bounded by 0.3 s (stalls).
  std::printf("watchdog: slave stopped at t = %.3f s (injection from 1.000 s)\n", t.back());
  EXPECT_GT(t.back(), 1.0 + 20 * 1.5e-3 - 2e-3);
  EXPECT_LT(t.back(), 1.3);

  const YAML::Node m = YAML::LoadFile(dir / "run/master.summary.yaml");
  EXPECT_EQ(m["fault"].as<std::string>(), "peer lost") << m["message"].as<std::string>();
  EXPECT_LE(m["loop"]["max_consecutive_overruns"].as<int>(), 5) << "the master's own loop kept its rate";
}

// Faults during a trial over Fast DDS (three processes, ch6_delay, T = 0.5 s both ways):
// 20 % random loss on both links, a delay spike on master→slave (0.5 → 0.65 s for 0.5 s from
// t = 4 s, inside the design's delay margin), uniform jitter ±3 ms on slave→master (samples
// overtake each other), and master and slave each sending 2 % NaN samples, 2 % duplicates and
// 2 % out-of-order samples from t = 1 s to 9 s. The loops keep their rate; every NaN is rejected,
// duplicates and overtaken samples are discarded, each counted; no NaN reaches a device; no
// peer is declared lost; the trial reaches the steady state x_s = (λ_m/λ_s)·x_m that csc-sim
// reaches for the same file (where the same faults are drawn from the same seeds).
TEST(FaultInjection, LossSpikesDuplicatesReorderingAndNaNsAreDiscardedAndTheTrialStaysStable) {
  test::Leftovers guard;
  test::TempDir dir("faults");
  const test::Isolation iso(15);
  const std::string trial = dir / "faults.yaml";
  {
    std::ofstream f(trial);
    f << test::text_of(kTrial) << R"(
links:
  master_to_slave:
    delay:
      type: piecewise
      interpolation: step
      points: [[0, 0.5], [4, 0.65], [4.5, 0.5]]
      loss: {probability: 0.2}
      seed: 3
  slave_to_master:
    delay:
      T_s: 0.5
      jitter: {type: uniform, half_width_s: 0.003}
      loss: {probability: 0.2}
      seed: 4
)";
  }
  constexpr double kP = 0.02, kFor = 8.0, kDur = 14.0;  // the inject_faults and duration set below
  std::vector<std::string> sets = test::cat(iso.sets(), {"--set", "trial.duration_s=14", "--set", "nodes.master.device.input_limit=5"});
  for (const char* n : {"master", "slave"})
    for (const std::string kv : {"from_s=1", "for_s=8", "nonfinite=0.02", "reorder=0.02", "duplicate=0.02"})
      sets = test::cat(sets, {"--set", std::string("nodes.") + n + ".inject_faults." + kv});

  // The design says the loop is stable at the largest delays of these links (the report
  // analyses time-varying links at their maximum): checked, not assumed.
  const auto design = test::run(test::cat({exe("csc-design"), trial, "--format", "yaml"}, sets), 120s, dir / "design.out");
  ASSERT_EQ(design.exit_code, 0) << design.output;
  const YAML::Node report = YAML::Load(design.output);
  ASSERT_TRUE(report["delayed_verdict"]) << design.output;
  ASSERT_EQ(report["delayed_verdict"].as<std::string>(), "stable") << design.output;

  const auto launch = test::run(test::cat({exe("csc-launch"), trial, "--output", dir / "run", "--no-live"}, sets), 120s,
                                dir / "launch.out");
  std::printf("%s", launch.output.c_str());
  ASSERT_EQ(launch.exit_code, 0) << launch.output;
  guard.expect_none();

  const double injected_window = kFor * 1000;  // samples per output stream in the window
  const double sd = std::sqrt(injected_window * kP * (1 - kP));
  std::map<std::string, YAML::Node> sum;
  for (const char* n : {"operator", "master", "slave"}) {
    sum[n] = YAML::LoadFile(dir / (std::string("run/") + n + ".summary.yaml"));
    EXPECT_EQ(sum[n]["exit_code"].as<int>(), 0) << n;
    EXPECT_EQ(sum[n]["fault"].as<std::string>(), "none") << n << ": " << sum[n]["message"].as<std::string>();
    EXPECT_EQ(sum[n]["engagement"]["peer_losses"].as<int>(), 0) << n << ": 20 % loss is no peer loss";
    // The loop kept its rate: about duration × 1 kHz ticks, no long overrun streak.
    EXPECT_NEAR(sum[n]["loop"]["ticks"].as<double>(), kDur * 1000, 0.02 * kDur * 1000) << n;
    EXPECT_LT(sum[n]["loop"]["max_consecutive_overruns"].as<int>(), 50) << n;
  }
  for (const char* n : {"master", "slave"}) {
    const YAML::Node inj = sum[n]["injected_send_faults"];
    const double outputs = inj["streams"].as<double>();  // each output stream draws per sample
    ASSERT_GE(outputs, 1) << n;
    for (const char* k : {"nonfinite", "reordered", "duplicated"}) {
      const double v = inj[k].as<double>();
      EXPECT_NEAR(v, outputs * injected_window * kP, 5 * std::sqrt(outputs) * sd) << n << " " << k;
      EXPECT_GT(v, 0) << "positive control: faults were injected";
    }
  }
  // Receivers: per input from a faulty peer, what was discarded and why. Every output of a
  // sender has one consumer (master → slave and operator, slave → master), so the sums over all
  // receivers' inputs from a sender match what the sender injected.
  auto from_peer = [&](const std::string& tx, const char* key, const std::string& only_rx = "") {
    double total = 0;
    for (const auto& [rx, node] : sum)
      if (only_rx.empty() || rx == only_rx)
        for (const auto& in : node["inputs"])
          if (in.second["peer"].as<std::string>() == tx) total += in.second[key].as<double>();
    return total;
  };
  for (const auto& [tx, rx] : {std::pair<std::string, std::string>{"master", "slave"}, {"slave", "master"}}) {
    const YAML::Node inj = sum[tx]["injected_send_faults"];
    const double nan_sent = inj["nonfinite"].as<double>(), dup_sent = inj["duplicated"].as<double>(),
                 reo_sent = inj["reordered"].as<double>();
    const double nan_rx = from_peer(tx, "rejected_nonfinite"), dup_rx = from_peer(tx, "duplicates"),
                 ovt_rx = from_peer(tx, "overtaken");
    // The 20 % loss is injected on the master↔slave links only.
    const double lost = from_peer(tx, "lost_injected", rx), recv = from_peer(tx, "received", rx),
                 rej = from_peer(tx, "rejected_nonfinite", rx);
    std::printf("from %s: NaN rejected %g (sent %g), duplicates %g (sent %g), overtaken %g (reordered %g); at %s: "
                "received %g, lost by injection %g (%.1f %%)\n",
                tx.c_str(), nan_rx, nan_sent, dup_rx, dup_sent, ovt_rx, reo_sent, rx.c_str(), recv, lost,
                100 * lost / (recv - rej));
    EXPECT_LE(nan_rx, nan_sent);
    EXPECT_GE(nan_rx, 0.95 * nan_sent) << "every NaN sample is rejected";
    EXPECT_LE(dup_rx, dup_sent);
    if (tx == "master") {  // master → slave: no jitter, so a duplicate follows its original
      EXPECT_GT(dup_rx, 0.3 * dup_sent) << "duplicates (both copies past the 20 % loss) are discarded and counted";
      EXPECT_GT(ovt_rx, 0.3 * reo_sent) << "out-of-order samples are discarded and counted";
    } else {  // slave → master: the ±3 ms jitter reorders too; a late copy is often behind a newer sample
      EXPECT_GT(dup_rx, 0) << "duplicates are discarded and counted";
      EXPECT_GT(ovt_rx, reo_sent) << "jitter and reordering: overtaken samples are discarded and counted";
    }
    EXPECT_NEAR(lost / (recv - rej), 0.2, 0.02) << "the injected loss rate";
  }
  // No NaN and nothing above the limit ever reached a device.
  for (const char* n : {"master", "slave"}) {
    const auto rec = runtime::read_recording(dir / (std::string("run/") + n + ".csv"));
    const auto& cmd = col(rec, "command_1");
    double peak = 0;
    for (double c : cmd) {
      ASSERT_TRUE(std::isfinite(c)) << n;
      peak = std::max(peak, std::abs(c));
    }
    if (std::string(n) == "master") EXPECT_LE(peak, 5.0);
  }
  // Stable where the design says so: the steady state of the loop, and the same as csc-sim's.
  const auto sim = test::run(test::cat({exe("csc-sim"), trial, "--output", dir / "sim", "--no-plot"}, sets), 60s, dir / "sim.out");
  ASSERT_EQ(sim.exit_code, 0) << sim.output;
  const double xm = runtime::read_recording(dir / "run/master.csv").final_mean("x_m1", 1.0);
  const double xs = runtime::read_recording(dir / "run/slave.csv").final_mean("x_s1", 1.0);
  const double xs_sim = runtime::read_recording(dir / "sim/slave.csv").final_mean("x_s1", 1.0);
  std::printf("end: x_m1 %.5f rad, x_s1 %.5f rad; csc-sim x_s1 %.5f rad\n", xm, xs, xs_sim);
  ASSERT_GT(std::abs(xm), 1e-3);
  EXPECT_NEAR(xs, 1.0 * xm, 0.03 * std::abs(xm));
  EXPECT_NEAR(xs, xs_sim, 0.05 * std::abs(xs_sim));
}
