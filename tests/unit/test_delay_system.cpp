// Delay systems: characteristic roots against the Lambert-W solution of scalar DDEs, the
// Taylor limit for small delays, residuals, and delay margins against the analytic crossing.
#include <gtest/gtest.h>

#include <algorithm>
#include <cmath>
#include <complex>
#include <iostream>
#include <numbers>
#include <vector>

#include "control/closed_loop.hpp"
#include "control/architectures/csc_bilateral.hpp"
#include "control/loop_analysis.hpp"
#include "design/delay_system.hpp"
#include "runtime/trial.hpp"

using namespace csc::design;
using cd = std::complex<double>;

namespace {

// Lambert W, branch k, by Halley's iteration on w e^w = z from the asymptotic start
// log z + 2 pi i k - log(log z + 2 pi i k) (the branch-point series near z = -1/e for k = 0).
cd lambert_w(cd z, int k) {
  const cd two_pi_i(0.0, 2.0 * std::numbers::pi);
  cd w;
  if (k == 0 && std::abs(z + std::exp(-1.0)) < 0.7) {
    const cd p = std::sqrt(2.0 * (std::exp(1.0) * z + 1.0));
    w = -1.0 + p - p * p / 3.0 + 11.0 / 72.0 * p * p * p;
  } else if (k == 0 && std::abs(z) <= 3.0) {
    w = std::log(1.0 + z);
  } else {
    const cd L1 = std::log(z) + two_pi_i * double(k);
    w = L1 - std::log(L1);
  }
  for (int it = 0; it < 100; ++it) {
    const cd ew = std::exp(w);
    const cd f = w * ew - z;
    const cd step = f / (ew * (w + 1.0) - (w + 2.0) * f / (2.0 * w + 2.0));
    w -= step;
    if (std::abs(step) <= 1e-15 * (1.0 + std::abs(w))) break;
  }
  return w;
}

// Roots of s - a - b e^{-s tau} = 0: s = a + W_k(b tau e^{-a tau}) / tau, rightmost first.
std::vector<cd> lambert_roots(double a, double b, double tau, int branches = 30) {
  std::vector<cd> r;
  const cd z = b * tau * std::exp(-a * tau);
  for (int k = -branches; k <= branches; ++k) {
    const cd s = a + lambert_w(z, k) / tau;
    bool dup = false;
    for (const cd& x : r) dup |= std::abs(x - s) < 1e-9 * (1 + std::abs(s));
    if (!dup) r.push_back(s);
  }
  std::sort(r.begin(), r.end(), [](cd x, cd y) { return x.real() > y.real(); });
  return r;
}

DelaySystem scalar(double a, double b, double tau) {
  DelaySystem s;
  s.A0 = Eigen::MatrixXd::Constant(1, 1, a);
  s.delayed.push_back({tau, Eigen::MatrixXd::Constant(1, 1, b)});
  return s;
}

// Every root in `got` is within tol of a distinct root of `want`.
::testing::AssertionResult same_set(const std::vector<cd>& got, const std::vector<cd>& want,
                                    double tol) {
  std::vector<bool> used(want.size(), false);
  for (const cd& g : got) {
    std::size_t best = want.size();
    double bd = INFINITY;
    for (std::size_t j = 0; j < want.size(); ++j)
      if (!used[j] && std::abs(g - want[j]) < bd) {
        bd = std::abs(g - want[j]);
        best = j;
      }
    if (best == want.size() || bd > tol * (1 + std::abs(g)))
      return ::testing::AssertionFailure() << "root " << g << " has no match (nearest " << bd << ")";
    used[best] = true;
  }
  return ::testing::AssertionSuccess();
}

double scale_of(const DelaySystem& s, cd z) {
  double sc = std::abs(z) + s.A0.norm();
  for (const auto& d : s.delayed) sc += d.A.norm() * std::abs(std::exp(-z * d.tau));
  return sc;
}

}  // namespace

TEST(LambertW, SatisfiesItsDefinition) {
  for (cd z : {cd(0.5, 0), cd(-0.2, 0), cd(-5.0, 0), cd(3.0, 2.0), cd(-0.36, 0.0)})
    for (int k = -3; k <= 3; ++k) {
      const cd w = lambert_w(z, k);
      EXPECT_LT(std::abs(w * std::exp(w) - z), 1e-12 * (1 + std::abs(z))) << z << " k=" << k;
    }
  EXPECT_NEAR(lambert_w(1.0, 0).real(), 0.5671432904097838, 1e-14);  // omega constant
}

class ScalarDde : public ::testing::TestWithParam<std::tuple<double, double, double>> {};

TEST_P(ScalarDde, RightmostRootsMatchLambertW) {
  const auto [a, b, tau] = GetParam();
  const DelaySystem sys = scalar(a, b, tau);
  const CharacteristicRoots r = rightmost_roots(sys, 8);
  const std::vector<cd> lw = lambert_roots(a, b, tau);
  ASSERT_EQ(r.roots.size(), 8u);
  EXPECT_TRUE(same_set(r.roots, lw, 1e-9));
  // The rightmost is the principal branch; the abscissa agrees.
  EXPECT_NEAR(r.spectral_abscissa, lw.front().real(), 1e-10);
  // Ordered rightmost first, and no Lambert root right of the last one was skipped.
  for (std::size_t i = 1; i < r.roots.size(); ++i) EXPECT_GE(r.roots[i - 1].real(), r.roots[i].real());
  for (const cd& s : lw) {
    if (s.real() > r.roots.back().real() + 1e-9) {
      EXPECT_TRUE(same_set({s}, r.roots, 1e-9)) << "missed " << s;
    }
  }
  EXPECT_LT(r.max_residual, 1e-12);
  for (const cd& s : r.roots) EXPECT_LT(std::abs(characteristic_determinant(sys, s)), 1e-11 * scale_of(sys, s));
  EXPECT_GT(r.collocation_points, 0);
}

INSTANTIATE_TEST_SUITE_P(Cases, ScalarDde,
                         ::testing::Values(std::make_tuple(-1.0, -2.0, 1.0),   // complex W_0
                                           std::make_tuple(0.5, -2.0, 0.3),
                                           std::make_tuple(-2.0, 1.0, 1.0),    // real W_0
                                           std::make_tuple(-1.0, -0.05, 1.0),  // two real roots
                                           std::make_tuple(0.0, -1.0, 5.0),
                                           std::make_tuple(1.0, 0.5, 0.7)));   // unstable

TEST(DelaySystem, DecoupledTwoDelaysMatchTwoScalarProblems) {
  // diag system with different delays: interpolation at a non-node delay is exercised.
  DelaySystem sys;
  sys.A0 = Eigen::Matrix2d{{-1.0, 0.0}, {0.0, 0.3}};
  sys.delayed.push_back({0.37, Eigen::Matrix2d{{-2.0, 0.0}, {0.0, 0.0}}});
  sys.delayed.push_back({1.1, Eigen::Matrix2d{{0.0, 0.0}, {0.0, -1.0}}});
  const CharacteristicRoots r = rightmost_roots(sys, 10);
  std::vector<cd> want = lambert_roots(-1.0, -2.0, 0.37);
  const auto w2 = lambert_roots(0.3, -1.0, 1.1);
  want.insert(want.end(), w2.begin(), w2.end());
  EXPECT_TRUE(same_set(r.roots, want, 1e-9));
  EXPECT_LT(r.max_residual, 1e-12);
}

TEST(DelaySystem, TaylorLimitForTinyDelay) {
  DelaySystem sys;
  sys.A0 = Eigen::Matrix2d{{0.0, 1.0}, {-2.0, -3.0}};
  const Eigen::Matrix2d A1{{0.0, 0.0}, {-1.0, -0.5}};
  double prev_err = 0.0;
  for (double tau : {1e-2, 1e-3}) {
    sys.delayed = {{tau, A1}};
    const Eigen::VectorXcd tay = taylor_eigenvalues(sys);
    const CharacteristicRoots r = rightmost_roots(sys, 2);
    ASSERT_EQ(r.roots.size(), 2u);
    std::vector<cd> t(tay.data(), tay.data() + tay.size());
    double err = 0.0;
    for (const cd& s : r.roots) {
      double best = INFINITY;
      for (const cd& x : t) best = std::min(best, std::abs(s - x));
      err = std::max(err, best);
    }
    EXPECT_LT(err, 10 * tau * tau) << "tau " << tau;  // Taylor model is O(tau^2) accurate
    if (prev_err > 0) {
      EXPECT_GT(prev_err / err, 30.0);  // and converges quadratically
    }
    prev_err = err;
    // tau -> 0 is the delay-free system A0 + A1
    Eigen::EigenSolver<Eigen::MatrixXd> es(sys.A0 + A1);
    for (const cd& s : r.roots) {
      double best = INFINITY;
      for (Eigen::Index i = 0; i < 2; ++i) best = std::min(best, std::abs(s - es.eigenvalues()(i)));
      EXPECT_LT(best, 10 * tau);
    }
  }
}

TEST(DelaySystem, NoDelayGivesEigenvalues) {
  DelaySystem sys;
  sys.A0 = Eigen::Matrix2d{{0.0, 1.0}, {-2.0, -3.0}};
  sys.delayed.push_back({0.0, Eigen::Matrix2d{{0.0, 0.0}, {-4.0, 0.0}}});
  const CharacteristicRoots r = rightmost_roots(sys);
  EXPECT_EQ(r.collocation_points, 0);
  ASSERT_EQ(r.roots.size(), 2u);  // s^2 + 3 s + 6
  EXPECT_NEAR(r.roots[0].real(), -1.5, 1e-12);
  EXPECT_NEAR(std::abs(r.roots[0].imag()), std::sqrt(6.0 - 2.25), 1e-12);
  EXPECT_TRUE(delay_margin(sys).unbounded);
}

TEST(DelaySystem, TaylorMatrixSingularThrows) {
  DelaySystem sys;
  sys.A0 = Eigen::Matrix2d::Identity();
  sys.delayed.push_back({0.5, -2.0 * Eigen::Matrix2d::Identity()});
  EXPECT_THROW(taylor_matrix(sys), DesignError);
  sys.delayed[0].tau = -1.0;
  EXPECT_THROW(rightmost_roots(sys), DesignError);
}

TEST(DelayMarginTest, MatchesAnalyticCrossing) {
  // x' = a x + b x(t - tau), b < -|a|: crossing at omega = sqrt(b^2 - a^2),
  // tau* = acos(-a / b) / omega.
  struct C {
    double a, b, tau;
  };
  for (const C c : {C{-1.0, -2.0, 1.0}, C{0.5, -2.0, 0.3}, C{-1.0, -2.0, 2.0}, C{0.0, -1.0, 0.5}}) {
    const double omega = std::sqrt(c.b * c.b - c.a * c.a);
    const double tau_star = std::acos(-c.a / c.b) / omega;
    const DelayMargin m = delay_margin(scalar(c.a, c.b, c.tau));
    EXPECT_FALSE(m.unbounded);
    EXPECT_NEAR(m.factor, tau_star / c.tau, 1e-5 * tau_star / c.tau)
        << "a=" << c.a << " b=" << c.b << " tau=" << c.tau;
    // Consistency with the root finder on either side.
    EXPECT_LT(rightmost_roots(scalar(c.a, c.b, 0.99 * tau_star), 2).spectral_abscissa, 0.0);
    EXPECT_GT(rightmost_roots(scalar(c.a, c.b, 1.01 * tau_star), 2).spectral_abscissa, 0.0);
  }
}

TEST(DelayMarginTest, DelayIndependentAndUnstableCases) {
  // |b| < -a: stable for every delay.
  for (double b : {1.0, -1.5, 0.0}) {
    const DelayMargin m = delay_margin(scalar(-2.0, b, 1.0));
    EXPECT_TRUE(m.unbounded) << b;
    EXPECT_EQ(m.factor, kDefaultMaxDelayFactor);
  }
  // unstable without delay
  const DelayMargin m0 = delay_margin(scalar(1.0, 0.5, 1.0));
  EXPECT_FALSE(m0.unbounded);
  EXPECT_EQ(m0.factor, 0.0);
  // custom limit
  const DelayMargin m10 = delay_margin(scalar(-1.0, -2.0, 0.01), 10.0);
  EXPECT_TRUE(m10.unbounded);  // tau* / 0.01 = 120.9 > 10
  EXPECT_EQ(m10.factor, 10.0);
  EXPECT_THROW(delay_margin(scalar(-1.0, -2.0, 1.0), 0.5), DesignError);
}

TEST(VerdictTest, Thresholds) {
  EXPECT_EQ(verdict(-1e-3, 1e-6), Verdict::Stable);
  EXPECT_EQ(verdict(1e-3, 1e-6), Verdict::Unstable);
  EXPECT_EQ(verdict(1e-9, 1e-6), Verdict::Marginal);
  EXPECT_EQ(verdict(-1e-9, 1e-6), Verdict::Marginal);
  EXPECT_STREQ(to_string(Verdict::Marginal), "marginal");
}

// The margin search is bounded: with a work limit too small for the whole scan it stops, says
// so (complete = false), spends no more than the limit, and what it reports is a true lower
// bound — every factor up to it is stable (closed form of the scalar loop x' = a x + b x(t−τ):
// τ* = acos(−a/b)/√(b² − a²)). Positive control: the same system with the default limit
// completes and finds τ*. (A loop that is stable for every delay needs ever larger collocation
// generators as the scaled delay grows — e.g. csc-design on ch6_delay with k_f = 0, which
// took over 5 minutes before the bound and now stops in about 20 s.)
TEST(DelayMarginTest, TheSearchIsBoundedAndReportsALowerBound) {
  const double a = -1.0, b = -2.0, tau = 0.05;
  const double tau_star = std::acos(-a / b) / std::sqrt(b * b - a * a);
  const DelayMargin full = delay_margin(scalar(a, b, tau));
  ASSERT_TRUE(full.complete);
  EXPECT_NEAR(full.factor, tau_star / tau, 1e-5 * tau_star / tau);
  const double limit = full.work_dim3 / 4;
  const DelayMargin cut = delay_margin(scalar(a, b, tau), kDefaultMaxDelayFactor, limit);
  EXPECT_FALSE(cut.complete);
  EXPECT_FALSE(cut.unbounded);
  EXPECT_LE(cut.work_dim3, limit);
  EXPECT_GE(cut.factor, 1.0) << "stable at the present delay, so at least 1 was verified";
  EXPECT_LE(cut.factor, tau_star / tau);
}

TEST(DelaySystem, AMultipleRootDoesNotDriveTheResolutionToItsCap) {
  // A csc-tune candidate of ch6_tune_example: λ_m = λ_s = 1 give the loop a double root at -1,
  // refined to slightly different clusters at each resolution; the root lists never agreed
  // and the search went to the largest generator (N = 798, 26 s). Agreeing abscissas end it.
  std::vector<std::string> ov;
  ov.emplace_back("design.p=3.6505787445552302");
  ov.emplace_back("design.q=13.650822034760688");
  const std::string file = CSC_SOURCE_DIR "/config/ch6_tune_example.yaml";
  auto trial = csc::runtime::load_trial(file, ov);
  const auto& arch = dynamic_cast<const csc::control::CscBilateralArchitecture&>(*trial->arch);
  const auto& P = arch.params();
  const auto loop = csc::control::build_bilateral_loop(csc::control::make_master_law(P, arch.design().gains),
                                                       csc::control::make_slave_law(P, arch.design().gains), P.master,
                                                       P.slave, P.k_e, P.b_e, P.T, P.T);
  const CharacteristicRoots r = rightmost_roots(loop.system, 8);
  EXPECT_LT(r.collocation_points, 200);
  EXPECT_NEAR(r.spectral_abscissa, -1.0, 1e-6);
  EXPECT_EQ(verdict(r.spectral_abscissa, csc::control::kLoopVerdictTol), Verdict::Stable);
  EXPECT_EQ(trial->report.delayed_verdict, "stable");
}
