// csc-sim runs the Ch 5 scenario config/ch5_2x2.yaml (sc_extended_dob) with the NodeRuntime,
// laws, observers, devices and delay lines the DDS nodes run. Checked against things written
// HERE: an RK4 solution of the continuous delayed loop (actual plants Eq 5.19 with the sin
// term and the environment, one ESO per node Eq 5.3 on the nominal model Eq 5.20, laws
// Eq 5.4/5.5, per-link delays); the convergence statement of Ch 5 (x_e = x_s − A x_m → 0, so
// each slave rests at Σ_i α_ji x_mi); and the observers' disturbance estimates against the
// lumped disturbance of the actual plant (nominal ≠ actual). Perturbed gains and delays fail.
#include <gtest/gtest.h>

#include <algorithm>
#include <array>
#include <cmath>
#include <iostream>
#include <map>
#include <string>
#include <vector>

#include "runtime/offline_sim.hpp"
#include "runtime/recording.hpp"
#include "runtime/trial.hpp"
#include "support/method_of_steps.hpp"
#include "support/reference.hpp"

using namespace csc;

namespace {

struct ScxRun {
  std::vector<runtime::Recording> m, s;
  std::map<std::string, double> gains, steady;
  bool truly_unstable = true;
  double abscissa = 0;
};

ScxRun run_2x2() {
  test::TempDir dir("scx22");
  auto trial = runtime::load_trial(test::source_path("config/ch5_2x2.yaml"), {});
  EXPECT_EQ(trial->arch->name(), "sc_extended_dob");
  const auto res = runtime::simulate(*trial, {dir.path(), -1, 0});
  EXPECT_TRUE(res.faults.empty());
  ScxRun r;
  for (int j = 1; j <= 2; ++j) r.m.push_back(runtime::read_recording(dir / ("master" + std::to_string(j) + ".csv")));
  for (int j = 1; j <= 2; ++j) r.s.push_back(runtime::read_recording(dir / ("slave" + std::to_string(j) + ".csv")));
  for (const auto& q : trial->report.gains) r.gains[q.name] = q.value;
  for (const auto& q : trial->report.steady_state) r.steady[q.name] = q.value;
  r.truly_unstable = trial->report.truly_unstable;
  r.abscissa = trial->report.spectral_abscissa;
  return r;
}

// ---- the set-up of config/ch5_2x2.yaml, written here ---------------------------------------

struct Node {
  double a2_nom, b_nom;        // nominal (Eq 5.20), a1 = 0
  double a2, b, c_sin;         // actual (Eq 5.19): x2' = c_sin sin x1 + a2 x2 + b (u − F_e)
  double k_e = 0, b_e = 0;     // environment (slaves)
};
const std::array<Node, 2> kM = {Node{-7.0, 0.2, -7.1429, 0.2656, -0.1}, Node{-5.0, 0.1, -7.1429, 0.2656, -0.1}};
const std::array<Node, 2> kS = {Node{-4.0, 0.4, -6.25, 0.2729, -0.1, 10, 0.1}, Node{-6.0, 0.3, -6.25, 0.2729, -0.1, 10, 0.1}};
const double kAlpha[2][2] = {{0.6, 0.4}, {0.7, 0.3}};  // [slave][master]
const double kF = 1.0;                                 // both operators, from t = 0

struct ScxSetup {
  double Km[2][2], Ks[2][2], Rs[2][2][2], Gs[2][2], Rm[2][2][2], Lm[2][3], Ls[2][3];
  double Tm[2][2] = {{0.1, 0.2}, {0.2, 0.1}};  // [master][slave]: slave → master
  double Ts[2][2] = {{0.1, 0.2}, {0.2, 0.1}};  // [slave][master]: master → slave
};

ScxSetup from_gains(const std::map<std::string, double>& g) {
  auto at = [&](const std::string& n) {
    auto it = g.find(n);
    EXPECT_NE(it, g.end()) << n;
    return it == g.end() ? 0.0 : it->second;
  };
  ScxSetup S;
  for (int j = 0; j < 2; ++j) {
    const std::string J = std::to_string(j + 1);
    for (int c = 0; c < 2; ++c) {
      const std::string C = "_x" + std::to_string(c + 1);
      S.Km[j][c] = at("K_m" + J + C);
      S.Ks[j][c] = at("K_s" + J + C);
      for (int i = 0; i < 2; ++i) {
        S.Rs[j][i][c] = at("R_s" + J + std::to_string(i + 1) + C);
        S.Rm[j][i][c] = at("R_m" + J + std::to_string(i + 1) + C);
      }
    }
    for (int i = 0; i < 2; ++i) S.Gs[j][i] = at("G_s" + J + std::to_string(i + 1));
    for (int r = 0; r < 3; ++r) {
      S.Lm[j][r] = at("L_m" + J + "e_" + std::to_string(r + 1));
      S.Ls[j][r] = at("L_s" + J + "e_" + std::to_string(r + 1));
    }
  }
  return S;
}

struct Traj {
  std::vector<std::array<double, 4>> x1;  // x_m1 (m1, m2), x_s1 (s1, s2) every 1 ms
  std::array<double, 4> dhat_end{}, u_end{}, x1_end{};
};

// RK4, h = 0.2 ms, state per node z = (x1, x2, x̂1, x̂2, d̂); delayed x̂ interpolated in the
// stored history (zero before t = 0); F_h seen at slave j from T_sj^i.
Traj rk4(const ScxSetup& S, double duration) {
  const double h = 2e-4;
  const auto N = static_cast<std::size_t>(std::lround(duration / h));
  constexpr int D = 20;
  using V = std::array<double, D>;
  std::vector<V> hist(N + 1);
  auto past = [&](double t, int idx) {
    if (t <= 0) return 0.0;
    const double q = t / h;
    const auto i = static_cast<std::size_t>(std::floor(q + 1e-9));
    const double w = std::max(0.0, q - static_cast<double>(i));
    return i + 1 < hist.size() ? (1 - w) * hist[i][static_cast<std::size_t>(idx)] + w * hist[i + 1][static_cast<std::size_t>(idx)]
                               : hist[std::min(i, hist.size() - 1)][static_cast<std::size_t>(idx)];
  };
  auto eso = [](const Node& nd, const double* L, const double* z, double u, double* dz) {  // Eq (5.3)
    const double e = z[0] - z[2];
    dz[2] = z[3] + L[0] * e;
    dz[3] = nd.a2_nom * z[3] + z[4] + nd.b_nom * u + L[1] * e;
    dz[4] = L[2] * e;
  };
  std::array<double, 4> u_last{};
  auto deriv = [&](double t, const V& z) {
    V d{};
    for (int j = 0; j < 2; ++j) {  // masters, Eq (5.4)
      const double* q = &z[static_cast<std::size_t>(5 * j)];
      double u = S.Km[j][0] * q[2] + S.Km[j][1] * q[3] - q[4] / kM[j].b_nom + kF;
      for (int i = 0; i < 2; ++i) {
        const int o = 5 * (2 + i);
        u += S.Rm[j][i][0] * past(t - S.Tm[j][i], o + 2) + S.Rm[j][i][1] * past(t - S.Tm[j][i], o + 3);
      }
      double* dq = &d[static_cast<std::size_t>(5 * j)];
      dq[0] = q[1];
      dq[1] = kM[j].c_sin * std::sin(q[0]) + kM[j].a2 * q[1] + kM[j].b * u;
      eso(kM[j], S.Lm[j], q, u, dq);
      u_last[static_cast<std::size_t>(j)] = u;
    }
    for (int j = 0; j < 2; ++j) {  // slaves, Eq (5.5)
      const double* q = &z[static_cast<std::size_t>(5 * (2 + j))];
      double u = S.Ks[j][0] * q[2] + S.Ks[j][1] * q[3] - q[4] / kS[j].b_nom;
      for (int i = 0; i < 2; ++i) {
        const int o = 5 * i;
        u += S.Rs[j][i][0] * past(t - S.Ts[j][i], o + 2) + S.Rs[j][i][1] * past(t - S.Ts[j][i], o + 3);
        u += S.Gs[j][i] * (t >= S.Ts[j][i] - 1e-12 ? kF : 0.0);
      }
      double* dq = &d[static_cast<std::size_t>(5 * (2 + j))];
      const double Fe = kS[j].k_e * q[0] + kS[j].b_e * q[1];
      dq[0] = q[1];
      dq[1] = kS[j].c_sin * std::sin(q[0]) + kS[j].a2 * q[1] + kS[j].b * (u - Fe);
      eso(kS[j], S.Ls[j], q, u, dq);
      u_last[static_cast<std::size_t>(2 + j)] = u;
    }
    return d;
  };
  Traj tr;
  V z{};
  for (std::size_t s = 0; s <= N; ++s) {
    const double t = static_cast<double>(s) * h;
    hist[s] = z;
    if (s % 5 == 0) tr.x1.push_back({z[0], z[5], z[10], z[15]});
    if (s == N) {
      (void)deriv(t, z);
      for (int n = 0; n < 4; ++n) {
        tr.dhat_end[static_cast<std::size_t>(n)] = z[static_cast<std::size_t>(5 * n + 4)];
        tr.x1_end[static_cast<std::size_t>(n)] = z[static_cast<std::size_t>(5 * n)];
      }
      tr.u_end = u_last;
      break;
    }
    test::rk4_step(z, t, h, deriv);
  }
  return tr;
}

// Largest deviation of the four positions from the RK4 solution, every 10 ms, relative to the
// largest |x| of the RK4 solution.
double deviation(const ScxRun& r, const Traj& ref, double duration) {
  double scale = 0, worst = 0;
  for (const auto& x : ref.x1)
    for (double v : x) scale = std::max(scale, std::abs(v));
  for (int ms = 10; ms <= std::lround(duration * 1000); ms += 10) {
    const double t = ms * 1e-3;
    const auto& x = ref.x1[static_cast<std::size_t>(ms)];
    worst = std::max({worst, std::abs(r.m[0].at("x_m1", t) - x[0]), std::abs(r.m[1].at("x_m1", t) - x[1]),
                      std::abs(r.s[0].at("x_s1", t) - x[2]), std::abs(r.s[1].at("x_s1", t) - x[3])});
  }
  return worst / scale;
}

// Sampled (1 kHz, ZOH, observers advanced over each period) runtime against the continuous
// loop: 1 % of the motion's size (measured value printed).
constexpr double kTrajTol = 1e-2;
constexpr double kRestTol = 1e-4;  // after 10 s the slowest mode e^{-6t} is gone

double rel(double a, double b) { return std::abs(a - b) / std::max(std::abs(b), 1e-12); }

/// Worst relative violation of x_s1^j → Σ_i α_ji x_m1^i (x_e → 0, Eq 5.14/5.18).
double invariant(const std::array<double, 4>& x1) {
  double w = 0;
  for (int j = 0; j < 2; ++j)
    w = std::max(w, rel(x1[static_cast<std::size_t>(2 + j)], kAlpha[j][0] * x1[0] + kAlpha[j][1] * x1[1]));
  return w;
}

}  // namespace

TEST(ScExtendedDobSim, TwoByTwoAgreesWithTheIndependentLoopAndConverges) {
  const ScxRun r = run_2x2();
  // The trial runs the Eq (5.21) gains and the Eq (5.22) observer gains.
  EXPECT_NEAR(r.gains.at("K_m1_x1"), -321.5036, 1e-3 * 321.5);
  EXPECT_NEAR(r.gains.at("R_s21_x2"), -9.3470, 1e-3 * 9.347);
  EXPECT_NEAR(r.gains.at("L_s1e_2"), 2356, 1e-3 * 2356);
  EXPECT_FALSE(r.truly_unstable);
  EXPECT_LT(r.abscissa, 0);
  const ScxSetup S = from_gains(r.gains);
  const double T = 10.0;
  const Traj ref = rk4(S, T);
  const double dev = deviation(r, ref, T);
  std::cout << "2x2 runtime vs RK4: " << dev << " of the motion's size\n";
  EXPECT_LT(dev, kTrajTol);
  // per-link delays really injected
  EXPECT_NEAR(r.s[0].final_mean("master2_state_delay_ms", 1.0), 200.0, 1e-6);
  EXPECT_NEAR(r.m[1].final_mean("slave2_state_delay_ms", 1.0), 100.0, 1e-6);

  // A perturbed gain or delay in the independent loop does not match the runtime.
  ScxSetup Sg = S;
  Sg.Km[0][0] *= 1.02;
  EXPECT_GT(deviation(r, rk4(Sg, 4.0), 4.0), kTrajTol);
  ScxSetup Sd = S;
  Sd.Ts[0][0] = 0.15;  // master1 → slave1
  Sd.Tm[0][0] = 0.15;
  EXPECT_GT(deviation(r, rk4(Sd, 4.0), 4.0), kTrajTol);

  // Convergence (Ch 5: x_e = x_s − A x_m → 0): each slave rests at Σ α x_m.
  std::array<double, 4> x1 = {r.m[0].final_mean("x_m1", 1.0), r.m[1].final_mean("x_m1", 1.0),
                              r.s[0].final_mean("x_s1", 1.0), r.s[1].final_mean("x_s1", 1.0)};
  std::cout << "rest: x_m1 = " << x1[0] << ", " << x1[1] << "; x_s1 = " << x1[2] << ", " << x1[3] << "\n";
  EXPECT_LT(invariant(x1), kRestTol);
  EXPECT_GT(std::abs(x1[0] - x1[1]), 1e-4);  // the masters rest apart, so the weights matter
  for (int j = 0; j < 2; ++j) EXPECT_NEAR(r.s[j].final_mean("e_x_s1", 1.0), 0.0, kRestTol * x1[2]);
  // … and the report's loop (from the laws) predicts the same rest per unit force.
  EXPECT_LT(rel(r.steady.at("x_s1_slave1"), r.steady.at("x_ref_slave1")), 1e-9);
  EXPECT_LT(rel(x1[0], r.steady.at("x_m1_master1")), 2e-2);  // nominal loop vs actual plants: same rest to ~1 %
  // A perturbed slave gain breaks the invariant (independent loop).
  ScxSetup Sr = S;
  Sr.Rs[0][0][0] *= 1.05;
  EXPECT_GT(invariant(rk4(Sr, T).x1.back()), 10 * kRestTol);

  // Disturbance estimates → the lumped disturbance of the actual plant written in the ESO's
  // nominal form (x2' = a2_nom x2 + d + b_nom u): at rest (x2 = 0)
  //   d = c_sin sin x1 + (b − b_nom) u − b F_e,   F_e = k_e x1 at a slave.
  for (int j = 0; j < 2; ++j) {
    const auto& mr = r.m[static_cast<std::size_t>(j)];
    const double xm = mr.final_mean("x_m1", 1.0), um = mr.final_mean("u_m", 1.0);
    const double d_true = kM[j].c_sin * std::sin(xm) + (kM[j].b - kM[j].b_nom) * um;
    const double mismatch = (kM[j].b - kM[j].b_nom) * um;
    EXPECT_NEAR(mr.final_mean("d_m_hat", 1.0), d_true, 1e-4 * std::abs(d_true)) << "master " << j + 1;
    EXPECT_GT(std::abs(mismatch), 0.1 * std::abs(d_true));  // nominal ≠ actual matters
    EXPECT_GT(std::abs(mr.final_mean("d_m_hat", 1.0) - (d_true - mismatch)), 1e-2 * std::abs(d_true));
    const auto& sr = r.s[static_cast<std::size_t>(j)];
    const double xs = sr.final_mean("x_s1", 1.0), us = sr.final_mean("u_s", 1.0);
    const double ds = kS[j].c_sin * std::sin(xs) + (kS[j].b - kS[j].b_nom) * us - kS[j].b * kS[j].k_e * xs;
    EXPECT_NEAR(sr.final_mean("d_s_hat", 1.0), ds, 1e-4 * std::abs(ds)) << "slave " << j + 1;
    EXPECT_NEAR(sr.final_mean("F_e", 1.0), kS[j].k_e * xs, 1e-9);
    // the independent loop's observer agrees
    EXPECT_NEAR(ref.dhat_end[static_cast<std::size_t>(2 + j)], kS[j].c_sin * std::sin(ref.x1_end[2 + j]) +
                                                                 (kS[j].b - kS[j].b_nom) * ref.u_end[2 + j] -
                                                                 kS[j].b * kS[j].k_e * ref.x1_end[2 + j],
                1e-4 * std::abs(ds));
  }
}

namespace {

struct Rest {
  double xm1, xm2, xs, um1, um2, us, dm1, dm2, ds, Fr1, Fr2, Fe;
};

Rest run_2x1(const std::string& config, const std::vector<std::string>& overrides, double window) {
  test::TempDir dir("scx21");
  auto trial = runtime::load_trial(test::source_path(config), overrides);
  EXPECT_EQ(trial->arch->name(), "sc_extended_dob");
  EXPECT_FALSE(trial->report.truly_unstable);
  // The chosen design's Taylor-delayed Ã is Hurwitz, so the report carries a Lyapunov matrix.
  EXPECT_NE(trial->report.theorem.find("Lyapunov certificate (Lyapunov LMI on Ã of Eq 5.17) P = ["), std::string::npos)
      << trial->report.theorem;
  const auto res = runtime::simulate(*trial, {dir.path(), -1, 0});
  EXPECT_TRUE(res.faults.empty());
  const auto m1 = runtime::read_recording(dir / "master1.csv"), m2 = runtime::read_recording(dir / "master2.csv"),
             s1 = runtime::read_recording(dir / "slave1.csv");
  return {m1.final_mean("x_m1", window), m2.final_mean("x_m1", window), s1.final_mean("x_s1", window),
          m1.final_mean("u_m", window),  m2.final_mean("u_m", window),  s1.final_mean("u_s", window),
          m1.final_mean("d_m_hat", window), m2.final_mean("d_m_hat", window), s1.final_mean("d_s_hat", window),
          m1.final_mean("F_r", window), m2.final_mean("F_r", window), s1.final_mean("F_e", window)};
}

}  // namespace

// The asymmetric 2 × 1 set-up (Figs 5.6-5.9, Taylor design at 1 ms, links 0.1/0.2 s) and the
// same under time-varying delays and force ramps (Figs 5.10/5.11): the slave rests at
// 0.6 x_m1 + 0.4 x_m2, the observers hold the lumped disturbance, each master reflects
// R_m x̂_s = k_f k_e x_s = k_f F_e (b_e is 0 in the design model).
TEST(ScExtendedDobSim, TwoByOneConstantAndTimeVaryingDelays) {
  const double b_nom[3] = {0.3187, 0.3187, 0.2183}, b_act[3] = {0.2656, 0.2656, 0.2729}, c_sin = -0.2, k_e = 20;
  for (const char* cfg : {"config/ch5_2x1.yaml", "config/ch5_tvdelay.yaml"}) {
    const Rest r = run_2x1(cfg, {}, 1.0);
    std::cout << cfg << ": x_m1 " << r.xm1 << ", " << r.xm2 << ", x_s1 " << r.xs << "\n";
    EXPECT_LT(rel(r.xs, 0.6 * r.xm1 + 0.4 * r.xm2), kRestTol) << cfg;
    EXPECT_GT(std::abs(r.xm1 - r.xm2), 1e-3) << cfg;
    EXPECT_NEAR(r.Fe, k_e * r.xs, 1e-9);
    EXPECT_LT(rel(r.Fr1, 0.1 * k_e * r.xs), 1e-3) << cfg;  // x̂_s → x_s at rest
    EXPECT_LT(rel(r.Fr2, 0.1 * k_e * r.xs), 1e-3) << cfg;
    const double dm1 = c_sin * std::sin(r.xm1) + (b_act[0] - b_nom[0]) * r.um1;
    const double dm2 = c_sin * std::sin(r.xm2) + (b_act[1] - b_nom[1]) * r.um2;
    const double ds = c_sin * std::sin(r.xs) + (b_act[2] - b_nom[2]) * r.us - b_act[2] * r.Fe;
    EXPECT_LT(rel(r.dm1, dm1), 1e-3) << cfg;
    EXPECT_LT(rel(r.dm2, dm2), 1e-3) << cfg;
    EXPECT_LT(rel(r.ds, ds), 1e-3) << cfg;
    EXPECT_GT(rel(r.ds, ds - (b_act[2] - b_nom[2]) * r.us), 1e-2) << cfg;  // the mismatch term is not negligible
  }
  // Explicit gains (design.gains) override the solved ones: a perturbed slave gain breaks the
  // convergence to 0.6 x_m1 + 0.4 x_m2.
  const std::vector<std::string> g = {
      "design.gains.K_m1_x1=-52.1158", "design.gains.K_m1_x2=1.82872",  "design.gains.K_m2_x1=-15.3214",
      "design.gains.K_m2_x2=13.4143",  "design.gains.K_s1_x1=-244.423", "design.gains.K_s1_x2=-45.8115",
      "design.gains.R_s11_x1=102.482", "design.gains.R_s11_x2=17.2597", "design.gains.R_s12_x1=89.9034",
      "design.gains.R_s12_x2=19.6183", "design.gains.G_s11=0.881451",   "design.gains.G_s12=0.590219"};
  auto bad = g;
  bad[6] = "design.gains.R_s11_x1=107.6";  // +5 %
  const Rest r = run_2x1("config/ch5_2x1.yaml", bad, 1.0);
  EXPECT_GT(rel(r.xs, 0.6 * r.xm1 + 0.4 * r.xm2), 10 * kRestTol);
}
