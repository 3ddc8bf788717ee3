// The baselines: the error-force-compensated scheme (Eq 6.49/6.50, Fig 6.11) and EFC-PD
// (Eq 9.28/9.29, Figs 9.8/9.9). Compensator coefficients and their discrete realisation
// against closed forms; trajectories of runtime::simulate against independent RK4
// method-of-steps solutions of the delayed equations written here; steady states against
// closed forms; failures when a gain or the delay is off.
#include <gtest/gtest.h>

#include <array>
#include <cmath>
#include <cstdio>
#include <functional>
#include <vector>

#include "control/architectures/efc.hpp"
#include "control/architectures/efc_pd.hpp"
#include "runtime/offline_sim.hpp"
#include "runtime/recording.hpp"
#include "runtime/trial.hpp"
#include "support/reference.hpp"

using namespace csc;

namespace {

struct Pair {
  runtime::Recording master, slave;
};

Pair simulate(const std::string& config, const std::vector<std::string>& overrides, const test::TempDir& dir) {
  auto trial = runtime::load_trial(test::source_path(config), overrides);
  const auto res = runtime::simulate(*trial, {dir.path(), -1, 0});
  EXPECT_TRUE(res.faults.empty());
  return {runtime::read_recording(dir / "master.csv"), runtime::read_recording(dir / "slave.csv")};
}

// A fixed-step RK4 method-of-steps integrator for x' = f(x, x(t − T)) with zero history
// before t = 0 and T a multiple of h (delayed values at half steps: linear interpolation).
template <std::size_t N>
struct DelayedRk4 {
  using State = std::array<double, N>;
  double T, h;
  std::function<State(double t, const State& x, const State& x_late)> f;
  std::vector<double> t;
  std::vector<State> x;

  void run(double duration) {
    const auto D = static_cast<long>(std::llround(T / h));
    const auto steps = static_cast<long>(std::llround(duration / h));
    x.assign(1, State{});
    t.assign(1, 0.0);
    auto late = [&](long k, double frac) {
      const double idx = static_cast<double>(k - D) + frac;
      State r{};
      if (idx < 0) return r;
      const auto i0 = static_cast<std::size_t>(std::floor(idx));
      const double w = idx - std::floor(idx);
      for (std::size_t i = 0; i < N; ++i) r[i] = w == 0.0 ? x[i0][i] : (1 - w) * x[i0][i] + w * x[i0 + 1][i];
      return r;
    };
    auto add = [](const State& a, const State& k, double c) {
      State r;
      for (std::size_t i = 0; i < N; ++i) r[i] = a[i] + c * k[i];
      return r;
    };
    for (long k = 0; k < steps; ++k) {
      const State& xk = x.back();
      const double tk = static_cast<double>(k) * h;
      const State k1 = f(tk, xk, late(k, 0));
      const State k2 = f(tk + h / 2, add(xk, k1, h / 2), late(k, 0.5));
      const State k3 = f(tk + h / 2, add(xk, k2, h / 2), late(k, 0.5));
      const State k4 = f(tk + h, add(xk, k3, h), late(k, 1));
      State n;
      for (std::size_t i = 0; i < N; ++i) n[i] = xk[i] + h / 6 * (k1[i] + 2 * k2[i] + 2 * k3[i] + k4[i]);
      x.push_back(n);
      t.push_back(static_cast<double>(k + 1) * h);
    }
  }
  double at(std::size_t i, double when) const { return x[static_cast<std::size_t>(std::llround(when / h))][i]; }
};

// Fig 6.11's EFC setting (config/ch6_efc_compare.yaml).
constexpr double bm = 0.2656, am2 = -7.1429, bs = 0.2729, as2 = -6.25, k_e = 50, T = 0.1;
constexpr double xi_m = 0.3855, xi_s = 0.983, w_m = 0.0348, w_s = 3.0386, Nf = 200;

// The continuous EFC loop, Eq (6.49)/(6.50), J = 1/b, the s of C1/C4 as N s/(s + N).
// State (x_m1, x_m2, x_s1, x_s2, z4, z1); ∫V = x (zero initial state and history).
DelayedRk4<6> efc_reference(double F, double omega_s, double delay, double duration) {
  const double Jm = 1 / bm, Js = 1 / bs;
  DelayedRk4<6> r;
  r.T = delay;
  r.h = 1e-4;
  r.f = [=](double, const std::array<double, 6>& x, const std::array<double, 6>& xl) {
    const double Vs_l = xl[3], Vm_l = xl[1];
    // u_m = F_h − C_m V_m − F_e(t − T) − C4 V_s(t − T), C4 = −(2ξ_mω_m + ω_m²/s + s) J_m
    const double Cm = (2 * xi_m * w_m * x[1] + w_m * w_m * x[0]) * Jm;
    const double C4 = -(2 * xi_m * w_m * Vs_l + w_m * w_m * xl[2] + Nf * (Vs_l - x[4])) * Jm;
    const double um = F - Cm - k_e * xl[2] - C4;
    // u_s = −C_s V_s + C1 V_m(t − T), C1 = (2ξ_sω_s + ω_s²/s + s) J_s
    const double Cs = (2 * xi_s * omega_s * x[3] + omega_s * omega_s * x[2]) * Js;
    const double C1 = (2 * xi_s * omega_s * Vm_l + omega_s * omega_s * xl[0] + Nf * (Vm_l - x[5])) * Js;
    const double us = -Cs + C1;
    return std::array<double, 6>{x[1], am2 * x[1] + bm * um, x[3], as2 * x[3] + bs * (us - k_e * x[2]),
                                 Nf * (Vs_l - x[4]), Nf * (Vm_l - x[5])};
  };
  r.run(duration);
  return r;
}

template <std::size_t N>
double worst_deviation(const Pair& p, const DelayedRk4<N>& ref, std::size_t im, std::size_t is, double t_end) {
  const double scale = std::max(std::abs(ref.x.back()[im]), std::abs(ref.x.back()[is]));
  double w = 0;
  for (double t = 0.01; t <= t_end - 0.01; t += 0.01) {
    w = std::max(w, std::abs(p.master.at("x_m1", t) - ref.at(im, t)) / scale);
    w = std::max(w, std::abs(p.slave.at("x_s1", t) - ref.at(is, t)) / scale);
  }
  return w;
}

constexpr double kTrajectoryTol = 5e-3;  // relative to the final position

}  // namespace

TEST(Efc, CompensatorsFollowEq650) {
  design::EfcParams P;
  P.J_m = 1 / bm;
  P.J_s = 1 / bs;
  P.xi_m = xi_m;
  P.xi_s = xi_s;
  P.omega_m = w_m;
  P.omega_s = w_s;
  P.C6 = 0;
  P.C2 = 1;
  const design::EfcGains g = design::efc_gains(P);
  EXPECT_DOUBLE_EQ(g.C_m.p, 2 * xi_m * w_m / bm);
  EXPECT_DOUBLE_EQ(g.C_m.i, w_m * w_m / bm);
  EXPECT_DOUBLE_EQ(g.C_m.d, 0);
  EXPECT_DOUBLE_EQ(g.C_s.p, 2 * xi_s * w_s / bs);
  EXPECT_DOUBLE_EQ(g.C_s.i, w_s * w_s / bs);
  EXPECT_DOUBLE_EQ(g.C1.p, g.C_s.p);
  EXPECT_DOUBLE_EQ(g.C1.i, g.C_s.i);
  EXPECT_DOUBLE_EQ(g.C1.d, 1 / bs);
  EXPECT_DOUBLE_EQ(g.C4.p, -g.C_m.p);
  EXPECT_DOUBLE_EQ(g.C4.i, -g.C_m.i);
  EXPECT_DOUBLE_EQ(g.C4.d, -1 / bm);
  EXPECT_EQ(g.C5, -1.0);
  EXPECT_TRUE(design::efc_warnings(P).empty());
  P.C2 = 2;
  EXPECT_FALSE(design::efc_warnings(P).empty());  // C2 ≠ 1 + C6
  P.C2 = 0;
  EXPECT_THROW(design::efc_gains(P), design::DesignError);
}

TEST(Efc, DiscreteCompensatorIsExactForPiecewiseLinearInput) {
  // v = 0.3 t (a ramp): ∫v = 0.15 t², N s/(s+N) v = 0.3 (1 − e^{−N t}) from zero history.
  control::EfcCompensator c({0.5, 2.0, 0.25}, 200.0);
  double worst = 0;
  for (int k = 0; k <= 3000; ++k) {
    const double t = k * 1e-3, v = 0.3 * t;
    const double out = c.update(t, v);
    const double want = 0.5 * v + 2.0 * 0.15 * t * t + 0.25 * 0.3 * (1 - std::exp(-200.0 * t));
    worst = std::max(worst, std::abs(out - want));
  }
  EXPECT_LT(worst, 1e-12);
  // A sine is not piecewise linear: O(h²) then, still close.
  control::EfcCompensator s({0.0, 1.0, 1.0}, 50.0);
  double w2 = 0;
  const double a = 50.0 / (50.0 * 50.0 + 4.0);  // N s/(s + N) on sin 2t: steady part
  for (int k = 0; k <= 5000; ++k) {
    const double t = k * 1e-3;
    const double out = s.update(t, std::sin(2 * t));
    const double integ = (1 - std::cos(2 * t)) / 2;
    // exact response of N s/(s+N) to sin(ωt), ω = 2, from rest
    const double d = 50.0 * (a * (50.0 * std::sin(2 * t) - 2.0 * std::cos(2 * t)) + 2.0 * a * std::exp(-50.0 * t));
    const double deriv = 50.0 * std::sin(2 * t) - d;  // N (v − z) with z the filter state
    w2 = std::max(w2, std::abs(out - (integ + deriv)));
  }
  EXPECT_LT(w2, 1e-4);
}

TEST(Efc, Fig611TrajectoryMatchesAnIndependentDelayedSolution) {
  test::TempDir dir("efc-traj");
  const Pair p = simulate("config/ch6_efc_compare.yaml", {}, dir);
  const auto ref = efc_reference(1.0, w_s, T, 10.0);
  const double err = worst_deviation(p, ref, 0, 2, 10.0);
  std::printf("EFC: largest deviation %.3g of the final position\n", err);
  EXPECT_LT(err, kTrajectoryTol);
  // Steady state (closed form): the slave rests where ω_s² J_s (x_m − x_s) = F_e, the master
  // where F_h = F_e + ω_m² J_m (x_m − x_s): a position error proportional to the force.
  const double Js = 1 / bs, Jm = 1 / bm;
  const double Fe = 1.0 / (1 + w_m * w_m * Jm / (w_s * w_s * Js));
  EXPECT_NEAR(p.slave.final_mean("F_e", 0.5), Fe, 2e-3 * Fe);
  EXPECT_NEAR(p.master.final_mean("x_m1", 0.5) - p.slave.final_mean("x_s1", 0.5), Fe / (w_s * w_s * Js), 3e-3 * Fe / (w_s * w_s * Js));
  EXPECT_NEAR(p.master.final_mean("F_r", 0.5), Fe, 2e-3);  // F_r = C2 F_e(t − T)
  // Perturbed ω_s, or a longer delay: the comparison fails.
  test::TempDir d2("efc-ws");
  const double e_w = worst_deviation(simulate("config/ch6_efc_compare.yaml", {"design.omega_s_rad_s=3.3"}, d2), ref, 0, 2, 10.0);
  test::TempDir d3("efc-T");
  const double e_T = worst_deviation(
      simulate("config/ch6_efc_compare.yaml", {"design.T_s=0.12", "safety.allow_unstable_design=true"}, d3), ref, 0, 2, 10.0);
  std::printf("EFC: ω_s = 3.3: %.3g, T = 0.12 s: %.3g\n", e_w, e_T);
  EXPECT_GT(e_w, 2 * kTrajectoryTol);
  EXPECT_GT(e_T, 2 * kTrajectoryTol);
}

TEST(Efc, ReportTaylorModelMisleadsTheTrueLoopIsStable) {
  auto trial = runtime::load_trial(test::source_path("config/ch6_efc_compare.yaml"), {});
  const auto& r = trial->report;
  EXPECT_EQ(r.architecture, "efc");
  EXPECT_EQ(r.taylor_verdict, "unstable");  // x(t − T) ≈ x − T x' fails for this loop
  EXPECT_EQ(r.delayed_verdict, "stable");
  EXPECT_LT(r.spectral_abscissa, 0);
  // The lightly damped pair near π/T: the nearly neutral acceleration feedback (N finite).
  EXPECT_NEAR(std::abs(r.delayed_roots[0].imag()), std::acos(-1.0) / T, 2.0);
  // A sharper derivative (larger N) moves it towards the imaginary axis.
  auto sharp = runtime::load_trial(test::source_path("config/ch6_efc_compare.yaml"), {"design.derivative_filter_rad_s=2000"});
  EXPECT_GT(sharp->report.spectral_abscissa, r.spectral_abscissa);
}

namespace {

// EFC-PD (Eq 9.28/9.29) with the Eq (9.31) gains on the Sec 9.3 plants, constant force.
constexpr double kpm = 15.8996, kdm = 2.3574, kps = 0.0005, kds = 7.1134, cx = -20, b_env = 0.1;

DelayedRk4<4> efc_pd_reference(double F, double k_pm, double delay, double duration) {
  DelayedRk4<4> r;
  r.T = delay;
  r.h = 1e-4;
  r.f = [=](double, const std::array<double, 4>& x, const std::array<double, 4>& xl) {
    const double um = F + k_pm * (xl[2] - x[0]) + kdm * (xl[3] - x[1]);
    const double Fe = k_e * x[2] + b_env * x[3];
    const double us = kps * (xl[0] - x[2]) + kds * (xl[1] - x[3]) + Fe;  // τ_e = F_e
    return std::array<double, 4>{x[1], am2 * x[1] + cx * x[0] * std::sin(x[0]) + bm * um, x[3],
                                 as2 * x[3] + cx * x[2] * std::sin(x[2]) + bs * (us - Fe)};
  };
  r.run(duration);
  return r;
}

const std::vector<std::string> kConstantForce = {"nodes.operator={device: {type: constant_force, force_N: 0.5}, force: {from: sensor}}",
                                                 "trial.duration_s=10"};

}  // namespace

TEST(EfcPd, TrajectoryMatchesAnIndependentDelayedSolution) {
  // The tolerance here is tighter than the EFC one: under a constant force this loop is slow
  // compared with T (the slave follows the master's velocity through k_ds with a lag), so a
  // change ΔT of the delay mostly shifts the slave's trajectory in time, by ΔT max|ẋ_s| ≈
  // 0.05 s × 3e-3 rad/s ≈ 1.6e-4 rad ≈ 0.5 % of the final position for T = 0.1 → 0.15 s.
  // The runtime (1 kHz, zero-order hold) matches the continuous solution within ~2e-4.
  constexpr double kTol = 1e-3;
  test::TempDir dir("efcpd-traj");
  const Pair p = simulate("config/ch9_efcpd_compare.yaml", kConstantForce, dir);
  const auto ref = efc_pd_reference(0.5, kpm, T, 10.0);
  const double err = worst_deviation(p, ref, 0, 2, 10.0);
  std::printf("EFC-PD: largest deviation %.3g of the final position\n", err);
  EXPECT_LT(err, kTol);
  // Near rest (ẋ, ẍ ≈ 0) the master's equation, Eq (9.25) plant with a_m1 x sin x, gives
  //   0 = −a_m1 x_m sin x_m + b_m (F + k_pm e_m):  e_m = −(F + c x_m sin x_m / b_m) / k_pm,
  // c = −a_m1 = −20, and F_r = −k_pm e_m = F + c x_m sin x_m / b_m (the plant's own
  // nonlinearity takes part of the operator's force; the pair still creeps, see efc_pd.hpp).
  const double xm = p.master.final_mean("x_m1", 0.5);
  const double F_r_rest = 0.5 + cx * xm * std::sin(xm) / bm;
  EXPECT_NEAR(p.master.final_mean("e_m_law", 0.5), -F_r_rest / kpm, 0.01 * F_r_rest / kpm);
  EXPECT_NEAR(p.master.final_mean("F_r", 0.5), F_r_rest, 0.01 * F_r_rest);
  // k_pm or the delay off: the comparison fails.
  std::vector<std::string> o = kConstantForce;
  o.push_back("design.gains.k_pm=14");
  test::TempDir d2("efcpd-k");
  const double e_k = worst_deviation(simulate("config/ch9_efcpd_compare.yaml", o, d2), ref, 0, 2, 10.0);
  o = kConstantForce;
  o.push_back("design.T_s=0.15");
  test::TempDir d3("efcpd-T");
  const double e_T = worst_deviation(simulate("config/ch9_efcpd_compare.yaml", o, d3), ref, 0, 2, 10.0);
  std::printf("EFC-PD: k_pm = 14: %.3g, T = 0.15 s: %.3g\n", e_k, e_T);
  EXPECT_GT(e_k, 2 * kTol);
  EXPECT_GT(e_T, 2 * kTol);
}

TEST(EfcPd, ReportShowsTheFreeCommonModeOfEnvironmentCompensation) {
  auto trial = runtime::load_trial(test::source_path("config/ch9_efcpd_compare.yaml"), {});
  EXPECT_EQ(trial->report.delayed_verdict, "marginal");  // s = 0: common displacement is free
  EXPECT_TRUE(trial->report.steady_state.empty());
  // Without τ_e the environment holds the slave: a unique rest state of the linear analysis
  // model (a_1 = 0). There the master balances F = k_pm (x_m − x_s) and the slave
  // k_ps (x_m − x_s) = F_e = k_e x_s: F_e / F = k_ps / k_pm (a PD coupling with
  // k_ps ≠ k_pm does not transmit the force), x_m − x_s = F / k_pm.
  auto plain = runtime::load_trial(test::source_path("config/ch9_efcpd_compare.yaml"), {"design.environment_compensation=false"});
  ASSERT_FALSE(plain->report.steady_state.empty());
  int seen = 0;
  for (const auto& q : plain->report.steady_state) {
    if (q.name == "F_e_per_N") {
      ++seen;
      EXPECT_NEAR(q.value, kps / kpm, 1e-6 * kps / kpm);
    }
    if (q.name == "e_m_per_N") {
      ++seen;
      EXPECT_NEAR(q.value, 1 / kpm, 1e-6 / kpm);
    }
    if (q.name == "x_s1_per_N") {
      ++seen;
      EXPECT_NEAR(q.value, kps / kpm / k_e, 1e-6 * kps / kpm / k_e);
    }
    if (q.name == "F_r_per_N") {
      ++seen;
      EXPECT_NEAR(q.value, 1.0, 1e-6);
    }
  }
  EXPECT_EQ(seen, 4);
  EXPECT_EQ(plain->report.delayed_verdict, "stable");
}
