// csc-sim runs the Ch 7 scenarios with the very NodeRuntime, laws and devices the DDS nodes
// run: it reproduces the thesis' eq7.30 simulation (tests/reference/gains.yaml) within 0.5 %,
// agrees with an independent RK4 solution of the nonlinear delayed equations written here,
// shows motion scaling and force reflection, and fails the comparisons for a wrong delay or gain.
#include <gtest/gtest.h>

#include <algorithm>
#include <array>
#include <cmath>
#include <iostream>
#include <string>
#include <vector>

#include "runtime/offline_sim.hpp"
#include "runtime/recording.hpp"
#include "runtime/trial.hpp"
#include "support/reference.hpp"

using namespace csc;

namespace {

struct SimRun {
  runtime::Recording master, slave, op;
  std::vector<double> gains;  // G2, k_m, k_s, r_s, r_m as the trial used them
};

SimRun simulate(const std::string& config, const std::vector<std::string>& overrides, const std::string& tag) {
  test::TempDir dir(tag);
  auto trial = runtime::load_trial(test::source_path(config), overrides);
  const auto res = runtime::simulate(*trial, {dir.path(), -1, 0});
  EXPECT_TRUE(res.faults.empty());
  SimRun r{runtime::read_recording(dir / "master.csv"), runtime::read_recording(dir / "slave.csv"),
           runtime::read_recording(dir / "operator.csv"), {}};
  for (const char* n : {"G2", "k_m", "k_s", "r_s", "r_m"})
    for (const auto& q : trial->report.gains)
      if (q.name == n) r.gains.push_back(q.value);
  EXPECT_EQ(r.gains.size(), 5u);
  return r;
}

// Printed values have 4-5 digits: 0.5 % relative, plus half a unit of the last printed digit.
bool close(double sim, double ref) { return std::abs(sim - ref) <= 0.005 * std::abs(ref) + 5e-6; }

// Every reference point and final value of `case_id`; returns how many are out of tolerance.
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
  const double fin[] = {r.master.final_mean("x_m1", 1.0), r.slave.final_mean("x_s1", 1.0), r.slave.final_mean("F_e", 1.0)};
  const double want[] = {f["x_m1"].as<double>(), f["x_s1"].as<double>(), f["F_e"].as<double>()};
  for (int i = 0; i < 3; ++i)
    if (!close(fin[i], want[i])) {
      ++bad;
      if (report) ADD_FAILURE() << case_id << " final value " << i << ": " << fin[i] << " vs " << want[i];
    }
  return bad;
}

// --- An independent solution of the nonlinear delayed loop (thesis equations, written here) --

struct Pendulum {
  double J, b, m, l, g;
};
// Eq (7.29) with g = 9.81.
const Pendulum kMaster{0.33 * 1 * 0.2 * 0.2, 10, 1, 0.2, 9.81};
const Pendulum kSlave{0.33 * 10 * 1 * 1, 15, 10, 1, 9.81};

struct Loop {
  Pendulum master_nom = kMaster, slave_nom = kSlave;  // in the laws
  Pendulum master_act = kMaster, slave_act = kSlave;  // in the world
  double k_e_nom = 10, b_e_nom = 0.1;                  // compensated by the slave
  double k_e_act = 10, b_e_act = 0.1;                  // F_e = k_e θ_s + b_e θ_s'
  double lambda_m = 1, lambda_s = 1, T = 0, F = 0.2;
  double G2 = 0, k_m = 0, k_s = 0, r_s = 0, r_m = 0;
};

struct Traj {
  std::vector<double> xm, xs;  // every 1 ms from t = 0
  double at_m(double t) const { return xm[static_cast<std::size_t>(std::lround(t * 1000))]; }
  double at_s(double t) const { return xs[static_cast<std::size_t>(std::lround(t * 1000))]; }
};

Loop loop_from(const SimRun& r) {
  Loop L;
  L.G2 = r.gains[0];
  L.k_m = r.gains[1];
  L.k_s = r.gains[2];
  L.r_s = r.gains[3];
  L.r_m = r.gains[4];
  return L;
}

// Continuous laws (Eq 7.7, 7.22, 7.23) on the pendulums of Eq (7.1): fixed-step RK4 with
// h = 0.1 ms; delayed composites interpolated linearly in the stored history (zero before
// t = 0); F_m applied from t = 0 and seen by the slave from t = T.
Traj rk4(const Loop& L, double duration) {
  const double h = 1e-4;
  const auto n = static_cast<std::size_t>(std::lround(duration / h));
  std::vector<double> hist_sm(n + 1, 0.0), hist_ss(n + 1, 0.0);
  auto delayed = [&](const std::vector<double>& hst, double tau) {
    if (tau <= 0) return 0.0;
    const double k = tau / h;
    const auto i = static_cast<std::size_t>(std::floor(k));
    const double w = k - static_cast<double>(i);
    return i + 1 < hst.size() ? (1 - w) * hst[i] + w * hst[i + 1] : hst[i];
  };
  using S = std::array<double, 4>;  // θ_m, ω_m, θ_s, ω_s
  auto deriv = [&](double t, const S& x) {
    const double sm = x[1] + L.lambda_m * x[0], ss = x[3] + L.lambda_s * x[2];
    const double ss_d = L.T > 0 ? delayed(hist_ss, t - L.T) : ss;
    const double sm_d = L.T > 0 ? delayed(hist_sm, t - L.T) : sm;
    const double F_d = t - L.T >= -1e-12 ? L.F : 0.0;
    const Pendulum &Mn = L.master_nom, &Ma = L.master_act, &Sn = L.slave_nom, &Sa = L.slave_act;
    const double v_m = -L.lambda_m * x[1] + L.k_m * sm + L.r_m * ss_d + L.F;
    const double u_m = Mn.b * x[1] + Mn.m * Mn.g * Mn.l * std::sin(x[0]) + Mn.J * v_m;
    const double v_s = -L.lambda_s * x[3] + L.k_s * ss + L.r_s * sm_d + L.G2 * F_d;
    const double u_s = Sn.b * x[3] + Sn.m * Sn.g * Sn.l * std::sin(x[2]) + Sn.J * v_s + L.k_e_nom * x[2] + L.b_e_nom * x[3];
    const double F_e = L.k_e_act * x[2] + L.b_e_act * x[3];
    return S{x[1], (u_m - Ma.b * x[1] - Ma.m * Ma.g * Ma.l * std::sin(x[0])) / Ma.J, x[3],
             (u_s - Sa.b * x[3] - Sa.m * Sa.g * Sa.l * std::sin(x[2]) - F_e) / Sa.J};
  };
  Traj tr;
  S x{0, 0, 0, 0};
  for (std::size_t i = 0; i <= n; ++i) {
    const double t = static_cast<double>(i) * h;
    hist_sm[i] = x[1] + L.lambda_m * x[0];
    hist_ss[i] = x[3] + L.lambda_s * x[2];
    if (i % 10 == 0) {
      tr.xm.push_back(x[0]);
      tr.xs.push_back(x[2]);
    }
    if (i == n) break;
    auto add = [](const S& a, const S& b, double c) { return S{a[0] + c * b[0], a[1] + c * b[1], a[2] + c * b[2], a[3] + c * b[3]}; };
    const S k1 = deriv(t, x);
    const S k2 = deriv(t + h / 2, add(x, k1, h / 2));
    const S k3 = deriv(t + h / 2, add(x, k2, h / 2));
    const S k4 = deriv(t + h, add(x, k3, h));
    for (int j = 0; j < 4; ++j) x[static_cast<std::size_t>(j)] += h / 6 * (k1[static_cast<std::size_t>(j)] + 2 * k2[static_cast<std::size_t>(j)] + 2 * k3[static_cast<std::size_t>(j)] + k4[static_cast<std::size_t>(j)]);
  }
  return tr;
}

// Largest deviation of the runtime's x_m1, x_s1 from the RK4 solution, every 10 ms up to
// `duration`, relative to the largest |x| of the RK4 solution.
double deviation(const SimRun& r, const Traj& ref, double duration) {
  double scale = 0, worst = 0;
  for (double v : ref.xm) scale = std::max(scale, std::abs(v));
  for (double v : ref.xs) scale = std::max(scale, std::abs(v));
  for (int k = 10; k <= std::lround(duration * 1000); k += 10) {
    const double t = k * 1e-3;
    worst = std::max(worst, std::abs(r.master.at("x_m1", t) - ref.at_m(t)));
    worst = std::max(worst, std::abs(r.slave.at("x_s1", t) - ref.at_s(t)));
  }
  return worst / scale;
}

// The sampled (1 kHz, zero-order hold) runtime against the continuous solution: 0.5 % of the
// motion's size (measured: 0.02 % to 0.1 %).
constexpr double kTrajTol = 5e-3;

}  // namespace

// --- the published simulation ----------------------------------------------------------

TEST(CscNonlinearSim, ReproducesTheEq730Simulation) {
  const SimRun r = simulate("config/ch7_nodelay.yaml", {}, "nl730");
  EXPECT_EQ(compare_with_reference(r, "eq7.30", true), 0);
  // The operator force is the reference's constant 0.2 N.
  EXPECT_NEAR(r.master.final_mean("F_m", 1.0), test::reference_simulation("eq7.30")["F_m"].as<double>(), 1e-12);
}

TEST(CscNonlinearSim, AWrongDelayOrGainFailsTheEq730Comparison) {
  // Designed for T = 0 but the channels delay by 0.1 s.
  EXPECT_GT(compare_with_reference(simulate("config/ch7_nodelay.yaml",
                                            {"links.master_to_slave.delay.T_s=0.1", "links.slave_to_master.delay.T_s=0.1"},
                                            "nlwrong1"),
                                   "eq7.30", false),
            0);
  // Designed and injected for 0.2 s: another trajectory and another rest point.
  EXPECT_GT(compare_with_reference(simulate("config/ch7_nodelay.yaml",
                                            {"design.T_s=0.2", "links.master_to_slave.delay.T_s=0.2",
                                             "links.slave_to_master.delay.T_s=0.2"},
                                            "nlwrong2"),
                                   "eq7.30", false),
            3);
  // One gain 4 % off (k_m = −12.5 instead of −12).
  EXPECT_GT(compare_with_reference(simulate("config/ch7_nodelay.yaml",
                                            {"design.gains.G2=1", "design.gains.k_m=-12.5", "design.gains.k_s=-10",
                                             "design.gains.r_s=8"},
                                            "nlwrong3"),
                                   "eq7.30", false),
            0);
  // The literal continuous law (no sampled-data correction) on the stiff master.
  EXPECT_GT(compare_with_reference(simulate("config/ch7_nodelay.yaml", {"design.zoh_compensation=false"}, "nlwrong4"),
                                   "eq7.30", false),
            1);
}

// --- against the independent RK4 solution -------------------------------------------------

TEST(CscNonlinearSim, AgreesWithAnIndependentRk4SolutionWithAndWithoutDelay) {
  struct C {
    const char* config;
    double T, lambda_s;
  };
  for (const C& c : {C{"config/ch7_nodelay.yaml", 0.0, 1.0}, C{"config/ch7_delay.yaml", 0.2, 1.0},
                     C{"config/ch7_nodelay_scaling.yaml", 0.0, 2.0}, C{"config/ch7_delay_scaling.yaml", 0.2, 4.0}}) {
    const SimRun r = simulate(c.config, {}, "nlrk4");
    Loop L = loop_from(r);
    L.T = c.T;
    L.lambda_s = c.lambda_s;
    const double dev = deviation(r, rk4(L, 8.0), 8.0);
    std::cout << c.config << ": runtime vs RK4, largest deviation " << dev * 100 << " % of the motion\n";
    EXPECT_LT(dev, kTrajTol) << c.config;
    // The comparison fails for a wrong delay (in the independent solution) or gain.
    Loop wrong = L;
    wrong.T = c.T + 0.05;
    EXPECT_GT(deviation(r, rk4(wrong, 8.0), 8.0), 2 * kTrajTol) << c.config << " wrong delay";
    wrong = L;
    wrong.k_s *= 1.05;
    EXPECT_GT(deviation(r, rk4(wrong, 8.0), 8.0), kTrajTol) << c.config << " wrong k_s";
  }
}

TEST(CscNonlinearSim, ANonlinearSlaveDifferentFromTheNominalOneStillMatchesRk4) {
  // Large motion (10 N → about 1 rad, where sin is far from linear) on an actual slave that
  // differs from the nominal one its law cancels (12 kg instead of 10), with a 0.2 s delay:
  // the feedback linearization is inexact, the loop truly nonlinear.
  const std::vector<std::string> ov = {"nodes.operator.device.force_N=10", "nodes.slave.device.m_kg=12"};
  const SimRun r = simulate("config/ch7_delay.yaml", ov, "nlmis");
  Loop L = loop_from(r);
  L.T = 0.2;
  L.F = 10;
  L.slave_act.m = 12;
  const Traj ref = rk4(L, 10.0);
  const double dev = deviation(r, ref, 10.0);
  std::cout << "slave 12 kg, F_m = 10: runtime vs RK4 " << dev * 100 << " %, x_m1(10 s) = " << ref.at_m(10)
            << " rad, x_s1(10 s) = " << ref.at_s(10) << " rad\n";
  EXPECT_LT(dev, kTrajTol);
  EXPECT_GT(ref.at_m(10), 0.8);  // the motion is large
  EXPECT_GT(ref.at_s(10), 0.4);
  // And the mismatch matters: the nominal-plant solution is clearly different.
  Loop nominal = L;
  nominal.slave_act = kSlave;
  EXPECT_GT(deviation(r, rk4(nominal, 10.0), 10.0), 4 * kTrajTol);
}

TEST(CscNonlinearSim, AMismatchedStiffMasterSettlesWhereTheSampledDataModelSays) {
  // A master arm 0.22 m instead of 0.2: the law leaves d = Δ(m g l) sin θ_m uncancelled. On
  // the stiff master (b/J = 758 1/s) the held command lets friction act within each 1 ms
  // period, so d moves x2 by only 1/κ of its continuous effect (κ = ah/(1 − e^{−ah}) = 1.43,
  // see the sampled-data note of csc_nonlinear.hpp): at rest J κ v_m = d rather than J v_m = d.
  // The runtime must settle at that sampled-data equilibrium, not the continuous one.
  const std::vector<std::string> ov = {"nodes.operator.device.force_N=3", "nodes.master.device.l_m=0.22"};
  const SimRun r = simulate("config/ch7_delay.yaml", ov, "nlmism");
  const double G2 = r.gains[0], k_m = r.gains[1], k_s = r.gains[2], r_s = r.gains[3], r_m = r.gains[4], F = 3;
  const double a = kMaster.b / kMaster.J, h = 1e-3, d_m = kMaster.m * kMaster.g * 0.02;
  // Rest (x2 = 0, s = x1): J_m κ v_m = d_m sin θ_m, v_s = 0 (the slave is nominal).
  auto equilibrium = [&](double kappa) {
    double tm = 0.1, ts = 0.1;
    for (int it = 0; it < 50; ++it) {
      const double f1 = k_m * tm + r_m * ts + F - d_m * std::sin(tm) / (kMaster.J * kappa);
      const double f2 = k_s * ts + r_s * tm + G2 * F;
      const double j11 = k_m - d_m * std::cos(tm) / (kMaster.J * kappa), j12 = r_m, j21 = r_s, j22 = k_s;
      const double det = j11 * j22 - j12 * j21;
      tm -= (f1 * j22 - j12 * f2) / det;
      ts -= (j11 * f2 - j21 * f1) / det;
    }
    return std::array<double, 2>{tm, ts};
  };
  const auto sampled = equilibrium(a * h / -std::expm1(-a * h));
  const auto continuous = equilibrium(1.0);
  const double xm = r.master.final_mean("x_m1", 1.0), xs = r.slave.final_mean("x_s1", 1.0);
  std::cout << "master arm 0.22 m: runtime x_m1 = " << xm << ", sampled-data equilibrium " << sampled[0]
            << ", continuous " << continuous[0] << "\n";
  EXPECT_NEAR(xm, sampled[0], 2e-3 * sampled[0]);
  EXPECT_NEAR(xs, sampled[1], 2e-3 * sampled[1]);
  EXPECT_GT(std::abs(xm - continuous[0]), 0.05 * continuous[0]);
  // The continuous equilibrium is the RK4 solution's rest point.
  Loop L = loop_from(r);
  L.T = 0.2;
  L.F = F;
  L.master_act.l = 0.22;
  EXPECT_NEAR(rk4(L, 20.0).at_m(20), continuous[0], 1e-3 * continuous[0]);
}

// --- motion scaling, force reflection, environment compensation ----------------------------

TEST(CscNonlinearSim, MotionScalingAtSteadyState) {
  struct C {
    const char* config;
    double ratio, x_m;
  };
  // x_s = (λ_m/λ_s) x_m; x_m = F_m / (λ_m p (1 + T r_m)).
  for (const C& c : {C{"config/ch7_nodelay_scaling.yaml", 0.5, 0.1}, C{"config/ch7_delay_scaling.yaml", 0.25, 0.2 / 6}}) {
    const SimRun r = simulate(c.config, {}, "nlscale");
    const double xm = r.master.final_mean("x_m1", 1.0), xs = r.slave.final_mean("x_s1", 1.0);
    EXPECT_NEAR(xs, c.ratio * xm, 1e-4 * xm) << c.config;
    EXPECT_NEAR(xm, c.x_m, 1e-4 * c.x_m) << c.config;
    // The composites converge, not the positions: s_m = s_s at rest.
    EXPECT_NEAR(r.master.final_mean("s_m", 1.0), r.slave.final_mean("s_s", 1.0), 1e-6) << c.config;
  }
  // Unit scaling as the negative control: the slave does not settle at half the master.
  const SimRun u = simulate("config/ch7_nodelay.yaml", {}, "nlscale1");
  EXPECT_GT(std::abs(u.slave.final_mean("x_s1", 1.0) - 0.5 * u.master.final_mean("x_m1", 1.0)), 0.04);
}

TEST(CscNonlinearSim, ReflectedForceOpposesTheOperatorWithThePredictedRatio) {
  const SimRun r = simulate("config/ch7_delay.yaml", {}, "nlrefl");
  const double F_m = r.op.final_mean("F_m", 1.0), F_r = r.master.final_mean("F_r", 1.0);
  const double render = r.op.final_mean("F_render", 1.0);
  const double r_m = 10, p = 2, T = 0.2;
  EXPECT_NEAR(F_r / F_m, r_m / (p * (1 + T * r_m)), 1e-4);
  EXPECT_LT(render, 0);
  EXPECT_NEAR(-render, F_r, 1e-9);
  // F_r = k_f λ_s F_e at rest.
  EXPECT_NEAR(F_r, r.slave.final_mean("F_e", 1.0), 1e-4);
}

TEST(CscNonlinearSim, MeasuredCompensationFollowsAnUnexpectedEnvironment) {
  // The environment is 20 N·m/rad, not the nominal 10. Measured compensation cancels it
  // (same trajectory as the nominal trial), nominal compensation does not.
  const SimRun nominal_env = simulate("config/ch7_delay.yaml", {}, "nlenv0");
  const SimRun measured =
      simulate("config/ch7_delay.yaml", {"design.environment.compensation=measured", "nodes.slave.device.environment.k_e=20"},
               "nlenv1");
  const SimRun nominal = simulate("config/ch7_delay.yaml", {"nodes.slave.device.environment.k_e=20"}, "nlenv2");
  double dm = 0, dn = 0;
  for (double t = 0.5; t <= 10; t += 0.5) {
    dm = std::max(dm, std::abs(measured.slave.at("x_s1", t) - nominal_env.slave.at("x_s1", t)));
    dn = std::max(dn, std::abs(nominal.slave.at("x_s1", t) - nominal_env.slave.at("x_s1", t)));
  }
  EXPECT_LT(dm, 1e-3 * 0.0333);
  EXPECT_GT(dn, 0.1 * 0.0333);
  EXPECT_NEAR(measured.slave.final_mean("F_e", 1.0), 20 * measured.slave.final_mean("x_s1", 1.0), 1e-6);
}

TEST(CscNonlinearSim, OmniExperimentSlaveFollowsTheMaster) {
  const SimRun r = simulate("config/ch7_omni.yaml", {}, "nlomni");
  // The operator pushes with F_m = k_op x_op (0.5 to 1 N) and feels −F_r.
  double fmin = 1e9, fmax = -1e9, worst = 0, range = 0;
  for (double t = 3; t <= 20; t += 0.05) {
    const double F = r.op.at("F_m", t);
    fmin = std::min(fmin, F);
    fmax = std::max(fmax, F);
    worst = std::max(worst, std::abs(r.slave.at("x_s1", t) - r.master.at("x_m1", t)));
    range = std::max(range, std::abs(r.master.at("x_m1", t)));
    EXPECT_LT(r.op.at("F_render", t), 0) << t;
  }
  EXPECT_GT(fmax - fmin, 0.3);  // time-varying force
  // Position synchronization under the time-varying force with 0.2 s delay (Fig 7.8): the
  // slave stays within 5 % of the master's excursion.
  std::cout << "omni: F_m in [" << fmin << ", " << fmax << "] N, |x_s1 - x_m1| <= " << worst << " rad of " << range << "\n";
  EXPECT_LT(worst, 0.05 * range);
  EXPECT_GT(range, 0.08);
}
