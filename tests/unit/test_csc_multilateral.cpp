// Generalized CSC for k masters × l slaves (thesis Ch 11, Appendix B): published gains
// (eq11.20, unique: false) and the Appendix B matrix (appB.2) of tests/reference/gains.yaml;
// the closed loop built HERE from the plants and the laws Eq (11.2)/(11.4)/(11.5) in the
// physical state x = (x1, x2 per node) — delay-free, Taylor-delayed (implicit M x' = N x) and
// with the true per-link delays (RK4 with history) — independently of the design code;
// steady-state invariants (s_s → A s_m, x_s1 → λ_s⁻¹ A λ_m x_m1, Fig 11.5: F_r = 0.1 Σ F_e);
// perturbed gains and delays that must fail; the Lyapunov LMI of Eq (B.1) feasible and
// infeasible; solver options (product condition, Taylor design, index / guess, search mode).
#include <gtest/gtest.h>
#include <yaml-cpp/yaml.h>

#include <Eigen/Dense>
#include <algorithm>
#include <cmath>
#include <complex>
#include <string>
#include <vector>

#include "design/csc_multilateral.hpp"
#include "support/reference.hpp"

using namespace csc;
using design::CscMultilateralGains;
using design::CscMultilateralParams;
using Eigen::MatrixXd;
using Eigen::VectorXcd;
using Eigen::VectorXd;

namespace {

MatrixXd mat(const YAML::Node& n) {
  const auto rows = n.size(), cols = n[0].size();
  MatrixXd M(rows, cols);
  for (std::size_t i = 0; i < rows; ++i)
    for (std::size_t j = 0; j < cols; ++j) M(static_cast<Eigen::Index>(i), static_cast<Eigen::Index>(j)) = n[i][j].as<double>();
  return M;
}
VectorXd vec(const YAML::Node& n) {
  VectorXd v(static_cast<Eigen::Index>(n.size()));
  for (std::size_t i = 0; i < n.size(); ++i) v(static_cast<Eigen::Index>(i)) = n[i].as<double>();
  return v;
}

CscMultilateralParams params_from(const YAML::Node& c) {
  const YAML::Node p = c["params"];
  CscMultilateralParams P;
  P.alpha = mat(p["alpha"]);
  const int l = static_cast<int>(P.alpha.rows()), k = static_cast<int>(P.alpha.cols());
  P.masters.assign(k, {p["a_m1"].as<double>(), p["a_m2"].as<double>(), p["b_m"].as<double>()});
  P.slaves.assign(l, {p["a_s1"].as<double>(), p["a_s2"].as<double>(), p["b_s"].as<double>()});
  P.k_e = vec(p["k_e"]);
  P.k_f = MatrixXd::Constant(k, l, p["k_f"].as<double>());
  P.T_m = MatrixXd::Constant(k, l, p["T"].as<double>());
  P.T_s = MatrixXd::Constant(l, k, p["T"].as<double>());
  P.p = vec(p["p"]);
  P.q = vec(p["q"]);
  P.lambda_m = VectorXd::Ones(k);
  P.lambda_s = VectorXd::Ones(l);
  return P;
}

CscMultilateralGains printed_gains(const YAML::Node& c) {
  const YAML::Node g = c["gains"];
  CscMultilateralGains G;
  G.G_s = mat(g["G_s"]);
  G.k_m = vec(g["k_m"]);
  G.k_s = vec(g["k_s"]);
  G.r_s = mat(g["r_s"]);
  return G;
}

bool close_printed(double computed, double printed) {
  const double d = std::abs(computed - printed);
  return d <= 1e-3 * std::abs(printed) || (std::abs(printed) < 1e-2 && d <= 1e-3);
}
bool close_all(const MatrixXd& computed, const MatrixXd& printed) {
  if (computed.rows() != printed.rows() || computed.cols() != printed.cols()) return false;
  for (Eigen::Index i = 0; i < printed.size(); ++i)
    if (!close_printed(computed.data()[i], printed.data()[i])) return false;
  return true;
}
bool matches(const CscMultilateralGains& g, const CscMultilateralGains& printed) {
  return close_all(g.k_m, printed.k_m) && close_all(g.k_s, printed.k_s) && close_all(g.r_s, printed.r_s) &&
         close_all(g.G_s, printed.G_s);
}

// The Appendix B delays: T_mi^i = 0.1, T_si^i = 0.3, T_mi^j = T_si^j = 0.2 (i != j).
void appendix_b_delays(CscMultilateralParams& P) {
  P.T_m = MatrixXd::Constant(2, 2, 0.2);
  P.T_s = MatrixXd::Constant(2, 2, 0.2);
  P.T_m.diagonal().setConstant(0.1);
  P.T_s.diagonal().setConstant(0.3);
}

// ---- The independent closed loop, from Eq (11.2), (11.3), (11.4), (11.5) -------------------
// State: masters (x1, x2) at 2j, slaves at 2k + 2j. Delayed composite s(t − T) enters as
//   s − T s'  (Taylor, Eq 11.8: implicit terms in M)  or  0-delay (T ignored).
struct XLoop {
  MatrixXd M, N, G;  // M x' = N x + G F_m
};

XLoop x_loop(const CscMultilateralParams& P, const CscMultilateralGains& g, bool taylor) {
  const int k = P.k(), l = P.l(), n = 2 * (k + l);
  XLoop L{MatrixXd::Identity(n, n), MatrixXd::Zero(n, n), MatrixXd::Zero(n, k)};
  auto xm = [&](int j) { return 2 * j; };
  auto xs = [&](int j) { return 2 * k + 2 * j; };
  // s = x2 + λ x1 of a node whose x1 index is i0: row vector over the state.
  auto add_s = [&](MatrixXd& T, int row, int i0, double lambda, double w) {
    T(row, i0) += w * lambda;
    T(row, i0 + 1) += w;
  };
  for (int j = 0; j < k; ++j) {
    const auto& m = P.masters[j];
    const double lam = P.lambda_m(j);
    const int r = xm(j) + 1;
    L.N(xm(j), xm(j) + 1) = 1.0;  // x1' = x2
    // x2' = a1 x1 + a2 x2 + b u,  b u = −a1 x1 − (a2 + λ) x2 + k_m s_m + b Σ r_m s_s(t−T) + b F_m
    L.N(r, xm(j)) += m.a1 - m.a1;
    L.N(r, xm(j) + 1) += m.a2 - (m.a2 + lam);
    add_s(L.N, r, xm(j), lam, g.k_m(j));
    // r_m = k_f k_e from the parameters, not from the design code
    for (int i = 0; i < l; ++i) {
      const double rm = P.k_f(j, i) * P.k_e(i);
      add_s(L.N, r, xs(i), P.lambda_s(i), m.b * rm);
      if (taylor) {  // − T s_s' = −T (x_s2' + λ x_s1'): to the left-hand side
        L.M(r, xs(i) + 1) += m.b * rm * P.T_m(j, i);
        L.M(r, xs(i)) += m.b * rm * P.T_m(j, i) * P.lambda_s(i);
      }
    }
    L.G(r, j) = m.b;
  }
  for (int j = 0; j < l; ++j) {
    const auto& s = P.slaves[j];
    const double lam = P.lambda_s(j);
    const int r = xs(j) + 1;
    L.N(xs(j), xs(j) + 1) = 1.0;
    L.N(r, xs(j) + 1) += s.a2 - (s.a2 + lam);
    add_s(L.N, r, xs(j), lam, g.k_s(j));
    for (int i = 0; i < k; ++i) {
      add_s(L.N, r, xm(i), P.lambda_m(i), s.b * g.r_s(j, i));
      if (taylor) {
        L.M(r, xm(i) + 1) += s.b * g.r_s(j, i) * P.T_s(j, i);
        L.M(r, xm(i)) += s.b * g.r_s(j, i) * P.T_s(j, i) * P.lambda_m(i);
      }
      L.G(r, i) = s.b * g.G_s(j, i);  // F_m(t − T) ≈ F_m (Eq 11.8)
    }
  }
  return L;
}

VectorXcd x_loop_eigenvalues(const XLoop& L) {
  return Eigen::EigenSolver<MatrixXd>(L.M.partialPivLu().solve(L.N), false).eigenvalues();
}

// Every expected eigenvalue is matched by a distinct computed one within tol (relative).
bool spectrum_contains(const VectorXcd& computed, const std::vector<std::complex<double>>& expected, double tol) {
  std::vector<bool> used(static_cast<std::size_t>(computed.size()), false);
  for (const auto& e : expected) {
    bool found = false;
    for (Eigen::Index i = 0; i < computed.size() && !found; ++i)
      if (!used[static_cast<std::size_t>(i)] && std::abs(computed(i) - e) <= tol * std::max(1.0, std::abs(e))) {
        used[static_cast<std::size_t>(i)] = true;
        found = true;
      }
    if (!found) return false;
  }
  return true;
}

std::vector<std::complex<double>> designed_spectrum(const CscMultilateralParams& P) {
  std::vector<std::complex<double>> e;
  for (Eigen::Index i = 0; i < P.p.size(); ++i) e.emplace_back(-P.p(i), 0.0);
  for (Eigen::Index i = 0; i < P.q.size(); ++i) e.emplace_back(-P.q(i), 0.0);
  for (Eigen::Index i = 0; i < P.lambda_m.size(); ++i) e.emplace_back(-P.lambda_m(i), 0.0);
  for (Eigen::Index i = 0; i < P.lambda_s.size(); ++i) e.emplace_back(-P.lambda_s(i), 0.0);
  return e;
}

// The true delayed loop x' = N0 x + Σ (delayed couplings) + G F_m(t − T), integrated by RK4
// (h = 1 ms; delayed states linearly interpolated in the stored history; zero history and
// F_m = const from t = 0, sent through the delay like every other signal).
VectorXd simulate(const CscMultilateralParams& P, const CscMultilateralGains& g, const VectorXd& F, double t_end) {
  const int k = P.k(), l = P.l(), n = 2 * (k + l);
  const XLoop L0 = x_loop(P, g, false);
  const double h = 1e-3;
  // Couplings to delay: entries of N0 in the master rows from slave states (T_m), in the slave
  // rows from master states (T_s); the force input to slaves (T_s).
  MatrixXd Nloc = L0.N;
  struct Term {
    int row, col;
    double w, tau;
  };
  std::vector<Term> terms;
  for (int j = 0; j < k; ++j)
    for (int i = 0; i < l; ++i)
      for (int c = 0; c < 2; ++c) {
        const int row = 2 * j + 1, col = 2 * k + 2 * i + c;
        terms.push_back({row, col, L0.N(row, col), P.T_m(j, i)});
        Nloc(row, col) = 0;
      }
  for (int j = 0; j < l; ++j)
    for (int i = 0; i < k; ++i)
      for (int c = 0; c < 2; ++c) {
        const int row = 2 * k + 2 * j + 1, col = 2 * i + c;
        terms.push_back({row, col, L0.N(row, col), P.T_s(j, i)});
        Nloc(row, col) = 0;
      }
  std::vector<VectorXd> hist;  // x at t = 0, h, 2h, …
  VectorXd x = VectorXd::Zero(n);
  hist.push_back(x);
  auto past = [&](double t) -> VectorXd {  // x(t) for t ≤ current, 0 before 0
    if (t <= 0) return VectorXd::Zero(n);
    const double u = t / h;
    const auto i = static_cast<std::size_t>(std::floor(u));
    if (i + 1 >= hist.size()) return hist.back();
    const double f = u - static_cast<double>(i);
    return (1 - f) * hist[i] + f * hist[i + 1];
  };
  auto rhs = [&](double t, const VectorXd& xn) {
    VectorXd d = Nloc * xn;
    for (const auto& tm : terms) d(tm.row) += tm.w * past(t - tm.tau)(tm.col);
    for (int j = 0; j < k; ++j) d(2 * j + 1) += L0.G(2 * j + 1, j) * F(j);
    for (int j = 0; j < l; ++j)
      for (int i = 0; i < k; ++i)
        if (t - P.T_s(j, i) >= 0) d(2 * k + 2 * j + 1) += L0.G(2 * k + 2 * j + 1, i) * F(i);
    return d;
  };
  const int steps = static_cast<int>(std::lround(t_end / h));
  for (int s = 0; s < steps; ++s) {
    const double t = s * h;
    // delays ≥ h: the interpolated history at the stage times is already stored
    const VectorXd k1 = rhs(t, x), k2 = rhs(t + h / 2, x + h / 2 * k1), k3 = rhs(t + h / 2, x + h / 2 * k2),
                   k4 = rhs(t + h, x + h * k3);
    x += h / 6 * (k1 + 2 * k2 + 2 * k3 + k4);
    hist.push_back(x);
  }
  return x;
}

// Composite variables and positions of a physical state.
struct Split {
  VectorXd s_m, s_s, x_m1, x_s1;
};
Split split(const CscMultilateralParams& P, const VectorXd& x) {
  const int k = P.k(), l = P.l();
  Split s{VectorXd(k), VectorXd(l), VectorXd(k), VectorXd(l)};
  for (int j = 0; j < k; ++j) {
    s.x_m1(j) = x(2 * j);
    s.s_m(j) = x(2 * j + 1) + P.lambda_m(j) * x(2 * j);
  }
  for (int j = 0; j < l; ++j) {
    s.x_s1(j) = x(2 * k + 2 * j);
    s.s_s(j) = x(2 * k + 2 * j + 1) + P.lambda_s(j) * x(2 * k + 2 * j);
  }
  return s;
}

double rel_err(const VectorXd& a, const VectorXd& b) { return (a - b).norm() / std::max(1e-12, b.norm()); }

double max_eig_sym(const MatrixXd& M) {
  return Eigen::SelfAdjointEigenSolver<MatrixXd>(0.5 * (M + M.transpose())).eigenvalues().maxCoeff();
}
double min_eig_sym(const MatrixXd& M) {
  return Eigen::SelfAdjointEigenSolver<MatrixXd>(0.5 * (M + M.transpose())).eigenvalues().minCoeff();
}

// The 1×3 set-up of Section 11.3 (Eq 11.21 withheld): p = 1.6, q = 4, 6, 10, k_e = 10, 20, 30,
// unity authority, k_f = 0.1, delays T_m1^j = T_sj^1 = 0.1, 0.15, 0.2 s.
CscMultilateralParams one_by_three() {
  CscMultilateralParams P;
  P.masters.assign(1, {0.0, -7.1429, 0.2656});
  P.slaves.assign(3, {0.0, -6.25, 0.2729});
  P.alpha = MatrixXd::Ones(3, 1);
  P.k_e = (VectorXd(3) << 10, 20, 30).finished();
  P.k_f = MatrixXd::Constant(1, 3, 0.1);
  P.T_m = (MatrixXd(1, 3) << 0.1, 0.15, 0.2).finished();
  P.T_s = P.T_m.transpose();
  P.p = (VectorXd(1) << 1.6).finished();
  P.q = (VectorXd(3) << 4, 6, 10).finished();
  P.lambda_m = VectorXd::Ones(1);
  P.lambda_s = VectorXd::Ones(3);
  return P;
}

}  // namespace

// ---- eq11.20 ------------------------------------------------------------------------------

TEST(CscMultilateral, Eq11_20PerBlockHasFourDistinctSolutionsAmongThemThePrintedSet) {
  const YAML::Node c = test::reference_case("eq11.20");
  ASSERT_FALSE(c["unique"].as<bool>());
  const CscMultilateralParams P = params_from(c);
  const design::CscMultilateralDesign d = design::design_csc_multilateral(P);
  EXPECT_TRUE(d.complete) << d.search;
  ASSERT_EQ(d.solutions.size(), 4u) << d.search;
  int printed = 0;
  for (std::size_t i = 0; i < d.solutions.size(); ++i) {
    const auto& s = d.solutions[i];
    EXPECT_LT(s.residual, 1e-9);
    // independently: the delay-free loop from the laws has the designed spectrum
    EXPECT_TRUE(spectrum_contains(x_loop_eigenvalues(x_loop(P, s.gains, false)), designed_spectrum(P), 1e-6))
        << "solution " << i;
    for (std::size_t j = 0; j < i; ++j)
      EXPECT_GT((s.gains.k_m - d.solutions[j].gains.k_m).norm() + (s.gains.k_s - d.solutions[j].gains.k_s).norm() +
                    (s.gains.r_s - d.solutions[j].gains.r_s).norm(),
                1e-6);
    if (matches(s.gains, printed_gains(c))) ++printed;
  }
  EXPECT_EQ(printed, 1) << "the printed Eq (11.20) set must be exactly one of the returned solutions";
  // G_s = B_s⁻¹ A B_m is the same for all (delays discarded)
  EXPECT_TRUE(close_all(d.chosen_solution().gains.G_s, printed_gains(c).G_s));
  // r_m = k_f k_e
  EXPECT_NEAR(d.chosen_solution().gains.r_m(0, 1), 2.0, 1e-15);
}

TEST(CscMultilateral, Eq11_20ProductConditionHasEightSolutions) {
  const YAML::Node c = test::reference_case("eq11.20");
  const CscMultilateralParams P = params_from(c);
  design::CscMultilateralOptions o;
  o.condition = design::PoleCondition::Product;
  const auto d = design::design_csc_multilateral(P, o);
  EXPECT_TRUE(d.complete) << d.search;
  ASSERT_EQ(d.solutions.size(), 8u) << d.search;
  int printed = 0;
  for (const auto& s : d.solutions) {
    EXPECT_LT(s.residual, 1e-9);
    // the product of the block polynomials is (s+2)(s+4)(s+10)^2: the whole loop has that spectrum
    EXPECT_TRUE(spectrum_contains(x_loop_eigenvalues(x_loop(P, s.gains, false)), designed_spectrum(P), 1e-6));
    if (matches(s.gains, printed_gains(c))) ++printed;
  }
  EXPECT_EQ(printed, 1);
  for (std::size_t i = 0; i < d.solutions.size(); ++i)
    for (std::size_t j = 0; j < i; ++j)
      EXPECT_GT((design::csc_multilateral_residuals(P, d.solutions[i].gains, design::PoleCondition::Product, 0) -
                 design::csc_multilateral_residuals(P, d.solutions[j].gains, design::PoleCondition::Product, 0))
                        .norm() +
                    (d.solutions[i].gains.k_m - d.solutions[j].gains.k_m).norm() +
                    (d.solutions[i].gains.k_s - d.solutions[j].gains.k_s).norm(),
                1e-6);
}

TEST(CscMultilateral, PrintedGainsSatisfyTheConditionsAndPerturbationsDoNot) {
  const YAML::Node c = test::reference_case("eq11.20");
  const CscMultilateralParams P = params_from(c);
  CscMultilateralGains g = printed_gains(c);
  g.r_m = design::csc_multilateral_r_m(P);
  // 4-digit print: residuals of order 1e-4, far below a perturbed gain's
  const double printed = design::csc_multilateral_residuals(P, g, design::PoleCondition::PerBlock, 0).cwiseAbs().maxCoeff();
  EXPECT_LT(printed, 2e-4);
  for (int which = 0; which < 4; ++which) {
    CscMultilateralGains h = g;
    if (which == 0) h.k_m(0) *= 1.01;
    if (which == 1) h.k_s(1) *= 1.01;
    if (which == 2) h.r_s(0, 1) *= 1.01;
    if (which == 3) h.G_s(1, 0) *= 1.01;
    EXPECT_GT(design::csc_multilateral_residuals(P, h, design::PoleCondition::PerBlock, 0).cwiseAbs().maxCoeff(),
              10 * printed)
        << which;
  }
}

// ---- appB.2 -------------------------------------------------------------------------------

TEST(CscMultilateral, AppendixB2TaylorMatrixFromTheLawsReproducesThePrint) {
  const YAML::Node c = test::reference_case("eq11.20");
  CscMultilateralParams P = params_from(c);
  const auto d = design::design_csc_multilateral(P);
  const design::CscMultilateralSolution* sol = nullptr;
  for (const auto& s : d.solutions)
    if (matches(s.gains, printed_gains(c))) sol = &s;
  ASSERT_NE(sol, nullptr);
  appendix_b_delays(P);
  std::vector<std::complex<double>> expected;
  for (const auto& e : test::reference_case("appB.2")["expected"]["eigenvalues"]) {
    std::string s = e.as<std::string>();
    const auto pos = s.find_first_of("+-", 1);
    if (pos == std::string::npos) {
      expected.emplace_back(std::stod(s), 0.0);
    } else {
      std::string im = s.substr(pos);
      im.pop_back();  // 'j'
      expected.emplace_back(std::stod(s.substr(0, pos)), std::stod(im));
    }
  }
  ASSERT_EQ(expected.size(), 4u);
  // (1) the design code's Ã (Eq 11.17 at the Appendix B delays)
  const auto st = design::csc_multilateral_stability(P, sol->gains, true);
  EXPECT_TRUE(spectrum_contains(st.eigenvalues, expected, 1e-3)) << st.eigenvalues.transpose();
  // (2) the independent Taylor-delayed physical loop from the laws: the same four plus −λ
  std::vector<std::complex<double>> with_lambda = expected;
  for (int i = 0; i < 4; ++i) with_lambda.emplace_back(-1.0, 0.0);
  EXPECT_TRUE(spectrum_contains(x_loop_eigenvalues(x_loop(P, sol->gains, true)), with_lambda, 1e-3));
  // (3) the matrix entries of Eq (B.2) as printed in Appendix B
  MatrixXd B2(4, 4);
  B2 << -8.1069, 0.2066, 0.7583, 1.5217, 3.0295, -2.1322, 0.8564, 0.8796, -12.9114, 0.7136, -3.4446, 0.5139, -5.0248,
      2.1746, -1.6064, -11.5093;
  EXPECT_LT((st.At - B2).cwiseAbs().maxCoeff(), 2e-3 * B2.cwiseAbs().maxCoeff()) << st.At;
  // (4) the printed second block row of Eq (11.13) (signs as printed) does not give Eq (B.2)
  {
    const int k = 2, l = 2;
    const double bm = P.masters[0].b, bs = P.slaves[0].b;
    const MatrixXd I = MatrixXd::Identity(2, 2);
    const MatrixXd Km = sol->gains.k_m.asDiagonal(), Ks = sol->gains.k_s.asDiagonal();
    const MatrixXd BmRm = bm * sol->gains.r_m, BsRs = bs * sol->gains.r_s, BsGs = bs * sol->gains.G_s;
    const MatrixXd Dm = P.T_m.cwiseProduct(BmRm), Ds = P.T_s.cwiseProduct(BsRs);
    const MatrixXd X = (I - Dm * Ds).inverse(), Y = (I - Ds * Dm).inverse();
    const MatrixXd A11 = X * Km - Dm * Y * BsRs, A12 = X * BmRm - Dm * Y * Ks;
    const MatrixXd& Al = P.alpha;
    for (double sign : {+1.0, -1.0}) {  // +1: corrected, −1: as printed
      const MatrixXd A21 = -Ds * X * Km + sign * Y * BsRs, A22 = -Ds * X * BmRm + sign * Y * Ks;
      MatrixXd At(4, 4);
      At.topLeftCorner(k, k) = A11 + A12 * Al;
      At.topRightCorner(k, l) = A12;
      At.bottomLeftCorner(l, k) = (A21 - Al * A11) + (A22 - Al * A12) * Al;
      At.bottomRightCorner(l, l) = A22 - Al * A12;
      const double dev = (At - B2).cwiseAbs().maxCoeff();
      if (sign > 0)
        EXPECT_LT(dev, 2e-3 * B2.cwiseAbs().maxCoeff());
      else
        EXPECT_GT(dev, 1.0) << "the printed signs unexpectedly reproduce Eq (B.2)";
    }
    (void)BsGs;
  }
  // (5) Eq (B.1): feasible, certificate checked here
  ASSERT_TRUE(st.lmi.has_value());
  ASSERT_TRUE(st.lmi->feasible) << st.lmi->reason;
  const MatrixXd& Pc = st.lmi->X.at(0);
  EXPECT_GT(min_eig_sym(Pc), 0.0);
  EXPECT_LT(max_eig_sym(st.At.transpose() * Pc + Pc * st.At), 0.0);
  // a perturbed delay moves the spectrum away from the print
  CscMultilateralParams Q = P;
  Q.T_s(0, 0) = 0.33;
  EXPECT_FALSE(spectrum_contains(design::csc_multilateral_stability(Q, sol->gains, false).eigenvalues, expected, 1e-3));
}

TEST(CscMultilateral, LmiInfeasibleWhenTheDelaysMakeTheTaylorModelUnstable) {
  const YAML::Node c = test::reference_case("eq11.20");
  CscMultilateralParams P = params_from(c);
  const auto d = design::design_csc_multilateral(P);
  const auto g = d.chosen_solution().gains;
  appendix_b_delays(P);
  ASSERT_TRUE(design::csc_multilateral_stability(P, g, true).lmi->feasible);
  // grow the delays until the Taylor model is no longer Hurwitz
  double f = 1.0;
  design::CscMultilateralStability st;
  for (; f < 40; f *= 1.25) {
    CscMultilateralParams Q = P;
    Q.T_m *= f;
    Q.T_s *= f;
    st = design::csc_multilateral_stability(Q, g, false);
    if (!st.hurwitz && std::isfinite(st.spectral_abscissa) && st.spectral_abscissa > 0.05) {
      st = design::csc_multilateral_stability(Q, g, true);
      break;
    }
  }
  ASSERT_LT(f, 40) << "no unstable delay scale found";
  ASSERT_TRUE(st.lmi.has_value());
  EXPECT_FALSE(st.lmi->feasible) << st.lmi->reason;
  EXPECT_LE(st.lmi->margin, design::LmiOptions{}.tolerance);
  EXPECT_NE(st.reason.find("infeasible"), std::string::npos) << st.reason;
  // independently: the Taylor-delayed physical loop at that delay has a root in Re s > 0
  CscMultilateralParams Q = P;
  Q.T_m *= f;
  Q.T_s *= f;
  EXPECT_GT(x_loop_eigenvalues(x_loop(Q, g, true)).real().maxCoeff(), 0.0);
}

// ---- steady state and the true delayed loop ------------------------------------------------

TEST(CscMultilateral, TwoByTwoWithTrueDelaysSlavesTrackTheWeightedMasters) {
  const YAML::Node c = test::reference_case("eq11.20");
  CscMultilateralParams P = params_from(c);
  P.lambda_m << 1.0, 1.5;  // motion scaling: x_s1 → λ_s⁻¹ A λ_m x_m1
  P.lambda_s << 2.0, 1.0;
  const auto d = design::design_csc_multilateral(P);
  appendix_b_delays(P);
  const auto g = d.chosen_solution().gains;
  const VectorXd F = (VectorXd(2) << 1.0, 0.4).finished();
  const Split s = split(P, simulate(P, g, F, 20.0));
  EXPECT_LT(rel_err(s.s_s, P.alpha * s.s_m), 1e-4) << s.s_s.transpose() << " vs " << (P.alpha * s.s_m).transpose();
  const VectorXd x_ref = P.lambda_s.cwiseInverse().asDiagonal() * P.alpha * P.lambda_m.asDiagonal() * s.x_m1;
  EXPECT_LT(rel_err(s.x_s1, x_ref), 1e-4);
  EXPECT_GT(s.x_m1.norm(), 1e-3);  // something moved
  // the composite-model steady state of the design code agrees with the simulation
  const auto ss = design::csc_multilateral_steady_state(P, g, F);
  EXPECT_LT(rel_err(ss.x_m1, s.x_m1), 1e-4);
  EXPECT_LT(rel_err(ss.x_s1, s.x_s1), 1e-4);
  // perturbed gains break the invariant
  for (int which = 0; which < 2; ++which) {
    CscMultilateralGains h = g;
    if (which == 0) h.r_s(1, 0) *= 1.05;
    if (which == 1) h.G_s(0, 1) *= 1.05;
    const Split t = split(P, simulate(P, h, F, 20.0));
    EXPECT_GT(rel_err(t.s_s, P.alpha * t.s_m), 1e-3) << which;
  }
}

TEST(CscMultilateral, OneByThreeReflectsATenthOfTheSummedEnvironmentForce) {
  const CscMultilateralParams P = one_by_three();
  const auto d = design::design_csc_multilateral(P);
  EXPECT_TRUE(d.complete);
  const auto& ch = d.chosen_solution();
  EXPECT_TRUE(ch.stability.hurwitz) << ch.stability.reason;
  ASSERT_TRUE(ch.stability.lmi.has_value());
  EXPECT_TRUE(ch.stability.lmi->feasible) << ch.stability.lmi->reason;
  EXPECT_LT(d.true_delay_abscissa, 0.0);
  const VectorXd F = VectorXd::Constant(1, 1.0);
  const Split s = split(P, simulate(P, ch.gains, F, 25.0));
  // F_r = Σ_j r_m^j s_s^j(t − T) at rest; F_e^j = k_e^j x_s1^j (Fig 11.5: F_r = 0.1 Σ F_e)
  double F_r = 0, F_e = 0;
  for (int j = 0; j < 3; ++j) {
    F_r += P.k_f(0, j) * P.k_e(j) * s.s_s(j);
    F_e += P.k_e(j) * s.x_s1(j);
  }
  EXPECT_NEAR(F_r / F_e, 0.1, 1e-4);
  EXPECT_LT(rel_err(s.x_s1, VectorXd::Constant(3, s.x_m1(0))), 1e-4);  // unity authority: x_s1 = x_m1
  // a perturbed k_s breaks tracking
  CscMultilateralGains h = ch.gains;
  h.k_s(2) *= 1.05;
  const Split t = split(P, simulate(P, h, F, 25.0));
  EXPECT_GT(rel_err(t.x_s1, VectorXd::Constant(3, t.x_m1(0))), 1e-3);
}

TEST(CscMultilateral, OneByThreeWithheldGainsAreTheSolutionReproducingEqB4) {
  // Eq (11.21) is withheld; Appendix B prints the Taylor-delayed Ã of the 1×3 case (Eq B.4).
  // Exactly one of the 3! = 6 real solutions reproduces it.
  const CscMultilateralParams P = one_by_three();
  const auto d = design::design_csc_multilateral(P);
  ASSERT_EQ(d.solutions.size(), 6u) << d.search;
  MatrixXd B4(4, 4);
  B4 << -1.6160, 0.5751, 1.1244, 3.0831, 0.6857, -6.5578, -1.5904, -4.3608, 0.4994, -0.7471, -5.0551, -4.0054, 2.4295,
      -1.4340, -2.8037, -16.7554;
  int hits = 0;
  for (const auto& s : d.solutions) {
    EXPECT_LT(s.residual, 1e-9);
    if ((s.stability.At - B4).cwiseAbs().maxCoeff() < 2e-3 * B4.cwiseAbs().maxCoeff()) {
      ++hits;
      // the independent Taylor-delayed physical loop has the spectrum of the printed matrix
      const VectorXcd e = Eigen::EigenSolver<MatrixXd>(B4, false).eigenvalues();
      std::vector<std::complex<double>> expected(e.data(), e.data() + e.size());
      for (int i = 0; i < 4; ++i) expected.emplace_back(-1.0, 0.0);
      EXPECT_TRUE(spectrum_contains(x_loop_eigenvalues(x_loop(P, s.gains, true)), expected, 1e-3));
      // Eq (B.5): the LMI is feasible for it
      ASSERT_TRUE(s.stability.lmi.has_value());
      EXPECT_TRUE(s.stability.lmi->feasible);
    }
  }
  EXPECT_EQ(hits, 1);
}

// ---- solver options ------------------------------------------------------------------------

TEST(CscMultilateral, TaylorDesignAssignsThePolesOfTheDelayedModel) {
  const YAML::Node c = test::reference_case("eq11.20");
  CscMultilateralParams P = params_from(c);
  appendix_b_delays(P);
  design::CscMultilateralOptions o;
  o.delays = design::DelayModel::Taylor;
  const auto d = design::design_csc_multilateral(P, o);
  EXPECT_FALSE(d.complete);
  ASSERT_GE(d.solutions.size(), 1u) << d.search;
  for (const auto& s : d.solutions) {
    EXPECT_LT(s.residual, 1e-9);
    // the independent Taylor-delayed loop from the laws has exactly the designed spectrum
    EXPECT_TRUE(spectrum_contains(x_loop_eigenvalues(x_loop(P, s.gains, true)), designed_spectrum(P), 1e-6));
    EXPECT_TRUE(s.stability.hurwitz);
  }
  // the delay-free design does not: its Taylor spectrum is that of Eq (B.2)
  const auto free = design::design_csc_multilateral(P);
  EXPECT_FALSE(spectrum_contains(x_loop_eigenvalues(x_loop(P, free.chosen_solution().gains, true)),
                                 designed_spectrum(P), 1e-3));
}

TEST(CscMultilateral, ChooseByIndexOrByInitialGuess) {
  const YAML::Node c = test::reference_case("eq11.20");
  const CscMultilateralParams P = params_from(c);
  const auto d = design::design_csc_multilateral(P);
  EXPECT_NE(d.rule.find("stable first"), std::string::npos);
  // rule: stable first, then gain norm
  for (std::size_t i = 1; i < d.solutions.size(); ++i) {
    const bool a = d.solutions[i - 1].stability.hurwitz, b = d.solutions[i].stability.hurwitz;
    EXPECT_TRUE(a >= b);
    if (a == b) EXPECT_LE(d.solutions[i - 1].gain_norm, d.solutions[i].gain_norm);
  }
  design::CscMultilateralOptions o;
  o.choose_index = 2;
  EXPECT_EQ(design::design_csc_multilateral(P, o).chosen, 2u);
  o.choose_index = 9;
  EXPECT_THROW(design::design_csc_multilateral(P, o), design::DesignError);
  design::CscMultilateralOptions g;
  g.initial_guess = printed_gains(c);
  const auto dg = design::design_csc_multilateral(P, g);
  EXPECT_TRUE(matches(dg.chosen_solution().gains, printed_gains(c)));
  EXPECT_EQ(dg.solutions.size(), 4u);
}

TEST(CscMultilateral, SearchBeyondTheExhaustiveSizeFindsASubsetOfTheExhaustiveSolutions) {
  // 3×3 (3!·3! = 36 assignments): exhaustive, then forced search
  CscMultilateralParams P;
  P.masters = {{0, -7.1429, 0.2656}, {0, -6.0, 0.3}, {0, -8.0, 0.25}};
  P.slaves = {{0, -6.25, 0.2729}, {0, -5.0, 0.3}, {0, -7.0, 0.26}};
  P.alpha = (MatrixXd(3, 3) << 0.5, 0.3, 0.2, 0.2, 0.6, 0.2, 0.1, 0.3, 0.6).finished();
  P.k_e = (VectorXd(3) << 20, 15, 25).finished();
  P.k_f = MatrixXd::Constant(3, 3, 0.1);
  P.T_m = MatrixXd::Constant(3, 3, 0.1);
  P.T_s = MatrixXd::Constant(3, 3, 0.15);
  P.p = (VectorXd(3) << 2, 5, 8).finished();
  P.q = (VectorXd(3) << 4, 7, 10).finished();
  P.lambda_m = VectorXd::Ones(3);
  P.lambda_s = VectorXd::Ones(3);
  const auto all = design::design_csc_multilateral(P);
  EXPECT_TRUE(all.complete) << all.search;
  EXPECT_NE(all.search.find("exhaustive"), std::string::npos);
  design::CscMultilateralOptions o;
  o.exhaustive_limit = 10;
  const auto some = design::design_csc_multilateral(P, o);
  EXPECT_FALSE(some.complete);
  EXPECT_NE(some.search.find("search"), std::string::npos) << some.search;
  ASSERT_GE(some.solutions.size(), 1u);
  EXPECT_LE(some.solutions.size(), all.solutions.size());
  for (const auto& s : some.solutions) {
    EXPECT_LT(s.residual, 1e-9);
    bool in = false;
    for (const auto& a : all.solutions)
      if ((a.gains.k_m - s.gains.k_m).norm() + (a.gains.k_s - s.gains.k_s).norm() < 1e-6) in = true;
    EXPECT_TRUE(in) << "search found a solution the exhaustive homotopy missed";
    EXPECT_TRUE(spectrum_contains(x_loop_eigenvalues(x_loop(P, s.gains, false)), designed_spectrum(P), 1e-6));
  }
}

TEST(CscMultilateral, AdditiveInverseEigenvalueProblemCountsAndResiduals) {
  // eig(diag(x) + V) = target: n! complex solutions; V = 0 has exactly the n! permutations
  const VectorXd t = (VectorXd(4) << -1, -2, -3, -5).finished();
  const auto r0 = design::additive_inverse_eigenvalues(MatrixXd::Zero(4, 4), t, true, 0, 3);
  EXPECT_TRUE(r0.complete);
  EXPECT_EQ(r0.paths, 24);
  EXPECT_EQ(r0.real.size(), 24u);
  MatrixXd V(3, 3);
  V << 0.3, -1.2, 0.4, 2.0, -0.5, 0.7, -0.3, 1.1, 0.2;
  const VectorXd t3 = (VectorXd(3) << -1, -4, -6).finished();
  const auto r = design::additive_inverse_eigenvalues(V, t3, true, 0, 1);
  EXPECT_TRUE(r.complete);
  EXPECT_EQ(r.finite_endpoints, 6);
  for (const auto& x : r.real) {
    MatrixXd M = V;
    M.diagonal() += x;
    VectorXd e = Eigen::EigenSolver<MatrixXd>(M, false).eigenvalues().real();
    std::sort(e.data(), e.data() + 3);
    EXPECT_NEAR(e(0), -6, 1e-8);
    EXPECT_NEAR(e(1), -4, 1e-8);
    EXPECT_NEAR(e(2), -1, 1e-8);
  }
}

TEST(CscMultilateral, BadInputAndAuthorityWarning) {
  const YAML::Node c = test::reference_case("eq11.20");
  CscMultilateralParams P = params_from(c);
  P.alpha(0, 0) = 0.8;  // row sums to 1.1: legitimate, warned
  const auto d = design::design_csc_multilateral(P);
  ASSERT_FALSE(d.warnings.empty());
  EXPECT_NE(d.warnings[0].find("sum to 1.1"), std::string::npos) << d.warnings[0];
  CscMultilateralParams Q = params_from(c);
  Q.p(0) = -2;
  EXPECT_THROW(design::design_csc_multilateral(Q), design::DesignError);
  Q = params_from(c);
  Q.alpha = MatrixXd::Ones(3, 2);
  EXPECT_THROW(design::design_csc_multilateral(Q), design::DesignError);
  Q = params_from(c);
  Q.slaves[1].b = 0;
  EXPECT_THROW(design::design_csc_multilateral(Q), design::DesignError);
  Q = params_from(c);
  Q.T_s(0, 1) = -0.1;
  EXPECT_THROW(design::design_csc_multilateral(Q), design::DesignError);
  CscMultilateralGains g = printed_gains(c);
  g.r_s.resize(1, 2);
  EXPECT_THROW(design::csc_multilateral_stability(params_from(c), g, false), design::DesignError);
}
