// The disturbance-observer TS-fuzzy state convergence architecture (thesis Ch 4): design
// against the published gains (eq4.29, eq4.30) and an independent elimination written here,
// the NDOB alone, the loop the runtime laws close, and csc-sim against an independent
// method-of-steps RK4 solution of the delayed nonlinear equations written here — each shown
// to fail when a gain or the delay is perturbed.
#include <gtest/gtest.h>

#include <algorithm>
#include <cmath>
#include <functional>
#include <iostream>
#include <vector>

#include "config/value.hpp"
#include "control/architectures/sc_fuzzy_ndob.hpp"
#include "control/ndob.hpp"
#include "design/sc_fuzzy_ndob.hpp"
#include "runtime/offline_sim.hpp"
#include "runtime/recording.hpp"
#include "runtime/trial.hpp"
#include "support/reference.hpp"

using namespace csc;

namespace {

// Reference comparisons: relative 1e-3, absolute 1e-3 near zero (tests/reference/gains.yaml).
bool ref_close(double got, double want) { return std::abs(got - want) <= std::max(1e-3 * std::abs(want), 1e-3); }

double gain_by_name(const design::ScFuzzyNdobGains& g, const std::string& n) {
  if (n == "c_m1") return g.c_m1;
  if (n == "c_m2") return g.c_m2;
  if (n == "c_s1") return g.c_s1;
  if (n == "c_s2") return g.c_s2;
  if (n == "r_s1") return g.r_s1;
  if (n == "r_s2") return g.r_s2;
  if (n == "g2") return g.g2;
  throw std::runtime_error("unknown gain " + n);
}

bool matches_reference(const design::ScFuzzyNdobGains& g, const YAML::Node& gains) {
  for (const auto& kv : gains)
    if (!ref_close(gain_by_name(g, kv.first.as<std::string>()), kv.second.as<double>())) return false;
  return true;
}

// Table 4.1's nominal links with J = m l² / 3 unrounded (the reference notes).
model::FuzzyLinkParams rod(double m, double l, double B, double g) { return {m * l * l / 3.0, B, m, l, g}; }

// Eq (4.29)'s parameters as the reference case lists them.
design::ScFuzzyNdobParams eq429_params() {
  const YAML::Node p = test::reference_case("eq4.29")["params"];
  design::ScFuzzyNdobParams P;
  P.master = rod(2.0, 0.5, 5.0, 9.81);  // J_mn = 1/6
  P.slave = rod(8.0, 1.0, 10.0, 9.81);  // J_sn = 8/3
  P.k_e = p["k_e"].as<double>();
  P.k_f = p["k_f"].as<double>();
  const auto r_m = p["r_m"].as<std::vector<double>>();
  EXPECT_NEAR(r_m[0], P.k_f * P.k_e, 1e-12);
  P.b_e = r_m[1] / P.k_f;  // r_m2 = k_f b_e = 0
  P.T = p["T"].as<double>();
  const auto sp = p["slave_poly"].as<std::vector<double>>(), ep = p["error_poly"].as<std::vector<double>>();
  P.p2 = sp[0];
  P.p1 = sp[1];
  P.q2 = ep[0];
  P.q1 = ep[1];
  return P;
}

// ---------------------------------------------------------------------------------------
// An independent solution of the design conditions, by hand elimination of the closed loop
//   J_mn x_m2' = J_mn (c_m1 x_m1 + c_m2 x_m2) + r_m1 x_s1(t−T) + r_m2 x_s2(t−T) + F
//   J_sn x_s2' = J_sn (c_s1 x_s1 + c_s2 x_s2) + r_s1 x_m1(t−T) + r_s2 x_m2(t−T) + g2 F
// with x(t−T) ≈ x − T x'. With α = J_sn + T r_s2, β = J_mn + T r_m2, D = J_mn J_sn − T² r_m2 r_s2:
//   e = x_m − x_s:  e2' = [α rhs_m − β rhs_s] / D;   x_s2' = [J_mn rhs_s − T r_s2 rhs_m] / D.
// Requiring e autonomous, F-free and the two polynomials gives (for D ≠ 0)
//   g2 = α/β,  J_mn c_m1 + r_m1 = −p1 β,  J_mn c_m2 + r_m2 − T r_m1 = −p2 β,
//   β r_s1 = q1 D − α (r_m1 + p1 β),
//   β r_s2 − (q2 + T q1) D + α (r_m2 + β (p2 + T p1)) = 0   (linear in r_s2),
// and c_s from the two coupling conditions.
design::ScFuzzyNdobGains eliminate_by_hand(const design::ScFuzzyNdobParams& P) {
  const double Jm = P.master.J, Js = P.slave.J, T = P.T;
  const double rm1 = P.k_f * P.k_e, rm2 = P.k_f * P.b_e;
  const double beta = Jm + T * rm2;
  // β ρ − (q2 + T q1)(Jm Js − T² rm2 ρ) + (Js + T ρ)(rm2 + β(p2 + T p1)) = a ρ + b
  const double k = rm2 + beta * (P.p2 + T * P.p1);
  const double a = beta + (P.q2 + T * P.q1) * T * T * rm2 + T * k;
  const double b = -(P.q2 + T * P.q1) * Jm * Js + Js * k;
  design::ScFuzzyNdobGains g;
  g.r_m1 = rm1;
  g.r_m2 = rm2;
  g.r_s2 = -b / a;
  const double alpha = Js + T * g.r_s2, D = Jm * Js - T * T * rm2 * g.r_s2;
  g.g2 = alpha / beta;
  g.r_s1 = (P.q1 * D - alpha * (rm1 + P.p1 * beta)) / beta;
  g.c_m1 = (beta * g.r_s1 - P.q1 * D) / (alpha * Jm);
  g.c_m2 = (beta * (g.r_s2 - T * g.r_s1) - P.q2 * D) / (alpha * Jm);
  g.c_s1 = (alpha * (Jm * g.c_m1 + rm1) / beta - g.r_s1) / Js;
  g.c_s2 = (alpha * (Jm * g.c_m2 + rm2 - T * rm1) / beta - g.r_s2 + T * g.r_s1) / Js;
  return g;
}

double rel_diff(const design::ScFuzzyNdobGains& a, const design::ScFuzzyNdobGains& b) {
  const double va[] = {a.c_m1, a.c_m2, a.c_s1, a.c_s2, a.r_s1, a.r_s2, a.g2};
  const double vb[] = {b.c_m1, b.c_m2, b.c_s1, b.c_s2, b.r_s1, b.r_s2, b.g2};
  double worst = 0;
  for (int i = 0; i < 7; ++i) worst = std::max(worst, std::abs(va[i] - vb[i]) / (1.0 + std::abs(vb[i])));
  return worst;
}

}  // namespace

// ---------------------------------------------------------------------------------------
// Design

TEST(ScFuzzyNdobDesign, ReproducesEq429AmongEveryRealRoot) {
  const YAML::Node ref = test::reference_case("eq4.29");
  ASSERT_EQ(ref["architecture"].as<std::string>(), "sc_fuzzy_ndob");
  ASSERT_FALSE(ref["unique"].as<bool>());
  const design::ScFuzzyNdobParams P = eq429_params();
  EXPECT_NEAR(P.master.J, 1.0 / 6.0, 1e-15);
  EXPECT_NEAR(P.slave.J, 8.0 / 3.0, 1e-15);
  const design::ScFuzzyNdobDesign d = design::design_sc_fuzzy_ndob(P);
  // The printed set is among the returned regular solutions (here the only one).
  int found = 0;
  for (const auto& g : d.regular) found += matches_reference(g, ref["gains"]) ? 1 : 0;
  EXPECT_EQ(found, 1);
  ASSERT_EQ(d.regular.size(), 1u);
  EXPECT_TRUE(matches_reference(d.gains, ref["gains"]));
  // The printed conditions have the second root of the notes (g2 ≈ −2133); it is rejected
  // because it is not a root of the conditions derived from the laws (misprinted Eq 4.25).
  ASSERT_EQ(d.printed_roots.size(), 2u);
  bool rejected = false;
  for (const auto& x : d.discarded)
    if (std::abs(x.gains.g2 - (-2133.0)) <= 1e-3 * 2133.0) {
      rejected = true;
      EXPECT_NE(x.reason.find("Eq (4.25)"), std::string::npos) << x.reason;
      EXPECT_NE(x.reason.find("derived"), std::string::npos) << x.reason;
      // Its Taylor closed loop really misses the desired slave polynomial.
      const auto t = design::sc_fuzzy_taylor_form(P, x.gains);
      EXPECT_GT(std::abs(t.slave_p1 - P.p1), 1.0);
      EXPECT_LT(design::sc_fuzzy_printed_conditions(P, x.gains).cwiseAbs().maxCoeff(), 1e-8);
      EXPECT_GT(design::sc_fuzzy_conditions(P, x.gains).cwiseAbs().maxCoeff(), 1e-2);
    }
  EXPECT_TRUE(rejected);
}

TEST(ScFuzzyNdobDesign, ReproducesEq430ImplementalGains) {
  const YAML::Node ref = test::reference_case("eq4.30");
  const YAML::Node p = ref["params"];
  design::ScFuzzyNdobParams P = eq429_params();
  const double g = p["g"].as<double>();
  P.master.g = P.slave.g = g;
  const auto z = p["z"].as<std::vector<double>>();
  P.z_max = z[0];
  P.z_min = z[1];
  // From the printed Eq (4.29) gains and from our own design.
  design::ScFuzzyNdobGains printed;
  const YAML::Node pg = test::reference_case("eq4.29")["gains"];
  printed.c_m1 = pg["c_m1"].as<double>();
  printed.c_m2 = pg["c_m2"].as<double>();
  printed.c_s1 = pg["c_s1"].as<double>();
  printed.c_s2 = pg["c_s2"].as<double>();
  const design::ScFuzzyNdobDesign d = design::design_sc_fuzzy_ndob(P);
  for (const design::FuzzyImplementalGains& D :
       {design::fuzzy_implemental_gains(P, printed), d.implemental}) {
    for (const auto& kv : ref["gains"]) {
      const std::string n = kv.first.as<std::string>();  // d_<side><rule><state>
      const int i = n[3] - '1', j = n[4] - '1';
      const double got = n[2] == 'm' ? D.d_m[i][j] : D.d_s[i][j];
      EXPECT_TRUE(ref_close(got, kv.second.as<double>())) << n << " = " << got << " vs " << kv.second.as<double>();
    }
  }
  // Table 4.1's g = 9.8 does not reproduce the print (the note): the check can fail.
  P.master.g = P.slave.g = 9.8;
  const auto D98 = design::fuzzy_implemental_gains(P, printed);
  EXPECT_FALSE(ref_close(D98.d_m[0][0], ref["gains"]["d_m11"].as<double>()));
  // Nor does the rounded J_sn = 2.6 of Table 4.1.
  P.master.g = P.slave.g = 9.81;
  P.slave.J = 2.6;
  EXPECT_FALSE(ref_close(design::fuzzy_implemental_gains(P, printed).d_s[0][0], ref["gains"]["d_s11"].as<double>()));
}

TEST(ScFuzzyNdobDesign, AgreesWithAnIndependentEliminationAndShowsTheEq425Misprint) {
  // Delays, r_m2 ≠ 0 and p ≠ q, so that r_s2 ≠ 0 and every term matters.
  struct Case {
    double T, b_e, p1, p2, q1, q2;
  } cases[] = {{0.1, 0.1, 100, 20, 100, 20}, {0.2, 0.1, 100, 20, 100, 20}, {0.3, 0.5, 36, 12, 64, 16},
               {0.0, 0.2, 4, 4, 25, 10},     {0.5, 0.0, 9, 6, 49, 14}};
  for (const auto& c : cases) {
    design::ScFuzzyNdobParams P = eq429_params();
    P.T = c.T;
    P.b_e = c.b_e;
    P.p1 = c.p1;
    P.p2 = c.p2;
    P.q1 = c.q1;
    P.q2 = c.q2;
    const design::ScFuzzyNdobGains hand = eliminate_by_hand(P);
    const design::ScFuzzyNdobDesign d = design::design_sc_fuzzy_ndob(P);
    ASSERT_EQ(d.regular.size(), 1u) << "T = " << c.T;
    EXPECT_LT(rel_diff(d.gains, hand), 1e-7) << "T = " << c.T;
    EXPECT_LT(design::sc_fuzzy_conditions(P, hand).cwiseAbs().maxCoeff(), 1e-9);
    // The printed Eq (4.22)-(4.24), (4.26)-(4.28) hold at the derived root; Eq (4.25) as printed
    // misses exactly −T r_m1 r_s2 (scaled as sc_fuzzy_printed_conditions scales it).
    const Eigen::VectorXd pr = design::sc_fuzzy_printed_conditions(P, hand);
    const double S = P.master.J * P.slave.J * (1 + P.p1 + P.p2 + P.q1 + P.q2);
    for (int i : {0, 1, 2, 4, 5, 6}) EXPECT_LT(std::abs(pr(i)), 1e-9) << "Eq (4.2" << i + 2 << ") T = " << c.T;
    EXPECT_NEAR(pr(3), P.T * hand.r_m1 * hand.r_s2 / S, 1e-12);
    if (c.T > 0 && std::abs(hand.r_s2) > 1e-6) EXPECT_GT(std::abs(pr(3)), 1e-6);
  }
}

TEST(ScFuzzyNdobDesign, PerturbedDelayOrGainsFailTheReference) {
  const YAML::Node ref = test::reference_case("eq4.29");
  design::ScFuzzyNdobParams P = eq429_params();
  P.T = 0.2;  // Table 4.3's delay does not reproduce Eq (4.29)
  EXPECT_FALSE(matches_reference(design::design_sc_fuzzy_ndob(P).gains, ref["gains"]));
  P = eq429_params();
  P.b_e = 0.1;  // r_m2 = 0.01 does not either
  EXPECT_FALSE(matches_reference(design::design_sc_fuzzy_ndob(P).gains, ref["gains"]));
  P = eq429_params();
  design::ScFuzzyNdobGains g = design::design_sc_fuzzy_ndob(P).gains;
  EXPECT_LT(design::sc_fuzzy_conditions(P, g).cwiseAbs().maxCoeff(), 1e-10);
  g.c_m1 *= 1.01;
  EXPECT_GT(design::sc_fuzzy_conditions(P, g).cwiseAbs().maxCoeff(), 1e-3);
  EXPECT_FALSE(matches_reference(g, ref["gains"]));
}

TEST(ScFuzzyNdobDesign, RejectsParametersWithoutAStableDesign) {
  design::ScFuzzyNdobParams P = eq429_params();
  P.p2 = -20;  // not Hurwitz
  EXPECT_THROW(design::design_sc_fuzzy_ndob(P), design::DesignError);
  P = eq429_params();
  P.lambda_m = 5;  // Eq (4.5): λ must be negative
  EXPECT_THROW(design::design_sc_fuzzy_ndob(P), design::DesignError);
  P = eq429_params();
  P.slave.J = 0;
  EXPECT_THROW(design::design_sc_fuzzy_ndob(P), design::DesignError);
  P = eq429_params();
  P.T = -0.1;
  EXPECT_THROW(design::design_sc_fuzzy_ndob(P), design::DesignError);
}

// ---------------------------------------------------------------------------------------
// The TS model and the NDOB alone

TEST(ScFuzzyNdobModel, TwoRuleModelIsExactInsideTheSectorAndClampedBeyond) {
  const model::FuzzyLinkParams p = rod(2.0, 0.5, 5.0, 9.81);
  const model::FuzzyTsLink ts(p, 0.827, 1.0);
  for (double x : {-1.0, -0.3, 0.0, 1e-6, 0.2, 0.7, 1.04})
    EXPECT_NEAR(ts.drift(x, 0.3), -(p.m * p.g * p.l / p.J) * std::sin(x) - p.B / p.J * 0.3, 1e-10) << x;
  EXPECT_DOUBLE_EQ(ts.h1(0.0), 1.0);
  EXPECT_DOUBLE_EQ(ts.h1(2.0), 0.0);  // beyond π/3: rule 2 alone, the rest is lumped disturbance
  EXPECT_GT(std::abs(ts.drift(2.0, 0) + (p.m * p.g * p.l / p.J) * std::sin(2.0)), 1.0);
}

TEST(ScFuzzyNdobObserver, OneStepIsTheExactSolutionAndAConstantDisturbanceIsFound) {
  // Plant x2' = g u + δ with u held over each period: exact integration is trivial.
  const double lam = -50, h = 1e-3, delta = 3.7, gain = 2.0;
  control::Ndob o(lam);
  double x2 = 0.4;
  o.reset(x2, 0.0);
  // The estimate is a difference of terms of size |λ x2| = 20: zero to their rounding (clang
  // and g++ round the expression differently by an ulp of 20, ~4e-15).
  EXPECT_NEAR(o.estimate(x2), 0.0, 1e-13);
  double t = 0;
  for (int k = 0; k < 400; ++k) {
    const double u = std::sin(3 * t);
    const double d_before = o.estimate(x2);
    const double x2n = x2 + h * (gain * u + delta);
    o.advance(h, x2, 0.0, gain * u, x2n);
    // δ̂' = λ(δ̂ − δ) solved over the period.
    EXPECT_NEAR(o.estimate(x2n), std::exp(lam * h) * d_before + (1 - std::exp(lam * h)) * delta, 1e-10);
    x2 = x2n;
    t += h;
  }
  EXPECT_NEAR(o.estimate(x2), delta, 1e-7);  // e^{−50·0.4} ≈ 2e-9
  // A sinusoidal disturbance is tracked with the lag of the first-order filter λ/(s − λ).
  control::Ndob s(lam);
  x2 = 0;
  s.reset(x2);
  double worst = 0;
  for (int k = 0; k < 4000; ++k) {
    const double tk = k * h;
    // δ(t) = sin(2t): its average over the period, exactly.
    const double avg = (std::cos(2 * tk) - std::cos(2 * (tk + h))) / (2 * h);
    const double x2n = x2 + h * avg;
    s.advance(h, x2, 0.0, 0.0, x2n);
    x2 = x2n;
    if (tk > 0.5) worst = std::max(worst, std::abs(s.estimate(x2) - std::sin(2 * (tk + h))));
  }
  EXPECT_LT(worst, 2.0 / 50.0 * 1.05);  // |δ'| / |λ|
  EXPECT_GT(worst, 0.5 * 2.0 / 50.0);   // and it is a real lag, not a copy of δ
}

// ---------------------------------------------------------------------------------------
// The loop the runtime laws close (control/architectures/sc_fuzzy_ndob)

namespace {
std::unique_ptr<runtime::Trial> load(const std::vector<std::string>& overrides,
                                     const std::string& file = "config/ch4_sim.yaml") {
  return runtime::load_trial(test::source_path(file), overrides);
}
}  // namespace

TEST(ScFuzzyNdobLoop, LawsCloseTheDesignedPolynomialsAndObserverPoles) {
  // At the design delay the Taylor model of the probed law loop has (s + 10)^4 and λ_m, λ_s.
  const auto t = load({"links.master_to_slave.delay.T_s=0.1", "links.slave_to_master.delay.T_s=0.1"});
  const auto& r = t->report;
  ASSERT_EQ(r.taylor_poles.size(), 6u);
  // The fourfold pole at −10 splits by ~eps^(1/4) numerically: compare the polynomial of the
  // four poles that are not the observers' with (s + 10)^4 = s⁴ + 40 s³ + 600 s² + 4000 s + 10⁴.
  std::vector<std::complex<double>> poly{1.0};
  int at50 = 0;
  for (const auto& p : r.taylor_poles) {
    if (std::abs(p - std::complex<double>(-50, 0)) < 1e-6) {
      ++at50;
      continue;
    }
    poly.push_back(0.0);
    for (std::size_t i = poly.size() - 1; i > 0; --i) poly[i] -= p * poly[i - 1];
  }
  EXPECT_EQ(at50, 2);
  ASSERT_EQ(poly.size(), 5u);
  const double want[] = {1, 40, 600, 4000, 10000};
  for (std::size_t i = 0; i < 5; ++i) EXPECT_NEAR(std::abs(poly[i] - want[i]) / want[i], 0.0, 1e-8) << i;
  EXPECT_EQ(r.taylor_verdict, "stable");
  EXPECT_EQ(r.delayed_verdict, "stable");
  EXPECT_FALSE(r.truly_unstable);
  // Steady state for 1 N: x = F / (p1 J_mn) = 0.06 rad on both sides; F_r = k_f F_e; δ̂ = 0.
  auto ss = [&](const std::string& n) {
    for (const auto& q : r.steady_state)
      if (q.name == n) return q.value;
    return std::nan("");
  };
  EXPECT_NEAR(ss("x_m1_per_N"), 0.06, 1e-9);
  EXPECT_NEAR(ss("x_s1_per_N"), 0.06, 1e-9);
  EXPECT_NEAR(ss("F_r_over_k_f_F_e"), 1.0, 1e-9);
  EXPECT_NEAR(ss("d_m_hat_per_N"), 0.0, 1e-9);
  // The configured 0.2 s (Table 4.3) is truly stable too.
  EXPECT_EQ(load({})->report.delayed_verdict, "stable");
}

TEST(ScFuzzyNdobLoop, APerturbedGainMovesTheTaylorPoles) {
  const auto t0 = load({"links.master_to_slave.delay.T_s=0.1", "links.slave_to_master.delay.T_s=0.1"});
  std::vector<std::string> o{"links.master_to_slave.delay.T_s=0.1", "links.slave_to_master.delay.T_s=0.1"};
  for (const auto& q : t0->report.gains)
    if (q.name.rfind("d_", 0) != 0) o.push_back("design.gains." + q.name + "=" + std::to_string(q.name == "c_s1" ? q.value * 1.05 : q.value));
  const auto t = load(o);
  double closest = 1e9;
  for (const auto& p : t->report.taylor_poles)
    if (std::abs(p.real() + 50) > 1) closest = std::min(closest, std::abs(p - std::complex<double>(-10, 0)));
  EXPECT_GT(closest, 0.1);
  bool warned = false;
  for (const auto& w : t->report.warnings) warned = warned || w.find("residual") != std::string::npos;
  EXPECT_TRUE(warned);
}

// ---------------------------------------------------------------------------------------
// csc-sim against an independent solution of the delayed nonlinear equations

namespace {

struct Side {
  model::FuzzyLinkParams actual, nominal;
  double d[2][2];
  double lambda;
};

struct World {
  Side m, s;
  double r_m1, r_m2, r_s1, r_s2, g2;
  double k_e_nom, b_e_nom, k_e_act, b_e_act;
  double T;
  bool ndob = true;
  std::function<double(double)> dist_m = [](double) { return 0.0; };
  std::function<double(double)> dist_s = [](double) { return 0.0; };
};

// Memberships, PDC and TS drift written out from Eq (4.14)-(4.18) (not the library's).
struct TestTs {
  double a11, a21, a2, Jn, zmin = 0.827, zmax = 1.0;
  explicit TestTs(const model::FuzzyLinkParams& n)
      : a11(n.m * n.g * n.l / n.J), a21(n.m * n.g * n.l * 0.827 / n.J), a2(n.B / n.J), Jn(n.J) {}
  double h1(double x) const {
    const double z = std::abs(x) < 1e-8 ? 1.0 : std::sin(x) / x;
    return std::clamp((z - zmin) / (zmax - zmin), 0.0, 1.0);
  }
  double drift(double x1, double x2) const { return -(h1(x1) * a11 + (1 - h1(x1)) * a21) * x1 - a2 * x2; }
};

using Y = std::array<double, 6>;  // x_m1, x_m2, x_s1, x_s2, ξ_m, ξ_s

// Method of steps: RK4 with step h (T/h integral), the delayed states from the stored
// history (linear interpolation between steps, zero before t = 0), F_m = 1 N from t = 0.
struct Reference {
  double h;
  std::vector<double> t;
  std::vector<Y> y;
  std::vector<double> dm_hat, ds_hat;
};

Reference solve_reference(const World& w, double t_end, double h) {
  const TestTs tm(w.m.nominal), ts(w.s.nominal);
  Reference R;
  R.h = h;
  const auto steps = static_cast<std::size_t>(std::llround(t_end / h));
  R.t.reserve(steps + 1);
  R.y.reserve(steps + 1);
  R.t.push_back(0);
  R.y.push_back(Y{});
  R.y[0][4] = w.m.lambda * 0.0;  // δ̂(0) = 0
  R.y[0][5] = w.s.lambda * 0.0;
  auto past = [&](double tau, int i) {  // state component i at time tau ≤ current
    if (tau <= 0) return 0.0;
    const double k = tau / h;
    const auto k0 = static_cast<std::size_t>(std::floor(k));
    if (k0 + 1 >= R.y.size()) return R.y.back()[static_cast<std::size_t>(i)];
    const double f = k - static_cast<double>(k0);
    return (1 - f) * R.y[k0][static_cast<std::size_t>(i)] + f * R.y[k0 + 1][static_cast<std::size_t>(i)];
  };
  auto pdc = [](const Side& s, const TestTs& T, double x1, double x2) {
    const double h1 = T.h1(x1);
    return s.nominal.J * (h1 * (s.d[0][0] * x1 + s.d[0][1] * x2) + (1 - h1) * (s.d[1][0] * x1 + s.d[1][1] * x2));
  };
  auto rhs = [&](double t, const Y& y) {
    const double F = 1.0, Fd = t >= w.T - 1e-12 ? 1.0 : 0.0;
    const double xs1d = past(t - w.T, 2), xs2d = past(t - w.T, 3), xm1d = past(t - w.T, 0), xm2d = past(t - w.T, 1);
    const double dm = w.ndob ? y[4] - w.m.lambda * y[1] : 0.0;
    const double ds = w.ndob ? y[5] - w.s.lambda * y[3] : 0.0;
    const double um = pdc(w.m, tm, y[0], y[1]) + w.r_m1 * xs1d + w.r_m2 * xs2d + F - w.m.nominal.J * dm;
    const double Fe_nom = w.k_e_nom * y[2] + w.b_e_nom * y[3];
    const double us = pdc(w.s, ts, y[2], y[3]) + w.r_s1 * xm1d + w.r_s2 * xm2d + w.g2 * Fd - w.s.nominal.J * ds + Fe_nom;
    const auto& am = w.m.actual;
    const auto& as = w.s.actual;
    const double Fe = w.k_e_act * y[2] + w.b_e_act * y[3];
    Y d{};
    d[0] = y[1];
    d[1] = (um - am.B * y[1] - am.m * am.g * am.l * std::sin(y[0])) / am.J + w.dist_m(t);
    d[2] = y[3];
    d[3] = (us - Fe - as.B * y[3] - as.m * as.g * as.l * std::sin(y[2])) / as.J + w.dist_s(t);
    // ξ' = λ (δ̂ + f_TS + g u), Eq (4.18)/(4.20); the slave's nominal model includes its environment.
    d[4] = w.ndob ? w.m.lambda * (dm + tm.drift(y[0], y[1]) + um / w.m.nominal.J) : 0.0;
    d[5] = w.ndob ? w.s.lambda * (ds + ts.drift(y[2], y[3]) + (us - Fe_nom) / w.s.nominal.J) : 0.0;
    return d;
  };
  auto axpy = [](const Y& a, double s, const Y& b) {
    Y r;
    for (std::size_t i = 0; i < 6; ++i) r[i] = a[i] + s * b[i];
    return r;
  };
  for (std::size_t k = 0; k < steps; ++k) {
    const double t = static_cast<double>(k) * h;
    const Y& y = R.y.back();
    // The delayed inputs at t + h/2 and t + h lie at or before t − T + h ≤ t (T ≥ h).
    const Y k1 = rhs(t, y), k2 = rhs(t + h / 2, axpy(y, h / 2, k1)), k3 = rhs(t + h / 2, axpy(y, h / 2, k2)),
            k4 = rhs(t + h, axpy(y, h, k3));
    Y n;
    for (std::size_t i = 0; i < 6; ++i) n[i] = y[i] + h / 6 * (k1[i] + 2 * k2[i] + 2 * k3[i] + k4[i]);
    R.t.push_back(t + h);
    R.y.push_back(n);
  }
  for (const Y& y : R.y) {
    R.dm_hat.push_back(y[4] - w.m.lambda * y[1]);
    R.ds_hat.push_back(y[5] - w.s.lambda * y[3]);
  }
  return R;
}

// Table 4.1 / 4.3 as in config/ch4_sim.yaml, gains from the printed Eq (4.29) via Eq (4.21)
// computed here.
World ch4_world(double T) {
  World w;
  const YAML::Node g = test::reference_case("eq4.29")["gains"];
  w.m.actual = {0.0898, 5.2, 2.2, 0.35, 9.8};
  w.s.actual = {1.4625, 10.5, 7.8, 0.75, 9.8};
  w.m.nominal = rod(2.0, 0.5, 5.0, 9.81);
  w.s.nominal = rod(8.0, 1.0, 10.0, 9.81);
  const auto side_gains = [](Side& s, double c1, double c2) {
    const auto& n = s.nominal;
    s.d[0][0] = c1 + n.m * n.g * n.l * 1.0 / n.J;
    s.d[1][0] = c1 + n.m * n.g * n.l * 0.827 / n.J;
    s.d[0][1] = s.d[1][1] = c2 + n.B / n.J;
  };
  side_gains(w.m, g["c_m1"].as<double>(), g["c_m2"].as<double>());
  side_gains(w.s, g["c_s1"].as<double>(), g["c_s2"].as<double>());
  w.m.lambda = w.s.lambda = -50;
  w.r_m1 = 0.1 * 5;
  w.r_m2 = 0;
  w.r_s1 = g["r_s1"].as<double>();
  w.r_s2 = g["r_s2"].as<double>();
  w.g2 = g["g2"].as<double>();
  w.k_e_nom = 5;
  w.b_e_nom = 0;
  w.k_e_act = 5;
  w.b_e_act = 0.1;
  w.T = T;
  return w;
}

struct SimRun {
  runtime::Recording master, slave, op;
};

SimRun run_sim(const std::vector<std::string>& overrides, const test::TempDir& dir,
               const std::string& file = "config/ch4_sim.yaml") {
  auto trial = load(overrides, file);
  const auto res = runtime::simulate(*trial, {dir.path(), -1, 0});
  EXPECT_TRUE(res.faults.empty());
  return {runtime::read_recording(dir / "master.csv"), runtime::read_recording(dir / "slave.csv"),
          runtime::read_recording(dir / "operator.csv")};
}

// Largest deviation of the recording from the reference over the run, relative to the
// reference's peak, for x_m1, x_s1 (positions) and x_m2, x_s2 (velocities).
double worst_deviation(const SimRun& r, const Reference& R) {
  struct Col {
    const runtime::Recording* rec;
    const char* name;
    int idx;
  } cols[] = {{&r.master, "x_m1", 0}, {&r.master, "x_m2", 1}, {&r.slave, "x_s1", 2}, {&r.slave, "x_s2", 3}};
  double worst = 0;
  for (const auto& c : cols) {
    const int ci = c.rec->column(c.name), ti = c.rec->column("t_s");
    EXPECT_GE(ci, 0);
    double peak = 0, dev = 0;
    for (const Y& y : R.y) peak = std::max(peak, std::abs(y[static_cast<std::size_t>(c.idx)]));
    for (std::size_t k = 0; k < c.rec->rows(); ++k) {
      const double t = c.rec->data[static_cast<std::size_t>(ti)][k];
      const auto j = static_cast<std::size_t>(std::llround(t / R.h));
      if (j >= R.y.size()) break;
      dev = std::max(dev, std::abs(c.rec->data[static_cast<std::size_t>(ci)][k] - R.y[j][static_cast<std::size_t>(c.idx)]));
    }
    worst = std::max(worst, dev / peak);
  }
  return worst;
}

constexpr double kSimDuration = 4.0;
constexpr double kRefStep = 2.5e-5;
// csc-sim holds each input over a period (zero-order hold) and runs the NDOB in its discrete
// form; the reference is continuous. The deviation is first order in the period: measured
// 0.8 % of the peak at 1 kHz, 0.4 % at 2 kHz, 0.2 % at 4 kHz (x_s2 dominates).
constexpr double kTrajectoryTol1k = 0.015;
constexpr double kTrajectoryTol4k = 0.005;

}  // namespace

TEST(ScFuzzyNdobSim, TrajectoriesMatchAnIndependentDelayedSolution) {
  const Reference R = solve_reference(ch4_world(0.2), kSimDuration, kRefStep);
  const std::string dur = "trial.duration_s=" + std::to_string(kSimDuration);
  test::TempDir dir("fuzzy-traj"), dir4("fuzzy-traj4");
  const SimRun r = run_sim({dur}, dir);
  const SimRun r4 = run_sim({dur, "trial.rate_hz=4000"}, dir4);
  const double dev = worst_deviation(r, R), dev4 = worst_deviation(r4, R);
  std::cout << "csc-sim vs the independent solution: largest deviation " << dev << " (1 kHz), " << dev4
            << " (4 kHz) of the peak\n";
  EXPECT_LT(dev, kTrajectoryTol1k);
  EXPECT_LT(dev4, kTrajectoryTol4k);
  EXPECT_LT(dev4, 0.5 * dev);  // the difference is the sampling, and it shrinks with the period
  // The NDOB estimates follow the reference's too (relative to their peak).
  double peak = 0, worst = 0;
  for (double v : R.dm_hat) peak = std::max(peak, std::abs(v));
  for (double t = 0.01; t < kSimDuration - 0.01; t += 0.01) {
    const auto j = static_cast<std::size_t>(std::llround(t / R.h));
    worst = std::max(worst, std::abs(r.master.at("d_m_hat", t) - R.dm_hat[j]));
  }
  EXPECT_LT(worst / peak, 0.03);
}

TEST(ScFuzzyNdobSim, AWrongDelayOrGainFailsTheComparison) {
  const Reference R = solve_reference(ch4_world(0.2), kSimDuration, kRefStep);
  const std::string dur = "trial.duration_s=" + std::to_string(kSimDuration);
  {
    test::TempDir dir("fuzzy-delay");
    const SimRun r = run_sim({dur, "links.master_to_slave.delay.T_s=0.15", "links.slave_to_master.delay.T_s=0.15"}, dir);
    const double dev = worst_deviation(r, R);
    std::cout << "delay 0.15 s instead of 0.2 s: deviation " << dev << "\n";
    EXPECT_GT(dev, 3 * kTrajectoryTol1k);
  }
  {
    test::TempDir dir("fuzzy-gain");
    auto t0 = load({});
    std::vector<std::string> o{dur};
    for (const auto& q : t0->report.gains)
      if (q.name.rfind("d_", 0) != 0)
        o.push_back("design.gains." + q.name + "=" + std::to_string(q.name == "c_s1" ? q.value * 1.1 : q.value));
    const SimRun r = run_sim(o, dir);
    const double dev = worst_deviation(r, R);
    std::cout << "c_s1 × 1.1: deviation " << dev << "\n";
    EXPECT_GT(dev, 3 * kTrajectoryTol1k);
  }
}

TEST(ScFuzzyNdobSim, NdobEstimatesTheLumpedDisturbanceWithNominalUnlikeActual) {
  // A time-varying external disturbance on the slave on top of the parameter errors.
  test::TempDir dir("fuzzy-dist");
  const SimRun r = run_sim({"trial.duration_s=6",
                            "nodes.slave.device.disturbance={type: sine, amplitude: 3, frequency_Hz: 0.5, offset: 1}"},
                           dir);
  const World w = ch4_world(0.2);
  const TestTs tm(w.m.nominal), ts(w.s.nominal);
  // The lumped disturbance (Eq 4.3) at each sample: the actual acceleration minus what the
  // nominal TS model predicts for the same state and input.
  auto check = [&](const runtime::Recording& rec, const char* x1n, const char* x2n, const char* un, const char* dn,
                   bool slave) {
    const auto& A = slave ? w.s.actual : w.m.actual;
    const TestTs& M = slave ? ts : tm;
    const double Jn = slave ? w.s.nominal.J : w.m.nominal.J;
    double worst = 0, peak = 0;
    const std::size_t n = rec.rows();
    const auto col = [&](const char* c) { return rec.data[static_cast<std::size_t>(rec.column(c))]; };
    const auto t = col("t_s"), x1 = col(x1n), x2 = col(x2n), u = col(un), dh = col(dn);
    for (std::size_t k = 1; k < n; ++k) {
      const double Fe_act = slave ? w.k_e_act * x1[k] + w.b_e_act * x2[k] : 0.0;
      const double Fe_nom = slave ? w.k_e_nom * x1[k] + w.b_e_nom * x2[k] : 0.0;
      const double dist = slave ? 1.0 + 3.0 * std::sin(2 * M_PI * 0.5 * t[k]) : 0.0;
      const double actual = (u[k] - Fe_act - A.B * x2[k] - A.m * A.g * A.l * std::sin(x1[k])) / A.J + dist;
      const double nominal = M.drift(x1[k], x2[k]) + (u[k] - Fe_nom) / Jn;
      const double delta = actual - nominal;
      if (t[k] > 1.0) {
        peak = std::max(peak, std::abs(delta));
        // δ̂ lags δ through the observer's first-order filter: |δ_e| ≲ |δ'| / |λ_eff| (Eq 4.12).
        worst = std::max(worst, std::abs(dh[k] - delta));
      }
    }
    return std::make_pair(worst, peak);
  };
  const auto [wm, pm] = check(r.master, "x_m1", "x_m2", "u_m", "d_m_hat", false);
  const auto [ws, ps] = check(r.slave, "x_s1", "x_s2", "u_s", "d_s_hat", true);
  std::cout << "lumped disturbance: master peak " << pm << ", worst error " << wm << "; slave peak " << ps
            << ", worst error " << ws << "\n";
  EXPECT_GT(pm, 0.01);  // the parameter errors really disturb the master …
  EXPECT_GT(ps, 1.0);   // … and the slave
  // Master: a slowly varying δ (parameter errors only) is estimated to within 1 % of its peak.
  EXPECT_LT(wm, 0.01 * pm);
  // Slave: the estimate lags a sinusoid. With the input-gain error, δ contains −k δ̂
  // (k = J_sn/J_s − 1), so δ − δ̂ = d_ext · s / (s − λ_s (1 + k)): |δ_e| ≤ ω A / (|λ_s| (1 + k)),
  // Eq (4.12)'s bound with the effective observer pole. 10 % margin for the sampling.
  const double k = w.s.nominal.J / w.s.actual.J - 1.0;
  const double bound = 2 * M_PI * 0.5 * 3.0 / (50.0 * (1.0 + k));
  EXPECT_LT(ws, 1.1 * bound);
  EXPECT_GT(ws, 0.5 * bound);  // the lag is there: δ̂ is an estimate, not a copy
  // And the estimate is not trivially right: the observer turned off estimates nothing.
  test::TempDir dir2("fuzzy-nodob");
  const SimRun r2 = run_sim({"trial.duration_s=6", "design.ndob.enabled=false",
                             "nodes.slave.device.disturbance={type: sine, amplitude: 3, frequency_Hz: 0.5, offset: 1}"},
                            dir2);
  EXPECT_GT(check(r2.slave, "x_s1", "x_s2", "u_s", "d_s_hat", true).first, 0.5);
  // The recorded raw estimate d_*_raw_hat (the one-period velocity increment the NDOB
  // filters, shown beside δ̂ in the figure like Figs 4.5/4.6) is δ itself up to the half
  // period it lags by, with the observer on or off.
  for (const SimRun* run : {&r, &r2}) {
    const auto [rm, pm2] = check(run->master, "x_m1", "x_m2", "u_m", "d_m_raw_hat", false);
    const auto [rs, ps2] = check(run->slave, "x_s1", "x_s2", "u_s", "d_s_raw_hat", true);
    std::cout << "raw estimate: master worst " << rm << " of " << pm2 << ", slave worst " << rs << " of " << ps2 << "\n";
    EXPECT_LT(rm, 0.01 * pm2);
    EXPECT_LT(rs, 0.01 * ps2);
    EXPECT_LT(rs, 0.2 * ws);  // far closer than the filtered δ̂: it is not the NDOB's output
  }
}

TEST(ScFuzzyNdobSim, ObserverRecoversTheDesignedSteadyStateAndForceReflection) {
  test::TempDir dir("fuzzy-ss");
  const SimRun r = run_sim({}, dir);
  const double xm = r.master.final_mean("x_m1", 1.0), xs = r.slave.final_mean("x_s1", 1.0);
  EXPECT_NEAR(xm, 0.06, 1e-4);  // F_m / (p1 J_mn) despite the parameter errors
  EXPECT_NEAR(xs, 0.06, 1e-4);
  const double F_r = r.master.final_mean("F_r", 1.0), F_e = r.slave.final_mean("F_e", 1.0);
  EXPECT_NEAR(F_r, 0.1 * F_e, 1e-4);  // F_r = k_f F_e at rest
  EXPECT_LT(r.op.final_mean("F_render", 1.0), 0);  // the device pushes back against the operator
  // Fig 4.2: without the NDOB the parameter errors leave the designed behaviour.
  test::TempDir dir2("fuzzy-ss-off");
  const SimRun r2 = run_sim({"design.ndob.enabled=false"}, dir2);
  EXPECT_GT(std::abs(r2.master.final_mean("x_m1", 1.0) - 0.06), 5e-3);
  EXPECT_GT(std::abs(r2.master.final_mean("x_m1", 1.0) - r2.slave.final_mean("x_s1", 1.0)), 1e-3);
}

// ---------------------------------------------------------------------------------------
// Scenario files and bad input

TEST(ScFuzzyNdobConfig, TheExperimentScenarioRunsWithTheOmniOperator) {
  test::TempDir dir("fuzzy-omni");
  const SimRun r = run_sim({"trial.duration_s=8"}, dir, "config/ch4_omni.yaml");
  EXPECT_GT(r.op.final_mean("F_m", 0.5), 0.5);  // k_op x_op with x_op in [0.1, 0.2] m
  // The slave follows the master it receives (Fig 4.8) despite the parameter errors …
  double peak = 0, err = 0;
  for (double t = 2.0; t < 8.0; t += 0.01) {
    peak = std::max(peak, std::abs(r.master.at("x_m1", t)));
    err = std::max(err, std::abs(r.slave.at("e_x1", t)));
  }
  EXPECT_GT(peak, 0.03);
  EXPECT_LT(err, 0.01 * peak);
  // … and the operator feels F_r = k_f F_e of the (delayed) environment force (Fig 4.12).
  for (double t : {3.0, 5.0, 7.0}) {
    EXPECT_NEAR(r.master.at("F_r", t), 0.1 * r.slave.at("F_e", t - 0.2), 0.02 * 0.1 * r.slave.at("F_e", t - 0.2)) << t;
    EXPECT_NEAR(r.op.at("F_render", t), -r.master.at("F_r", t - 0.001), 1e-3 * r.master.at("F_r", t)) << t;
  }
}

TEST(ScFuzzyNdobConfig, BadDesignKeysAreConfigErrors) {
  EXPECT_THROW(load({"design.ndob.lambda_m=10"}), config::ConfigError);
  EXPECT_THROW(load({"design.slave_poles=[-10, -10]"}), config::ConfigError);  // both poly and poles
  EXPECT_THROW(load({"design.error_poly=[-20, 100]"}), config::ConfigError);
  EXPECT_THROW(load({"design.master.m_kg=0"}), config::ConfigError);  // J = m l²/3 = 0
  // Poles instead of coefficients give the same design.
  const auto a = load({});
  const auto b = load({"design.slave_poly=null", "design.slave_poles=[-10, -10]"});
  EXPECT_EQ(a->canonical, b->canonical);
}
