// csc-sim on the Ch 10 3×1 trial (config/ch10_3x1.yaml) against an independent solution of
// the delayed equations written here (plants Eq 10.1, laws Eq 10.3 written out, exact
// delays, RK4 at a tenth of the loop period with the law re-evaluated every substep), the
// weighted motion and force reflection at rest, and the drift of the marginal modes under
// unequal operator forces (none under equal ones).
#include <gtest/gtest.h>

#include <cmath>
#include <cstdio>
#include <iostream>
#include <vector>

#include "control/architectures/csc_mmss.hpp"
#include "runtime/offline_sim.hpp"
#include "runtime/recording.hpp"
#include "runtime/trial.hpp"
#include "support/reference.hpp"

using namespace csc;

namespace {

constexpr int K = 3;

struct SimRun {
  std::vector<runtime::Recording> master, op;
  runtime::Recording slave;
};

SimRun simulate(const std::vector<std::string>& overrides, const test::TempDir& dir, double duration = -1) {
  auto trial = runtime::load_trial(test::source_path("config/ch10_3x1.yaml"), overrides);
  const auto res = runtime::simulate(*trial, {dir.path(), duration, 0});
  EXPECT_TRUE(res.faults.empty());
  SimRun r;
  for (int j = 1; j <= K; ++j) {
    r.master.push_back(runtime::read_recording(dir / ("master" + std::to_string(j) + ".csv")));
    r.op.push_back(runtime::read_recording(dir / ("operator" + std::to_string(j) + ".csv")));
  }
  r.slave = runtime::read_recording(dir / "slave.csv");
  return r;
}

// The parameters and gains of a loaded trial.
struct MmssSetup {
  design::CscMmssParams P;
  design::CscMmssGains g;
};
MmssSetup setup(const std::vector<std::string>& overrides = {}) {
  auto trial = runtime::load_trial(test::source_path("config/ch10_3x1.yaml"), overrides);
  const auto* a = dynamic_cast<const control::CscMmssArchitecture*>(trial->arch.get());
  return {a->params(), a->gains()};
}

// Independent solution of the delayed loop: state per plant (x1, x2), the slave in contact
// with the spring F_e = k_e x_s1; laws written from Eq (10.3) with the Eq (6.26) compensation;
// delayed signals read from the stored history (zero before t = 0), the operator forces F
// constant from t = 0 (seen by the slave through T_s like every other signal).
struct Solution {
  double h;
  std::vector<std::array<double, 2 * K + 2>> x;  // at t = i h
  double at(int idx, double t) const {
    const double f = t / h;
    const auto i = static_cast<std::size_t>(std::floor(f));
    if (i + 1 >= x.size()) return x.back()[static_cast<std::size_t>(idx)];
    const double w = f - static_cast<double>(i);
    return (1 - w) * x[i][static_cast<std::size_t>(idx)] + w * x[i + 1][static_cast<std::size_t>(idx)];
  }
};

Solution solve_delayed(const MmssSetup& S, const std::array<double, K>& F, const std::array<double, K>& T_m,
                       const std::array<double, K>& T_s, double duration, double h) {
  const auto& P = S.P;
  const auto& g = S.g;
  using State = std::array<double, 2 * K + 2>;
  Solution sol{h, {}};
  sol.x.push_back(State{});
  auto s_m = [&](const State& x, int j) { return x[2 * j + 1] + P.lambda_m(j) * x[2 * j]; };
  auto s_s = [&](const State& x) { return x[2 * K + 1] + P.lambda_s * x[2 * K]; };
  // A past value, linearly interpolated on the grid; 0 before t = 0.
  auto past = [&](double t, auto&& f) {
    if (t < -1e-12) return 0.0;
    const double fi = t / h;
    auto i = static_cast<std::size_t>(std::floor(fi + 1e-9));
    if (i >= sol.x.size() - 1) return f(sol.x.back());
    const double w = std::max(0.0, fi - static_cast<double>(i));
    return (1 - w) * f(sol.x[i]) + w * f(sol.x[i + 1]);
  };
  auto deriv = [&](const State& x, double t) {
    State d{};
    for (int j = 0; j < K; ++j) {
      const auto& m = P.masters[static_cast<std::size_t>(j)];
      const double ssd = past(t - T_m[static_cast<std::size_t>(j)], s_s);
      const double u = (-m.a1 * x[2 * j] - (m.a2 + P.lambda_m(j)) * x[2 * j + 1]) / m.b - g.g_m(j) * g.r_m(j) * ssd +
                       F[static_cast<std::size_t>(j)];
      d[2 * j] = x[2 * j + 1];
      d[2 * j + 1] = m.a1 * x[2 * j] + m.a2 * x[2 * j + 1] + m.b * u;
    }
    const auto& sp = P.slave;
    const double x1 = x[2 * K], x2 = x[2 * K + 1];
    double u = ((-sp.a1 + sp.b * P.k_e) * x1 - (sp.a2 - sp.b * P.b_e + P.lambda_s) * x2 + g.k_s * (x2 + P.lambda_s * x1)) / sp.b;
    for (int j = 0; j < K; ++j) {
      const double Ts = T_s[static_cast<std::size_t>(j)];
      u += g.r_s(j) * past(t - Ts, [&](const State& y) { return s_m(y, j); }) +
           g.g_s(j) * (t - Ts >= -1e-12 ? F[static_cast<std::size_t>(j)] : 0.0);
    }
    d[2 * K] = x2;
    d[2 * K + 1] = sp.a1 * x1 + sp.a2 * x2 + sp.b * (u - P.k_e * x1 - P.b_e * x2);
    return d;
  };
  const auto n = static_cast<std::size_t>(std::llround(duration / h));
  for (std::size_t i = 0; i < n; ++i) {
    const double t = static_cast<double>(i) * h;
    const State x = sol.x.back();
    auto add = [](const State& a, const State& b, double c) {
      State r;
      for (std::size_t q = 0; q < r.size(); ++q) r[q] = a[q] + c * b[q];
      return r;
    };
    // Delays are multiples of h: the delayed arguments at the half steps interpolate the history.
    const State k1 = deriv(x, t), k2 = deriv(add(x, k1, h / 2), t + h / 2), k3 = deriv(add(x, k2, h / 2), t + h / 2),
                k4 = deriv(add(x, k3, h), t + h);
    State y;
    for (std::size_t q = 0; q < y.size(); ++q) y[q] = x[q] + h / 6 * (k1[q] + 2 * k2[q] + 2 * k3[q] + k4[q]);
    sol.x.push_back(y);
  }
  return sol;
}

const std::array<double, K> kEqual{0.25, 0.25, 0.25};
const std::array<double, K> kT{0.1, 0.15, 0.2};

// Positions of every node at 0.25 s steps over [0.25, 10]; returns how many differ from the
// independent solution by more than 0.5 % of the final slave position (+ 1e-5 rad).
int compare(const SimRun& r, const Solution& s, bool report, double* worst = nullptr) {
  const double scale = 0.005 * std::abs(s.at(2 * K, 10.0)) + 1e-5;
  int bad = 0;
  if (worst) *worst = 0;
  for (double t = 0.25; t <= 10.0 + 1e-9; t += 0.25) {
    for (int j = 0; j < K; ++j) {
      const double sim = r.master[static_cast<std::size_t>(j)].at("x_m1", t), ref = s.at(2 * j, t);
      if (worst) *worst = std::max(*worst, std::abs(sim - ref));
      if (std::abs(sim - ref) > scale) {
        ++bad;
        if (report) ADD_FAILURE() << "master" << j + 1 << " t=" << t << ": " << sim << " vs " << ref;
      }
    }
    const double sim = r.slave.at("x_s1", t), ref = s.at(2 * K, t);
    if (worst) *worst = std::max(*worst, std::abs(sim - ref));
    if (std::abs(sim - ref) > scale) {
      ++bad;
      if (report) ADD_FAILURE() << "slave t=" << t << ": " << sim << " vs " << ref;
    }
  }
  return bad;
}

}  // namespace

TEST(CscMmssSim, FollowsTheIndependentDelayedSolution) {
  test::TempDir dir("mmss");
  const SimRun r = simulate({}, dir, 10);
  const MmssSetup S = setup();
  const Solution s = solve_delayed(S, kEqual, kT, kT, 10.0, 1e-4);
  double worst = 0;
  EXPECT_EQ(compare(r, s, true, &worst), 0);
  std::cout << "largest |x_sim − x_independent| over [0.25, 10] s: " << worst << " rad (final x_s1 "
            << s.at(2 * K, 10.0) << ")\n";
  // The composite channels arrive T later (exact in the simulator).
  EXPECT_NEAR(r.slave.final_mean("master3_composite_delay_ms", 1.0), 200.0, 1e-6);
  EXPECT_NEAR(r.master[1].final_mean("slave_composite_delay_ms", 1.0), 150.0, 1e-6);
}

TEST(CscMmssSim, WeightedMotionAndForceReflectionAtRest) {
  test::TempDir dir("mmssrest");
  const SimRun r = simulate({}, dir);
  const MmssSetup S = setup();
  double weighted = 0;
  for (int j = 0; j < K; ++j) weighted += S.P.alpha(j) * r.master[static_cast<std::size_t>(j)].final_mean("x_m1", 1.0);
  const double xs = r.slave.final_mean("x_s1", 1.0);
  EXPECT_NEAR(xs, weighted, 1e-4 * std::abs(xs));  // x_s1 = Σ α_j x_m1^j (λ = 1)
  EXPECT_NEAR(xs, 0.25 / 10, 1e-5);                // s_s = F_m/(g_m k_e)
  const double Fe = r.slave.final_mean("F_e", 1.0);
  EXPECT_NEAR(Fe, 0.25, 1e-4);
  for (int j = 0; j < K; ++j) {
    EXPECT_NEAR(r.master[static_cast<std::size_t>(j)].final_mean("F_r", 1.0), Fe, 1e-4);  // F_r^j = F_e
    EXPECT_LT(std::abs(r.master[static_cast<std::size_t>(j)].final_mean("x_m2", 1.0)), 1e-6);  // no drift
    // The operator's device pushes back.
    EXPECT_LT(r.op[static_cast<std::size_t>(j)].final_mean("F_render", 1.0), 0);
  }
  EXPECT_LT(std::abs(r.slave.final_mean("e_s", 1.0)), 1e-6);
}

TEST(CscMmssSim, UnequalForcesDriftEqualForcesDoNot) {
  // d/dt (s_m^3 − s_m^1) = b_m (F_m^3 − F_m^1) exactly (identical masters and g_m), so at
  // late times x_m1^3 − x_m1^1 grows at b_m ΔF / λ_m.
  test::TempDir dir("mmssdrift");
  const SimRun r = simulate({"nodes.operator3.device.force_N=0.35"}, dir);
  auto slope = [](const runtime::Recording& a, const runtime::Recording& b, const char* col) {
    return ((a.at(col, 19.5) - b.at(col, 19.5)) - (a.at(col, 14.5) - b.at(col, 14.5))) / 5.0;
  };
  const double b_m = 0.2656;
  EXPECT_NEAR(slope(r.master[2], r.master[0], "s_m"), b_m * 0.1, 1e-3 * b_m * 0.1);
  EXPECT_NEAR(slope(r.master[2], r.master[0], "x_m1"), b_m * 0.1, 1e-2 * b_m * 0.1);
  EXPECT_GT(std::abs(r.master[2].final_mean("x_m2", 1.0)), 1e-3);  // still moving at 20 s
  // No rest: the reflected forces cannot all equal their operators' forces.
  double worst = 0;
  for (int j = 0; j < K; ++j)
    worst = std::max(worst, std::abs(r.master[static_cast<std::size_t>(j)].final_mean("F_r", 1.0) -
                                     r.master[static_cast<std::size_t>(j)].final_mean("F_m", 1.0)));
  EXPECT_GT(worst, 1e-2);
  // The independent solution drifts the same way.
  const MmssSetup S = setup();
  const Solution s = solve_delayed(S, {0.25, 0.25, 0.35}, kT, kT, 20.0, 1e-3);
  EXPECT_NEAR(r.master[2].at("x_m1", 19.0), s.at(4, 19.0), 1e-2 * std::abs(s.at(4, 19.0)));

  test::TempDir dir2("mmssnodrift");
  const SimRun e = simulate({}, dir2);
  EXPECT_LT(std::abs(slope(e.master[2], e.master[0], "x_m1")), 1e-6);
  EXPECT_LT(std::abs(slope(e.master[1], e.master[0], "s_m")), 1e-6);
}

TEST(CscMmssSim, APerturbedGainOrDelayFailsTheComparison) {
  const MmssSetup S = setup();
  const Solution s = solve_delayed(S, kEqual, kT, kT, 10.0, 1e-4);
  auto vec = [](const Eigen::VectorXd& v) {
    std::string t = "[";
    char b[40];
    for (Eigen::Index i = 0; i < v.size(); ++i) {
      std::snprintf(b, sizeof b, "%.17g", v(i));
      t += (i ? "," : "") + std::string(b);
    }
    return t + "]";
  };
  auto gains = [&](double k_s, const Eigen::VectorXd& r_s) {
    char b[40];
    std::snprintf(b, sizeof b, "%.17g", k_s);
    return std::vector<std::string>{"design.gains.k_s=" + std::string(b), "design.gains.r_s=" + vec(r_s),
                                    "design.gains.g_s=" + vec(S.g.g_s)};
  };
  {
    // Positive control: the designed gains given explicitly pass.
    test::TempDir dir("mmssgiven");
    EXPECT_EQ(compare(simulate(gains(S.g.k_s, S.g.r_s), dir, 10), s, true), 0);
  }
  {
    test::TempDir dir("mmssks");
    Eigen::VectorXd r_s = S.g.r_s;
    r_s(1) *= 1.05;
    double worst = 0;
    EXPECT_GT(compare(simulate(gains(S.g.k_s, r_s), dir, 10), s, false, &worst), 3);
    std::cout << "r_s2 +5 %: largest deviation " << worst << " rad\n";
  }
  {
    // Designed for T_s3 = 0.2 s but the channel delays by 0.3 s.
    test::TempDir dir("mmssdelay");
    EXPECT_GT(compare(simulate({"links.master3_to_slave.delay.T_s=0.3", "links.slave_to_master3.delay.T_s=0.3"}, dir, 10), s,
                      false),
              3);
  }
}
