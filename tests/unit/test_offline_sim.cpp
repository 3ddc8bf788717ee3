// csc-sim reproduces the thesis' Ch 6 simulations (tests/reference/gains.yaml) with the very
// NodeRuntime, laws and devices the DDS nodes run; a wrong delay fails the comparison.
#include <gtest/gtest.h>

#include <cmath>
#include <random>

#include "config/number_text.hpp"
#include "control/architectures/csc_bilateral.hpp"
#include "design/design_error.hpp"
#include "runtime/offline_sim.hpp"
#include "runtime/recording.hpp"
#include "runtime/trial.hpp"
#include "support/reference.hpp"

using namespace csc;

namespace {

struct SimRun {
  runtime::Recording master, slave, op;
};

SimRun simulate(const std::string& config, const std::vector<std::string>& overrides, const test::TempDir& dir) {
  auto trial = runtime::load_trial(test::source_path(config), overrides);
  const auto res = runtime::simulate(*trial, {dir.path(), -1, 0});
  EXPECT_TRUE(res.faults.empty());
  return {runtime::read_recording(dir / "master.csv"), runtime::read_recording(dir / "slave.csv"),
          runtime::read_recording(dir / "operator.csv")};
}

// Printed values have 4-5 digits: 0.5 % relative, plus half a unit of the last printed digit.
bool close(double sim, double ref) { return std::abs(sim - ref) <= 0.005 * std::abs(ref) + 5e-6; }

// Every reference point and final value of `case_id`; returns how many were out of tolerance.
int compare_with_reference(const SimRun& r, const std::string& case_id, bool report) {
  const YAML::Node ref = test::reference_simulation(case_id);
  int bad = 0;
  for (const auto& p : ref["points"]) {
    const double t = p[0].as<double>(), xm = p[1].as<double>(), xs = p[2].as<double>();
    const double sm = r.master.at("x_m1", t), ss = r.slave.at("x_s1", t);
    if (!close(sm, xm) || !close(ss, xs)) {
      ++bad;
      if (report) ADD_FAILURE() << case_id << " t=" << t << ": x_m1 " << sm << " vs " << xm << ", x_s1 " << ss << " vs " << xs;
    }
  }
  const YAML::Node f = ref["final"];
  const double fin[] = {r.master.final_mean("x_m1", 1.0), r.slave.final_mean("x_s1", 1.0), r.slave.final_mean("F_e", 1.0),
                        f["F_r"] ? r.master.final_mean("F_r", 1.0) : f["F_e"].as<double>()};
  const double want[] = {f["x_m1"].as<double>(), f["x_s1"].as<double>(), f["F_e"].as<double>(),
                         f["F_r"] ? f["F_r"].as<double>() : f["F_e"].as<double>()};
  for (int i = 0; i < 4; ++i)
    if (!close(fin[i], want[i])) {
      ++bad;
      if (report) ADD_FAILURE() << case_id << " final value " << i << ": " << fin[i] << " vs " << want[i];
    }
  return bad;
}

}  // namespace

TEST(OfflineSim, ReproducesEq645WithoutDelay) {
  test::TempDir dir("sim645");
  const SimRun r = simulate("config/ch6_nodelay.yaml", {}, dir);
  EXPECT_EQ(compare_with_reference(r, "eq6.45", true), 0);
}

TEST(OfflineSim, ReproducesEq647WithHalfSecondDelay) {
  test::TempDir dir("sim647");
  const SimRun r = simulate("config/ch6_delay.yaml", {}, dir);
  EXPECT_EQ(compare_with_reference(r, "eq6.47", true), 0);
  // The composite channels really arrive T = 0.5 s late (exact in the simulator).
  EXPECT_NEAR(r.slave.final_mean("master_composite_delay_ms", 1.0), 500.0, 1e-6);
  EXPECT_NEAR(r.master.final_mean("slave_composite_delay_ms", 1.0), 500.0, 1e-6);
}

TEST(OfflineSim, AWrongDelayFailsTheComparison) {
  {
    // Designed and injected for 0.4 s instead of 0.5 s.
    test::TempDir dir("simwrong");
    const SimRun r = simulate("config/ch6_delay.yaml", {"design.T_s=0.4"}, dir);
    EXPECT_GT(compare_with_reference(r, "eq6.47", false), 2);
  }
  {
    // Designed for 0.5 s but the channel delays by 0.4 s: the trajectory differs as well.
    test::TempDir dir("simwrong2");
    const SimRun r = simulate("config/ch6_delay.yaml",
                           {"links.master_to_slave.delay.T_s=0.4", "links.slave_to_master.delay.T_s=0.4"}, dir);
    EXPECT_GT(compare_with_reference(r, "eq6.47", false), 0);
  }
}

TEST(OfflineSim, MotionScalingAndFullReflectionAtSteadyState) {
  // Eq (6.46)'s scenario: λ_s = 2, k_f = 1/λ_s, p = b_m r_m (full reflection), T = 0.
  test::TempDir dir("simscale");
  const SimRun r = simulate("config/ch6_nodelay.yaml",
                         {"design.lambda_s=2", "design.k_f=0.5", "design.p=full_reflection"}, dir);
  const double xm = r.master.final_mean("x_m1", 1.0), xs = r.slave.final_mean("x_s1", 1.0);
  EXPECT_NEAR(xs, (1.0 / 2.0) * xm, 1e-4 * xm);  // x_s = (λ_m/λ_s) x_m, Eq (6.23)
  const double F_m = r.master.final_mean("F_m", 1.0), F_r = r.master.final_mean("F_r", 1.0);
  EXPECT_NEAR(F_r / F_m, 1.0, 1e-3);  // the operator feels the environment fully
  // Force balance: F_r = k_f λ_s F_e.
  EXPECT_NEAR(F_r, 0.5 * 2.0 * r.slave.final_mean("F_e", 1.0), 1e-3);
}

TEST(OfflineSim, ReflectedForceOpposesTheOperatorAndHasThePredictedRatio) {
  test::TempDir dir("simrefl");
  const SimRun r = simulate("config/ch6_delay.yaml", {}, dir);
  const double F_m = r.op.final_mean("F_m", 1.0), render = r.op.final_mean("F_render", 1.0);
  EXPECT_GT(F_m, 0);
  EXPECT_LT(render, 0);  // the device pushes back against the operator
  const double b_m = 0.2656, r_m = 50, p = 1.7, T = 0.5;
  EXPECT_NEAR(-render / F_m, b_m * r_m / (p * (1 + T * b_m * r_m)), 2e-4);
}

// The delay guard (safety.delay_guard) on the offline simulator, Ch 6 with T = 0.5 s: the
// master→slave delay steps to 0.7 s for samples arriving from t = 3 s, so the slave sees them
// from t = 3.7 s with 0.7 s, 0.2 s outside the design delay. With a band of ±0.05 s and a hold
// of 0.1 s the slave enters its safe state at 3.8 s (± a period) and its command ramps to
// zero over safety.ramp_down_s (0.2 s); the master, whose input keeps 0.5 s, stays engaged.
// Positive controls: the same step inside the band (0.52 s), and no guard, both run clean.
TEST(OfflineSim, DelayGuardStopsTheNodeWhoseDelayLeftTheDesignBand) {
  auto run = [](const std::string& step_to, bool guard, const test::TempDir& dir) {
    std::vector<std::string> o = {"trial.duration_s=5",
                                  "links.master_to_slave.delay.type=piecewise",
                                  "links.master_to_slave.delay.interpolation=step",
                                  "links.master_to_slave.delay.points=[[0, 0.5], [3, " + step_to + "]]"};
    if (guard) {
      o.push_back("safety.delay_guard.band_s=0.05");
      o.push_back("safety.delay_guard.hold_s=0.1");
    }
    auto trial = runtime::load_trial(test::source_path("config/ch6_delay.yaml"), o);
    return runtime::simulate(*trial, {dir.path(), -1, 0});
  };
  test::TempDir out("guard_out"), in("guard_in"), off("guard_off");
  const auto r = run("0.7", true, out);
  ASSERT_EQ(r.faults.size(), 1u);
  EXPECT_NE(r.faults[0].find("slave"), std::string::npos) << r.faults[0];
  EXPECT_NE(r.faults[0].find("delay out of band"), std::string::npos) << r.faults[0];
  const auto slave = runtime::read_recording(out / "slave.csv");
  const auto& t = slave.data[static_cast<std::size_t>(slave.column("t_s"))];
  const auto& g = slave.data[static_cast<std::size_t>(slave.column("safety_gain"))];
  double first_below = -1, zero_at = -1;
  for (std::size_t i = 0; i < t.size(); ++i) {
    if (first_below < 0 && g[i] < 1.0) first_below = t[i];
    if (zero_at < 0 && g[i] == 0.0) zero_at = t[i];
  }
  std::printf("delay guard: slave's safety gain leaves 1 at t = %.3f s, reaches 0 at t = %.3f s\n", first_below, zero_at);
  EXPECT_NEAR(first_below, 3.8, 0.003);
  EXPECT_NEAR(zero_at, 3.8 + 0.2, 0.003);
  EXPECT_EQ(slave.at("command_1", 4.5), 0.0) << "latched: the guard does not re-engage by itself";
  const auto master = runtime::read_recording(out / "master.csv");
  EXPECT_EQ(master.at("safety_gain", 4.9), 1.0);

  EXPECT_TRUE(run("0.52", true, in).faults.empty()) << "a step inside the band is no fault";
  EXPECT_TRUE(run("0.7", false, off).faults.empty()) << "without the guard the node runs on";
}

// The delay guard's re-design (safety.delay_guard.action redesign), first the design step alone:
// a Ch 6 trial designed for T = 0.3 s re-designed for 0.5 s gives exactly the published gains of
// Eq (6.47) (Theorem 6.2 at T = 0.5 s); the operator's law has no delay-dependent gain; a delay
// with no stable design is refused with the reason; an architecture that cannot re-design (or
// a trial with explicit gains) is refused when the trial loads, at the key.
TEST(DelayRedesign, TheGainsReDesignedForTheMeasuredDelayAreThePublishedOnes) {
  auto trial = runtime::load_trial(test::source_path("config/ch6_delay.yaml"), {"design.T_s=0.3"});
  const YAML::Node ref = test::reference_case("eq6.47")["gains"];
  auto master = trial->arch->law_for_delay("master", 0.5);
  auto slave = trial->arch->law_for_delay("slave", 0.5);
  const auto* m = dynamic_cast<const control::CscMasterNodeLaw*>(master.get());
  const auto* s = dynamic_cast<const control::CscSlaveNodeLaw*>(slave.get());
  ASSERT_NE(m, nullptr);
  ASSERT_NE(s, nullptr);
  auto rel = [](double v, const YAML::Node& r) { return std::abs(v - r.as<double>()) / std::abs(r.as<double>()); };
  EXPECT_LT(rel(m->law().k_m, ref["k_m"]), 1e-3) << m->law().k_m;
  EXPECT_LT(rel(s->law().k_s, ref["k_s"]), 1e-3) << s->law().k_s;
  EXPECT_LT(rel(s->law().r_s, ref["r_s"]), 1e-3) << s->law().r_s;
  EXPECT_LT(rel(s->law().G2, ref["G2"]), 1e-3) << s->law().G2;
  EXPECT_EQ(m->law().r_m, 50.0) << "r_m = k_f k_e does not depend on T";
  // Positive control: the trial's own law (T = 0.3 s) has other gains.
  auto at03 = trial->arch->law_for_delay("master", 0.3);
  EXPECT_GT(rel(dynamic_cast<const control::CscMasterNodeLaw&>(*at03).law().k_m, ref["k_m"]), 0.05);
  EXPECT_EQ(trial->arch->law_for_delay("operator", 0.5), nullptr);
  // Theorem 6.2's designs of this plant stay stable for every delay up to T_s's 10 s (csc-design:
  // the delay margin is unbounded), so the refusal is shown with a delay no design exists for
  // (a negative one, as a wrong clock-offset estimate could measure): refused, saying why.
  EXPECT_NE(trial->arch->law_for_delay("master", 9.0), nullptr);
  try {
    trial->arch->law_for_delay("master", -0.01);
    ADD_FAILURE() << "a negative delay was designed for";
  } catch (const design::DesignError& e) {
    std::printf("no re-design for T = -0.01 s: %s\n", e.what());
  }
  // Refused at load where it cannot work.
  auto refused_at = [](const std::string& file, std::vector<std::string> o) -> std::string {
    o.push_back("safety.delay_guard={band_s: 0.05, action: redesign}");
    try {
      runtime::load_trial(test::source_path(file), o);
    } catch (const config::ConfigError& e) {
      return e.key() + ": " + e.problem();
    }
    return "";
  };
  EXPECT_NE(refused_at("config/ch3_sc_standard.yaml", {}).find("safety.delay_guard.action: architecture sc_standard cannot "
                                                              "re-design"),
            std::string::npos);
  EXPECT_NE(refused_at("config/ch6_delay.yaml", {"design.gains={G2: 0.0857, k_m: -26.268, k_s: -0.4903, r_s: -2.3961}"})
                .find("cannot re-design"),
            std::string::npos)
      << "explicit gains are not re-designed";
  EXPECT_EQ(refused_at("config/ch6_delay.yaml", {}), "") << "positive control";
}

// The re-design at run time on the offline simulator: Ch 6 designed for T = 0.3 s with both
// links at 0.3 s until t = 3 s, then 0.5 s (samples arriving from 3 s on: seen with 0.5 s from
// 3.5 s). The guard (band ±0.05 s, hold 0.1 s) trips at 3.6 s; every node ramps to zero over
// 0.2 s, switches at one trial time (0.7 s after the trip) to the gains for the measured 0.5 s
// (Eq 6.47) and ramps back in over 1 s; the trial ends clean at the published rest state
// (x_m1 = x_s1 = 0.02044 rad, Ch 6 with F_m = 1 N). Positive control: action safe_state ends
// in the safe state.
TEST(DelayRedesign, ATrippedGuardReDesignsEveryNodeAtOneTimeAndTheTrialConverges) {
  const std::vector<std::string> base = {
      "design.T_s=0.3",
      "links.master_to_slave.delay={type: piecewise, interpolation: step, points: [[0, 0.3], [3, 0.5]]}",
      "links.slave_to_master.delay={type: piecewise, interpolation: step, points: [[0, 0.3], [3, 0.5]]}"};
  auto run = [&](const std::string& action, const test::TempDir& dir) {
    auto o = base;
    o.push_back("safety.delay_guard={band_s: 0.05, hold_s: 0.1, action: " + action + "}");
    auto trial = runtime::load_trial(test::source_path("config/ch6_delay.yaml"), o);
    return runtime::simulate(*trial, {dir.path(), -1, 0});
  };
  test::TempDir d("redesign_run"), safe("redesign_safe");
  const auto r = run("redesign", d);
  for (const auto& l : r.redesigns) std::printf("%s\n", l.c_str());
  EXPECT_TRUE(r.faults.empty()) << (r.faults.empty() ? "" : r.faults[0]);
  int redesigned = 0, recentred = 0;
  for (const auto& l : r.redesigns) {
    if (l.find("gains re-designed for T = 500.0 ms") != std::string::npos) ++redesigned;
    if (l.rfind("operator: delay guard: nothing to re-design (no gain of this node depends on it) for T = 500.0 ms", 0) == 0)
      ++recentred;
  }
  EXPECT_EQ(redesigned, 2) << "master and slave";
  EXPECT_EQ(recentred, 1) << "the operator's law stays";
  const auto slave = runtime::read_recording(d / "slave.csv");
  const auto master = runtime::read_recording(d / "master.csv");
  // One switch time for both: the safety gains are 0 just before it and ramp in together.
  for (const auto* rec : {&slave, &master}) {
    const auto& t = rec->data[static_cast<std::size_t>(rec->column("t_s"))];
    const auto& g = rec->data[static_cast<std::size_t>(rec->column("safety_gain"))];
    double left = -1, zero = -1, back = -1, full = -1;
    for (std::size_t i = 0; i < t.size(); ++i) {
      if (left < 0 && g[i] < 1.0) left = t[i];
      if (left >= 0 && zero < 0 && g[i] == 0.0) zero = t[i];
      if (zero >= 0 && back < 0 && g[i] > 0.0) back = t[i];
      if (back >= 0 && full < 0 && g[i] == 1.0) full = t[i];
    }
    std::printf("safety gain: leaves 1 at %.3f s, 0 at %.3f s, ramps in from %.3f s, 1 again at %.3f s\n", left, zero, back,
                full);
    EXPECT_NEAR(left, 3.6, 0.003);
    EXPECT_NEAR(zero, 3.8, 0.003);
    EXPECT_NEAR(back, 4.3, 0.003) << "trip + ramp-down + 0.5 s";
    EXPECT_NEAR(full, 5.3, 0.003) << "+ reengage_ramp_s";
  }
  const YAML::Node fin = test::reference_simulation("eq6.47")["final"];
  const double x_m = master.at("x_m1", 19.99), x_s = slave.at("x_s1", 19.99);
  std::printf("after the re-design: x_m1 = %.6f, x_s1 = %.6f rad at t = 20 s (published rest state %.5f)\n", x_m, x_s,
              fin["x_m1"].as<double>());
  EXPECT_NEAR(x_m, fin["x_m1"].as<double>(), 2e-3 * fin["x_m1"].as<double>());
  EXPECT_NEAR(x_s, fin["x_s1"].as<double>(), 2e-3 * fin["x_s1"].as<double>());

  const auto s = run("safe_state", safe);
  ASSERT_FALSE(s.faults.empty()) << "positive control: without the re-design the guard leaves the trial safe";
  EXPECT_TRUE(s.redesigns.empty());
}

// Property: whatever the fault schedule, no node ever commands its device beyond the device
// limit, and never a non-finite value. 24 random schedules (fixed seed) on the offline
// simulator, Ch 6 with T = 0.5 s and tight input limits on master and slave (0.3 N·m, below
// what the unlimited loop commands): random loss and jitter per link, a random delay spike,
// random NaN / reordered / duplicated samples from master and slave, random operator force.
// Positive control: the limit is reached (clamping happens) in most schedules.
TEST(OfflineSim, CommandsNeverExceedTheDeviceLimitUnderRandomFaultSchedules) {
  constexpr double kLimit = 0.3;  // N·m
  std::mt19937_64 rng(20261214);
  auto u = [&](double a, double b) { return std::uniform_real_distribution<double>(a, b)(rng); };
  auto num = [](double v) { return config::g17(v); };
  int at_limit = 0, runs = 0;
  for (int k = 0; k < 24; ++k) {
    const double spike_t = u(0.5, 2.5), spike_T = u(0.5, 1.5);
    std::vector<std::string> o = {
        "trial.duration_s=3",
        "nodes.master.device.input_limit=" + num(kLimit),
        "nodes.slave.device.input_limit=" + num(kLimit),
        "nodes.operator.device.force_N=" + num(u(-3, 3)),
        "links.master_to_slave.delay.type=piecewise",
        "links.master_to_slave.delay.interpolation=step",
        "links.master_to_slave.delay.points=[[0, 0.5], [" + num(spike_t) + ", " + num(spike_T) + "], [" +
            num(spike_t + u(0.01, 0.3)) + ", 0.5]]",
        "links.master_to_slave.delay.loss.probability=" + num(u(0, 0.5)),
        "links.master_to_slave.delay.seed=" + std::to_string(k + 1),
        "links.slave_to_master.delay.T_s=0.5",
        "links.slave_to_master.delay.jitter.type=uniform",
        "links.slave_to_master.delay.jitter.half_width_s=" + num(u(0, 0.02)),
        "links.slave_to_master.delay.loss.probability=" + num(u(0, 0.5)),
        "links.slave_to_master.delay.seed=" + std::to_string(k + 100),
        "safety.allow_unstable_design=true",  // spikes may leave the stable range: still bounded
    };
    for (const char* n : {"master", "slave"}) {
      const std::string p = std::string("nodes.") + n + ".inject_faults.";
      o.push_back(p + "from_s=" + num(u(0, 1)));
      o.push_back(p + "for_s=" + num(u(0.5, 2)));
      o.push_back(p + "nonfinite=" + num(u(0, 0.1)));
      o.push_back(p + "reorder=" + num(u(0, 0.1)));
      o.push_back(p + "duplicate=" + num(u(0, 0.1)));
      o.push_back(p + "seed=" + std::to_string(k + 7));
    }
    test::TempDir dir("limits");
    auto trial = runtime::load_trial(test::source_path("config/ch6_delay.yaml"), o);
    runtime::simulate(*trial, {dir.path(), -1, 0});
    double peak = 0;
    for (const char* n : {"master", "slave"}) {
      const auto rec = runtime::read_recording(dir / (std::string(n) + ".csv"));
      for (double c : rec.data[static_cast<std::size_t>(rec.column("command_1"))]) {
        ASSERT_TRUE(std::isfinite(c)) << "schedule " << k << ", " << n;
        ASSERT_LE(std::abs(c), kLimit) << "schedule " << k << ", " << n;
        peak = std::max(peak, std::abs(c));
      }
    }
    ++runs;
    if (peak == kLimit) ++at_limit;
  }
  std::printf("%d of %d random fault schedules drove a device to its limit (%.1f N·m), none beyond\n", at_limit, runs, kLimit);
  EXPECT_GE(at_limit, runs / 2) << "positive control: the limit must be reached for the property to mean anything";
}
