// csc-sim runs the Ch 12 scenarios (config/ch12_2x2.yaml, config/ch12_1x2_qube.yaml) with the
// very NodeRuntime, laws, observers, devices and delay lines the DDS nodes run. Checked here:
// the 2×2 trajectories against an independent RK4 solution of the delayed loop with observers
// (plants Eq 12.31, laws Eq 12.3/12.4, observers on the nominal Eq 12.28, written HERE); the
// steady-state invariants of Sec 12.1 (composite slaves → α s_m, slave positions →
// λ_s⁻¹ α λ_m x_m) with nominal ≠ actual plants and an injected disturbance; every observer's
// estimate against the lumped uncertainty f = x2' − (a1 x1 + a2 x2 + b u) of its nominal model
// computed from the actual plant; and that a perturbed gain or delay fails these comparisons.
#include <gtest/gtest.h>

#include <algorithm>
#include <array>
#include <cmath>
#include <cstdio>
#include <cstdlib>
#include <new>
#include <map>
#include <string>
#include <vector>

#include "config/section.hpp"
#include "control/architectures/csc_multilateral_dob.hpp"
#include "runtime/offline_sim.hpp"
#include "runtime/recording.hpp"
#include "runtime/trial.hpp"
#include "support/method_of_steps.hpp"
#include "support/reference.hpp"

using namespace csc;

// Counting global operator new (this executable only): the node laws' step() must not allocate.
namespace {
thread_local bool t_count_allocs = false;
long g_allocs = 0;
}  // namespace
void* operator new(std::size_t n) {
  if (t_count_allocs) ++g_allocs;
  if (void* p = std::malloc(n ? n : 1)) return p;
  throw std::bad_alloc();
}
void operator delete(void* p) noexcept { std::free(p); }
void operator delete(void* p, std::size_t) noexcept { std::free(p); }
// The nothrow forms too (std::stable_sort's temporary buffer uses them): left to the runtime,
// ASan's would pair its own allocation with the free above (alloc-dealloc mismatch).
void* operator new(std::size_t n, const std::nothrow_t&) noexcept {
  if (t_count_allocs) ++g_allocs;
  return std::malloc(n ? n : 1);
}
void operator delete(void* p, const std::nothrow_t&) noexcept { std::free(p); }

namespace {

struct DobRun {
  std::vector<runtime::Recording> masters, slaves;
  std::map<std::string, double> gains;
  std::map<std::string, double> steady;  // the report's steady state per unit operator force
  double delayed_abscissa = 0;
};

DobRun run(const std::string& config, const std::vector<std::string>& overrides, const std::string& tag, int k, int l) {
  test::TempDir dir(tag);
  auto trial = runtime::load_trial(test::source_path(config), overrides);
  EXPECT_EQ(trial->arch->name(), "csc_multilateral_dob");
  EXPECT_EQ(trial->nodes.size(), static_cast<std::size_t>(2 * k + l));
  const auto res = runtime::simulate(*trial, {dir.path(), -1, 0});
  EXPECT_TRUE(res.faults.empty());
  DobRun r;
  for (int j = 1; j <= k; ++j) r.masters.push_back(runtime::read_recording(dir / ("master" + std::to_string(j) + ".csv")));
  for (int j = 1; j <= l; ++j) r.slaves.push_back(runtime::read_recording(dir / ("slave" + std::to_string(j) + ".csv")));
  for (const auto& q : trial->report.gains) r.gains[q.name] = q.value;
  for (const auto& q : trial->report.steady_state) r.steady[q.name] = q.value;
  r.delayed_abscissa = trial->report.spectral_abscissa;
  return r;
}

// ---- the Sec 12.2 set-up as config/ch12_2x2.yaml states it, written here --------------------

struct Joint {
  double a1, a2, b;
};
struct DobSetup {
  int k = 2, l = 2;
  std::vector<Joint> nom_m{{0, -7.8572, 0.31872}, {0, -6.4286, 0.21248}};  // Eq (12.28), b as gains.yaml
  std::vector<Joint> nom_s{{0, -7.5, 0.32748}, {0, -8.125, 0.32748}};
  std::vector<Joint> act_m{{0, -7.1429, 0.2656}, {0, -7.1429, 0.2656}};     // Eq (12.31)
  std::vector<Joint> act_s{{0, -6.25, 0.2729}, {0, -6.25, 0.2729}};
  std::vector<double> k_e{20, 20};
  double k_f = 0.1;
  std::vector<std::vector<double>> alpha{{0.7, 0.3}, {0.6, 0.4}};
  std::vector<std::vector<double>> T_m{{0.1, 0.2}, {0.2, 0.1}};  // [master j][slave i]
  std::vector<std::vector<double>> T_s{{0.3, 0.2}, {0.2, 0.3}};  // [slave j][master i]
  std::vector<double> F{0.5, 0.5};
  double d_slave1 = 1.0, d_at = 10.0;  // external disturbance on slave 1 (rad/s²)
  double obs_w2 = 90, obs_w1 = 2700, obs_w0 = 27000;
  std::vector<double> k_m, k_s;
  std::vector<std::vector<double>> r_s, G_s;
};

void take_gains(DobSetup& S, const std::map<std::string, double>& g) {
  auto at = [&](const std::string& n) {
    auto it = g.find(n);
    EXPECT_NE(it, g.end()) << n;
    return it == g.end() ? 0.0 : it->second;
  };
  S.k_m = {at("k_m1"), at("k_m2")};
  S.k_s = {at("k_s1"), at("k_s2")};
  S.r_s = {{at("r_s1_1"), at("r_s1_2")}, {at("r_s2_1"), at("r_s2_2")}};
  S.G_s = {{at("G_s1_1"), at("G_s1_2")}, {at("G_s2_1"), at("G_s2_2")}};
}

// Observer gains from the polynomial, solved here from Eq (12.11): l1 = w2 + a2,
// l2 = w1 + a1 + a2 l1, l3 = w0.
std::array<double, 3> obs_gains(const DobSetup& S, const Joint& n) {
  const double l1 = S.obs_w2 + n.a2;
  return {l1, S.obs_w1 + n.a1 + n.a2 * l1, S.obs_w0};
}

struct Traj {
  std::vector<std::vector<double>> xm, xs;  // every 1 ms
};

// Fixed-step RK4 (h = 0.2 ms; h·|λ|max ≈ 0.02) of the continuous delayed loop: per node z = (x1, x2, x̂1, x̂2, f̂);
// actual plants x2' = a1 x1 + a2 x2 + b (u − F_e) + d, F_e = k_e x1 on the slaves; observers on
// the nominal model with x̂(0) = 0; the composites ŝ = x̂2 + x̂1 (λ = 1) are sent and read at
// t − T (linear interpolation in the stored history, zero before t = 0).
Traj rk4(const DobSetup& S, double duration) {
  const double h = 2e-4;
  const int k = S.k, l = S.l, n = 5 * (k + l);
  const int per_ms = 5;
  const auto N = static_cast<std::size_t>(std::lround(duration / h));
  std::vector<std::vector<double>> hm(k, std::vector<double>(N + 1, 0.0)), hs(l, std::vector<double>(N + 1, 0.0));
  auto delayed = [&](const std::vector<double>& hst, double t) {
    if (t <= 0) return 0.0;
    const double q = t / h;
    const auto i = static_cast<std::size_t>(std::floor(q + 1e-9));
    const double w = std::max(0.0, q - static_cast<double>(i));
    return i + 1 < hst.size() ? (1 - w) * hst[i] + w * hst[i + 1] : hst[std::min(i, hst.size() - 1)];
  };
  using V = std::vector<double>;
  std::vector<std::array<double, 3>> Lm, Ls;
  for (int j = 0; j < k; ++j) Lm.push_back(obs_gains(S, S.nom_m[j]));
  for (int j = 0; j < l; ++j) Ls.push_back(obs_gains(S, S.nom_s[j]));
  auto node = [&](const double* z, double u, double Fe, double d, const Joint& act, const Joint& nom,
                  const std::array<double, 3>& L, double* dz) {
    const double e1 = z[0] - z[2];
    dz[0] = z[1];
    dz[1] = act.a1 * z[0] + act.a2 * z[1] + act.b * (u - Fe) + d;
    dz[2] = z[3] + L[0] * e1;
    dz[3] = nom.a1 * z[2] + nom.a2 * z[3] + nom.b * u + L[1] * e1 + z[4];
    dz[4] = L[2] * e1;
  };
  auto deriv = [&](double t, const V& z) {
    V dz(static_cast<std::size_t>(n), 0.0);
    for (int j = 0; j < k; ++j) {
      const double* x = z.data() + 5 * j;
      const Joint& nm = S.nom_m[j];
      const double s = x[3] + x[2];
      double u = (-nm.a1 * x[2] - (nm.a2 + 1) * x[3] + S.k_m[j] * s - x[4]) / nm.b + S.F[j];
      for (int i = 0; i < l; ++i) u += S.k_f * S.k_e[i] * delayed(hs[i], t - S.T_m[j][i]);
      node(x, u, 0.0, 0.0, S.act_m[j], nm, Lm[j], dz.data() + 5 * j);
    }
    for (int j = 0; j < l; ++j) {
      const double* x = z.data() + 5 * (k + j);
      const Joint& ns = S.nom_s[j];
      const double s = x[3] + x[2];
      double u = (-ns.a1 * x[2] - (ns.a2 + 1) * x[3] + S.k_s[j] * s - x[4]) / ns.b;
      for (int i = 0; i < k; ++i)
        u += S.r_s[j][i] * delayed(hm[i], t - S.T_s[j][i]) + S.G_s[j][i] * (t - S.T_s[j][i] >= -1e-12 ? S.F[i] : 0.0);
      const double d = (j == 0 && t >= S.d_at - 1e-12) ? S.d_slave1 : 0.0;
      node(x, u, S.k_e[j] * x[0], d, S.act_s[j], ns, Ls[j], dz.data() + 5 * (k + j));
    }
    return dz;
  };
  Traj tr;
  tr.xm.resize(k);
  tr.xs.resize(l);
  V z(static_cast<std::size_t>(n), 0.0);
  for (std::size_t s = 0; s <= N; ++s) {
    const double t = static_cast<double>(s) * h;
    for (int j = 0; j < k; ++j) hm[j][s] = z[5 * j + 3] + z[5 * j + 2];
    for (int j = 0; j < l; ++j) hs[j][s] = z[5 * (k + j) + 3] + z[5 * (k + j) + 2];
    if (s % per_ms == 0) {
      for (int j = 0; j < k; ++j) tr.xm[j].push_back(z[5 * j]);
      for (int j = 0; j < l; ++j) tr.xs[j].push_back(z[5 * (k + j)]);
    }
    if (s == N) break;
    test::rk4_step(z, t, h, deriv);
  }
  return tr;
}

// Largest deviation of every node's position from the RK4 solution, every 10 ms, relative to
// the largest |x| of the RK4 solution.
double deviation(const DobRun& r, const Traj& ref, double duration) {
  double scale = 0, worst = 0;
  for (const auto* v : {&ref.xm, &ref.xs})
    for (const auto& w : *v)
      for (double x : w) scale = std::max(scale, std::abs(x));
  for (int ms = 10; ms <= std::lround(duration * 1000); ms += 10) {
    const double t = ms * 1e-3;
    for (std::size_t j = 0; j < ref.xm.size(); ++j)
      worst = std::max(worst, std::abs(r.masters[j].at("x_m1", t) - ref.xm[j][static_cast<std::size_t>(ms)]));
    for (std::size_t j = 0; j < ref.xs.size(); ++j)
      worst = std::max(worst, std::abs(r.slaves[j].at("x_s1", t) - ref.xs[j][static_cast<std::size_t>(ms)]));
  }
  return worst / scale;
}

// The sampled runtime (1 kHz, zero-order hold, observers advanced with the previous sample)
// against the continuous solution: 0.5 % of the motion's size.
constexpr double kTrajTol = 5e-3;
// Invariants at the end of 30 s (slowest mode of the loop about e^{−0.66 t}; the disturbance
// steps in at 10 s: e^{−0.66·19.5} ≈ 3e-6).
constexpr double kRestTol = 1e-4;
constexpr double kDuration = 30.0;

double rel(double a, double b) { return std::abs(a - b) / std::max(std::abs(b), 1e-12); }

double invariant_violation(const DobRun& r, const DobSetup& S) {
  double worst = 0;
  for (int j = 0; j < S.l; ++j) {
    double s_ref = 0, x_ref = 0;
    for (int i = 0; i < S.k; ++i) {
      s_ref += S.alpha[j][i] * r.masters[i].final_mean("s_m", 1.0);
      x_ref += S.alpha[j][i] * r.masters[i].final_mean("x_m1", 1.0);  // λ_m = λ_s = 1
    }
    worst = std::max({worst, rel(r.slaves[j].final_mean("s_s", 1.0), s_ref), rel(r.slaves[j].final_mean("x_s1", 1.0), x_ref)});
  }
  return worst;
}

// Worst |d̂ − f| at rest over all nodes, f = x2' − (a1 x1 + a2 x2 + b u) of the nominal model
// from the ACTUAL plant: (a1' − a1) x1 + (a2' − a2) x2 + (b' − b) u − b' F_e + d. `b_scale`
// multiplies the actual b (1: the truth; ≠ 1 to show the comparison can fail).
double disturbance_error(const DobRun& r, const DobSetup& S, double b_scale) {
  double worst = 0;
  for (int j = 0; j < S.k; ++j) {
    const auto& R = r.masters[j];
    const Joint a = S.act_m[j], n = S.nom_m[j];
    const double x1 = R.final_mean("x_m1", 1.0), x2 = R.final_mean("x_m2", 1.0), u = R.final_mean("u_m", 1.0);
    const double f = (a.a1 - n.a1) * x1 + (a.a2 - n.a2) * x2 + (b_scale * a.b - n.b) * u;
    worst = std::max(worst, std::abs(R.final_mean("d_m_hat", 1.0) - f));
  }
  for (int j = 0; j < S.l; ++j) {
    const auto& R = r.slaves[j];
    const Joint a = S.act_s[j], n = S.nom_s[j];
    const double x1 = R.final_mean("x_s1", 1.0), x2 = R.final_mean("x_s2", 1.0), u = R.final_mean("u_s", 1.0),
                 Fe = R.final_mean("F_e", 1.0);
    const double d = j == 0 ? S.d_slave1 : 0.0;
    const double f = (a.a1 - n.a1) * x1 + (a.a2 - n.a2) * x2 + (b_scale * a.b - n.b) * u - b_scale * a.b * Fe + d;
    worst = std::max(worst, std::abs(R.final_mean("d_s_hat", 1.0) - f));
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

TEST(CscMultilateralDobSim, TwoByTwoTrajectoriesInvariantsAndDisturbanceEstimates) {
  const DobRun r = run("config/ch12_2x2.yaml", {}, "mldob22", 2, 2);
  // The trial runs the Eq (12.29)/(12.30) gains (refined from the printed digits).
  const YAML::Node c = test::reference_case("eq12.29");
  const YAML::Node g = c["gains"];
  for (int j = 0; j < 2; ++j) {
    EXPECT_NEAR(r.gains.at("k_m" + std::to_string(j + 1)), g["k_m"][j].as<double>(), 1e-3 * std::abs(g["k_m"][j].as<double>()));
    EXPECT_NEAR(r.gains.at("k_s" + std::to_string(j + 1)), g["k_s"][j].as<double>(), 1e-3 * std::abs(g["k_s"][j].as<double>()));
    for (int i = 0; i < 2; ++i) {
      const std::string ix = std::to_string(j + 1) + "_" + std::to_string(i + 1);
      EXPECT_NEAR(r.gains.at("r_s" + ix), g["r_s"][j][i].as<double>(), 1e-3 * std::abs(g["r_s"][j][i].as<double>()));
      EXPECT_NEAR(r.gains.at("G_s" + ix), g["G_s"][j][i].as<double>(), 1e-3 * std::abs(g["G_s"][j][i].as<double>()));
      const std::string li = std::to_string(j + 1) + "_" + std::to_string(i + 1);
      EXPECT_NEAR(r.gains.at("L_m" + li), g["L_m" + std::to_string(j + 1)][i].as<double>(), 1e-3 * g["L_m" + std::to_string(j + 1)][i].as<double>());
      EXPECT_NEAR(r.gains.at("L_s" + li), g["L_s" + std::to_string(j + 1)][i].as<double>(), 1e-3 * g["L_s" + std::to_string(j + 1)][i].as<double>());
    }
  }
  EXPECT_LT(r.delayed_abscissa, 0.0);
  DobSetup S;
  take_gains(S, r.gains);
  const Traj ref = rk4(S, kDuration);
  const double dev = deviation(r, ref, kDuration);
  std::printf("2x2: trajectory deviation from RK4 %.3g of the motion\n", dev);
  EXPECT_LT(dev, kTrajTol);
  // the channels delay as configured
  EXPECT_NEAR(r.slaves[0].final_mean("master1_composite_delay_ms", 1.0), 300.0, 1e-6);
  EXPECT_NEAR(r.masters[0].final_mean("slave2_composite_delay_ms", 1.0), 200.0, 1e-6);
  // invariants of Sec 12.1 with nominal ≠ actual plants and the injected disturbance
  const double inv = invariant_violation(r, S);
  std::printf("2x2: invariant violation %.3g\n", inv);
  EXPECT_LT(inv, kRestTol);
  // the slaves actually move (not the trivial rest) and slave 1's estimate carries the step
  EXPECT_GT(r.slaves[0].final_mean("x_s1", 1.0), 0.04);
  EXPECT_GT(r.slaves[0].final_mean("d_s_hat", 1.0) - r.slaves[1].final_mean("d_s_hat", 1.0), 0.9 * S.d_slave1);
  // the report's rest state (the loop it builds from the runtime laws and observers on the
  // actual plants, per unit force; both operators push 0.5 N) is where the simulation rests —
  // the injected disturbance does not move it (the observer cancels it at rest)
  for (int j = 0; j < 2; ++j) {
    EXPECT_LT(rel(r.masters[j].final_mean("x_m1", 1.0), 0.5 * r.steady.at("x_m1_master" + std::to_string(j + 1))), kRestTol);
    EXPECT_LT(rel(r.slaves[j].final_mean("x_s1", 1.0), 0.5 * r.steady.at("x_s1_slave" + std::to_string(j + 1))), kRestTol);
    EXPECT_LT(rel(r.masters[j].final_mean("F_r", 1.0), 0.5 * r.steady.at("F_r_master" + std::to_string(j + 1))), kRestTol);
  }
  EXPECT_LT(r.steady.at("max_abs_d_hat_minus_lumped"), 1e-9);
  // every observer estimates the lumped uncertainty of its nominal model
  const double de = disturbance_error(r, S, 1.0);
  std::printf("2x2: |d_hat - f| at rest %.3g rad/s²\n", de);
  EXPECT_LT(de, 1e-4);
  // … and the comparison is sharp: a plant b 2 % off, or the disturbance ignored, fails it
  EXPECT_GT(disturbance_error(r, S, 1.02), 1e-2);
  DobSetup S0 = S;
  S0.d_slave1 = 0.0;
  EXPECT_GT(disturbance_error(r, S0, 1.0), 0.5);
  // a perturbed delay in the reference fails the trajectory comparison
  DobSetup Sd = S;
  Sd.T_s[0][0] = 0.35;
  const double dev_T = deviation(r, rk4(Sd, kDuration), kDuration);
  std::printf("2x2: deviation with T_s1^1 = 0.35 s in the reference %.3g\n", dev_T);
  EXPECT_GT(dev_T, kTrajTol);
  // a perturbed observer polynomial in the reference fails it too
  DobSetup So = S;
  So.obs_w2 = 60;
  So.obs_w1 = 1200;
  So.obs_w0 = 8000;  // (s + 20)³
  const double dev_o = deviation(r, rk4(So, kDuration), kDuration);
  std::printf("2x2: deviation with observer poles at -20 in the reference %.3g\n", dev_o);
  EXPECT_GT(dev_o, kTrajTol);
}

TEST(CscMultilateralDobSim, TwoByTwoPerturbedGainFailsAndGivenGainsReproduce) {
  DobRun r0;  // the designed gains, from the trial's report (no need to simulate)
  // (the trial held in a variable: a range-for over a member of the temporary would dangle)
  const auto designed = runtime::load_trial(test::source_path("config/ch12_2x2.yaml"), {});
  for (const auto& q : designed->report.gains) r0.gains[q.name] = q.value;
  DobSetup S;
  take_gains(S, r0.gains);
  const Traj ref = rk4(S, kDuration);
  {
    // design.gains override: r_s2_1 × 1.05 — the trajectories leave the RK4 solution of the
    // designed gains and the composite slave no longer converges to α s_m exactly
    const DobRun r = run("config/ch12_2x2.yaml", gains_overrides(r0.gains, "r_s2_1", 1.05), "mldob22g", 2, 2);
    EXPECT_NEAR(r.gains.at("r_s2_1"), 1.05 * r0.gains.at("r_s2_1"), 1e-9);
    const double dev = deviation(r, ref, kDuration), inv = invariant_violation(r, S);
    std::printf("2x2: r_s2_1 x 1.05: deviation %.3g, invariant violation %.3g\n", dev, inv);
    EXPECT_GT(dev, kTrajTol);
    EXPECT_GT(inv, 1e-3);
  }
  {
    // an observer gain given explicitly (L_s1_3 = 8000 instead of 27000) changes the run
    std::vector<std::string> o = gains_overrides(r0.gains, "L_s1_3", 8000.0 / 27000.0);
    o.push_back("trial.duration_s=12");
    const DobRun r = run("config/ch12_2x2.yaml", o, "mldob22l", 2, 2);
    EXPECT_NEAR(r.gains.at("L_s1_3"), 8000.0, 1e-6);
    EXPECT_GT(deviation(r, ref, 11.9), kTrajTol);
  }
}

TEST(CscMultilateralDobSim, QubeOneByTwoRunsStablyAndTracks) {
  const DobRun r = run("config/ch12_1x2_qube.yaml", {}, "mldobq", 1, 2);
  EXPECT_LT(r.delayed_abscissa, 0.0);
  // Eq (12.34): one observer for all, [0.0083 0.2144 2.70] × 10⁴
  for (const char* n : {"L_m1_", "L_s1_", "L_s2_"}) {
    EXPECT_NEAR(r.gains.at(std::string(n) + "1"), 83.3, 0.1);
    EXPECT_NEAR(r.gains.at(std::string(n) + "2"), 2144.0, 1.0);
    EXPECT_NEAR(r.gains.at(std::string(n) + "3"), 27000.0, 1e-6);
  }
  // both slaves follow the master's motion (α = 1, λ = 1): position tracking of the delayed
  // reference within a few encoder counts plus the lag, over the last 30 s
  const auto& m = r.masters[0];
  double span = 0, worst = 0, sq = 0;
  int n = 0;
  for (double t = 10.0; t <= 39.9; t += 0.05) {
    span = std::max(span, std::abs(m.at("x_m1", t)));
    for (int j = 0; j < 2; ++j) {
      const double e = r.slaves[j].at("e_x_s1", t);
      worst = std::max(worst, std::abs(e));
      sq += e * e;
      ++n;
    }
  }
  const double rms = std::sqrt(sq / n);
  std::printf("qube: motion %.3g rad, |x_s - x_ref| worst %.3g rad, rms %.3g rad\n", span, worst, rms);
  EXPECT_GT(span, 0.05);
  // Measured 5.3 % (the same without encoder quantization): while the operator moves, the
  // slaves' composites converge to α s_m only in the Taylor design model; against the delayed
  // reference the error is of the order of T ṡ_m (0.2 s × 0.03 rad/s).
  EXPECT_LT(rms, 0.08 * span);
  EXPECT_LT(worst, 0.2 * span);
  // the environment force rises with the slave angle and is reflected to the master
  EXPECT_GT(r.slaves[0].final_mean("F_e", 1.0), 0.04);
  EXPECT_GT(m.final_mean("F_r", 1.0), 0.0);
}

TEST(CscMultilateralDobSim, ConfigChoicesAndErrors) {
  const auto path = test::source_path("config/ch12_2x2.yaml");
  // by index: solution 3 of the rule order
  const auto t = runtime::load_trial(path, {"design.solution=null", "design.solution.index=3"});
  const auto* a = dynamic_cast<const control::CscMultilateralDobArchitecture*>(t->arch.get());
  ASSERT_NE(a, nullptr);
  EXPECT_EQ(a->design().chosen, 3u);
  EXPECT_EQ(a->design().solutions.size(), 4u);
  // a per-node observer polynomial overrides the common one: (s + 20)³ on slave 2
  const auto t2 = runtime::load_trial(path, {"design.slaves.1.observer_poly=[60, 1200, 8000]"});
  const auto* a2 = dynamic_cast<const control::CscMultilateralDobArchitecture*>(t2->arch.get());
  ASSERT_NE(a2, nullptr);
  EXPECT_NEAR(a2->L_s(1)(0), 60 - 8.125, 1e-12);
  EXPECT_NEAR(a2->L_s(0)(0), 90 - 7.5, 1e-12);
  // errors: no observer polynomial, a wrong-sized one, a non-Hurwitz one, an unknown node key
  EXPECT_THROW(runtime::load_trial(path, {"design.observer_poly=null"}), config::ConfigError);
  EXPECT_THROW(runtime::load_trial(path, {"design.observer_poly=[90, 2700]"}), config::ConfigError);
  EXPECT_ANY_THROW(runtime::load_trial(path, {"design.observer_poly=[-90, 2700, 27000]"}));
  EXPECT_THROW(runtime::load_trial(path, {"design.masters.0.analysis_plant.c=1"}), config::ConfigError);
}

TEST(CscMultilateralDobSim, NodeLawStepIsAllocationFree) {
  const auto t = runtime::load_trial(test::source_path("config/ch12_2x2.yaml"), {});
  const auto* a = dynamic_cast<const control::CscMultilateralDobArchitecture*>(t->arch.get());
  ASSERT_NE(a, nullptr);
  control::CscMlDobMasterNodeLaw m(a->master_law(0), a->master_observer(0));
  control::CscMlDobSlaveNodeLaw sl(a->slave_law(1), a->slave_observer(1));
  device::DeviceState st;
  control::LawStep io;
  io.device = &st;
  const long before = g_allocs;
  t_count_allocs = true;
  for (int i = 0; i < 2000; ++i) {
    io.t_s = i * 1e-3;
    st.position[0] = 0.01 * std::sin(io.t_s);
    m.step(io);
    sl.step(io);
  }
  t_count_allocs = false;
  EXPECT_EQ(g_allocs - before, 0);
  for (std::size_t c = 0; c < sl.record_columns().size(); ++c) EXPECT_TRUE(std::isfinite(io.record[c])) << c;
  // the counter counts: an allocation on the flagged thread is seen
  t_count_allocs = true;
  auto* p = new std::vector<double>(16);
  t_count_allocs = false;
  delete p;
  EXPECT_GT(g_allocs - before, 0);
}
