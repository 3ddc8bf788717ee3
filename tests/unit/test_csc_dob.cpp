// Ch 9 disturbance-observer CSC: the design conditions Eq (9.19)-(9.21), checked against the
// exact elimination of Theorem 6.2 and against the closed loop probed from the runtime laws
// and observers (Taylor-model poles), and shown to fail when a gain or the delay is off.
#include <gtest/gtest.h>

#include <algorithm>
#include <cmath>
#include <complex>

#include "control/architectures/csc_dob.hpp"
#include "design/csc_bilateral.hpp"
#include "design/csc_dob.hpp"
#include "runtime/trial.hpp"
#include "support/reference.hpp"

using namespace csc;

namespace {

// Eq (9.26): the Sec 9.3 simulation.
design::CscDobParams eq926() {
  design::CscDobParams P;
  P.master = {0.0, -7.1429, 0.2656};
  P.slave = {0.0, -6.25, 0.2729};
  P.k_e = 50;
  P.b_e = 0.1;
  P.k_f = 1;
  P.lambda_m = 1;
  P.lambda_s = 1;
  P.T = 0.1;
  P.p = 5;
  P.q = 10;
  P.master_observer = {90, 2700, 27000};
  P.slave_observer = {90, 2700, 27000};
  return P;
}

design::CscBilateralParams as_ch6(const design::CscDobParams& P) {
  design::CscBilateralParams Q;
  Q.master = P.master;
  Q.slave = P.slave;
  Q.k_e = P.k_e;
  Q.k_f = P.k_f;
  Q.lambda_m = P.lambda_m;
  Q.lambda_s = P.lambda_s;
  Q.T = P.T;
  Q.p = P.p;
  Q.q = P.q;
  return Q;
}

bool rel_close(double a, double b, double rel = 1e-6) { return std::abs(a - b) <= rel * std::max(1.0, std::abs(b)); }

// The loop of the runtime objects on double-integrator plants without an environment: the
// lumped disturbance is then zero and Eq (9.8) holds exactly (h = 0).
control::CscDobLoop ideal_loop(const design::CscDobParams& P, const design::CscDobGains& g, double T_ms, double T_sm) {
  const model::JointModel di{0.0, 0.0, 0.0};
  model::JointModel m = di, s = di;
  m.b = P.master.b;
  s.b = P.slave.b;
  return control::build_csc_dob_loop(control::make_csc_dob_master_law(P, g), control::make_csc_dob_master_observer(P, g),
                                     control::make_csc_dob_slave_law(P, g), control::make_csc_dob_slave_observer(P, g), m, s,
                                     0.0, 0.0, T_ms, T_sm);
}

// max over test points of |det(sI − M) / Π(s − λ_i) − 1|: the whole spectrum at once
// (triple observer roots make eigenvalue-by-eigenvalue comparisons ill-conditioned).
double spectrum_mismatch(const Eigen::MatrixXd& M, const std::vector<double>& expected) {
  double worst = 0;
  for (std::complex<double> s : {std::complex<double>(0.3, 0.7), std::complex<double>(-2.0, 3.0),
                                 std::complex<double>(4.0, -1.0), std::complex<double>(-12.0, 20.0)}) {
    const Eigen::MatrixXcd A = s * Eigen::MatrixXcd::Identity(M.rows(), M.cols()) - M.cast<std::complex<double>>();
    std::complex<double> want = 1.0;
    for (double l : expected) want *= (s - l);
    worst = std::max(worst, std::abs(A.determinant() / want - 1.0));
  }
  return worst;
}

std::vector<double> designed_spectrum(const design::CscDobParams& P) {
  // −p, −q (Eq 9.20), −λ_m, −λ_s (Eq 9.22), the observers' (s + 30)³ twice (Eq 9.21).
  return {-P.p, -P.q, -P.lambda_m, -P.lambda_s, -30, -30, -30, -30, -30, -30};
}

// |s_e(s) / F_m(s)| relative to |s_s(s) / F_m(s)| in the Taylor model: zero when Eq (9.19)
// holds (the composite error is not driven by the operator force).
double error_transfer(const design::CscDobParams& P, const Eigen::MatrixXd& M, const Eigen::VectorXd& B) {
  Eigen::RowVectorXd cs = Eigen::RowVectorXd::Zero(10), cm = Eigen::RowVectorXd::Zero(10);
  cs(8) = 1.0;
  cs(7) = P.lambda_s;
  cm(3) = 1.0;
  cm(2) = P.lambda_m;
  double worst = 0;
  for (std::complex<double> s : {std::complex<double>(0.0, 0.0), std::complex<double>(0.5, 1.0), std::complex<double>(-3.0, 6.0)}) {
    const Eigen::MatrixXcd A = s * Eigen::MatrixXcd::Identity(10, 10) - M.cast<std::complex<double>>();
    const Eigen::VectorXcd x = A.fullPivLu().solve(B.cast<std::complex<double>>());
    const std::complex<double> ss = cs.cast<std::complex<double>>() * x, sm = cm.cast<std::complex<double>>() * x;
    worst = std::max(worst, std::abs(ss - sm) / std::abs(ss));
  }
  return worst;
}

}  // namespace

TEST(CscDobDesign, ObserverGainsSolveEq921) {
  const auto L = design::csc_dob_observer_gains({90, 2700, 27000});
  EXPECT_NEAR(L[0], 90, 1e-9);
  EXPECT_NEAR(L[1], 2700, 1e-7);
  EXPECT_NEAR(L[2], 27000, 1e-6);
  const auto L2 = design::csc_dob_observer_gains({6, 11, 6});  // (s+1)(s+2)(s+3)
  EXPECT_NEAR(L2[0], 6, 1e-12);
  EXPECT_NEAR(L2[1], 11, 1e-12);
  EXPECT_NEAR(L2[2], 6, 1e-12);
  EXPECT_THROW(design::csc_dob_observer_gains({1, 1, 5}), design::DesignError);  // not Hurwitz
}

TEST(CscDobDesign, Eq926GainsEqualTheorem62ExactElimination) {
  // The Ch 9 conditions, derived numerically, coincide with Eq (6.28)-(6.31) (see
  // design/csc_dob.hpp); csc_bilateral solves those by exact elimination: an independent method.
  for (const auto& [T, k_e, p, q] : std::vector<std::array<double, 4>>{{0.1, 50, 5, 10}, {0.0, 10, 2, 6}, {0.5, 50, 1.7, 4},
                                                                        {0.3, 20, 3, 9}}) {
    design::CscDobParams P = eq926();
    P.T = T;
    P.k_e = k_e;
    P.p = p;
    P.q = q;
    const design::CscDobDesign d = design::design_csc_dob(P);
    const design::CscBilateralDesign ref = design::design_csc_bilateral(as_ch6(P));
    ASSERT_EQ(d.regular.size(), ref.regular.size()) << "T = " << T;
    EXPECT_TRUE(rel_close(d.gains.G2, ref.gains.G2)) << T << ": " << d.gains.G2 << " vs " << ref.gains.G2;
    EXPECT_TRUE(rel_close(d.gains.k_m, ref.gains.k_m)) << T;
    EXPECT_TRUE(rel_close(d.gains.k_s, ref.gains.k_s)) << T;
    EXPECT_TRUE(rel_close(d.gains.r_s, ref.gains.r_s)) << T;
    EXPECT_DOUBLE_EQ(d.gains.r_m, k_e);
    EXPECT_LT(design::csc_dob_residuals(P, d.gains).cwiseAbs().maxCoeff(), 1e-9);
  }
  // Eq (9.27) is withheld; what the conditions give for Eq (9.26):
  const design::CscDobDesign d = design::design_csc_dob(eq926());
  EXPECT_TRUE(rel_close(d.gains.G2, 0.316607, 1e-5));
  EXPECT_TRUE(rel_close(d.gains.k_m, -24.92, 1e-5));
  EXPECT_TRUE(rel_close(d.gains.k_s, -1.35979, 1e-5));
  EXPECT_TRUE(rel_close(d.gains.r_s, -8.89265, 1e-5));
  for (int i = 0; i < 3; ++i) {
    EXPECT_NEAR(d.gains.L_m[static_cast<std::size_t>(i)], eq926().master_observer[static_cast<std::size_t>(i)], 1e-6);
    EXPECT_NEAR(d.gains.L_s[static_cast<std::size_t>(i)], eq926().slave_observer[static_cast<std::size_t>(i)], 1e-6);
  }
}

TEST(CscDobDesign, SingularRootIsFoundAndDiscarded) {
  const design::CscDobDesign d = design::design_csc_dob(eq926());
  ASSERT_EQ(d.discarded.size(), 1u);
  EXPECT_NEAR(d.discarded[0].gains.k_m, 10.0, 1e-6);  // 1/T
  EXPECT_NEAR(d.discarded[0].gains.k_s, 10.0, 1e-6);
  EXPECT_NE(d.discarded[0].reason.find("singular"), std::string::npos);
}

TEST(CscDobDesign, TaylorCompositeMatrixHasTheDesignedPoles) {
  const design::CscDobParams P = eq926();
  const design::CscDobDesign d = design::design_csc_dob(P);
  const design::CscDobTaylor t = design::csc_dob_taylor(P, d.gains);
  EXPECT_NEAR(t.At(1, 0), 0.0, 1e-10);  // Eq (9.19)
  EXPECT_NEAR(t.Bt(1), 0.0, 1e-10);
  Eigen::Vector2cd ev = t.A.eigenvalues();
  std::vector<double> re = {ev(0).real(), ev(1).real()};
  std::sort(re.begin(), re.end());
  EXPECT_NEAR(re[0], -P.q, 1e-9);  // Eq (9.20)
  EXPECT_NEAR(re[1], -P.p, 1e-9);
  // A perturbed gain violates them.
  design::CscDobGains g = d.gains;
  g.k_m *= 1.01;
  EXPECT_GT(design::csc_dob_residuals(P, g).cwiseAbs().maxCoeff(), 1e-3);
}

TEST(CscDobDesign, BadParametersAreRefused) {
  design::CscDobParams P = eq926();
  P.p = 0;
  EXPECT_THROW(design::design_csc_dob(P), design::DesignError);
  P = eq926();
  P.slave.b = 0;
  EXPECT_THROW(design::design_csc_dob(P), design::DesignError);
  P = eq926();
  P.master_observer = {1, 1, 2};
  EXPECT_THROW(design::design_csc_dob(P), design::DesignError);
}

TEST(CscDobLoop, ProbedLawsGiveTheDesignedSpectrumAndAnAutonomousError) {
  for (const auto& [T, k_e, p, q] : std::vector<std::array<double, 4>>{{0.1, 50, 5, 10}, {0.0, 10, 2, 6}, {0.3, 20, 3, 9}}) {
    design::CscDobParams P = eq926();
    P.T = T;
    P.k_e = k_e;
    P.p = p;
    P.q = q;
    P.lambda_s = 2.0;  // distinct λ's: both appear
    const design::CscDobDesign d = design::design_csc_dob(P);
    const control::CscDobLoop L = ideal_loop(P, d.gains, T, T);
    const Eigen::MatrixXd M = design::taylor_matrix(L.system);
    // M's Taylor model with B: (I + Σ τ A_k)⁻¹ B
    Eigen::MatrixXd E = Eigen::MatrixXd::Identity(10, 10);
    for (const auto& k : L.system.delayed) E += k.tau * k.A;
    const Eigen::VectorXd Bt = E.fullPivLu().solve(L.B);
    EXPECT_LT(spectrum_mismatch(M, designed_spectrum(P)), 1e-8) << "T = " << T;
    EXPECT_LT(error_transfer(P, M, Bt), 1e-9) << "T = " << T;  // Eq (9.19): s_e not driven by F_m

    // A gain or the delay off: both checks fail.
    design::CscDobGains g = d.gains;
    g.r_s *= 1.02;
    const control::CscDobLoop Lg = ideal_loop(P, g, T, T);
    EXPECT_GT(spectrum_mismatch(design::taylor_matrix(Lg.system), designed_spectrum(P)), 1e-3) << "T = " << T;
    if (T > 0) {
      const control::CscDobLoop Lt = ideal_loop(P, d.gains, 1.3 * T, 1.3 * T);
      const Eigen::MatrixXd Mt = design::taylor_matrix(Lt.system);
      Eigen::MatrixXd Et = Eigen::MatrixXd::Identity(10, 10);
      for (const auto& k : Lt.system.delayed) Et += k.tau * k.A;
      EXPECT_GT(spectrum_mismatch(Mt, designed_spectrum(P)), 1e-3);
      EXPECT_GT(error_transfer(P, Mt, Et.fullPivLu().solve(Lt.B)), 1e-3);
    }
  }
}

TEST(CscDobLoop, ReportOnTheEq926PlantsIsTrulyStableWithFullReflectionOption) {
  auto trial = runtime::load_trial(test::source_path("config/ch9_dob_sim.yaml"), {});
  const auto& r = trial->report;
  EXPECT_EQ(r.architecture, "csc_dob");
  EXPECT_EQ(r.delayed_verdict, "stable");
  EXPECT_FALSE(r.truly_unstable);
  EXPECT_LT(r.spectral_abscissa, 0.0);
  auto ss = [&](const std::string& n) {
    for (const auto& q : r.steady_state)
      if (q.name == n) return q.value;
    ADD_FAILURE() << "no " << n;
    return 0.0;
  };
  // At rest x_s = x_m (λ_m = λ_s) and F_r/F_m = b_m r_m / (p (1 + T b_m r_m)) (Eq 9.24).
  EXPECT_NEAR(ss("x_s1_per_N"), ss("x_m1_per_N"), 1e-9);
  const double beta = 0.2656 * 50;
  EXPECT_NEAR(ss("F_r_per_N"), beta / (5 * (1 + 0.1 * beta)), 1e-9);
  // p: full_reflection (Eq 9.24) makes the ratio one.
  auto full = runtime::load_trial(test::source_path("config/ch9_dob_sim.yaml"), {"design.p=full_reflection"});
  for (const auto& q : full->report.steady_state)
    if (q.name == "F_r_per_N") EXPECT_NEAR(q.value, 1.0, 1e-9);
  for (const auto& q : full->report.parameters)
    if (q.name == "p") EXPECT_NEAR(q.value, beta / (1 + 0.1 * beta), 1e-12);
}

TEST(CscDobLoop, ExplicitGainsOverrideTheDesign) {
  auto trial = runtime::load_trial(test::source_path("config/ch9_dob_sim.yaml"),
                                   {"design.gains={G2: 0.3, k_m: -20, k_s: -2, r_s: -8, l_s3: 20000}"});
  auto gain = [&](const std::string& n) {
    for (const auto& q : trial->report.gains)
      if (q.name == n) return q.value;
    ADD_FAILURE() << "no " << n;
    return 0.0;
  };
  EXPECT_EQ(gain("k_m"), -20);
  EXPECT_EQ(gain("r_m"), 50);     // default k_f k_e
  EXPECT_EQ(gain("l_s3"), 20000);
  EXPECT_EQ(gain("l_m3"), 27000); // from the polynomial
  bool warned = false;
  for (const auto& w : trial->report.warnings) warned = warned || w.find("residuals") != std::string::npos;
  EXPECT_TRUE(warned);
}
