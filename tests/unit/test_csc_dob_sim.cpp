// Ch 9 disturbance-observer CSC through runtime::simulate (the NodeRuntime, laws, observers,
// devices and delay lines the DDS nodes run): trajectories against an independent RK4
// method-of-steps solution of the continuous delayed equations (Eq 9.3, 9.6, 9.9, 9.10,
// 9.25) written here; observers' estimates against the injected lumped disturbance with
// nominal ≠ actual plants; motion scaling; full force reflection; failures when the delay or
// a gain is off.
#include <gtest/gtest.h>

#include <array>
#include <cmath>
#include <cstdio>
#include <vector>

#include "control/architectures/csc_dob.hpp"
#include "runtime/offline_sim.hpp"
#include "runtime/recording.hpp"
#include "runtime/trial.hpp"
#include "support/reference.hpp"

using namespace csc;

namespace {

struct DobRun {
  runtime::Recording master, slave;
  design::CscDobParams P;
  design::CscDobGains g;
};

DobRun simulate(const std::vector<std::string>& overrides, const test::TempDir& dir,
             const std::string& config = "config/ch9_dob_sim.yaml") {
  auto trial = runtime::load_trial(test::source_path(config), overrides);
  const auto res = runtime::simulate(*trial, {dir.path(), -1, 0});
  EXPECT_TRUE(res.faults.empty());
  const auto* arch = dynamic_cast<const control::CscDobArchitecture*>(trial->arch.get());
  EXPECT_NE(arch, nullptr);
  return {runtime::read_recording(dir / "master.csv"), runtime::read_recording(dir / "slave.csv"), arch->params(),
          arch->design().gains};
}

// The continuous closed loop of Sec 9.3, integrated here with classical RK4 (step h, the
// delay T a multiple of h; delayed composites from the stored history, linearly
// interpolated at the half steps; zero history before t = 0; F_m applied from t = 0 and
// arriving at the slave T later). Plants x2' = a2 x2 + c x1 sin x1 + b (u − F_e).
struct Reference {
  double T, h, F;
  double a2m, bm, cm, a2s, bs, cs, k_e, b_e;
  double lam_m, lam_s, k_m, k_s, r_m, r_s, G2;
  std::array<double, 3> Lm, Ls;
  double b_obs_m, b_obs_s;  // the observers' (nominal) input gains
  std::vector<double> t, xm1, xs1, dm_hat, ds_hat;

  using State = std::array<double, 10>;  // x_m1 x_m2 x̂_m1 x̂_m2 d̂_m x_s1 x_s2 x̂_s1 x̂_s2 d̂_s
  static double sm(const State& x, double lam) { return x[3] + lam * x[2]; }
  static double ss(const State& x, double lam) { return x[8] + lam * x[7]; }

  State f(const State& x, double s_s_late, double s_m_late, double F_late) const {
    State d{};
    const double um = (1.0 / b_obs_m) * (-x[4] - lam_m * x[3] + k_m * sm(x, lam_m)) + r_m * s_s_late + F;  // Eq (9.9)
    const double us = (1.0 / b_obs_s) * (-x[9] - lam_s * x[8] + k_s * ss(x, lam_s)) + r_s * s_m_late + G2 * F_late;  // (9.10)
    d[0] = x[1];
    d[1] = a2m * x[1] + cm * x[0] * std::sin(x[0]) + bm * um;
    const double em = x[0] - x[2];  // Eq (9.6)
    d[2] = x[3] + Lm[0] * em;
    d[3] = x[4] + b_obs_m * um + Lm[1] * em;
    d[4] = Lm[2] * em;
    const double Fe = k_e * x[5] + b_e * x[6];
    d[5] = x[6];
    d[6] = a2s * x[6] + cs * x[5] * std::sin(x[5]) + bs * (us - Fe);
    const double es = x[5] - x[7];
    d[7] = x[8] + Ls[0] * es;
    d[8] = x[9] + b_obs_s * us + Ls[1] * es;
    d[9] = Ls[2] * es;
    return d;
  }

  void run(double duration) {
    const auto N = static_cast<long>(std::llround(T / h));
    const auto steps = static_cast<long>(std::llround(duration / h));
    std::vector<double> hist_sm(static_cast<std::size_t>(steps + 1)), hist_ss(static_cast<std::size_t>(steps + 1));
    State x{};
    auto late = [&](const std::vector<double>& hs, long k, double frac) {
      // value at time (k + frac) h − T
      const double idx = static_cast<double>(k - N) + frac;
      if (idx < 0) return 0.0;
      const auto i0 = static_cast<std::size_t>(std::floor(idx));
      const double w = idx - std::floor(idx);
      return w == 0.0 ? hs[i0] : (1 - w) * hs[i0] + w * hs[i0 + 1];
    };
    auto F_late = [&](long k, double frac) { return static_cast<double>(k - N) + frac >= -1e-9 ? F : 0.0; };
    auto add = [](const State& a, const State& k, double c) {
      State r;
      for (std::size_t i = 0; i < r.size(); ++i) r[i] = a[i] + c * k[i];
      return r;
    };
    for (long k = 0; k <= steps; ++k) {
      hist_sm[static_cast<std::size_t>(k)] = sm(x, lam_m);
      hist_ss[static_cast<std::size_t>(k)] = ss(x, lam_s);
      t.push_back(static_cast<double>(k) * h);
      xm1.push_back(x[0]);
      xs1.push_back(x[5]);
      dm_hat.push_back(x[4]);
      ds_hat.push_back(x[9]);
      if (k == steps) break;
      // N ≥ 1: every delayed value needed here is already in the history
      const State k1 = f(x, late(hist_ss, k, 0), late(hist_sm, k, 0), F_late(k, 0));
      const State k2 = f(add(x, k1, h / 2), late(hist_ss, k, 0.5), late(hist_sm, k, 0.5), F_late(k, 0.5));
      const State k3 = f(add(x, k2, h / 2), late(hist_ss, k, 0.5), late(hist_sm, k, 0.5), F_late(k, 0.5));
      const State k4 = f(add(x, k3, h), late(hist_ss, k, 1), late(hist_sm, k, 1), F_late(k, 1));
      for (std::size_t i = 0; i < x.size(); ++i) x[i] += h / 6 * (k1[i] + 2 * k2[i] + 2 * k3[i] + k4[i]);
    }
  }

  double at(const std::vector<double>& v, double when) const {
    const auto i = static_cast<std::size_t>(std::llround(when / h));
    return v[i];
  }
};

// The Sec 9.3 loop (config/ch9_dob_sim.yaml) with the gains the trial designed.
Reference reference_for(const DobRun& r) {
  Reference ref{};
  ref.T = 0.1;
  ref.h = 1e-4;
  ref.F = 0.5;
  ref.a2m = -7.1429;
  ref.bm = 0.2656;
  ref.cm = -20;
  ref.a2s = -6.25;
  ref.bs = 0.2729;
  ref.cs = -20;
  ref.k_e = 50;
  ref.b_e = 0.1;
  ref.lam_m = 1;
  ref.lam_s = 1;
  ref.k_m = r.g.k_m;
  ref.k_s = r.g.k_s;
  ref.r_m = r.g.r_m;
  ref.r_s = r.g.r_s;
  ref.G2 = r.g.G2;
  ref.Lm = r.g.L_m;
  ref.Ls = r.g.L_s;
  ref.b_obs_m = 0.2656;
  ref.b_obs_s = 0.2729;
  ref.run(10.0);
  return ref;
}

// Largest deviation of the runtime's x_m1, x_s1 from the reference over the run, relative to
// the reference's final value.
double trajectory_error(const DobRun& r, const Reference& ref) {
  const double scale = std::abs(ref.xm1.back());
  double worst = 0;
  for (double t = 0.01; t <= 9.99; t += 0.01) {
    worst = std::max(worst, std::abs(r.master.at("x_m1", t) - ref.at(ref.xm1, t)) / scale);
    worst = std::max(worst, std::abs(r.slave.at("x_s1", t) - ref.at(ref.xs1, t)) / scale);
  }
  return worst;
}

// 1 kHz zero-order hold and the observers' per-period RK4 against the continuous solution:
// the measured deviation is 0.05 % of the final position (T off by 20 %: 13 %; links at
// 0.14 s: 1.7 %; k_m off by 5 %: 4.4 %).
constexpr double kTrajectoryTol = 5e-3;

}  // namespace

TEST(CscDobSim, TrajectoriesMatchAnIndependentDelayedSolution) {
  test::TempDir dir("dob-traj");
  const DobRun r = simulate({}, dir);
  const Reference ref = reference_for(r);
  const double err = trajectory_error(r, ref);
  std::printf("largest deviation from the reference: %.3g of the final position\n", err);
  EXPECT_LT(err, kTrajectoryTol);
  // The disturbance estimates follow the same course.
  const double dscale = std::abs(ref.ds_hat.back());
  for (double t : {0.5, 1.0, 2.0, 5.0, 9.5}) {
    EXPECT_NEAR(r.slave.at("d_s_hat", t), ref.at(ref.ds_hat, t), 1e-2 * dscale) << "t = " << t;
    EXPECT_NEAR(r.master.at("d_m_hat", t), ref.at(ref.dm_hat, t), 1e-2 * dscale) << "t = " << t;
  }
  // Synchronised at rest: x_s = x_m (λ_m = λ_s).
  EXPECT_NEAR(r.slave.final_mean("x_s1", 0.5), r.master.final_mean("x_m1", 0.5), 2e-3 * std::abs(ref.xm1.back()));
}

TEST(CscDobSim, AWrongDelayOrGainFailsTheComparison) {
  test::TempDir base_dir("dob-base");
  const DobRun base = simulate({}, base_dir);
  const Reference ref = reference_for(base);
  {
    // Designed and injected for 0.08 s instead of 0.1 s.
    test::TempDir dir("dob-wrongT");
    const DobRun r = simulate({"design.T_s=0.08"}, dir);
    std::printf("T = 0.08 s: %.3g\n", trajectory_error(r, ref));
    EXPECT_GT(trajectory_error(r, ref), 4 * kTrajectoryTol);
  }
  {
    // Designed for 0.1 s but the channel delays by 0.14 s.
    test::TempDir dir("dob-wrongL");
    const DobRun r = simulate({"links.master_to_slave.delay.T_s=0.14", "links.slave_to_master.delay.T_s=0.14"}, dir);
    std::printf("links 0.14 s: %.3g\n", trajectory_error(r, ref));
    EXPECT_GT(trajectory_error(r, ref), 2 * kTrajectoryTol);
  }
  {
    // k_m off by 5 %.
    test::TempDir dir("dob-wrongk");
    char g[200];
    std::snprintf(g, sizeof g, "design.gains={G2: %.17g, k_m: %.17g, k_s: %.17g, r_s: %.17g}", base.g.G2, 1.05 * base.g.k_m,
                  base.g.k_s, base.g.r_s);
    const DobRun r = simulate({g}, dir);
    std::printf("k_m + 5 %%: %.3g\n", trajectory_error(r, ref));
    EXPECT_GT(trajectory_error(r, ref), 2 * kTrajectoryTol);
  }
}

TEST(CscDobSim, ObserversEstimateTheLumpedDisturbanceOfMismatchedPlants) {
  // Actual plants differ from the observers' nominal b and know nothing of a2, x sin x, the
  // environment or the injected disturbances: all of that is d_z (Eq 9.3).
  const double am2 = -8.5, bm = 0.30, as2 = -5.0, bs = 0.24, c = -20, k_e = 50, b_e = 0.1;
  const double bm_nom = 0.2656, bs_nom = 0.2729;
  test::TempDir dir("dob-dist");
  const DobRun r = simulate({"nodes.master.device.plant={a1: 0, a2: -8.5, b: 0.30}",
                          "nodes.master.device.disturbance={type: step, value: 0.4, at_s: 3}",
                          "nodes.slave.device.plant={a1: 0, a2: -5.0, b: 0.24}",
                          "nodes.slave.device.disturbance={type: sine, amplitude: 0.2, frequency_Hz: 0.05, offset: -0.3}",
                          "trial.duration_s=12"},
                         dir);
  // The true lumped disturbance d = x2' − b_nominal u, from the recorded states and inputs.
  auto d_master = [&](double t, bool with_injection) {
    const double x1 = r.master.at("x_m1", t), x2 = r.master.at("x_m2", t), u = r.master.at("u_m", t);
    return am2 * x2 + c * x1 * std::sin(x1) + (bm - bm_nom) * u + (with_injection && t >= 3 ? 0.4 : 0.0);
  };
  auto d_slave = [&](double t, bool with_injection) {
    const double x1 = r.slave.at("x_s1", t), x2 = r.slave.at("x_s2", t), u = r.slave.at("u_s", t);
    const double inj = -0.3 + 0.2 * std::sin(2 * std::acos(-1.0) * 0.05 * t);
    return as2 * x2 + c * x1 * std::sin(x1) + bs * (u - (k_e * x1 + b_e * x2)) - bs_nom * u + (with_injection ? inj : 0.0);
  };
  double worst_m = 0, worst_s = 0, wrong_m = 0, wrong_s = 0, scale_m = 0, scale_s = 0;
  for (double t = 8.0; t <= 11.99; t += 0.01) {  // after the transients (step at 3 s)
    worst_m = std::max(worst_m, std::abs(r.master.at("d_m_hat", t) - d_master(t, true)));
    worst_s = std::max(worst_s, std::abs(r.slave.at("d_s_hat", t) - d_slave(t, true)));
    wrong_m = std::max(wrong_m, std::abs(r.master.at("d_m_hat", t) - d_master(t, false)));
    wrong_s = std::max(wrong_s, std::abs(r.slave.at("d_s_hat", t) - d_slave(t, false)));
    scale_m = std::max(scale_m, std::abs(d_master(t, true)));
    scale_s = std::max(scale_s, std::abs(d_slave(t, true)));
  }
  // Slowly varying d: the observer lags by about l2/l3 = 0.1 s of its rate of change.
  EXPECT_LT(worst_m, 0.02 * scale_m);
  EXPECT_LT(worst_s, 0.02 * scale_s);
  // Leaving out the injected part of d is detected: the comparison can fail.
  EXPECT_GT(wrong_m, 10 * worst_m);
  EXPECT_GT(wrong_s, 10 * worst_s);
}

TEST(CscDobSim, ConstantDisturbancesOfMismatchedPlantsAreRejected) {
  // Steps of the lumped disturbance on both sides, actual ≠ nominal plants: at rest the
  // estimates equal the states and the disturbances, and the slave follows the master.
  const double bm = 0.30, bm_nom = 0.2656, bs = 0.24, bs_nom = 0.2729, k_e = 50;
  test::TempDir dir("dob-reject");
  const DobRun r = simulate({"nodes.master.device.plant={a1: 0, a2: -8.5, b: 0.30}",
                             "nodes.master.device.disturbance={type: step, value: 0.4, at_s: 2}",
                             "nodes.slave.device.plant={a1: 0, a2: -5.0, b: 0.24}",
                             "nodes.slave.device.disturbance={type: step, value: -0.3, at_s: 4}", "trial.duration_s=20"},
                            dir);
  const double xm = r.master.final_mean("x_m1", 0.5), xs = r.slave.final_mean("x_s1", 0.5);
  EXPECT_NEAR(xs, xm, 1e-3 * std::abs(xm));
  EXPECT_NEAR(r.master.final_mean("x_m1_hat", 0.5), xm, 1e-6 * std::abs(xm));
  EXPECT_NEAR(r.slave.final_mean("x_s2_hat", 0.5), r.slave.final_mean("x_s2", 0.5), 1e-6);
  // At rest d = −20 x sin x + (b − b_nom) u + injected (and −b_s F_e on the slave).
  const double um = r.master.final_mean("u_m", 0.5), us = r.slave.final_mean("u_s", 0.5);
  const double dm = -20 * xm * std::sin(xm) + (bm - bm_nom) * um + 0.4;
  const double ds = -20 * xs * std::sin(xs) + bs * (us - k_e * xs) - bs_nom * us - 0.3;
  EXPECT_NEAR(r.master.final_mean("d_m_hat", 0.5), dm, 1e-3 * std::abs(dm));
  EXPECT_NEAR(r.slave.final_mean("d_s_hat", 0.5), ds, 1e-3 * std::abs(ds));
  // Without the observers' cancellation (csc_bilateral's laws on the same mismatch) the
  // rest positions disagree: the test would see a failing ESO.
  test::TempDir dir2("dob-reject-ch6");
  auto t6 = runtime::load_trial(test::source_path("config/ch6_delay.yaml"),
                                {"design.T_s=0.1", "design.p=5", "design.q=10", "nodes.operator.device.force_N=0.5",
                                 "nodes.master.device.plant={a1: 0, a2: -8.5, b: 0.30}",
                                 "nodes.master.device.disturbance={type: step, value: 0.4, at_s: 2}",
                                 "nodes.slave.device.plant={a1: 0, a2: -5.0, b: 0.24}",
                                 "nodes.slave.device.disturbance={type: step, value: -0.3, at_s: 4}", "trial.duration_s=20"});
  runtime::simulate(*t6, {dir2.path(), -1, 0});
  const auto m6 = runtime::read_recording(dir2 / "master.csv"), s6 = runtime::read_recording(dir2 / "slave.csv");
  EXPECT_GT(std::abs(s6.final_mean("x_s1", 0.5) - m6.final_mean("x_m1", 0.5)), 0.1 * std::abs(m6.final_mean("x_m1", 0.5)));
}

TEST(CscDobSim, MotionScalingAndFullForceReflection) {
  // λ_s = 2, k_f = 1/λ_s: x_s = (λ_m/λ_s) x_m; p = b_m r_m / (1 + T b_m r_m): F_r = F_m (Eq 9.24).
  test::TempDir dir("dob-scale");
  const DobRun r = simulate({"design.lambda_s=2", "design.k_f=0.5", "design.p=full_reflection", "trial.duration_s=15"}, dir);
  const double xm = r.master.final_mean("x_m1", 1.0), xs = r.slave.final_mean("x_s1", 1.0);
  EXPECT_NEAR(xs, 0.5 * xm, 1e-3 * std::abs(xm));
  const double F_m = r.master.final_mean("F_m", 1.0), F_r = r.master.final_mean("F_r", 1.0);
  EXPECT_NEAR(F_r / F_m, 1.0, 2e-3);
  EXPECT_NEAR(F_r, 0.5 * 2.0 * r.slave.final_mean("F_e", 1.0), 2e-3);  // F_r = k_f λ_s F_e
  // With the printed p = 5 the ratio is b_m r_m / (p (1 + T b_m r_m)) = 1.141, not 1.
  test::TempDir dir2("dob-p5");
  const DobRun r5 = simulate({}, dir2);
  const double beta = 0.2656 * 50;
  EXPECT_NEAR(r5.master.final_mean("F_r", 1.0) / r5.master.final_mean("F_m", 1.0), beta / (5 * (1 + 0.1 * beta)), 3e-3);
}

TEST(CscDobSim, EveryChapter9ScenarioRuns) {
  for (const char* f : {"config/ch9_dob_sim.yaml", "config/ch9_dob_omni.yaml", "config/ch9_dob_compare.yaml",
                        "config/ch9_efcpd_compare.yaml"}) {
    test::TempDir dir("ch9-any");
    auto trial = runtime::load_trial(test::source_path(f), {"trial.duration_s=2"});
    const auto res = runtime::simulate(*trial, {dir.path(), -1, 0});
    EXPECT_TRUE(res.faults.empty()) << f;
    const auto m = runtime::read_recording(dir / "master.csv");
    const auto s = runtime::read_recording(dir / "slave.csv");
    EXPECT_GT(m.rows(), 1900u) << f;
    EXPECT_TRUE(std::isfinite(m.final_mean("x_m1", 0.1)) && std::isfinite(s.final_mean("x_s1", 0.1))) << f;
    EXPECT_GT(std::abs(s.final_mean("x_s1", 0.1)), 1e-4) << f;  // something moved
  }
}
