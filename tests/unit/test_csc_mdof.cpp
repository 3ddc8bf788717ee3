// The multi-DOF CSC architecture of thesis Ch 8 ("csc_mdof"): Theorem 8.1's gains against the
// published sec8.2 case and Eq 8.19 written here; Theorem 8.3's LMI (Eq 8.24) with its
// certificate checked here with Eigen, the printed L1/L2 checked against the corrected Eq 8.23,
// and an infeasible case that the true delayed loop confirms (finite delay margin); the loop the
// runtime laws make on the arms (Coriolis/gravity cancelled) against the linear loop written
// here; and csc-sim trajectories against an independent method-of-steps RK4 integration of
// the linear delayed composite equations, failing for a wrong delay, a wrong gain or an arm
// the laws do not cancel.
#include <gtest/gtest.h>

#include <cmath>
#include <cstdio>
#include <sstream>

#include <Eigen/Dense>

#include "control/architectures/csc_mdof.hpp"
#include "design/csc_mdof.hpp"
#include "design/delay_system.hpp"
#include "device/registry.hpp"
#include "device/sims/constant_force_nd.hpp"
#include "runtime/offline_sim.hpp"
#include "runtime/recording.hpp"
#include "runtime/trial.hpp"
#include "support/reference.hpp"

using namespace csc;

namespace {

constexpr const char* kScenario = "config/ch8_two_link.yaml";

bool rel_close(double got, double want) { return std::abs(got - want) <= 1e-3 * std::abs(want) + 1e-3 * (want == 0); }

// "0.2 I" → 0.2 (the reference writes diagonal matrices as multiples of I).
double multiple_of_identity(const YAML::Node& n) {
  std::istringstream in(n.as<std::string>());
  double v = 0;
  std::string I;
  in >> v >> I;
  if (I.empty()) I = "I";
  if (I != "I") throw std::runtime_error("not a multiple of I: " + n.as<std::string>());
  if (n.as<std::string>() == "I") return 1.0;
  return v;
}

design::CscMdofParams params(double B_m, double B_s, double R_m, double p, double q, double T = 0.5) {
  design::CscMdofParams P;
  P.B_m = Eigen::VectorXd::Constant(2, B_m);
  P.B_s = Eigen::VectorXd::Constant(2, B_s);
  P.k_e = Eigen::VectorXd::Constant(2, 10.0);
  P.k_f = Eigen::VectorXd::Constant(2, R_m / 10.0);
  P.lambda_m = Eigen::VectorXd::Ones(2);
  P.lambda_s = Eigen::VectorXd::Ones(2);
  P.p = Eigen::VectorXd::Constant(2, p);
  P.q = Eigen::VectorXd::Constant(2, q);
  P.T = T;
  return P;
}

// Eq (8.19), written here: K_m = −P − B_m R_m, K_s = −Q + B_m R_m, R_s = B_s⁻¹(−P + Q − B_m R_m), G2 = B_s⁻¹ B_m.
struct Eq819 {
  double K_m, K_s, R_s, G2;
};
Eq819 eq8_19(double B_m, double B_s, double R_m, double p, double q) {
  return {-p - B_m * R_m, -q + B_m * R_m, (-p + q - B_m * R_m) / B_s, B_m / B_s};
}

// Eq 8.23 with the corrected A, per joint scalars expanded to Z = (S_m1, S_m2, S_e1, S_e2).
void eq8_23(const Eq819& g, double B_m, double B_s, double R_m, Eigen::MatrixXd& A, Eigen::MatrixXd& Ad) {
  const Eigen::Matrix2d I = Eigen::Matrix2d::Identity();
  A = Eigen::MatrixXd::Zero(4, 4);
  Ad = Eigen::MatrixXd::Zero(4, 4);
  A.block(0, 0, 2, 2) = g.K_m * I;
  A.block(2, 0, 2, 2) = (g.K_m - g.K_s) * I;  // the print has 0 here (misprint)
  A.block(2, 2, 2, 2) = g.K_s * I;
  Ad.block(0, 0, 2, 2) = B_m * R_m * I;
  Ad.block(0, 2, 2, 2) = -B_m * R_m * I;
  Ad.block(2, 0, 2, 2) = (B_m * R_m - B_s * g.R_s) * I;
  Ad.block(2, 2, 2, 2) = -B_m * R_m * I;
}

Eigen::MatrixXd eq8_24(const Eigen::MatrixXd& A, const Eigen::MatrixXd& Ad, const Eigen::MatrixXd& L1,
                       const Eigen::MatrixXd& L2) {
  Eigen::MatrixXd M(8, 8);
  M << A.transpose() * L1 + L1 * A + L2, L1 * Ad, Ad.transpose() * L1, -L2;
  return M;
}

double max_eig(const Eigen::MatrixXd& M) {
  return Eigen::SelfAdjointEigenSolver<Eigen::MatrixXd>(0.5 * (M + M.transpose())).eigenvalues().maxCoeff();
}
double min_eig(const Eigen::MatrixXd& M) {
  return Eigen::SelfAdjointEigenSolver<Eigen::MatrixXd>(0.5 * (M + M.transpose())).eigenvalues().minCoeff();
}

// registry.cpp wires constant_force_nd (device/sims); register it here too if it is not (yet).
void ensure_devices() {
  auto& r = device::DeviceRegistry::global();
  if (!r.has("constant_force_nd")) device::register_constant_force_nd(r);
}

// ---- independent reference: the linear delayed composite loop, method of steps + RK4 ----
//   S_m' = K_m S_m + B_m R_m S_s(t − T_sm) + B_m F,   S_s' = K_s S_s + B_s R_s S_m(t − T_ms) + B_s G2 F(t − T_ms)
//   q_m' = S_m − λ_m q_m,   q_s' = S_s − λ_s q_s      (zero history, F applied from t = 0)
struct JointRef {
  std::vector<double> t, q_m, q_s, S_m, S_s;
  double at(const std::vector<double>& v, double ts) const {
    const double h = t[1] - t[0];
    const auto k = static_cast<std::size_t>(std::floor(ts / h));
    if (k + 1 >= t.size()) return v.back();
    const double a = (ts - t[k]) / h;
    return (1 - a) * v[k] + a * v[k + 1];
  }
};

JointRef integrate_joint(const Eq819& g, double B_m, double B_s, double R_m, double lam_m, double lam_s, double F,
                         double T_ms, double T_sm, double t_end) {
  const double h = 1e-4;
  const auto n = static_cast<std::size_t>(std::llround(t_end / h));
  JointRef r;
  r.t.resize(n + 1);
  r.q_m.assign(n + 1, 0);
  r.q_s.assign(n + 1, 0);
  r.S_m.assign(n + 1, 0);
  r.S_s.assign(n + 1, 0);
  auto past = [&](const std::vector<double>& v, double ts) {  // zero history before t = 0
    if (ts <= 0) return 0.0;
    const double x = ts / h;
    const auto k = static_cast<std::size_t>(std::floor(x));
    const double a = x - static_cast<double>(k);
    return (1 - a) * v[k] + a * v[std::min(k + 1, n)];
  };
  auto f = [&](double t, const Eigen::Vector4d& y) {
    const double F_s = t - T_ms >= -1e-12 ? F : 0.0;
    Eigen::Vector4d d;
    d(0) = g.K_m * y(0) + B_m * R_m * past(r.S_s, t - T_sm) + B_m * F;
    d(1) = g.K_s * y(1) + B_s * g.R_s * past(r.S_m, t - T_ms) + B_s * g.G2 * F_s;
    d(2) = y(0) - lam_m * y(2);
    d(3) = y(1) - lam_s * y(3);
    return d;
  };
  Eigen::Vector4d y = Eigen::Vector4d::Zero();
  for (std::size_t k = 0; k < n; ++k) {
    const double t = static_cast<double>(k) * h;
    r.t[k] = t;
    const Eigen::Vector4d k1 = f(t, y), k2 = f(t + h / 2, y + h / 2 * k1), k3 = f(t + h / 2, y + h / 2 * k2),
                          k4 = f(t + h, y + h * k3);
    y += h / 6 * (k1 + 2 * k2 + 2 * k3 + k4);
    r.S_m[k + 1] = y(0);
    r.S_s[k + 1] = y(1);
    r.q_m[k + 1] = y(2);
    r.q_s[k + 1] = y(3);
  }
  r.t[n] = static_cast<double>(n) * h;
  return r;
}

struct SimRun {
  runtime::Recording master, slave, op;
  std::vector<std::string> faults;
  control::DesignReport report;
};

SimRun simulate(const std::vector<std::string>& overrides, const std::string& tag) {
  ensure_devices();
  test::TempDir dir(tag);
  auto trial = runtime::load_trial(test::source_path(kScenario), overrides);
  SimRun r;
  r.report = trial->report;
  const auto res = runtime::simulate(*trial, {dir.path(), -1, 0});
  r.faults = res.faults;
  r.master = runtime::read_recording(dir / "master.csv");
  r.slave = runtime::read_recording(dir / "slave.csv");
  r.op = runtime::read_recording(dir / "operator.csv");
  return r;
}

// Largest |simulated − reference| of q_m and q_s of joint j over [0, t_end] s, every 10 ms.
double max_deviation(const SimRun& run, const JointRef& ref, int j, double t_end = 20.0) {
  const std::string J = "_j" + std::to_string(j + 1);
  double e = 0;
  const int n = static_cast<int>(std::lround(t_end / 0.01));
  for (int k = 0; k <= n; ++k) {
    const double t = 0.01 * k;
    e = std::max(e, std::abs(run.master.at("x_m1" + J, t) - ref.at(ref.q_m, t)));
    e = std::max(e, std::abs(run.slave.at("x_s1" + J, t) - ref.at(ref.q_s, t)));
  }
  return e;
}

// The sec8.2 reference loop (B_m = 0.2, B_s = 1, R_m = 1, p = 2, q = 6, T = 0.5, F = 1 N·m).
JointRef sec82_reference(double T_ms = 0.5, double T_sm = 0.5) {
  return integrate_joint(eq8_19(0.2, 1, 1, 2, 6), 0.2, 1, 1, 1, 1, 1.0, T_ms, T_sm, 20.0);
}

// Simulated trajectories follow the linear reference within this (rad), 0.3 % of the final
// 0.1 rad: the runtime holds each command over its 1 ms period (zero-order hold), so the
// cancellation of gravity, Coriolis and contact torques is exact only at the samples
// (measured: 3.6e-5 rad on joint 1, 1.6e-4 on the lighter joint 2; first order in the period,
// see HalvingThePeriodHalvesTheDeviation).
constexpr double kTrajectoryTol = 3e-4;

}  // namespace

// ---------------------------------------------------------------------------------------
// Theorem 8.1

TEST(CscMdofDesign, ReproducesTheSec82GainsOfTheReference) {
  const YAML::Node c = test::reference_case("sec8.2");
  ASSERT_EQ(c["architecture"].as<std::string>(), "csc_mdof");
  const double B_m = multiple_of_identity(c["params"]["B_m"]), B_s = multiple_of_identity(c["params"]["B_s"]),
               R_m = multiple_of_identity(c["params"]["R_m"]), p = multiple_of_identity(c["params"]["P"]),
               q = multiple_of_identity(c["params"]["Q"]);
  const design::CscMdofDesign d = design::design_csc_mdof(params(B_m, B_s, R_m, p, q));
  for (int j = 0; j < 2; ++j) {
    EXPECT_TRUE(rel_close(d.gains.K_m(j), multiple_of_identity(c["gains"]["K_m"]))) << d.gains.K_m(j);
    EXPECT_TRUE(rel_close(d.gains.K_s(j), multiple_of_identity(c["gains"]["K_s"]))) << d.gains.K_s(j);
    EXPECT_TRUE(rel_close(d.gains.R_s(j), multiple_of_identity(c["gains"]["R_s"]))) << d.gains.R_s(j);
    EXPECT_TRUE(rel_close(d.gains.G2(j), multiple_of_identity(c["gains"]["G2"]))) << d.gains.G2(j);
    EXPECT_TRUE(rel_close(d.gains.R_m(j), R_m));
  }
  // A perturbed design parameter does not reproduce them.
  const design::CscMdofDesign w = design::design_csc_mdof(params(B_m, B_s, R_m, p * 1.01, q));
  EXPECT_FALSE(rel_close(w.gains.K_m(0), multiple_of_identity(c["gains"]["K_m"])));
}

TEST(CscMdofDesign, SolvesEq819PerJointForArbitraryParameters) {
  design::CscMdofParams P = params(0.2, 1, 1, 2, 6);
  P.B_m << 0.35, -0.8;
  P.B_s << 1.7, 0.45;
  P.k_e << 12, 3;
  P.k_f << 0.3, 2;
  P.p << 1.5, 4;
  P.q << 7, 2.5;
  const design::CscMdofDesign d = design::design_csc_mdof(P);
  for (int j = 0; j < 2; ++j) {
    const Eq819 e = eq8_19(P.B_m(j), P.B_s(j), P.k_e(j) * P.k_f(j), P.p(j), P.q(j));
    EXPECT_NEAR(d.gains.K_m(j), e.K_m, 1e-12 * (1 + std::abs(e.K_m)));
    EXPECT_NEAR(d.gains.K_s(j), e.K_s, 1e-12 * (1 + std::abs(e.K_s)));
    EXPECT_NEAR(d.gains.R_s(j), e.R_s, 1e-12 * (1 + std::abs(e.R_s)));
    EXPECT_NEAR(d.gains.G2(j), e.G2, 1e-12 * (1 + std::abs(e.G2)));
  }
  EXPECT_LT(design::csc_mdof_residuals(P, d.gains).cwiseAbs().maxCoeff(), 1e-12);
  // A wrong gain leaves a residual (the conditions can fail).
  design::CscMdofGains bad = d.gains;
  bad.R_s(1) *= 1.05;
  EXPECT_GT(design::csc_mdof_residuals(P, bad).cwiseAbs().maxCoeff(), 1e-3);
}

TEST(CscMdofDesign, RejectsInvalidParameters) {
  design::CscMdofParams P = params(0.2, 1, 1, 2, 6);
  P.B_s(1) = 0;
  EXPECT_THROW(design::design_csc_mdof(P), design::DesignError);
  P = params(0.2, 1, 1, 2, 6);
  P.q(0) = -1;
  EXPECT_THROW(design::design_csc_mdof(P), design::DesignError);
  P = params(0.2, 1, 1, 2, 6);
  P.p.resize(3);
  P.p << 1, 2, 3;
  EXPECT_THROW(design::design_csc_mdof(P), design::DesignError);
}

// ---------------------------------------------------------------------------------------
// Theorem 8.3

TEST(CscMdofLmi, Sec82IsFeasibleAndTheCertificateChecksOutIndependently) {
  const design::CscMdofDesign d = design::design_csc_mdof(params(0.2, 1, 1, 2, 6));
  ASSERT_TRUE(d.lmi.feasible) << d.lmi.reason << " / " << d.lmi.solver_status;
  ASSERT_EQ(d.lmi.X.size(), 2u);
  Eigen::MatrixXd A, Ad;
  eq8_23(eq8_19(0.2, 1, 1, 2, 6), 0.2, 1, 1, A, Ad);
  // The design's composite system is the corrected Eq 8.23 …
  EXPECT_LT((d.system.A - A).cwiseAbs().maxCoeff(), 1e-12);
  EXPECT_LT((d.system.A_d() - Ad).cwiseAbs().maxCoeff(), 1e-12);
  // … and the certificate satisfies Eq 8.24 by eigenvalues computed here.
  const Eigen::MatrixXd &L1 = d.lmi.X[0], &L2 = d.lmi.X[1];
  EXPECT_GT(min_eig(L1), 0.0);
  EXPECT_GT(min_eig(L2), 0.0);
  EXPECT_LT(max_eig(eq8_24(A, Ad, L1, L2)), 0.0);
  EXPECT_GT(d.lmi.margin, 1e-4);
}

TEST(CscMdofLmi, ThePrintedL1L2SatisfyEq824WithTheCorrectedA) {
  Eigen::MatrixXd L1(4, 4), L2(4, 4);  // Eq (8.25), (8.26)
  L1 << 10.8258, 0, 0.1672, 0, 0, 10.8258, 0, 0.1672, 0.1672, 0, 3.1263, 0, 0, 0.1672, 0, 3.1263;
  L2 << 23.2592, 0, 0.4458, 0, 0, 23.2592, 0, 0.4458, 0.4458, 0, 19.4699, 0, 0, 0.4458, 0, 19.4699;
  Eigen::MatrixXd A, Ad;
  eq8_23(eq8_19(0.2, 1, 1, 2, 6), 0.2, 1, 1, A, Ad);
  EXPECT_GT(min_eig(L1), 0.0);
  EXPECT_GT(min_eig(L2), 0.0);
  EXPECT_LT(max_eig(eq8_24(A, Ad, L1, L2)), -1.0);
  // The printed A = diag(K_m, K_s) differs from what the laws give (the (2,1) block K_m − K_s).
  const design::CscMdofDesign d = design::design_csc_mdof(params(0.2, 1, 1, 2, 6));
  Eigen::MatrixXd printed = Eigen::MatrixXd::Zero(4, 4);
  printed.diagonal() << -2.2, -2.2, -5.8, -5.8;
  EXPECT_NEAR((d.system.A - printed).cwiseAbs().maxCoeff(), 3.6, 1e-12);
}

TEST(CscMdofLmi, InfeasibleCaseIsConfirmedByAFiniteDelayMargin) {
  // R_m = 10, q = 1: K_s = −q + B_m R_m = +1, the slave composite alone is unstable. Stable
  // without delay (poles −p, −q), but no delay-independent certificate can exist.
  const design::CscMdofParams P = params(0.2, 1, 10, 2, 1);
  const design::CscMdofDesign d = design::design_csc_mdof(P);
  EXPECT_NEAR(d.gains.K_s(0), 1.0, 1e-12);
  EXPECT_FALSE(d.lmi.feasible) << d.lmi.reason;
  EXPECT_LT(d.lmi.margin, -1e-4);
  // Independent: the composite delayed loop built here loses stability at a finite delay.
  Eigen::MatrixXd A, Ad;
  eq8_23(eq8_19(0.2, 1, 10, 2, 1), 0.2, 1, 10, A, Ad);
  design::DelaySystem sys{A, {{0.5, Ad}}};
  const design::DelayMargin m = design::delay_margin(sys);
  EXPECT_FALSE(m.unbounded);
  EXPECT_LT(m.factor * 0.5, 10.0);
  // The feasible sec8.2 case has an unbounded margin.
  Eigen::MatrixXd A2, Ad2;
  eq8_23(eq8_19(0.2, 1, 1, 2, 6), 0.2, 1, 1, A2, Ad2);
  EXPECT_TRUE(design::delay_margin(design::DelaySystem{A2, {{0.5, Ad2}}}, 20).unbounded);
}

TEST(CscMdofLmi, ATrialWithAnInfeasibleLmiIsRefusedUnlessReportOnly) {
  ensure_devices();
  const std::vector<std::string> infeasible = {"design.k_f=1", "design.q=1"};
  try {
    runtime::load_trial(test::source_path(kScenario), infeasible);
    ADD_FAILURE() << "an infeasible Eq 8.24 was accepted";
  } catch (const config::ConfigError& e) {
    EXPECT_NE(std::string(e.what()).find("Theorem 8.3"), std::string::npos) << e.what();
  }
  // lmi: report runs the design check and warns (the loop itself is analysed as usual).
  std::vector<std::string> report = infeasible;
  report.push_back("design.lmi=report");
  // This design's true delayed loop is unstable too, so the loader refuses it on that ground
  // unless the file asks to run it anyway.
  try {
    runtime::load_trial(test::source_path(kScenario), report);
    ADD_FAILURE() << "a design whose true delayed loop is unstable was accepted";
  } catch (const config::ConfigError& e) {
    EXPECT_NE(std::string(e.what()).find("the true delayed loop is unstable"), std::string::npos) << e.what();
  }
  report.push_back("safety.allow_unstable_design=true");
  auto t = runtime::load_trial(test::source_path(kScenario), report);
  bool warned = false;
  for (const auto& w : t->report.warnings) warned = warned || w.find("Theorem 8.3") != std::string::npos;
  EXPECT_TRUE(warned);
  EXPECT_NE(t->report.theorem.find("NOT feasible"), std::string::npos) << t->report.theorem;
  // Consistent with the true delayed loop: unstable at the configured 0.5 s.
  EXPECT_EQ(t->report.delayed_verdict, "unstable");
  EXPECT_GT(t->report.spectral_abscissa, 0.1);
}

// ---------------------------------------------------------------------------------------
// The loop the runtime laws make

TEST(CscMdofLoop, CancellationMakesTheArmLoopTheLinearOne) {
  ensure_devices();
  auto t = runtime::load_trial(test::source_path(kScenario), {});
  const auto* a = dynamic_cast<const control::CscMdofArchitecture*>(t->arch.get());
  ASSERT_NE(a, nullptr);
  const control::CscMdofMasterLaw m = a->master_law();
  const control::CscMdofSlaveLaw s = a->slave_law();
  const control::CscMdofLoop L = control::build_csc_mdof_loop(m, s, m.arm, s.arm, control::Vec2(10, 10),
                                                              control::Vec2(0.3, 0.1), 0.5, 0.4);
  EXPECT_LT(L.nonlinearity, 1e-10);
  EXPECT_LT(L.c.cwiseAbs().maxCoeff(), 1e-10);
  EXPECT_LT(L.reduction_residual, 1e-10);
  // The linear loop written here, x = [q_m, q_m', q_s, q_s'] per joint j:
  //   q_m'' = −λ q_m' + K_m (q_m' + λ q_m) + B_m R_m (q_s' + λ q_s)(t − T_sm) + B_m F_m
  //   q_s'' = −λ q_s' + K_s (q_s' + λ q_s) + B_s R_s (q_m' + λ q_m)(t − T_ms) + B_s G2 F_m(t − T_ms)
  const Eq819 g = eq8_19(0.2, 1, 1, 2, 6);
  const double B_m = 0.2, B_s = 1, R_m = 1, lam = 1;
  Eigen::MatrixXd A0 = Eigen::MatrixXd::Zero(8, 8), Ams = A0, Asm = A0, B = Eigen::MatrixXd::Zero(8, 2);
  for (int j = 0; j < 2; ++j) {
    A0(j, 2 + j) = 1;
    A0(4 + j, 6 + j) = 1;
    A0(2 + j, 2 + j) = -lam + g.K_m;
    A0(2 + j, j) = g.K_m * lam;
    A0(6 + j, 6 + j) = -lam + g.K_s;
    A0(6 + j, 4 + j) = g.K_s * lam;
    Asm(2 + j, 6 + j) = B_m * R_m;
    Asm(2 + j, 4 + j) = B_m * R_m * lam;
    Ams(6 + j, 2 + j) = B_s * g.R_s;
    Ams(6 + j, j) = B_s * g.R_s * lam;
    B(2 + j, j) = B_m;
    B(6 + j, j) = B_s * g.G2;
  }
  EXPECT_LT((L.system.A0 - A0).cwiseAbs().maxCoeff(), 1e-9);
  ASSERT_EQ(L.system.delayed.size(), 2u);
  EXPECT_DOUBLE_EQ(L.system.delayed[0].tau, 0.5);
  EXPECT_DOUBLE_EQ(L.system.delayed[1].tau, 0.4);
  EXPECT_LT((L.system.delayed[0].A - Ams).cwiseAbs().maxCoeff(), 1e-9);
  EXPECT_LT((L.system.delayed[1].A - Asm).cwiseAbs().maxCoeff(), 1e-9);
  EXPECT_LT((L.B - B).cwiseAbs().maxCoeff(), 1e-9);
  // Reduced to Z = (S_m, S_e) it is the corrected Eq 8.23.
  Eigen::MatrixXd A, Ad;
  eq8_23(g, B_m, B_s, R_m, A, Ad);
  EXPECT_LT((L.composite.A - A).cwiseAbs().maxCoeff(), 1e-9);
  EXPECT_LT((L.composite.A_d() - Ad).cwiseAbs().maxCoeff(), 1e-9);

  // On an arm the laws do not model (heavier slave link 2), the loop is not linear any more.
  model::TwoLinkArmParams heavy = a->slave_arm();
  heavy.m2_kg *= 1.25;
  const control::CscMdofLoop H = control::build_csc_mdof_loop(m, s, m.arm, model::TwoLinkArmModel(heavy),
                                                              control::Vec2(10, 10), control::Vec2::Zero(), 0.5, 0.5);
  EXPECT_GT(H.nonlinearity, 1e-3);
}

TEST(CscMdofLoop, ReportIsStableForEveryDelay) {
  ensure_devices();
  runtime::LoadOptions lo;
  lo.with_delay_margin = true;
  auto t = runtime::load_trial(test::source_path(kScenario), {}, lo);
  const auto& r = t->report;
  EXPECT_EQ(r.taylor_verdict, "stable");
  EXPECT_EQ(r.delayed_verdict, "stable");
  EXPECT_FALSE(r.truly_unstable);
  EXPECT_TRUE(r.delay_margin_unbounded);
  EXPECT_NE(r.theorem.find("FEASIBLE"), std::string::npos) << r.theorem;
  // The slowest roots are the composite filters q' = S − λ q at −λ = −1; every other is left of it.
  EXPECT_NEAR(r.spectral_abscissa, -1.0, 1e-6);
  for (const auto& w : r.warnings) EXPECT_EQ(w.find("cancel"), std::string::npos) << w;
  double x = NAN;
  for (const auto& q : r.steady_state)
    if (q.name == "x_s1_j2_per_Nm") x = q.value;
  EXPECT_NEAR(x, 0.2 / 2.0, 1e-9);  // B_m F_m / (p λ)
}

// ---------------------------------------------------------------------------------------
// Trajectories (csc-sim) against the independent integration

TEST(CscMdofSim, TrajectoriesFollowTheLinearDelayedLoop) {
  const SimRun run = simulate({}, "mdof");
  EXPECT_TRUE(run.faults.empty());
  const JointRef ref = sec82_reference();
  for (int j = 0; j < 2; ++j) {
    const double e = max_deviation(run, ref, j);
    EXPECT_LT(e, kTrajectoryTol) << "joint " << j + 1;
    // The composites too (they are what the channel carries).
    const std::string J = "_j" + std::to_string(j + 1);
    for (double t : {0.7, 1.5, 3.0, 8.0}) {
      EXPECT_NEAR(run.master.at("s_m" + J, t), ref.at(ref.S_m, t), 5e-4) << t;
      EXPECT_NEAR(run.slave.at("s_s" + J, t), ref.at(ref.S_s, t), 5e-4) << t;
    }
  }
  // The slave channel really arrives T = 0.5 s late.
  EXPECT_NEAR(run.slave.final_mean("master_composite_delay_ms", 1.0), 500.0, 1e-6);
}

TEST(CscMdofSim, AWrongDelayGainOrArmFailsTheComparison) {
  const JointRef ref = sec82_reference();
  {
    const SimRun r = simulate({"links.master_to_slave.delay.T_s=0.4", "links.slave_to_master.delay.T_s=0.4"}, "mdofT");
    EXPECT_GT(max_deviation(r, ref, 0), 3 * kTrajectoryTol);
  }
  {
    // Joint 1's K_m 10 % off (explicit gains), joint 2 as designed.
    const SimRun r = simulate({"design.gains={K_m_1: -2.42, K_m_2: -2.2, K_s_1: -5.8, K_s_2: -5.8, R_s_1: 3.8, R_s_2: 3.8, "
                            "G2_1: 0.2, G2_2: 0.2}", "design.lmi=report"},
                           "mdofK");
    EXPECT_GT(max_deviation(r, ref, 0), 3 * kTrajectoryTol);
    EXPECT_LT(max_deviation(r, ref, 1), kTrajectoryTol);
  }
  {
    // The simulated slave arm is heavier than the one the laws cancel.
    const SimRun r = simulate({"nodes.slave.device.arm={m1_kg: 2, m2_kg: 2.6, l1_m: 1, l2_m: 1}"}, "mdofM");
    EXPECT_GT(std::max(max_deviation(r, ref, 0), max_deviation(r, ref, 1)), 3 * kTrajectoryTol);
  }
}

TEST(CscMdofSim, HalvingThePeriodHalvesTheDeviation) {
  // The deviation from the continuous linear loop is the sampling (first order in the period),
  // not a modelling error: at 2 kHz it is about half of that at 1 kHz.
  const JointRef ref = sec82_reference();
  const SimRun slow = simulate({}, "mdof1k");
  const SimRun fast = simulate({"trial.rate_hz=2000"}, "mdof2k");
  for (int j = 0; j < 2; ++j) {
    const double e1 = max_deviation(slow, ref, j), e2 = max_deviation(fast, ref, j);
    EXPECT_GT(e1 / e2, 1.6) << "joint " << j + 1 << ": " << e1 << " vs " << e2;
    EXPECT_LT(e1 / e2, 2.6) << "joint " << j + 1 << ": " << e1 << " vs " << e2;
  }
}

TEST(CscMdofSim, TheMeasuredContactTorqueIsCancelled) {
  // A ten times stiffer environment moves nothing (the slave cancels the measured F_e, up to
  // its sampling: run at 4 kHz), but shows on the force channel.
  const SimRun r = simulate({"nodes.slave.device.environment.k_e=100", "trial.rate_hz=4000", "trial.duration_s=12"}, "mdofE");
  const JointRef ref = sec82_reference();
  EXPECT_LT(max_deviation(r, ref, 0, 12.0), kTrajectoryTol);
  EXPECT_LT(max_deviation(r, ref, 1, 12.0), kTrajectoryTol);
  EXPECT_NEAR(r.slave.final_mean("F_e_j1", 1.0), 100 * 0.1, 2e-3);
}

TEST(CscMdofSim, SteadyStatePerJointWithMotionScaling) {
  // Different poles and forces per joint, λ_s = 2 on joint 2: at rest S_m = S_s = B_m F / p,
  // q_m = S/λ_m, q_s = S/λ_s (Theorem 8.2), F_r = R_m S_s, F_e = k_e q_s.
  const SimRun r = simulate({"design.p=[2, 3]", "design.lambda_s=[1, 2]", "nodes.operator.device.force_N=[1.0, -0.5]",
                          "trial.duration_s=25"},
                         "mdofS");
  EXPECT_TRUE(r.faults.empty());
  const double B_m = 0.2, R_m = 1.0, k_e = 10.0;
  const double F[2] = {1.0, -0.5}, p[2] = {2, 3}, lam_s[2] = {1, 2};
  for (int j = 0; j < 2; ++j) {
    const std::string J = "_j" + std::to_string(j + 1);
    const double S = B_m * F[j] / p[j];
    const double qm = r.master.final_mean("x_m1" + J, 1.0), qs = r.slave.final_mean("x_s1" + J, 1.0);
    EXPECT_NEAR(qm, S, 1e-4 * std::abs(S)) << J;
    EXPECT_NEAR(qs, S / lam_s[j], 1e-4 * std::abs(S)) << J;
    EXPECT_NEAR(qs, qm / lam_s[j], 1e-4 * std::abs(qm)) << "motion scaling q_s = (λ_m/λ_s) q_m" << J;
    EXPECT_NEAR(r.master.final_mean("F_r" + J, 1.0), R_m * S, 1e-4 * std::abs(S)) << J;
    EXPECT_NEAR(r.slave.final_mean("F_e" + J, 1.0), k_e * S / lam_s[j], 1e-3 * std::abs(S)) << J;
    EXPECT_NEAR(r.master.final_mean("x_m2" + J, 1.0), 0.0, 1e-6);  // at rest
  }
  // The operator renders −F_r (it opposes the push) on each joint.
  EXPECT_NEAR(r.op.final_mean("F_render1", 1.0), -R_m * B_m * 1.0 / 2, 1e-5);
  EXPECT_NEAR(r.op.final_mean("F_render2", 1.0), -R_m * B_m * -0.5 / 3, 1e-5);
}

TEST(CscMdofConfig, BadKeysAreReportedWithTheirPath) {
  ensure_devices();
  auto msg = [](const std::vector<std::string>& o) -> std::string {
    try {
      runtime::load_trial(test::source_path(kScenario), o);
    } catch (const config::ConfigError& e) {
      return e.what();
    }
    return "";
  };
  EXPECT_NE(msg({"design.B_s=0"}).find("design.B_s"), std::string::npos);
  EXPECT_NE(msg({"design.p=[1, 2, 3]"}).find("design.p"), std::string::npos);
  EXPECT_NE(msg({"design.q=-1"}).find("design.q"), std::string::npos);
  EXPECT_NE(msg({"design.gains={K_m_1: -2}"}).find("design.gains"), std::string::npos);
  EXPECT_NE(msg({"design.master_arm.l1_m=0"}).find("design.master_arm.l1_m"), std::string::npos);
  EXPECT_NE(msg({"design.lmi=maybe"}).find("design.lmi"), std::string::npos);
}
