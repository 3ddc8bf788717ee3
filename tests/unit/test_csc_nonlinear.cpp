// Nonlinear CSC (thesis Ch 7): the published gains of Eq (7.30), the delayed design
// conditions checked independently (the Taylor model built here from the probed runtime laws
// on pendulums written here has the assigned poles), the misprints of Theorem 7.3, the
// elimination against the root search, the stability report, the sampled-data correction,
// and configuration errors.
#include <gtest/gtest.h>
#include <yaml-cpp/yaml.h>

#include <Eigen/Dense>
#include <algorithm>
#include <array>
#include <cmath>
#include <complex>
#include <fstream>
#include <iostream>
#include <random>
#include <regex>
#include <string>
#include <vector>

#include "config/value.hpp"
#include "control/architectures/csc_nonlinear.hpp"
#include "design/csc_nonlinear.hpp"
#include "design/root_finder.hpp"
#include "runtime/trial.hpp"
#include "support/reference.hpp"

using namespace csc;
using design::CscNonlinearGains;
using design::CscNonlinearParams;
using design::PendulumModel;

namespace {

// Printed values have 4-5 digits: relative 1e-3, absolute 1e-3 near zero.
bool close_printed(double computed, double printed) {
  const double d = std::abs(computed - printed);
  return d <= 1e-3 * std::abs(printed) || (std::abs(printed) < 1e-2 && d <= 1e-3);
}

// "0.33*m_m*l_m^2" → 0.33 m l² (the only form the reference uses; anything else fails).
double inertia_from(const YAML::Node& v, double m, double l) {
  const std::string s = v.as<std::string>();
  std::smatch mt;
  if (!std::regex_match(s, mt, std::regex(R"(([0-9.]+)\*m_[ms]\*l_[ms]\^2)"))) {
    ADD_FAILURE() << "unexpected inertia expression " << s;
    return NAN;
  }
  return std::stod(mt[1].str()) * m * l * l;
}

CscNonlinearParams params_from(const YAML::Node& c) {
  const YAML::Node p = c["params"];
  CscNonlinearParams P;
  P.master = {0, p["b_m"].as<double>(), p["m_m"].as<double>(), p["l_m"].as<double>(), 9.81};
  P.master.J = inertia_from(p["J_m"], P.master.m, P.master.l);
  P.slave = {0, p["b_s"].as<double>(), p["m_s"].as<double>(), p["l_s"].as<double>(), 9.81};
  P.slave.J = inertia_from(p["J_s"], P.slave.m, P.slave.l);
  P.k_e = p["k_e"].as<double>();
  P.k_f = p["k_f"].as<double>();
  P.lambda_m = p["lambda_m"].as<double>();
  P.lambda_s = p["lambda_s"].as<double>();
  P.T = p["T"].as<double>();
  P.p = p["p"].as<double>();
  P.q = p["q"].as<double>();
  return P;
}

// Eq (7.29) with the Sec 7.3 poles; T as given.
CscNonlinearParams sec73(double T, double lambda_s = 1.0) {
  CscNonlinearParams P;
  P.master = {0.33 * 1 * 0.2 * 0.2, 10, 1, 0.2, 9.81};
  P.slave = {0.33 * 10 * 1 * 1, 15, 10, 1, 9.81};
  P.k_e = 10;
  P.b_e = 0.1;
  P.k_f = 1;
  P.lambda_m = 1;
  P.lambda_s = lambda_s;
  P.T = T;
  P.p = 2;
  P.q = 20;
  return P;
}

// --- The independent check: written here, not taken from the library ----------------------

// J θ'' + b θ' + m g l sin θ = u − F_e (Eq 7.1), the pendulum the laws were designed for.
double pendulum_acc(const PendulumModel& P, double th, double om, double u, double F_e) {
  return (u - P.b * om - P.m * P.g * P.l * std::sin(th) - F_e) / P.J;
}

struct ProbedLoop {
  Eigen::Matrix4d A0 = Eigen::Matrix4d::Zero(), A_ms = Eigen::Matrix4d::Zero(), A_sm = Eigen::Matrix4d::Zero();
  Eigen::Vector4d B = Eigen::Vector4d::Zero();
};

// The closed loop of the runtime law objects on the nominal pendulums and environment, by
// central differences at rest (exact for the exactly cancelled, hence linear, loop).
ProbedLoop probe(const control::CscNonlinearMasterLaw& m, const control::CscNonlinearSlaveLaw& s,
                 const CscNonlinearParams& P) {
  const auto am = [&](double x1, double x2, double ssd, double F) {
    return pendulum_acc(P.master, x1, x2, m.input(x1, x2, ssd, F), 0.0);
  };
  const auto as = [&](double x1, double x2, double smd, double Fd) {
    const double F_e = P.k_e * x1 + P.b_e * x2;
    return pendulum_acc(P.slave, x1, x2, s.input(x1, x2, smd, Fd, F_e), F_e);
  };
  const double h = 1e-4;
  auto d = [h](auto f, int i) {
    double a[4] = {0, 0, 0, 0}, b[4] = {0, 0, 0, 0};
    a[i] = h;
    b[i] = -h;
    return (f(a[0], a[1], a[2], a[3]) - f(b[0], b[1], b[2], b[3])) / (2 * h);
  };
  ProbedLoop L;
  L.A0(0, 1) = 1;
  L.A0(2, 3) = 1;
  L.A0(1, 0) = d(am, 0);
  L.A0(1, 1) = d(am, 1);
  L.A0(3, 2) = d(as, 0);
  L.A0(3, 3) = d(as, 1);
  // The transmitted composites s = x2 + λ x1 (Eq 7.12).
  L.A_sm(1, 2) = d(am, 2) * P.lambda_s;
  L.A_sm(1, 3) = d(am, 2);
  L.A_ms(3, 0) = d(as, 2) * P.lambda_m;
  L.A_ms(3, 1) = d(as, 2);
  L.B(1) = d(am, 3);
  L.B(3) = d(as, 3);
  return L;
}

// First-order Taylor model x(t − T) ≈ x − T x' (Eq 7.25).
Eigen::Matrix4d taylor(const ProbedLoop& L, double T_ms, double T_sm) {
  const Eigen::Matrix4d M = Eigen::Matrix4d::Identity() + T_ms * L.A_ms + T_sm * L.A_sm;
  return M.inverse() * (L.A0 + L.A_ms + L.A_sm);
}

std::vector<double> sorted_real(const Eigen::Matrix4d& A, double* max_imag) {
  const Eigen::VectorXcd ev = A.eigenvalues();
  std::vector<double> r;
  *max_imag = 0;
  for (int i = 0; i < 4; ++i) {
    r.push_back(ev(i).real());
    *max_imag = std::max(*max_imag, std::abs(ev(i).imag()));
  }
  std::sort(r.begin(), r.end());
  return r;
}

// The Taylor poles are {−p, −q, −λ_m, −λ_s} within `tol`.
bool has_poles(const Eigen::Matrix4d& A, const CscNonlinearParams& P, double tol) {
  double im = 0;
  const std::vector<double> got = sorted_real(A, &im);
  std::vector<double> want = {-P.p, -P.q, -P.lambda_m, -P.lambda_s};
  std::sort(want.begin(), want.end());
  if (im > tol) return false;
  for (int i = 0; i < 4; ++i)
    if (std::abs(got[static_cast<std::size_t>(i)] - want[static_cast<std::size_t>(i)]) > tol * (1 + std::abs(want[static_cast<std::size_t>(i)])))
      return false;
  return true;
}

bool laws_have_poles(const CscNonlinearParams& P, const CscNonlinearGains& g, double T_taylor, double tol = 1e-6) {
  const auto m = control::make_csc_nonlinear_master_law(P, g);
  const auto s = control::make_csc_nonlinear_slave_law(P, g, control::EnvironmentCompensation::Nominal);
  return has_poles(taylor(probe(m, s, P), T_taylor, T_taylor), P, tol);
}

// Theorem 7.3 exactly as printed, Eq (7.18)-(7.21).
Eigen::VectorXd printed_theorem_7_3(const CscNonlinearParams& P, const Eigen::VectorXd& x) {
  const double G2 = x(0), k_m = x(1), k_s = x(2), r_s = x(3), T = P.T, r_m = P.k_f * P.k_e;
  Eigen::VectorXd f(4);
  f(0) = G2 * (1 + T * r_m) - T * r_s - 1;
  f(1) = k_s + (1 - T * k_m) * r_s - k_m + (T * k_s - 1) * r_m;
  f(2) = k_s - T * r_s * r_m + r_s - T * r_s * k_m + P.p;
  f(3) = r_s - T * r_s * k_m - r_m + T * r_m * k_s + P.q;
  return f;
}

std::string yaml_of(const std::string& rel) {
  std::ifstream in(test::source_path(rel));
  return {std::istreambuf_iterator<char>(in), std::istreambuf_iterator<char>()};
}

std::string write(const test::TempDir& dir, const std::string& text) {
  const std::string p = dir / "trial.yaml";
  std::ofstream(p) << text;
  return p;
}

// The ConfigError text of loading `text`, or "" when it loads.
std::string load_error(const std::string& text, const std::vector<std::string>& overrides = {}) {
  test::TempDir dir("cscnl-cfg");
  try {
    runtime::load_trial(write(dir, text), overrides);
  } catch (const config::ConfigError& e) {
    return e.what();
  }
  return "";
}

}  // namespace

// --- published gains -------------------------------------------------------------------

TEST(CscNonlinearDesign, ReproducesEq730) {
  const YAML::Node c = test::reference_case("eq7.30");
  ASSERT_EQ(c["architecture"].as<std::string>(), "csc_nonlinear");
  const CscNonlinearParams P = params_from(c);
  EXPECT_NEAR(P.master.J, 0.0132, 1e-12);
  EXPECT_NEAR(P.slave.J, 3.3, 1e-12);
  const auto d = design::design_csc_nonlinear(P);
  const YAML::Node g = c["gains"];
  EXPECT_TRUE(close_printed(d.gains.G2, g["G2"].as<double>())) << d.gains.G2;
  EXPECT_TRUE(close_printed(d.gains.k_m, g["k_m"].as<double>())) << d.gains.k_m;
  EXPECT_TRUE(close_printed(d.gains.k_s, g["k_s"].as<double>())) << d.gains.k_s;
  EXPECT_TRUE(close_printed(d.gains.r_s, g["r_s"].as<double>())) << d.gains.r_s;
  EXPECT_DOUBLE_EQ(d.gains.r_m, 10.0);  // r_m = k_f k_e: unit input gain after Eq (7.7)
  ASSERT_TRUE(c["unique"].as<bool>());
  EXPECT_EQ(d.regular.size(), 1u);
  EXPECT_TRUE(d.discarded.empty());
  // Eq (7.8)-(7.11) as printed hold for it.
  const auto& G = d.gains;
  EXPECT_NEAR(G.G2 - 1, 0, 1e-12);
  EXPECT_NEAR(G.k_s + G.r_s - G.k_m - G.r_m, 0, 1e-12);
  EXPECT_NEAR(G.k_s + G.r_s, -P.p, 1e-12);
  EXPECT_NEAR(G.k_m - G.r_s, -P.q, 1e-12);
}

TEST(CscNonlinearDesign, AWrongGainOrPoleMissesEq730) {
  const YAML::Node c = test::reference_case("eq7.30");
  CscNonlinearParams P = params_from(c);
  P.q = 21;  // a different pole: the comparison must fail
  const auto d = design::design_csc_nonlinear(P);
  EXPECT_FALSE(close_printed(d.gains.r_s, c["gains"]["r_s"].as<double>()));
  EXPECT_TRUE(close_printed(d.gains.k_m, c["gains"]["k_m"].as<double>()));  // k_m = −r_m − p: q-free
  P = params_from(c);
  P.k_f = 1.1;  // r_m = 11
  EXPECT_FALSE(close_printed(design::design_csc_nonlinear(P).gains.r_s, c["gains"]["r_s"].as<double>()));
}

// --- the delayed conditions, checked independently --------------------------------------

TEST(CscNonlinearDesign, DelayedGainsGiveTheAssignedTaylorPolesThroughTheProbedLaws) {
  for (double lambda_s : {1.0, 4.0}) {
    const CscNonlinearParams P = sec73(0.2, lambda_s);
    const auto d = design::design_csc_nonlinear(P);
    ASSERT_EQ(d.regular.size(), 1u);
    EXPECT_TRUE(laws_have_poles(P, d.gains, 0.2)) << "lambda_s = " << lambda_s;
    // The same gains are NOT right for another delay, and a perturbed gain breaks them.
    EXPECT_FALSE(laws_have_poles(P, d.gains, 0.25, 1e-3));
    EXPECT_FALSE(laws_have_poles(P, d.gains, 0.0, 1e-3));
    for (double CscNonlinearGains::*k : {&CscNonlinearGains::G2, &CscNonlinearGains::k_m, &CscNonlinearGains::k_s,
                                         &CscNonlinearGains::r_s}) {
      CscNonlinearGains w = d.gains;
      w.*k *= 1.02;
      if (k == &CscNonlinearGains::G2) {
        // G2 does not move the poles: it breaks the error's autonomy, s_m ≠ s_s at rest.
        const auto m = control::make_csc_nonlinear_master_law(P, w);
        const auto s = control::make_csc_nonlinear_slave_law(P, w, control::EnvironmentCompensation::Nominal);
        const ProbedLoop L = probe(m, s, P);
        const Eigen::Vector4d x = (L.A0 + L.A_ms + L.A_sm).fullPivLu().solve(-L.B);
        EXPECT_GT(std::abs((x(1) + P.lambda_m * x(0)) - (x(3) + P.lambda_s * x(2))), 1e-4);
      } else {
        EXPECT_FALSE(laws_have_poles(P, w, 0.2, 1e-3));
      }
    }
  }
  // Without the delay: Theorem 7.2's gains have the poles at T = 0.
  const CscNonlinearParams P0 = sec73(0.0);
  EXPECT_TRUE(laws_have_poles(P0, design::design_csc_nonlinear(P0).gains, 0.0));
}

TEST(CscNonlinearDesign, WithheldEq731AndItsSingularRoot) {
  const CscNonlinearParams P = sec73(0.2);
  const auto d = design::design_csc_nonlinear(P);
  // Eq (7.31) is withheld in the copy: these are our numbers, derived by hand from the
  // elimination (r_s = 4/14.2) and checked through the probed laws above.
  EXPECT_NEAR(d.gains.r_s, 4.0 / 14.2, 1e-12);
  EXPECT_NEAR(d.gains.k_m, -16.0, 1e-10);
  EXPECT_NEAR(d.gains.k_s, -2.0 + 1.8 * (4.0 / 14.2) - 3.2 * (4.0 / 14.2), 1e-10);
  EXPECT_NEAR(d.gains.G2, (1 + 0.2 * 4.0 / 14.2) / 3.0, 1e-12);
  // k_m + r_m = −p (1 + T r_m): the composite steady state F_m / (p (1 + T r_m)).
  EXPECT_NEAR(d.gains.k_m + d.gains.r_m, -P.p * (1 + P.T * d.gains.r_m), 1e-10);
  // The cleared conditions also vanish on det M = 1 − T² r_m r_s = 0 (k_m = k_s = 1/T, as in
  // Ch 6): that root is found and discarded with its reason.
  ASSERT_EQ(d.discarded.size(), 1u);
  EXPECT_NEAR(d.discarded[0].gains.r_s, 1.0 / (P.T * P.T * 10), 1e-8);
  EXPECT_NEAR(d.discarded[0].gains.k_m, 1 / P.T, 1e-8);
  EXPECT_NEAR(d.discarded[0].gains.k_s, 1 / P.T, 1e-8);
  EXPECT_NE(d.discarded[0].reason.find("singular"), std::string::npos);
  std::cout << "Eq (7.31), T = 0.2 s: G2 = " << d.gains.G2 << ", k_m = " << d.gains.k_m << ", k_s = " << d.gains.k_s
            << ", r_s = " << d.gains.r_s << " (r_m = " << d.gains.r_m << ")\n";
}

TEST(CscNonlinearDesign, PrintedTheorem73IsWrong) {
  // (1) At T = 0 the printed Eq (7.20)/(7.21) do not reduce to Eq (7.10)/(7.11): their
  // solution is not Eq (7.30).
  const YAML::Node c = test::reference_case("eq7.30");
  CscNonlinearParams P = params_from(c);
  design::RootSearch rs;
  rs.random_starts = 100;
  const auto f0 = [&](const Eigen::VectorXd& x) { return printed_theorem_7_3(P, x); };
  const auto roots0 = design::find_real_roots(f0, 4, rs);
  ASSERT_EQ(roots0.size(), 1u);  // linear at T = 0
  EXPECT_FALSE(close_printed(roots0[0].x(3), c["gains"]["r_s"].as<double>()));  // r_s = r_m − q = −10, not 8
  EXPECT_NEAR(roots0[0].x(3), -10, 1e-9);
  // (2) At T = 0.2 no root of the printed conditions has the Taylor poles −p, −q.
  P = sec73(0.2);
  const auto f = [&](const Eigen::VectorXd& x) { return printed_theorem_7_3(P, x); };
  const auto roots = design::find_real_roots(f, 4, rs);
  EXPECT_FALSE(roots.empty());
  for (const auto& r : roots) {
    const CscNonlinearGains g{r.x(0), r.x(1), r.x(2), r.x(3), 10.0};
    if (std::abs(1 - P.T * P.T * 10 * g.r_s) < 1e-6) continue;  // Taylor model undefined
    EXPECT_FALSE(laws_have_poles(P, g, P.T, 1e-3)) << "printed root r_s = " << g.r_s;
  }
  // (3) Our gains satisfy the printed Eq (7.18)/(7.19) but not Eq (7.20)/(7.21).
  const auto d = design::design_csc_nonlinear(P);
  const Eigen::VectorXd res = printed_theorem_7_3(P, Eigen::Vector4d(d.gains.G2, d.gains.k_m, d.gains.k_s, d.gains.r_s));
  EXPECT_NEAR(res(0), 0, 1e-12);
  EXPECT_NEAR(res(1), 0, 1e-12);
  EXPECT_GT(std::abs(res(2)), 0.1);
  EXPECT_GT(std::abs(res(3)), 0.1);
}

TEST(CscNonlinearDesign, EliminationAgreesWithTheRootSearchAcrossParameters) {
  std::mt19937 rng(7);
  std::uniform_real_distribution<double> T(0.01, 0.8), p(0.5, 10), q(2, 40), r(0.5, 60);
  int designs = 0;
  for (int i = 0; i < 25; ++i) {
    CscNonlinearParams P = sec73(T(rng));
    P.p = p(rng);
    P.q = q(rng);
    P.k_e = r(rng);
    design::CscNonlinearDesign d;
    try {
      d = design::design_csc_nonlinear(P);
    } catch (const design::DesignError& e) {
      ADD_FAILURE() << e.what();
      continue;
    }
    ++designs;
    const CscNonlinearGains cf = design::csc_nonlinear_closed_form(P);
    ASSERT_EQ(d.regular.size(), 1u) << "T = " << P.T;
    EXPECT_NEAR(d.gains.r_s, cf.r_s, 1e-8 * (1 + std::abs(cf.r_s)));
    EXPECT_NEAR(d.gains.k_m, cf.k_m, 1e-8 * (1 + std::abs(cf.k_m)));
    EXPECT_NEAR(d.gains.k_s, cf.k_s, 1e-8 * (1 + std::abs(cf.k_s)));
    EXPECT_NEAR(d.gains.G2, cf.G2, 1e-8 * (1 + std::abs(cf.G2)));
    EXPECT_LT(design::csc_nonlinear_relative_residual(P, d.gains), 1e-12);
    EXPECT_TRUE(laws_have_poles(P, d.gains, P.T, 1e-5)) << "T = " << P.T << " p = " << P.p << " q = " << P.q;
    EXPECT_EQ(d.discarded.size(), 1u);  // the singular root, always there for T r_m ≠ 0
  }
  EXPECT_EQ(designs, 25);
}

TEST(CscNonlinearDesign, InvalidParametersAreDesignErrors) {
  CscNonlinearParams P = sec73(0.2);
  P.master.J = 0;
  EXPECT_THROW(design::design_csc_nonlinear(P), design::DesignError);
  P = sec73(0.2);
  P.p = -1;
  EXPECT_THROW(design::design_csc_nonlinear(P), design::DesignError);
  P = sec73(-0.1);
  EXPECT_THROW(design::design_csc_nonlinear(P), design::DesignError);
  P = sec73(0.5);
  P.k_f = -0.2;  // r_m = −2: 1 + T r_m = 0
  try {
    design::design_csc_nonlinear(P);
    ADD_FAILURE() << "no error";
  } catch (const design::DesignError& e) {
    EXPECT_NE(std::string(e.what()).find("1 + T r_m"), std::string::npos) << e.what();
  }
}

// --- the stability report and steady state ------------------------------------------------

TEST(CscNonlinearReport, DelayedDesignIsTrulyStableWithThePredictedSteadyState) {
  auto trial = runtime::load_trial(test::source_path("config/ch7_delay.yaml"), {}, {true});
  const auto& r = trial->report;
  EXPECT_EQ(r.architecture, "csc_nonlinear");
  EXPECT_EQ(r.taylor_verdict, "stable");
  EXPECT_EQ(r.delayed_verdict, "stable");
  EXPECT_FALSE(r.truly_unstable);
  // Taylor poles from the runtime laws: {−2, −20, −1, −1}.
  std::vector<double> tp;
  for (auto z : r.taylor_poles) tp.push_back(z.real());
  std::sort(tp.begin(), tp.end());
  ASSERT_EQ(tp.size(), 4u);
  EXPECT_NEAR(tp[0], -20, 1e-8);
  EXPECT_NEAR(tp[1], -2, 1e-8);
  EXPECT_NEAR(tp[2], -1, 1e-6);
  EXPECT_NEAR(tp[3], -1, 1e-6);
  // Small-gain: |r_m r_s| < |k_m k_s| makes the composite loop delay-independently stable.
  EXPECT_TRUE(r.delay_margin_computed);
  EXPECT_TRUE(r.delay_margin_unbounded);
  auto ss = [&](const std::string& n) -> double {
    for (const auto& q : r.steady_state)
      if (q.name == n) return q.value;
    ADD_FAILURE() << n;
    return NAN;
  };
  EXPECT_NEAR(ss("x_m1_per_N"), 1.0 / (2 * 3), 1e-10);  // 1 / (p (1 + T r_m))
  EXPECT_NEAR(ss("x_s1_per_N"), 1.0 / 6, 1e-10);
  EXPECT_NEAR(ss("F_r_per_N"), 10.0 / 6, 1e-9);
  EXPECT_NEAR(ss("F_r_over_F_m_closed_form"), 10.0 / 6, 1e-12);
}

TEST(CscNonlinearReport, MotionScalingInTheSteadyState) {
  auto trial = runtime::load_trial(test::source_path("config/ch7_delay_scaling.yaml"), {});
  double xm = 0, xs = 0;
  for (const auto& q : trial->report.steady_state) {
    if (q.name == "x_m1_per_N") xm = q.value;
    if (q.name == "x_s1_per_N") xs = q.value;
  }
  EXPECT_NEAR(xs, 0.25 * xm, 1e-12);
}

TEST(CscNonlinearReport, AnAggressiveDesignHasAFiniteDelayMarginAndIsUnstableBeyondIt) {
  // Theorem 7.2 with r_m = 50, q = 6: k_s = 44 > 0, so the loop leans on the cross terms and
  // a delay the design ignores destabilizes it. The report gives the margin; beyond it the
  // true delayed loop is unstable and the trial says so.
  const std::vector<std::string> base = {"design.environment.k_e=50", "design.q=6",
                                         "nodes.slave.device.environment.k_e=50"};
  auto with_delay = [&](double T) {
    std::vector<std::string> o = base;
    o.push_back("links.master_to_slave.delay.T_s=" + std::to_string(T));
    o.push_back("links.slave_to_master.delay.T_s=" + std::to_string(T));
    return o;
  };
  const double T0 = 0.0005;
  auto t = runtime::load_trial(test::source_path("config/ch7_nodelay.yaml"), with_delay(T0), {true});
  double k_s = 0;
  for (const auto& q : t->report.gains)
    if (q.name == "k_s") k_s = q.value;
  EXPECT_NEAR(k_s, 44, 1e-9);
  EXPECT_EQ(t->report.delayed_verdict, "stable");
  ASSERT_TRUE(t->report.delay_margin_computed);
  ASSERT_FALSE(t->report.delay_margin_unbounded);
  const double f = t->report.delay_margin_factor;
  std::cout << "r_m = 50, q = 6, T = 0: delay margin x" << f << " of " << T0 << " s, i.e. " << f * T0 << " s\n";
  EXPECT_GT(f, 1.0);
  auto below = runtime::load_trial(test::source_path("config/ch7_nodelay.yaml"), with_delay(0.9 * f * T0));
  EXPECT_EQ(below->report.delayed_verdict, "stable");
  // Beyond the margin the true delayed loop is unstable: the trial is refused (exit 2 in every
  // tool), at the design section, unless the file asks for it (simulation studies).
  try {
    runtime::load_trial(test::source_path("config/ch7_nodelay.yaml"), with_delay(1.1 * f * T0));
    ADD_FAILURE() << "an unstable design was accepted";
  } catch (const config::ConfigError& e) {
    EXPECT_EQ(e.key(), "design");
    EXPECT_NE(e.problem().find("the true delayed loop is unstable (Taylor model: unstable)"), std::string::npos)
        << e.what();
  }
  auto o = with_delay(1.1 * f * T0);
  o.push_back("safety.allow_unstable_design=true");
  auto above = runtime::load_trial(test::source_path("config/ch7_nodelay.yaml"), o);
  EXPECT_EQ(above->report.delayed_verdict, "unstable");
  // Here the Taylor model sees the instability too (not the "truly unstable" case of a stable
  // Taylor model); a scan of this design family (T, p, q, r_m on a grid, designed and analysed
  // delays) found no Taylor-stable but truly unstable case.
  EXPECT_EQ(above->report.taylor_verdict, "unstable");
  EXPECT_FALSE(above->report.truly_unstable);
}

// --- the laws ---------------------------------------------------------------------------

TEST(CscNonlinearLaws, FeedbackLinearizationMakesTheCompositeDynamicsOfEq724) {
  // On the nominal pendulum, s_m' = k_m s_m + r_m s_s(t − T) + F_m exactly, at any state
  // (large angles included: the gravity cancellation is exact, not a small-angle one).
  const CscNonlinearParams P = sec73(0.2);
  const auto g = design::design_csc_nonlinear(P).gains;
  const auto m = control::make_csc_nonlinear_master_law(P, g);
  const auto s = control::make_csc_nonlinear_slave_law(P, g, control::EnvironmentCompensation::Nominal);
  std::mt19937 rng(3);
  std::uniform_real_distribution<double> U(-2.5, 2.5);
  for (int i = 0; i < 50; ++i) {
    const double x1 = U(rng), x2 = U(rng), sd = U(rng), F = U(rng);
    const double sm_dot = x2 * P.lambda_m + pendulum_acc(P.master, x1, x2, m.input(x1, x2, sd, F), 0);
    EXPECT_NEAR(sm_dot, g.k_m * (x2 + P.lambda_m * x1) + g.r_m * sd + F, 1e-10);
    const double F_e = P.k_e * x1 + P.b_e * x2;
    const double ss_dot = x2 * P.lambda_s + pendulum_acc(P.slave, x1, x2, s.input(x1, x2, sd, F, F_e), F_e);
    EXPECT_NEAR(ss_dot, g.k_s * (x2 + P.lambda_s * x1) + g.r_s * sd + g.G2 * F, 1e-10);
    // Measured compensation with a sensor reading the same force: identical command.
    auto sm = s;
    sm.compensation = control::EnvironmentCompensation::Measured;
    EXPECT_NEAR(sm.input(x1, x2, sd, F, F_e), s.input(x1, x2, sd, F, F_e), 1e-12);
  }
}

TEST(CscNonlinearLaws, SampledDataCorrectionReproducesTheDoubleIntegratorOverOnePeriod) {
  // One held period of the stiff nominal master (b/J = 758 1/s) under the command: with the
  // correction x2 gains h·v to O(h²·v) and O(h² x2²) terms; the literal Eq (7.7) only 70 %.
  const CscNonlinearParams P = sec73(0.0);
  const auto g = design::design_csc_nonlinear(P).gains;
  const auto m = control::make_csc_nonlinear_master_law(P, g);
  const double h = 1e-3;
  for (double x1 : {0.0, 0.4, 1.2}) {
    const double x2 = 0.3, ssd = 0.05, F = 0.2;
    const double v = m.virtual_input(x1, x2, ssd, F);
    auto step = [&](control::ZohCorrection z) {
      const double u = m.input(x1, x2, ssd, F, z);
      // fine RK4 of the pendulum with u held (written here)
      double th = x1, om = x2;
      const int n = 2000;
      const double dt = h / n;
      for (int k = 0; k < n; ++k) {
        auto f = [&](double a, double b) { return std::array<double, 2>{b, pendulum_acc(P.master, a, b, u, 0)}; };
        const auto k1 = f(th, om);
        const auto k2 = f(th + dt / 2 * k1[0], om + dt / 2 * k1[1]);
        const auto k3 = f(th + dt / 2 * k2[0], om + dt / 2 * k2[1]);
        const auto k4 = f(th + dt * k3[0], om + dt * k3[1]);
        th += dt / 6 * (k1[0] + 2 * k2[0] + 2 * k3[0] + k4[0]);
        om += dt / 6 * (k1[1] + 2 * k2[1] + 2 * k3[1] + k4[1]);
      }
      return om - x2;
    };
    const double ideal = h * v;
    const double with = step(m.zoh(h)), literal = step({});
    EXPECT_NEAR(with / ideal, 1.0, 0.01) << "x1 = " << x1;
    EXPECT_LT(std::abs(literal / ideal - 1.0), 0.5);
    EXPECT_GT(std::abs(literal / ideal - 1.0), 0.05) << "the literal law should visibly lose gain";
  }
  // κ, τ of the correction: known limits.
  const auto z = control::zoh_correction(758.0, 1e-3);
  EXPECT_NEAR(z.kappa, 0.758 / (1 - std::exp(-0.758)), 1e-12);
  EXPECT_GT(z.tau, 0.5e-3);
  EXPECT_LT(z.tau, 1e-3);
  const auto z0 = control::zoh_correction(758.0, 0.0);
  EXPECT_EQ(z0.kappa, 1.0);
  EXPECT_EQ(z0.tau, 0.0);
  const auto zs = control::zoh_correction(1e-3, 1e-3);  // series branch
  EXPECT_NEAR(zs.kappa, 1.0, 1e-6);
  EXPECT_NEAR(zs.tau, 0.5e-3, 1e-9);
}

// --- configuration ------------------------------------------------------------------------

TEST(CscNonlinearConfig, GainsOverrideAndErrors) {
  // design.gains replaces the solved gains; the report says how far they are from a design.
  {
    auto t = runtime::load_trial(test::source_path("config/ch7_nodelay.yaml"),
                                 {"design.gains.G2=1", "design.gains.k_m=-12.5", "design.gains.k_s=-10",
                                  "design.gains.r_s=8"});
    double km = 0;
    for (const auto& q : t->report.gains)
      if (q.name == "k_m") km = q.value;
    EXPECT_EQ(km, -12.5);
    bool warned = false;
    for (const auto& w : t->report.warnings) warned |= w.find("given gains") != std::string::npos;
    EXPECT_TRUE(warned);
  }
  const std::string base = yaml_of("config/ch7_nodelay.yaml");
  EXPECT_EQ(load_error(base), "");
  // A missing inertia, a bad compensation, a non-positive J, a linear plant 'nominal'.
  std::string e = load_error(std::regex_replace(base, std::regex("master: \\{J_kgm2: 0.0132, "), "master: {"));
  EXPECT_NE(e.find("J_kgm2"), std::string::npos) << e;
  e = load_error(base, {"design.environment.compensation=sensor"});
  EXPECT_NE(e.find("compensation"), std::string::npos) << e;
  e = load_error(base, {"design.slave.J_kgm2=0"});
  EXPECT_NE(e.find("design.slave.J_kgm2"), std::string::npos) << e;
  e = load_error(std::regex_replace(base, std::regex("device: \\{type: pendulum_sim, J_kgm2: 0.0132, b_Nms: 10, m_kg: 1, "
                                                     "l_m: 0.2, g_m_s2: 9.81\\}"),
                                    "device: {type: linear_joint_sim, plant: nominal}"));
  EXPECT_NE(e.find("nominal"), std::string::npos) << e;
  e = load_error(base, {"design.master.b=3"});
  EXPECT_NE(e.find("design.master.b"), std::string::npos) << e;  // Ch 6's key is not accepted
  // The fingerprint follows the compensation mode and the sampled-data switch.
  auto a = runtime::load_trial(test::source_path("config/ch7_nodelay.yaml"), {});
  auto b = runtime::load_trial(test::source_path("config/ch7_nodelay.yaml"), {"design.environment.compensation=measured"});
  auto c = runtime::load_trial(test::source_path("config/ch7_nodelay.yaml"), {"design.zoh_compensation=false"});
  EXPECT_NE(a->fingerprint, b->fingerprint);
  EXPECT_NE(a->fingerprint, c->fingerprint);
}
