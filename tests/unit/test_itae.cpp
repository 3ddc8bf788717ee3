// The ITAE of Eq (6.51)/(9.30) from recordings, against closed forms on synthetic signals.
#include <gtest/gtest.h>

#include <cmath>
#include <stdexcept>

#include "runtime/itae.hpp"

using namespace csc;

namespace {

std::vector<double> grid(double t_end, double h) {
  std::vector<double> t;
  const auto n = static_cast<std::size_t>(std::llround(t_end / h));
  for (std::size_t i = 0; i <= n; ++i) t.push_back(static_cast<double>(i) * h);
  return t;
}

// ∫₀^τ t e^{−a t} dt
double closed_exp(double a, double tau) { return (1.0 - (1.0 + a * tau) * std::exp(-a * tau)) / (a * a); }

// ∫₀^τ t |cos ω t| dt: on each interval between zeros the antiderivative of t cos ωt is
// t sin ωt / ω + cos ωt / ω².
double closed_abs_cos(double w, double tau) {
  auto F = [w](double t) { return t * std::sin(w * t) / w + std::cos(w * t) / (w * w); };
  const double pi = std::acos(-1.0);
  double sum = 0.0, a = 0.0;
  for (int k = 0;; ++k) {
    const double zero = (pi / 2 + k * pi) / w;
    const double b = std::min(zero, tau);
    sum += std::abs(F(b) - F(a));
    if (zero >= tau) break;
    a = zero;
  }
  return sum;
}

runtime::Recording rec(const std::vector<std::string>& cols, const std::vector<std::vector<double>>& data) {
  runtime::Recording r;
  r.path = "synthetic";
  r.columns = cols;
  r.data = data;
  return r;
}

}  // namespace

TEST(Itae, IntegralMatchesClosedFormsOnSyntheticSignals) {
  const auto t = grid(6.0, 1e-3);
  std::vector<double> e1, e2;
  for (double x : t) {
    e1.push_back(0.3 * std::exp(-1.5 * x));
    e2.push_back(std::cos(2.0 * x));  // changes sign: the split at the crossings matters
  }
  // Piecewise-linear interpolation of e: O(h²) relative error, about 2e-7 at h = 1 ms.
  EXPECT_NEAR(runtime::itae_integral(t, e1), 0.3 * closed_exp(1.5, 6.0), 1e-6 * 0.3 * closed_exp(1.5, 6.0));
  EXPECT_NEAR(runtime::itae_integral(t, e2), closed_abs_cos(2.0, 6.0), 1e-6 * closed_abs_cos(2.0, 6.0));
  // The absolute value is what is integrated: the signed integral is far smaller.
  double signed_sum = 0;
  for (std::size_t i = 1; i < t.size(); ++i) signed_sum += 0.5 * (t[i] - t[i - 1]) * (t[i] * e2[i] + t[i - 1] * e2[i - 1]);
  EXPECT_GT(runtime::itae_integral(t, e2), 3.0 * std::abs(signed_sum));
}

TEST(Itae, ExactForPiecewiseLinearErrorsWithSignChange) {
  // e = 1 − t on [0, 2]: ∫ t |1 − t| dt = ∫₀¹ (t − t²) + ∫₁² (t² − t) = 1/6 + 5/6 = 1.
  EXPECT_NEAR(runtime::itae_integral({0.0, 2.0}, {1.0, -1.0}), 1.0, 1e-15);
  EXPECT_NEAR(runtime::itae_integral({0.0, 1.0, 2.0}, {1.0, 0.0, -1.0}), 1.0, 1e-15);
  EXPECT_EQ(runtime::itae_integral({1.0}, {5.0}), 0.0);
  EXPECT_THROW(runtime::itae_integral({0.0, 1.0}, {1.0}), std::invalid_argument);
  EXPECT_THROW(runtime::itae_integral({1.0, 0.0}, {1.0, 1.0}), std::invalid_argument);
  EXPECT_THROW(runtime::itae_integral({0.0, 1.0}, {1.0, std::nan("")}), std::invalid_argument);
}

TEST(Itae, FromRecordingsSumsPositionAndForceTerms) {
  // e_m = x_m1 − x_s1 = 0.3 e^{−1.5 t}, e_f = F_m − F_e = cos 2t.
  const auto t = grid(6.0, 1e-3);
  std::vector<double> xm, fm, xs, fe;
  for (double x : t) {
    xs.push_back(0.1 * std::sin(x));
    xm.push_back(xs.back() + 0.3 * std::exp(-1.5 * x));
    fm.push_back(1.0);
    fe.push_back(1.0 - std::cos(2.0 * x));
  }
  const auto master = rec({"t_s", "x_m1", "F_m"}, {t, xm, fm});
  const auto slave = rec({"t_s", "x_s1", "F_e"}, {t, xs, fe});
  const runtime::ItaeParts p = runtime::itae_parts(runtime::tracking_errors(master, slave));
  const double want_p = 0.3 * closed_exp(1.5, 6.0), want_f = closed_abs_cos(2.0, 6.0);
  EXPECT_NEAR(p.position, want_p, 1e-6 * want_p);
  EXPECT_NEAR(p.force, want_f, 1e-6 * want_f);
  EXPECT_NEAR(runtime::itae(master, slave), want_p + want_f, 1e-6 * (want_p + want_f));
}

TEST(Itae, LaterErrorsWeighMore) {
  // The same error pulse late in the run costs more (the t weight of Eq 6.51).
  const auto t = grid(4.0, 1e-2);
  std::vector<double> early, late;
  for (double x : t) {
    early.push_back(x < 1.0 ? 1.0 : 0.0);
    late.push_back(x >= 3.0 ? 1.0 : 0.0);
  }
  EXPECT_GT(runtime::itae_integral(t, late), 4.0 * runtime::itae_integral(t, early));
}

TEST(Itae, SlaveOnAnotherTimeGridIsInterpolated) {
  const auto tm = grid(2.0, 1e-3);
  std::vector<double> ts;
  for (double x : grid(2.0, 1e-3)) ts.push_back(x + 0.0004);  // offset sampling
  std::vector<double> xm, fm, xs, fe;
  for (double x : tm) {
    xm.push_back(x);  // e_m = x_m − x_s = 0.5 t
    fm.push_back(2.0);
  }
  for (double x : ts) {
    xs.push_back(0.5 * x);
    fe.push_back(2.0);
  }
  const auto e = runtime::tracking_errors(rec({"t_s", "x_m1", "F_m"}, {tm, xm, fm}), rec({"t_s", "x_s1", "F_e"}, {ts, xs, fe}));
  ASSERT_GT(e.t.size(), 1000u);
  EXPECT_GE(e.t.front(), ts.front());  // master samples before the slave's first are dropped
  for (std::size_t i = 0; i < e.t.size(); ++i) {
    EXPECT_NEAR(e.e_m[i], 0.5 * e.t[i], 1e-12);
    EXPECT_NEAR(e.e_f[i], 0.0, 1e-12);
  }
  EXPECT_THROW(runtime::tracking_errors(rec({"t_s", "x_m1"}, {tm, xm}), rec({"t_s", "x_s1", "F_e"}, {ts, xs, fe})),
               std::runtime_error);
}
