// csc-sim runs the Ch 11 multilateral scenarios (config/ch11_2x2.yaml, config/ch11_1x3.yaml)
// with the very NodeRuntime, laws, devices and delay lines the DDS nodes run: the trajectories
// of every master and slave agree with an independent RK4 solution of the delayed equations
// (Eq 11.2, 11.4, 11.5, written here), the steady-state invariants of Sec 11.2 hold (composite
// slaves → α s_m, slave positions → λ_s⁻¹ α λ_m x_m), the 1×3 master reflects 0.1 Σ F_e
// (Fig 11.5), and a perturbed gain or delay fails the comparisons.
#include <gtest/gtest.h>

#include <algorithm>
#include <cmath>
#include <complex>
#include <cstdio>
#include <iostream>
#include <map>
#include <string>
#include <vector>

#include "control/architectures/csc_multilateral.hpp"
#include "runtime/offline_sim.hpp"
#include "runtime/recording.hpp"
#include "runtime/trial.hpp"
#include "support/method_of_steps.hpp"
#include "support/reference.hpp"

using namespace csc;

namespace {

struct MlRun {
  std::vector<runtime::Recording> masters, slaves;
  std::map<std::string, double> gains;  // as the trial's report lists them
};

MlRun run(const std::string& config, const std::vector<std::string>& overrides, const std::string& tag, int k, int l) {
  test::TempDir dir(tag);
  auto trial = runtime::load_trial(test::source_path(config), overrides);
  EXPECT_EQ(trial->arch->name(), "csc_multilateral");
  EXPECT_EQ(trial->nodes.size(), static_cast<std::size_t>(2 * k + l));
  const auto res = runtime::simulate(*trial, {dir.path(), -1, 0});
  EXPECT_TRUE(res.faults.empty());
  MlRun r;
  for (int j = 1; j <= k; ++j) r.masters.push_back(runtime::read_recording(dir / ("master" + std::to_string(j) + ".csv")));
  for (int j = 1; j <= l; ++j) r.slaves.push_back(runtime::read_recording(dir / ("slave" + std::to_string(j) + ".csv")));
  for (const auto& q : trial->report.gains) r.gains[q.name] = q.value;
  return r;
}

// ---- the thesis' set-ups (Sec 11.3), written here, and an RK4 solution of their delayed loop --

struct Joint {
  double a1, a2, b;
};
const Joint kMaster{0, -7.1429, 0.2656}, kSlave{0, -6.25, 0.2729};

struct MlSetup {
  int k = 0, l = 0;
  std::vector<double> lambda_m, lambda_s, k_e;
  std::vector<std::vector<double>> alpha;  // [slave j][master i]
  std::vector<std::vector<double>> T_m;    // [master j][slave i]: slave i → master j
  std::vector<std::vector<double>> T_s;    // [slave j][master i]: master i → slave j
  double k_f = 0.1;
  // operator forces: F_m^j(t) = F[j] for t ≥ t_on[j]
  std::vector<double> F, t_on;
  // gains
  std::vector<double> k_m, k_s;
  std::vector<std::vector<double>> r_s, G_s;  // [slave j][master i]
};

MlSetup two_by_two() {  // Sec 11.3 and Appendix B delays; operators as in config/ch11_2x2.yaml
  MlSetup S;
  S.k = S.l = 2;
  S.lambda_m = {1, 1};
  S.lambda_s = {1, 1};
  S.k_e = {20, 20};
  S.alpha = {{0.7, 0.3}, {0.6, 0.4}};
  S.T_m = {{0.1, 0.2}, {0.2, 0.1}};
  S.T_s = {{0.3, 0.2}, {0.2, 0.3}};
  S.F = {1.0, 0.5};
  S.t_on = {0.0, 5.0};
  return S;
}

MlSetup one_by_three() {
  MlSetup S;
  S.k = 1;
  S.l = 3;
  S.lambda_m = {1};
  S.lambda_s = {1, 1, 1};
  S.k_e = {10, 20, 30};
  S.alpha = {{1}, {1}, {1}};
  S.T_m = {{0.1, 0.15, 0.2}};
  S.T_s = {{0.1}, {0.15}, {0.2}};
  S.F = {1.0};
  S.t_on = {0.0};
  return S;
}

void take_gains(MlSetup& S, const std::map<std::string, double>& g) {
  auto at = [&](const std::string& n) {
    auto it = g.find(n);
    EXPECT_NE(it, g.end()) << n;
    return it == g.end() ? 0.0 : it->second;
  };
  S.k_m.assign(static_cast<std::size_t>(S.k), 0);
  S.k_s.assign(static_cast<std::size_t>(S.l), 0);
  S.r_s.assign(static_cast<std::size_t>(S.l), std::vector<double>(static_cast<std::size_t>(S.k), 0));
  S.G_s = S.r_s;
  for (int j = 0; j < S.k; ++j) S.k_m[j] = at("k_m" + std::to_string(j + 1));
  for (int j = 0; j < S.l; ++j) {
    S.k_s[j] = at("k_s" + std::to_string(j + 1));
    for (int i = 0; i < S.k; ++i) {
      S.r_s[j][i] = at("r_s" + std::to_string(j + 1) + "_" + std::to_string(i + 1));
      S.G_s[j][i] = at("G_s" + std::to_string(j + 1) + "_" + std::to_string(i + 1));
    }
  }
}

struct Traj {
  std::vector<std::vector<double>> xm, xs;  // [node][ms index], every 1 ms from t = 0
};

// Fixed-step RK4 (h = 0.1 ms) of the continuous delayed loop: plants Eq (11.2) with
// x2' = a1 x1 + a2 x2 + b (u − F_e), F_e = k_e x1; laws Eq (11.4) and Eq (11.5) plus the
// environment compensation k_e x1 (Eq 6.26); each delayed composite interpolated linearly in
// its stored history (zero before t = 0); F_m^i seen by slave j from t_on + T_sj^i.
Traj rk4(const MlSetup& S, double duration) {
  const double h = 1e-4;
  const int k = S.k, l = S.l, n = 2 * (k + l);
  const auto N = static_cast<std::size_t>(std::lround(duration / h));
  std::vector<std::vector<double>> hm(static_cast<std::size_t>(k), std::vector<double>(N + 1, 0.0)),
      hs(static_cast<std::size_t>(l), std::vector<double>(N + 1, 0.0));
  auto delayed = [&](const std::vector<double>& hst, double t) {
    if (t <= 0) return 0.0;
    const double q = t / h;
    const auto i = static_cast<std::size_t>(std::floor(q + 1e-9));
    const double w = std::max(0.0, q - static_cast<double>(i));
    return i + 1 < hst.size() ? (1 - w) * hst[i] + w * hst[i + 1] : hst[std::min(i, hst.size() - 1)];
  };
  auto force = [&](int i, double t) { return t >= S.t_on[i] - 1e-12 ? S.F[i] : 0.0; };
  using V = std::vector<double>;
  auto deriv = [&](double t, const V& x) {
    V d(static_cast<std::size_t>(n), 0.0);
    for (int j = 0; j < k; ++j) {
      const double x1 = x[2 * j], x2 = x[2 * j + 1], s = x2 + S.lambda_m[j] * x1;
      double u = (-kMaster.a1 * x1 - (kMaster.a2 + S.lambda_m[j]) * x2 + S.k_m[j] * s) / kMaster.b + force(j, t);
      for (int i = 0; i < l; ++i) u += S.k_f * S.k_e[i] * delayed(hs[i], t - S.T_m[j][i]);  // r_m = k_f k_e
      d[2 * j] = x2;
      d[2 * j + 1] = kMaster.a1 * x1 + kMaster.a2 * x2 + kMaster.b * u;
    }
    for (int j = 0; j < l; ++j) {
      const double x1 = x[2 * (k + j)], x2 = x[2 * (k + j) + 1], s = x2 + S.lambda_s[j] * x1;
      double u = (-kSlave.a1 * x1 - (kSlave.a2 + S.lambda_s[j]) * x2 + S.k_s[j] * s) / kSlave.b + S.k_e[j] * x1;
      for (int i = 0; i < k; ++i)
        u += S.r_s[j][i] * delayed(hm[i], t - S.T_s[j][i]) + S.G_s[j][i] * force(i, t - S.T_s[j][i]);
      d[2 * (k + j)] = x2;
      d[2 * (k + j) + 1] = kSlave.a1 * x1 + kSlave.a2 * x2 + kSlave.b * (u - S.k_e[j] * x1);
    }
    return d;
  };
  Traj tr;
  tr.xm.resize(static_cast<std::size_t>(k));
  tr.xs.resize(static_cast<std::size_t>(l));
  V x(static_cast<std::size_t>(n), 0.0);
  for (std::size_t s = 0; s <= N; ++s) {
    const double t = static_cast<double>(s) * h;
    for (int j = 0; j < k; ++j) hm[j][s] = x[2 * j + 1] + S.lambda_m[j] * x[2 * j];
    for (int j = 0; j < l; ++j) hs[j][s] = x[2 * (k + j) + 1] + S.lambda_s[j] * x[2 * (k + j)];
    if (s % 10 == 0) {
      for (int j = 0; j < k; ++j) tr.xm[j].push_back(x[2 * j]);
      for (int j = 0; j < l; ++j) tr.xs[j].push_back(x[2 * (k + j)]);
    }
    if (s == N) break;
    test::rk4_step(x, t, h, deriv);
  }
  return tr;
}

// Largest deviation of every node's position from the RK4 solution, every 10 ms, relative to
// the largest |x| of the RK4 solution.
double deviation(const MlRun& r, const Traj& ref, double duration) {
  double scale = 0, worst = 0;
  for (const auto& v : ref.xm)
    for (double x : v) scale = std::max(scale, std::abs(x));
  for (const auto& v : ref.xs)
    for (double x : v) scale = std::max(scale, std::abs(x));
  for (int ms = 10; ms <= std::lround(duration * 1000); ms += 10) {
    const double t = ms * 1e-3;
    for (std::size_t j = 0; j < ref.xm.size(); ++j)
      worst = std::max(worst, std::abs(r.masters[j].at("x_m1", t) - ref.xm[j][static_cast<std::size_t>(ms)]));
    for (std::size_t j = 0; j < ref.xs.size(); ++j)
      worst = std::max(worst, std::abs(r.slaves[j].at("x_s1", t) - ref.xs[j][static_cast<std::size_t>(ms)]));
  }
  return worst / scale;
}

// The sampled (1 kHz, zero-order hold) runtime against the continuous solution: 0.5 % of the
// motion's size (measured: about 0.1 %).
constexpr double kTrajTol = 5e-3;
// Steady-state invariants after 20 s (slowest mode e^{−t}: e^{−15} ≈ 3e-7 at the window).
constexpr double kRestTol = 1e-4;

double rel(double a, double b) { return std::abs(a - b) / std::max(std::abs(b), 1e-12); }

// Worst relative violation of s_s^j → Σ α s_m and x_s^j → λ_s⁻¹ Σ α λ_m x_m at the end.
double invariant_violation(const MlRun& r, const MlSetup& S) {
  double worst = 0;
  for (int j = 0; j < S.l; ++j) {
    double s_ref = 0, x_ref = 0;
    for (int i = 0; i < S.k; ++i) {
      s_ref += S.alpha[j][i] * r.masters[i].final_mean("s_m", 1.0);
      x_ref += S.alpha[j][i] * S.lambda_m[i] * r.masters[i].final_mean("x_m1", 1.0) / S.lambda_s[j];
    }
    worst = std::max({worst, rel(r.slaves[j].final_mean("s_s", 1.0), s_ref), rel(r.slaves[j].final_mean("x_s1", 1.0), x_ref)});
  }
  return worst;
}

std::vector<std::string> gains_overrides(const std::map<std::string, double>& g, const std::string& name, double factor) {
  std::vector<std::string> o = {"design.solution=null"};
  for (const auto& [n, v] : g) {
    char b[64];
    std::snprintf(b, sizeof b, "%.17g", n == name ? v * factor : v);
    o.push_back("design.gains." + n + "=" + b);
  }
  return o;
}

}  // namespace

// ---- 2 × 2 ------------------------------------------------------------------------------------

TEST(CscMultilateralSim, TwoByTwoFollowsTheIndependentDelayedSolution) {
  const MlRun r = run("config/ch11_2x2.yaml", {}, "ml22", 2, 2);
  // The trial runs the Eq (11.20) gains (refined from the printed 4 digits).
  const std::map<std::string, double> printed = {{"k_m1", -10.6583}, {"k_m2", -2.4041}, {"k_s1", -3.5162},
                                                 {"k_s2", -9.4214},  {"r_s1_1", -15.7894}, {"r_s1_2", 2.5851},
                                                 {"r_s2_1", -0.1891}, {"r_s2_2", 11.6481}, {"G_s1_1", 0.6813},
                                                 {"G_s1_2", 0.2920}, {"G_s2_1", 0.5840}, {"G_s2_2", 0.3893}};
  for (const auto& [n, v] : printed) EXPECT_NEAR(r.gains.at(n), v, 1e-3 * std::abs(v) + 1e-3) << n;
  MlSetup S = two_by_two();
  take_gains(S, r.gains);
  const Traj ref = rk4(S, 20.0);
  const double dev = deviation(r, ref, 20.0);
  std::cout << "2x2 runtime vs RK4: " << dev << " of the motion's size\n";
  EXPECT_LT(dev, kTrajTol);
  // The channels really arrive with the per-link delays (exact in the simulator).
  EXPECT_NEAR(r.slaves[0].final_mean("master1_composite_delay_ms", 1.0), 300.0, 1e-6);
  EXPECT_NEAR(r.slaves[0].final_mean("master2_composite_delay_ms", 1.0), 200.0, 1e-6);
  EXPECT_NEAR(r.masters[1].final_mean("slave2_composite_delay_ms", 1.0), 100.0, 1e-6);
  EXPECT_NEAR(r.masters[1].final_mean("slave1_composite_delay_ms", 1.0), 200.0, 1e-6);
  // Steady state: composite slaves at α s_m, positions at λ_s⁻¹ α λ_m x_m (here λ = 1).
  EXPECT_LT(invariant_violation(r, S), kRestTol);
  EXPECT_GT(r.masters[1].final_mean("x_m1", 1.0), 1e-2);  // both masters moved
  // The slave's own reference signals converge to what it tracks.
  for (int j = 0; j < 2; ++j) {
    EXPECT_LT(std::abs(r.slaves[j].final_mean("e_s", 1.0)), 1e-6);
    EXPECT_LT(std::abs(r.slaves[j].final_mean("e_x_s1", 1.0)), 1e-6);
  }
  // Each master reflects Σ_i r_m^i s_s^i = k_f Σ_i k_e^i λ_s^i x_s^i = 0.1 Σ F_e.
  const double sum_Fe = r.slaves[0].final_mean("F_e", 1.0) + r.slaves[1].final_mean("F_e", 1.0);
  for (int j = 0; j < 2; ++j) EXPECT_NEAR(r.masters[j].final_mean("F_r", 1.0) / sum_Fe, 0.1, 1e-4);
}

TEST(CscMultilateralSim, TwoByTwoMotionScalingRestsAtLambdaSInverseAlphaLambdaM) {
  // λ_m = (1, 1.5), λ_s = (2, 1): the laws cancel λ, so the gains stay those of Eq (11.20).
  const MlRun r = run("config/ch11_2x2.yaml",
                    {"design.masters.1.lambda=1.5", "design.slaves.0.lambda=2"}, "ml22scale", 2, 2);
  MlSetup S = two_by_two();
  S.lambda_m = {1, 1.5};
  S.lambda_s = {2, 1};
  take_gains(S, r.gains);
  EXPECT_LT(invariant_violation(r, S), kRestTol);
  EXPECT_LT(deviation(r, rk4(S, 20.0), 20.0), kTrajTol);
  // …and the invariant with unit λ does not hold here (the check can fail).
  EXPECT_GT(invariant_violation(r, two_by_two()), 0.05);
}

TEST(CscMultilateralSim, TwoByTwoFailsForAPerturbedGainOrDelay) {
  const MlRun r0 = run("config/ch11_2x2.yaml", {}, "ml22ref", 2, 2);
  MlSetup S = two_by_two();
  take_gains(S, r0.gains);
  const Traj ref = rk4(S, 20.0);
  {
    // r_s1_1 5 % off (through design.gains): another trajectory, and s_s ≠ α s_m at rest.
    const MlRun r = run("config/ch11_2x2.yaml", gains_overrides(r0.gains, "r_s1_1", 1.05), "ml22g", 2, 2);
    std::cout << "2x2 r_s1_1 +5 %: deviation " << deviation(r, ref, 20.0) << ", invariant " << invariant_violation(r, S) << "\n";
    EXPECT_GT(deviation(r, ref, 20.0), kTrajTol);
    EXPECT_GT(invariant_violation(r, S), 1e-3);
  }
  {
    // the unperturbed gains through design.gains reproduce the run (the override path works)
    const MlRun r = run("config/ch11_2x2.yaml", gains_overrides(r0.gains, "", 1.0), "ml22g0", 2, 2);
    EXPECT_LT(deviation(r, ref, 20.0), kTrajTol);
  }
  {
    // master1 → slave1 delayed by 0.4 s instead of 0.3 s: the trajectory differs (the rest
    // point does not depend on the delays).
    const MlRun r = run("config/ch11_2x2.yaml", {"links.master1_to_slave1.delay.T_s=0.4"}, "ml22d", 2, 2);
    std::cout << "2x2 T_s1^1 = 0.4 s: deviation " << deviation(r, ref, 20.0) << "\n";
    EXPECT_GT(deviation(r, ref, 20.0), kTrajTol);
    EXPECT_LT(invariant_violation(r, S), kRestTol);
  }
}

// ---- 1 × 3 ------------------------------------------------------------------------------------

TEST(CscMultilateralSim, OneByThreeTracksAndReflectsATenthOfTheSummedEnvironmentForce) {
  const MlRun r = run("config/ch11_1x3.yaml", {}, "ml13", 1, 3);
  MlSetup S = one_by_three();
  take_gains(S, r.gains);
  const double dev = deviation(r, rk4(S, 20.0), 20.0);
  std::cout << "1x3 runtime vs RK4: " << dev << " of the motion's size\n";
  EXPECT_LT(dev, kTrajTol);
  EXPECT_LT(invariant_violation(r, S), kRestTol);  // unity authority: x_s^j = x_m
  // Fig 11.5: F_r = 0.1 Σ F_e at the master (r_m^i = k_f k_e^i, λ_s = 1).
  double sum_Fe = 0;
  for (const auto& s : r.slaves) sum_Fe += s.final_mean("F_e", 1.0);
  EXPECT_GT(sum_Fe, 1.0);
  EXPECT_NEAR(r.masters[0].final_mean("F_r", 1.0) / sum_Fe, 0.1, 1e-4);
  {
    // The trial runs the withheld Eq (11.21) gains: their Taylor-delayed Ã is Eq (B.4).
    auto trial = runtime::load_trial(test::source_path("config/ch11_1x3.yaml"), {});
    const auto* arch = dynamic_cast<const control::CscMultilateralArchitecture*>(trial->arch.get());
    ASSERT_NE(arch, nullptr);
    Eigen::MatrixXd B4(4, 4);
    B4 << -1.6160, 0.5751, 1.1244, 3.0831, 0.6857, -6.5578, -1.5904, -4.3608, 0.4994, -0.7471, -5.0551, -4.0054, 2.4295,
        -1.4340, -2.8037, -16.7554;
    const auto st = design::csc_multilateral_stability(arch->params(), arch->gains(), true);
    EXPECT_LT((st.At - B4).cwiseAbs().maxCoeff(), 2e-3 * B4.cwiseAbs().maxCoeff()) << st.At;
    ASSERT_TRUE(st.lmi.has_value());
    EXPECT_TRUE(st.lmi->feasible);  // Eq (B.5)
  }
  // each slave's environment force is k_e^j x_s^j with x_s^j = x_m
  const double xm = r.masters[0].final_mean("x_m1", 1.0);
  for (int j = 0; j < 3; ++j) EXPECT_NEAR(r.slaves[j].final_mean("F_e", 1.0), S.k_e[j] * xm, 1e-4 * S.k_e[j] * xm);
}

TEST(CscMultilateralSim, OneByThreeFailsForAPerturbedGainOrDelay) {
  const MlRun r0 = run("config/ch11_1x3.yaml", {}, "ml13ref", 1, 3);
  MlSetup S = one_by_three();
  take_gains(S, r0.gains);
  const Traj ref = rk4(S, 20.0);
  {
    const MlRun r = run("config/ch11_1x3.yaml", gains_overrides(r0.gains, "k_s3", 1.05), "ml13g", 1, 3);
    std::cout << "1x3 k_s3 +5 %: deviation " << deviation(r, ref, 20.0) << ", invariant " << invariant_violation(r, S) << "\n";
    EXPECT_GT(deviation(r, ref, 20.0), kTrajTol);
    EXPECT_GT(invariant_violation(r, S), 1e-3);
  }
  {
    const MlRun r = run("config/ch11_1x3.yaml", {"links.slave3_to_master1.delay.T_s=0.3"}, "ml13d", 1, 3);
    std::cout << "1x3 T_m1^3 = 0.3 s: deviation " << deviation(r, ref, 20.0) << "\n";
    EXPECT_GT(deviation(r, ref, 20.0), kTrajTol);
  }
}

// ---- the trial's report ----------------------------------------------------------------------

TEST(CscMultilateralSim, ReportListsEverySolutionAndTheDelayedLoopOfTheLaws) {
  auto trial = runtime::load_trial(test::source_path("config/ch11_2x2.yaml"), {});
  const auto& rep = trial->report;
  ASSERT_EQ(rep.solutions.size(), 4u);  // eq11.20 under the per-block conditions
  for (const auto& s : rep.solutions) {
    double residual = 1;
    for (const auto& q : s)
      if (q.name == "residual") residual = q.value;
    EXPECT_LT(residual, 1e-9);
  }
  // The Taylor model of the laws' loop holds the Appendix B spectrum (Eq B.2) besides −λ.
  const std::vector<std::complex<double>> b2 = {{-9.4906, 3.0395}, {-9.4906, -3.0395}, {-4.4122, 0}, {-1.7996, 0}};
  for (const auto& z : b2) {
    double best = 1e9;
    for (const auto& p : rep.taylor_poles) best = std::min(best, std::abs(p - z));
    EXPECT_LT(best, 2e-3 * std::abs(z)) << z;
  }
  EXPECT_EQ(rep.taylor_verdict, "stable");
  EXPECT_EQ(rep.delayed_verdict, "stable");
  EXPECT_NE(rep.theorem.find("Lyapunov certificate (Eq B.1) P = "), std::string::npos) << rep.theorem;
  // Designed with the per-link Taylor delays, the laws' Taylor model has exactly p ∪ q (and −λ).
  {
    auto tt = runtime::load_trial(test::source_path("config/ch11_2x2.yaml"),
                                  {"design.delay_model=taylor", "design.solution=null"});
    std::vector<double> want = {-1, -1, -1, -1, -2, -4, -10, -10}, got;
    for (const auto& z : tt->report.taylor_poles) {
      EXPECT_LT(std::abs(z.imag()), 1e-5) << z;  // −10 is double: it splits at ~1e-7
      got.push_back(z.real());
    }
    std::sort(got.begin(), got.end());
    std::sort(want.begin(), want.end());
    ASSERT_EQ(got.size(), want.size());
    for (std::size_t i = 0; i < got.size(); ++i) EXPECT_NEAR(got[i], want[i], 1e-5 * std::abs(want[i]));
  }
  // Unit-sum authority: no warning; a row that does not sum to one warns.
  for (const auto& w : rep.warnings) EXPECT_EQ(w.find("authority"), std::string::npos) << w;
  auto t2 = runtime::load_trial(test::source_path("config/ch11_2x2.yaml"),
                                {"design.slaves.1.alpha=[0.6, 0.5]", "design.solution=null"});
  bool warned = false;
  for (const auto& w : t2->report.warnings) warned = warned || w.find("authority factors of slave 2") != std::string::npos;
  EXPECT_TRUE(warned);
  // Bad input is a ConfigError at the key.
  EXPECT_THROW(runtime::load_trial(test::source_path("config/ch11_2x2.yaml"), {"design.p=[2]"}), config::ConfigError);
  EXPECT_THROW(runtime::load_trial(test::source_path("config/ch11_2x2.yaml"), {"design.slaves.0.alpha=[1, 2, 3]"}),
               config::ConfigError);
}
