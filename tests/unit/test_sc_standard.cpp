// Standard state convergence (sc_standard, Sec 2.3 / 3.1): the 3n + 1 design conditions with
// delay against the published Eq (3.24) controller gains, Eq (2.5) typed in from the thesis
// (with S and M as derived — the printed Eq 2.6 swaps them and does not reproduce Eq 3.24),
// an n = 3 design, the runtime trajectory against an independent method-of-steps solution of
// the delayed equations, the force reflection, and failures for perturbed gains and delays.
#include <gtest/gtest.h>
#include <yaml-cpp/yaml.h>

#include <Eigen/Dense>
#include <cmath>
#include <functional>
#include <vector>

#include "config/value.hpp"
#include "control/architectures/sc_standard.hpp"
#include "design/sc_standard.hpp"
#include "runtime/offline_sim.hpp"
#include "runtime/recording.hpp"
#include "runtime/trial.hpp"
#include "support/method_of_steps.hpp"
#include "support/reference.hpp"

using namespace csc;
using design::ScGains;
using design::ScStandardParams;

namespace {

bool close_printed(double computed, double printed) {
  const double d = std::abs(computed - printed);
  return d <= 1e-3 * std::abs(printed) || (std::abs(printed) < 1e-2 && d <= 1e-3);
}

Eigen::VectorXd vec(const YAML::Node& n) {
  Eigen::VectorXd v(static_cast<Eigen::Index>(n.size()));
  for (std::size_t i = 0; i < n.size(); ++i) v(static_cast<Eigen::Index>(i)) = n[i].as<double>();
  return v;
}

// The controller part of gains.yaml case eq3.24: design model A = [0 1; 0 0], B = [0; 1].
ScStandardParams eq324_params() {
  const YAML::Node c = test::reference_case("eq3.24");
  const YAML::Node p = c["params"];
  ScStandardParams P;
  P.master.a = Eigen::Vector2d(0, 0);
  P.master.b = 1.0;
  P.slave = P.master;
  P.k_e = p["k_e"].as<double>();
  P.b_e = p["b_e"].as<double>();
  P.k_f = p["k_f"].as<double>();
  P.T = p["T"].as<double>();
  P.p = vec(p["p"]);  // [p0, p1] (notes: s² + 15 s + 20)
  P.q = vec(p["q"]);
  EXPECT_TRUE(design::sc_force_feedback_row(P).isApprox(vec(p["R_m"])));
  return P;
}

ScGains eq324_printed(const ScStandardParams& P) {
  const YAML::Node g = test::reference_case("eq3.24")["gains"];
  ScGains G;
  G.G2 = g["G2"].as<double>();
  G.K_m = vec(g["K_m"]);
  G.K_s = vec(g["K_s"]);
  G.R_s = vec(g["R_s"]);
  G.R_m = design::sc_force_feedback_row(P);
  return G;
}

// Eq (2.5) typed in from the thesis, with S on the slave rows and M on the master rows as our
// derivation gives (`swap = false`), or as Eq (2.6) prints them (`swap = true`). The slave's
// A_s here includes the environment, −B_s K_e (K_s holds it, Sec 3.1).
struct Eq25 {
  Eigen::MatrixXd A11, A12, A21, A22;
  Eigen::VectorXd B1, B2;
};
Eq25 eq25(const ScStandardParams& P, const ScGains& g, bool printed_eq26) {
  const int n = P.master.order();
  const Eigen::MatrixXd I = Eigen::MatrixXd::Identity(n, n);
  const Eigen::MatrixXd As = P.slave.A() - P.slave.B() * design::sc_environment_row(P).transpose(), Am = P.master.A();
  const Eigen::VectorXd Bs = P.slave.B(), Bm = P.master.B();
  const Eigen::MatrixXd BsRs = Bs * g.R_s.transpose(), BmRm = Bm * g.R_m.transpose();
  const Eigen::MatrixXd BsKs = Bs * g.K_s.transpose(), BmKm = Bm * g.K_m.transpose();
  const double T = P.T;
  Eigen::MatrixXd S = (I - T * T * BsRs * BmRm).inverse();  // derived
  Eigen::MatrixXd M = (I - T * T * BmRm * BsRs).inverse();
  if (printed_eq26) std::swap(S, M);  // Eq (2.6) as printed
  Eq25 e;
  e.A11 = S * (As + BsKs - T * BsRs * BmRm);
  e.A12 = S * (BsRs - T * BsRs * (Am + BmKm));
  e.A21 = M * (BmRm - T * BmRm * (As + BsKs));
  e.A22 = M * (Am + BmKm - T * BmRm * BsRs);
  e.B1 = S * (Bs * g.G2 - T * BsRs * Bm);
  e.B2 = M * (Bm - T * BmRm * Bs * g.G2);
  return e;
}

// Eq (2.3) residuals from the Eq (2.5) blocks: B1 − B2, A11 − A21 + A12 − A22, and the
// characteristic polynomials of A11 + A12 and A22 − A12 against p and q.
double eq23_residual(const ScStandardParams& P, const Eq25& e) {
  double r = (e.B1 - e.B2).cwiseAbs().maxCoeff();
  r = std::max(r, (e.A11 - e.A21 + e.A12 - e.A22).cwiseAbs().maxCoeff());
  const Eigen::VectorXd cp = design::sc_char_poly(e.A11 + e.A12), cq = design::sc_char_poly(e.A22 - e.A12);
  for (Eigen::Index i = 0; i < P.p.size(); ++i) {
    r = std::max(r, std::abs(cp(i) - P.p(i)) / std::max(1.0, std::abs(P.p(i))));
    r = std::max(r, std::abs(cq(i) - P.q(i)) / std::max(1.0, std::abs(P.q(i))));
  }
  return r;
}

// ---- independent method-of-steps solution of the delayed loop -----------------------------


/// x = [x_m1, x_m2, x_s1, x_s2] of the Sec 3.1 laws on second-order plants, constant F from 0.
std::vector<Eigen::VectorXd> reference_trajectory(const ScStandardParams& P, const ScGains& g, double T, double F,
                                                  double h, double t_end) {
  const Eigen::MatrixXd Am = P.master.A(), As = P.slave.A();
  const Eigen::VectorXd Bm = P.master.B(), Bs = P.slave.B(), Ke = design::sc_environment_row(P);
  auto f = [&](double t, const Eigen::VectorXd& x, const Eigen::VectorXd& xd) {
    const Eigen::Vector2d xm = x.head<2>(), xs = x.tail<2>(), xm_d = xd.head<2>(), xs_d = xd.tail<2>();
    const double F_d = t - T >= 0 ? F : 0.0;
    const double um = g.K_m.dot(xm) + g.R_m.dot(xs_d) + F;
    const double us = g.K_s.dot(xs) + g.R_s.dot(xm_d) + g.G2 * F_d;
    Eigen::VectorXd dx(4);
    dx.head<2>() = Am * xm + Bm * um;
    dx.tail<2>() = As * xs + Bs * (us - Ke.dot(xs));
    return dx;
  };
  return test::method_of_steps(f, Eigen::VectorXd::Zero(4), T, h, t_end);
}

struct SimRun {
  runtime::Recording master, slave, op;
  std::unique_ptr<runtime::Trial> trial;
};

SimRun simulate(const std::string& config, const std::vector<std::string>& overrides, const test::TempDir& dir) {
  SimRun r;
  r.trial = runtime::load_trial(test::source_path(config), overrides);
  const auto res = runtime::simulate(*r.trial, {dir.path(), -1, 0});
  EXPECT_TRUE(res.faults.empty());
  r.master = runtime::read_recording(dir / "master.csv");
  r.slave = runtime::read_recording(dir / "slave.csv");
  r.op = runtime::read_recording(dir / "operator.csv");
  return r;
}

/// Mismatches between the recordings and a reference trajectory at fixed times (0.5 % of the
/// peak of each signal).
int compare(const SimRun& r, const std::vector<Eigen::VectorXd>& ref, double h, bool report) {
  double peak_m = 0, peak_s = 0;
  for (const auto& x : ref) {
    peak_m = std::max(peak_m, std::abs(x(0)));
    peak_s = std::max(peak_s, std::abs(x(2)));
  }
  int bad = 0;
  for (double t : {0.3, 0.5, 0.8, 1.0, 1.5, 2.0, 3.0, 5.0, 8.0, 9.9}) {
    const auto& x = ref[static_cast<std::size_t>(std::llround(t / h))];
    const double xm = r.master.at("x_m1", t), xs = r.slave.at("x_s1", t);
    if (std::abs(xm - x(0)) > 5e-3 * peak_m || std::abs(xs - x(2)) > 5e-3 * peak_s) {
      ++bad;
      if (report) ADD_FAILURE() << "t=" << t << ": x_m1 " << xm << " vs " << x(0) << ", x_s1 " << xs << " vs " << x(2);
    }
  }
  return bad;
}

}  // namespace

TEST(ScStandardDesign, ReproducesTheEq324ControllerGains) {
  const ScStandardParams P = eq324_params();
  const design::ScStandardDesign D = design::design_sc_standard(P);
  const ScGains want = eq324_printed(P);
  ASSERT_EQ(D.regular.size(), 1u) << D.search;  // gains.yaml: unique: true
  const Eigen::VectorXd got = design::sc_pack(D.gains), w = design::sc_pack(want);
  for (Eigen::Index i = 0; i < got.size(); ++i) EXPECT_TRUE(close_printed(got(i), w(i))) << i << ": " << got(i) << " vs " << w(i);
  EXPECT_LT(design::sc_conditions(P, D.gains).cwiseAbs().maxCoeff(), 1e-9);
  EXPECT_LT(D.regular_abscissa[0], 0.0);  // the delayed nominal loop is stable
}

TEST(ScStandardDesign, TheTextsP0Of2GivesTheNotesG2) {
  ScStandardParams P = eq324_params();
  P.p(0) = 2.0;  // the text's p0 = 2 (gains.yaml notes: gives G2 = 1.5733)
  EXPECT_TRUE(close_printed(design::design_sc_standard(P).gains.G2, 1.5733));
}

TEST(ScStandardDesign, EngineMatchesEq25TypedInAndThePrintedEq26DoesNot) {
  const ScStandardParams P = eq324_params();
  const ScGains printed = eq324_printed(P);
  // Derived S, M: the printed gains satisfy Eq (2.3) to their 4-5 printed digits.
  EXPECT_LT(eq23_residual(P, eq25(P, printed, false)), 5e-3);
  // Eq (2.6) as printed: far from satisfied.
  EXPECT_GT(eq23_residual(P, eq25(P, printed, true)), 5e-2);
  // The numeric engine (Taylor model of the loop built from the law structure) gives the same
  // blocks as Eq (2.5) for arbitrary gains.
  ScGains g = printed;
  g.G2 = 0.7;
  g.K_m << -3.0, 1.5;
  g.K_s << 2.0, -4.0;
  g.R_s << 5.0, 0.9;
  const Eq25 e = eq25(P, g, false);
  const design::ScErrorSystem es = design::sc_error_system(P, g);
  EXPECT_LT((es.A11 - (e.A11 + e.A12)).norm(), 1e-10);
  EXPECT_LT((es.A12 + e.A12).norm(), 1e-10);
  EXPECT_LT((es.A21 - (e.A11 - e.A21 + e.A12 - e.A22)).norm(), 1e-10);
  EXPECT_LT((es.A22 - (e.A22 - e.A12)).norm(), 1e-10);
  EXPECT_LT((es.B2 - (e.B1 - e.B2)).norm(), 1e-10);
}

TEST(ScStandardDesign, DelayFreeClosedFormPlacesThePoles) {
  ScStandardParams P = eq324_params();
  P.T = 0;
  const ScGains g = design::design_sc_standard(P).gains;
  EXPECT_LT(design::sc_conditions(P, g).cwiseAbs().maxCoeff(), 1e-12);
  EXPECT_NEAR(g.G2, 1.0, 1e-12);  // b_m / b_s
  const design::ScLoop L = design::sc_loop(P, g, 0, 0);
  Eigen::MatrixXd A = L.system.A0;
  for (const auto& d : L.system.delayed) A += d.A;
  // char(A) = p · q.
  const Eigen::VectorXd c = design::sc_char_poly(A);
  const Eigen::VectorXd pq = (Eigen::VectorXd(5) << 20 * 64, 20 * 16 + 15 * 64, 20 + 15 * 16 + 64, 15 + 16, 1).finished();
  for (int i = 0; i < 4; ++i) EXPECT_NEAR(c(i), pq(i), 1e-9 * pq(i));
}

TEST(ScStandardDesign, ThirdOrderPlantsWithDelay) {
  // n = 3: 3n + 1 = 10 unknowns. x''' = a x + b u with distinct master and slave models.
  ScStandardParams P;
  P.master.a = Eigen::Vector3d(-2.0, -5.0, -3.0);
  P.master.b = 2.0;
  P.slave.a = Eigen::Vector3d(-1.0, -4.0, -2.5);
  P.slave.b = 1.5;
  P.k_e = 5.0;
  P.b_e = 0.2;
  P.k_f = 0.5;
  P.T = 0.05;
  P.p = Eigen::Vector3d(6.0, 11.0, 6.0);     // (s+1)(s+2)(s+3)
  P.q = Eigen::Vector3d(60.0, 47.0, 12.0);   // (s+3)(s+4)(s+5)
  const design::ScStandardDesign D = design::design_sc_standard(P);
  ASSERT_FALSE(D.regular.empty()) << D.search;
  for (const auto& g : D.regular) {
    EXPECT_LT(design::sc_conditions(P, g).cwiseAbs().maxCoeff(), 1e-9);
    // The Taylor model's poles are those of p and q: −1, −2, −3, −3, −4, −5.
    const Eigen::VectorXcd ev = design::taylor_eigenvalues(design::sc_loop(P, g, P.T, P.T).system);
    std::vector<double> re;
    for (Eigen::Index i = 0; i < ev.size(); ++i) {
      EXPECT_NEAR(ev(i).imag(), 0.0, 1e-5);
      re.push_back(ev(i).real());
    }
    std::sort(re.begin(), re.end());
    const double want[] = {-5, -4, -3, -3, -2, -1};
    for (int i = 0; i < 6; ++i) EXPECT_NEAR(re[static_cast<std::size_t>(i)], want[i], 1e-4);
  }
}

TEST(ScStandardDesign, RejectsBadParametersClearly) {
  ScStandardParams P = eq324_params();
  P.p(1) = -1.0;  // s² − s + 20: not Hurwitz
  EXPECT_THROW(design::design_sc_standard(P), design::DesignError);
  P = eq324_params();
  P.slave.a = Eigen::Vector3d(0, 0, 0);
  EXPECT_THROW(design::design_sc_standard(P), design::DesignError);
  P = eq324_params();
  P.master.b = 0.0;
  EXPECT_THROW(design::design_sc_standard(P), design::DesignError);
}

TEST(ScStandardTrial, ConfigErrorsNameTheKey) {
  const std::string f = test::source_path("config/ch3_sc_standard.yaml");
  auto expect_key = [&](const std::vector<std::string>& ov, const std::string& key) {
    try {
      runtime::load_trial(f, ov);
      ADD_FAILURE() << "no error for " << ov[0];
    } catch (const config::ConfigError& e) {
      EXPECT_EQ(e.key(), key) << e.what();
    }
  };
  expect_key({"design.slave_poly=[2, 15, 20]"}, "design.slave_poly");             // not monic
  expect_key({"design.error_poly=[1, 16]"}, "design.error_poly");                 // wrong degree
  expect_key({"design.slave_poles=[-1, -2]"}, "design.slave_poles");              // both given
  expect_key({"design.slave.a=[0, 0, 0]"}, "design.slave");                       // orders differ
  expect_key({"design.master.b=0"}, "design.master.b");
}

TEST(ScStandardTrial, PolesAndPolynomialKeysAgree) {
  auto a = runtime::load_trial(test::source_path("config/ch3_sc_standard.yaml"), {});
  auto b = runtime::load_trial(test::source_path("config/ch3_sc_standard.yaml"),
                               {"design.error_poly=null", "design.error_poles=[-8, -8]"});
  // (s + 8)² = s² + 16 s + 64: same design, same fingerprint.
  EXPECT_EQ(a->fingerprint, b->fingerprint);
}

TEST(ScStandardSim, TrajectoryMatchesAnIndependentMethodOfStepsSolution) {
  test::TempDir dir("scstd");
  const SimRun r = simulate("config/ch3_sc_standard.yaml", {}, dir);
  const auto& arch = dynamic_cast<const control::ScStandardArchitecture&>(*r.trial->arch);
  const double h = 1e-3;
  const auto ref = reference_trajectory(arch.params(), arch.design().gains, 0.2, 0.5, h, 10.0);
  EXPECT_EQ(compare(r, ref, h, true), 0);
  // The same comparison fails for a wrong delay or a perturbed gain.
  EXPECT_GT(compare(r, reference_trajectory(arch.params(), arch.design().gains, 0.25, 0.5, h, 10.0), h, false), 2);
  ScGains g = arch.design().gains;
  g.K_s(0) *= 1.05;
  EXPECT_GT(compare(r, reference_trajectory(arch.params(), g, 0.2, 0.5, h, 10.0), h, false), 2);
  // The delayed state streams really arrive 0.2 s late.
  EXPECT_NEAR(r.slave.final_mean("master_state_delay_ms", 1.0), 200.0, 1e-6);
  EXPECT_NEAR(r.master.final_mean("slave_state_delay_ms", 1.0), 200.0, 1e-6);
}

TEST(ScStandardSim, SlaveConvergesToMasterAndTheEnvironmentForceIsReflected) {
  test::TempDir dir("scstdss");
  const SimRun r = simulate("config/ch3_sc_standard.yaml", {}, dir);
  const double xm = r.master.final_mean("x_m1", 1.0), xs = r.slave.final_mean("x_s1", 1.0);
  EXPECT_GT(xm, 1e-3);
  EXPECT_NEAR(xs, xm, 1e-4 * xm);  // state convergence at rest
  // F_r = R_m x_s(t − T) = k_f (k_e x_s1 + b_e x_s2) = k_f F_e at rest (Sec 3.1).
  const double F_r = r.master.final_mean("F_r", 1.0), F_e = r.slave.final_mean("F_e", 1.0);
  EXPECT_NEAR(F_r, 1.0 * F_e, 1e-4 * F_e);
  // … and F_r / F_m is the report's prediction; the operator device renders −F_r.
  double predicted = 0;
  for (const auto& q : r.trial->report.steady_state)
    if (q.name == "F_r_per_N") predicted = q.value;
  EXPECT_NEAR(F_r / r.master.final_mean("F_m", 1.0), predicted, 1e-3 * predicted);
  EXPECT_LT(r.op.final_mean("F_render", 1.0), 0.0);
}

TEST(ScStandardReport, TaylorPolesAreTheDesignedOnesAndTheTrueLoopIsChecked) {
  auto t = runtime::load_trial(test::source_path("config/ch3_sc_standard.yaml"), {}, {true});
  const auto& r = t->report;
  // Built by probing the runtime laws: Taylor poles = roots of p (−1.4792, −13.5208) and q (−8, −8).
  std::vector<double> re;
  for (const auto& z : r.taylor_poles) re.push_back(z.real());
  std::sort(re.begin(), re.end());
  const double want[] = {-13.520797, -8, -8, -1.479202};
  ASSERT_EQ(re.size(), 4u);
  for (int i = 0; i < 4; ++i) EXPECT_NEAR(re[static_cast<std::size_t>(i)], want[i], 1e-4);
  EXPECT_EQ(r.delayed_verdict, "stable");
  EXPECT_LT(r.spectral_abscissa, -1.0);
  EXPECT_TRUE(r.delay_margin_computed);
  // A design for the wrong delay is reported against the injected delays.
  auto u = runtime::load_trial(test::source_path("config/ch3_sc_standard.yaml"),
                               {"links.master_to_slave.delay.T_s=1.5", "links.slave_to_master.delay.T_s=1.5",
                                "safety.allow_unstable_design=true"});
  EXPECT_NE(u->report.spectral_abscissa, r.spectral_abscissa);
  EXPECT_FALSE(u->report.warnings.empty());
}

TEST(ScStandardTrial, ExplicitGainsOverrideTheDesign) {
  auto t = runtime::load_trial(test::source_path("config/ch3_sc_standard.yaml"),
                               {"design.gains={G2: 1, K_m: [-30, -10], K_s: [-20, -8], R_s: [10, 1]}"});
  const auto& arch = dynamic_cast<const control::ScStandardArchitecture&>(*t->arch);
  EXPECT_DOUBLE_EQ(arch.design().gains.K_m(0), -30.0);
  EXPECT_DOUBLE_EQ(arch.design().gains.R_m(0), 20.0);  // default k_f k_e
  bool warned = false;
  for (const auto& w : t->report.warnings) warned = warned || w.find("given gains") != std::string::npos;
  EXPECT_TRUE(warned);
}
