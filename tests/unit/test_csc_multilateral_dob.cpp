// Ch 12 design (design/csc_multilateral_dob): the eq12.29 case of tests/reference/gains.yaml
// (unique: false) with its observer gains Eq (12.30); the conditions in the notation of Ch 12
// (Eq 12.19–12.27, evaluated by csc_multilateral_dob_conditions) against the Ch 11 evaluation
// and against the closed loop built HERE from the laws; the observer polynomial Eq (12.11);
// perturbed gains that must fail; the 1×2 Qube design of Sec 12.3 (Eq 12.33 is withheld).
#include <gtest/gtest.h>
#include <yaml-cpp/yaml.h>

#include <Eigen/Dense>
#include <algorithm>
#include <cmath>
#include <complex>
#include <cstdio>
#include <string>
#include <vector>

#include "design/csc_multilateral_dob.hpp"
#include "support/reference.hpp"

using namespace csc;
using design::CscMultilateralGains;
using design::CscMultilateralParams;
using Eigen::MatrixXd;
using Eigen::VectorXd;

namespace {

MatrixXd mat(const YAML::Node& n) {
  MatrixXd M(static_cast<Eigen::Index>(n.size()), static_cast<Eigen::Index>(n[0].size()));
  for (std::size_t i = 0; i < n.size(); ++i)
    for (std::size_t j = 0; j < n[0].size(); ++j) M(static_cast<Eigen::Index>(i), static_cast<Eigen::Index>(j)) = n[i][j].as<double>();
  return M;
}
VectorXd vec(const YAML::Node& n) {
  VectorXd v(static_cast<Eigen::Index>(n.size()));
  for (std::size_t i = 0; i < n.size(); ++i) v(static_cast<Eigen::Index>(i)) = n[i].as<double>();
  return v;
}

design::CscMultilateralDobParams params_from(const YAML::Node& c) {
  const YAML::Node p = c["params"];
  design::CscMultilateralDobParams D;
  auto& P = D.control;
  const VectorXd am = vec(p["a_m2"]), bm = vec(p["b_m"]), as = vec(p["a_s2"]), bs = vec(p["b_s"]);
  for (Eigen::Index i = 0; i < am.size(); ++i) P.masters.push_back({0.0, am(i), bm(i)});
  for (Eigen::Index i = 0; i < as.size(); ++i) P.slaves.push_back({0.0, as(i), bs(i)});
  const int k = P.k(), l = P.l();
  P.lambda_m = VectorXd::Ones(k);
  P.lambda_s = VectorXd::Ones(l);
  P.alpha = mat(p["alpha"]);
  P.k_e = vec(p["k_e"]);
  P.k_f = MatrixXd::Constant(k, l, p["k_f"].as<double>());
  P.T_m = MatrixXd::Constant(k, l, p["T"].as<double>());
  P.T_s = MatrixXd::Constant(l, k, p["T"].as<double>());
  P.p = vec(p["p"]);
  P.q = vec(p["q"]);
  const VectorXd w = vec(p["observer_poly"]);
  D.observer_m = {design::ObserverPoly(w(0), w(1), w(2))};
  D.observer_s = D.observer_m;
  return D;
}

CscMultilateralGains printed_gains(const YAML::Node& c) {
  const YAML::Node g = c["gains"];
  CscMultilateralGains G;
  G.k_m = vec(g["k_m"]);
  G.k_s = vec(g["k_s"]);
  G.r_s = mat(g["r_s"]);
  G.G_s = mat(g["G_s"]);
  return G;
}

bool close(double a, double b) { return std::abs(a - b) <= 1e-3 * std::abs(b) + 1e-3; }
bool close_all(const MatrixXd& a, const MatrixXd& b) {
  if (a.rows() != b.rows() || a.cols() != b.cols()) return false;
  for (Eigen::Index i = 0; i < a.size(); ++i)
    if (!close(a.data()[i], b.data()[i])) return false;
  return true;
}
bool matches(const CscMultilateralGains& a, const CscMultilateralGains& b) {
  return close_all(a.k_m, b.k_m) && close_all(a.k_s, b.k_s) && close_all(a.r_s, b.r_s) && close_all(a.G_s, b.G_s);
}

// The delay-free closed loop built here from the plants and laws Eq (12.1)-(12.4) in the
// state z = (x1, x2, x̂1, x̂2, f̂) per node on the nominal plants. Without environment (f = 0)
// the observer errors are autonomous (Eq 12.10/12.17) and its spectrum is −p ∪ −q ∪ the
// observer roots; with the environment force −b k_e x_s1 lumped into f_s, f_s' depends on the
// state and the separation holds only approximately (the "slowly varying" assumption).
MatrixXd z_loop(const CscMultilateralParams& P, const CscMultilateralGains& g, const std::vector<Eigen::Vector3d>& Lm,
                const std::vector<Eigen::Vector3d>& Ls, bool environment) {
  const int k = P.k(), l = P.l(), n = 5 * (k + l);
  MatrixXd A = MatrixXd::Zero(n, n);
  // u as a row over z: u = U z
  auto node = [&](int idx, const model::JointModel& m, double lambda, double kz, const Eigen::Vector3d& L, double k_e,
                  MatrixXd& U /* 1×n, filled with the cross terms already */) {
    const int o = 5 * idx;
    // own terms of the law: (−a1 x̂1 − (a2 + λ) x̂2 + k ŝ − f̂)/b
    U(0, o + 2) += (-m.a1 + kz * lambda) / m.b;
    U(0, o + 3) += (-(m.a2 + lambda) + kz) / m.b;
    U(0, o + 4) += -1.0 / m.b;
    // plant x2' = a1 x1 + a2 x2 + b (u − k_e x1)
    A(o, o + 1) = 1.0;
    A(o + 1, o) += m.a1 - m.b * k_e;
    A(o + 1, o + 1) += m.a2;
    A.row(o + 1) += m.b * U.row(0);
    // observer: x̂1' = x̂2 + l1 e1, x̂2' = a1 x̂1 + a2 x̂2 + b u + l2 e1 + f̂, f̂' = l3 e1
    A(o + 2, o + 3) += 1.0;
    A(o + 2, o) += L(0);
    A(o + 2, o + 2) -= L(0);
    A(o + 3, o + 2) += m.a1 - L(1);
    A(o + 3, o) += L(1);
    A(o + 3, o + 3) += m.a2;
    A(o + 3, o + 4) += 1.0;
    A.row(o + 3) += m.b * U.row(0);
    A(o + 4, o) += L(2);
    A(o + 4, o + 2) -= L(2);
  };
  const MatrixXd r_m = design::csc_multilateral_r_m(P);
  for (int j = 0; j < k; ++j) {
    MatrixXd U = MatrixXd::Zero(1, n);
    for (int i = 0; i < l; ++i) {  // Σ r_m s_s^i, s_s from the slave's estimates
      const int o = 5 * (k + i);
      U(0, o + 3) += r_m(j, i);
      U(0, o + 2) += r_m(j, i) * P.lambda_s(i);
    }
    node(j, P.masters[j], P.lambda_m(j), g.k_m(j), Lm[j], 0.0, U);
  }
  for (int j = 0; j < l; ++j) {
    MatrixXd U = MatrixXd::Zero(1, n);
    for (int i = 0; i < k; ++i) {
      const int o = 5 * i;
      U(0, o + 3) += g.r_s(j, i);
      U(0, o + 2) += g.r_s(j, i) * P.lambda_m(i);
    }
    node(k + j, P.slaves[j], P.lambda_s(j), g.k_s(j), Ls[j], environment ? P.k_e(j) : 0.0, U);
  }
  return A;
}

bool spectrum_contains(const Eigen::VectorXcd& ev, const VectorXd& targets, double tol) {
  std::vector<bool> used(static_cast<std::size_t>(ev.size()), false);
  for (Eigen::Index t = 0; t < targets.size(); ++t) {
    bool found = false;
    for (Eigen::Index i = 0; i < ev.size() && !found; ++i)
      if (!used[i] && std::abs(ev(i) - std::complex<double>(targets(t), 0)) < tol * std::max(1.0, std::abs(targets(t)))) {
        used[i] = true;
        found = true;
      }
    if (!found) return false;
  }
  return true;
}

VectorXd designed_spectrum(const CscMultilateralParams& P) {
  VectorXd s(P.k() + P.l());
  s << -P.p, -P.q;
  return s;
}

}  // namespace

// ---- eq12.29 / eq12.30 ------------------------------------------------------------------------

TEST(CscMultilateralDob, Eq12_29PrintedSetIsAmongTheFourPerBlockSolutions) {
  const YAML::Node c = test::reference_case("eq12.29");
  ASSERT_EQ(c["architecture"].as<std::string>(), "csc_multilateral_dob");
  ASSERT_FALSE(c["unique"].as<bool>());
  const auto D = params_from(c);
  const auto d = design::design_csc_multilateral_dob(D);
  EXPECT_TRUE(d.control.complete) << d.control.search;
  // 4 = 2 × 2: per block, eig(a11) = −p and eig(a22) = −q are two 2×2 additive inverse
  // eigenvalue problems (Eq 12.26/12.27 at T = 0: a11 = K_m + B_m R_m α, a22 = K_s − α B_m R_m);
  // each has 2! = 2 complex solutions (Friedland), here both real, and R_s, G_s follow
  // uniquely (linearly) from Eq (12.23)/(12.24). The homotopy certifies the count.
  ASSERT_EQ(d.control.solutions.size(), 4u) << d.control.search;
  int printed = 0;
  const VectorXd spectrum = designed_spectrum(D.control);
  for (std::size_t i = 0; i < d.control.solutions.size(); ++i) {
    const auto& s = d.control.solutions[i];
    EXPECT_LT(s.residual, 1e-9);
    // the conditions in Ch 12 notation hold too
    EXPECT_LT(design::csc_multilateral_dob_residuals(D.control, s.gains, design::PoleCondition::PerBlock, 0.0)
                  .cwiseAbs()
                  .maxCoeff(),
              1e-9);
    // independently: the loop of plants, laws and observers written here has the designed spectrum
    const Eigen::VectorXcd ev = z_loop(D.control, s.gains, d.L_m, d.L_s, false).eigenvalues();
    EXPECT_TRUE(spectrum_contains(ev, spectrum, 1e-6)) << "solution " << i << ": " << ev.transpose();
    VectorXd obs = VectorXd::Constant(3 * (D.control.k() + D.control.l()), -30.0);
    EXPECT_TRUE(spectrum_contains(ev, obs, 1e-3)) << ev.transpose();  // (s + 30)³ splits at ~eps^(1/3)
    // with the environment lumped into f_s the loop is still stable, its spectrum moved
    const Eigen::VectorXcd eve = z_loop(D.control, s.gains, d.L_m, d.L_s, true).eigenvalues();
    EXPECT_LT(eve.real().maxCoeff(), 0.0) << "solution " << i;
    EXPECT_FALSE(spectrum_contains(eve, spectrum, 1e-6));
    for (std::size_t j = 0; j < i; ++j)
      EXPECT_GT((s.gains.k_m - d.control.solutions[j].gains.k_m).norm() +
                    (s.gains.k_s - d.control.solutions[j].gains.k_s).norm() +
                    (s.gains.r_s - d.control.solutions[j].gains.r_s).norm(),
                1e-6);
    if (matches(s.gains, printed_gains(c))) ++printed;
  }
  EXPECT_EQ(printed, 1) << "the printed Eq (12.29) set must be exactly one of the returned solutions";
  // Observer gains Eq (12.30)
  const YAML::Node g = c["gains"];
  ASSERT_EQ(d.L_m.size(), 2u);
  ASSERT_EQ(d.L_s.size(), 2u);
  for (int j = 0; j < 2; ++j) {
    const VectorXd lm = vec(g["L_m" + std::to_string(j + 1)]), ls = vec(g["L_s" + std::to_string(j + 1)]);
    for (int i = 0; i < 3; ++i) {
      EXPECT_NEAR(d.L_m[j](i), lm(i), 1e-3 * std::abs(lm(i))) << "L_m" << j + 1 << "(" << i << ")";
      EXPECT_NEAR(d.L_s[j](i), ls(i), 1e-3 * std::abs(ls(i))) << "L_s" << j + 1 << "(" << i << ")";
    }
  }
}

TEST(CscMultilateralDob, ObserverGainsPlaceThePrintedPolynomialOfEq12_11) {
  const auto D = params_from(test::reference_case("eq12.29"));
  for (const auto& m : D.control.masters) {
    const Eigen::Vector3d L = design::csc_multilateral_dob_observer_gains(m, D.observer_m[0]);
    // Eq (12.11) as printed, and the notes' closed form (a1 = 0)
    EXPECT_LT((design::csc_multilateral_dob_observer_poly(m, L) - Eigen::Vector3d(90, 2700, 27000)).norm(), 1e-9);
    EXPECT_NEAR(L(0), 90 + m.a2, 1e-12);
    EXPECT_NEAR(L(1), 2700 + m.a2 * L(0), 1e-9);
    EXPECT_NEAR(L(2), 27000, 1e-9);
    // a perturbed gain moves the polynomial
    Eigen::Vector3d Lp = L;
    Lp(1) *= 1.01;
    EXPECT_GT((design::csc_multilateral_dob_observer_poly(m, Lp) - Eigen::Vector3d(90, 2700, 27000)).norm(), 1.0);
  }
  // a1 ≠ 0 enters l2 (Eq 12.11): s³ + (l1 − a2) s² + (l2 − a1 − a2 l1) s + l3
  const model::JointModel m{-4.0, -2.0, 1.5};
  const Eigen::Vector3d L = design::csc_multilateral_dob_observer_gains(m, design::ObserverPoly(90, 2700, 27000));
  EXPECT_NEAR(L(1), 2700 + m.a1 + m.a2 * L(0), 1e-9);
  EXPECT_THROW(design::csc_multilateral_dob_observer_gains(m, design::ObserverPoly(-1, 2, 3)), design::DesignError);
}

TEST(CscMultilateralDob, Ch12ConditionsEqualTheCh11EvaluationWithDelays) {
  // Eq (12.19)-(12.27) (corrected: M_s = (I − b_rsT b_rmT)⁻¹ on the slave rows, α in a11) at
  // arbitrary gains and unequal per-link delays, against Ã of Eq (11.16)/(11.17) by LU.
  auto D = params_from(test::reference_case("eq12.29"));
  auto& P = D.control;
  P.T_m.resize(2, 2);
  P.T_m << 0.1, 0.2, 0.25, 0.05;
  P.T_s.resize(2, 2);
  P.T_s << 0.3, 0.2, 0.15, 0.1;
  CscMultilateralGains g;
  g.k_m = VectorXd(2);
  g.k_m << -3.1, -2.2;
  g.k_s = VectorXd(2);
  g.k_s << -1.7, -6.3;
  g.r_s = MatrixXd(2, 2);
  g.r_s << -2.1, 0.4, 5.2, 3.3;
  g.G_s = MatrixXd(2, 2);
  g.G_s << 0.5, 0.2, 0.6, 0.3;
  for (auto cond : {design::PoleCondition::PerBlock, design::PoleCondition::Product})
    for (double mu : {0.0, 0.5, 1.0}) {
      const VectorXd a = design::csc_multilateral_dob_residuals(P, g, cond, mu);
      const VectorXd b = design::csc_multilateral_residuals(P, g, cond, mu);
      EXPECT_LT((a - b).cwiseAbs().maxCoeff(), 1e-12 * std::max(1.0, b.cwiseAbs().maxCoeff())) << mu;
    }
  const auto loop = design::csc_multilateral_loop(P, g, 1.0);
  const auto c = design::csc_multilateral_dob_conditions(P, g, 1.0);
  EXPECT_LT((c.a11 - loop.At.topLeftCorner(2, 2)).cwiseAbs().maxCoeff(), 1e-12);
  EXPECT_LT((c.a12 - loop.At.topRightCorner(2, 2)).cwiseAbs().maxCoeff(), 1e-12);  // a12 with "+", not the printed "−"
  EXPECT_LT((c.a22 - loop.At.bottomRightCorner(2, 2)).cwiseAbs().maxCoeff(), 1e-12);
  EXPECT_LT((c.c23 - loop.At.bottomLeftCorner(2, 2)).cwiseAbs().maxCoeff(), 1e-12);
  EXPECT_LT((c.c24 - loop.Bt.bottomRows(2)).cwiseAbs().maxCoeff(), 1e-12);
  // The printed slave factor (I − b_rmT b_rsT)⁻¹ differs when the delays are unequal.
  const VectorXd bm(Eigen::Vector2d(P.masters[0].b, P.masters[1].b)), bs(Eigen::Vector2d(P.slaves[0].b, P.slaves[1].b));
  const MatrixXd b_rmT = P.T_m.cwiseProduct(bm.asDiagonal() * design::csc_multilateral_r_m(P));
  const MatrixXd b_rsT = P.T_s.cwiseProduct(bs.asDiagonal() * g.r_s);
  EXPECT_GT(((MatrixXd::Identity(2, 2) - b_rmT * b_rsT).inverse() - (MatrixXd::Identity(2, 2) - b_rsT * b_rmT).inverse())
                .cwiseAbs()
                .maxCoeff(),
            1e-3);
}

TEST(CscMultilateralDob, PerturbedGainsViolateTheConditions) {
  const YAML::Node c = test::reference_case("eq12.29");
  const auto D = params_from(c);
  const auto d = design::design_csc_multilateral_dob(D);
  CscMultilateralGains g;
  for (const auto& s : d.control.solutions)
    if (matches(s.gains, printed_gains(c))) g = s.gains;
  ASSERT_EQ(g.k_m.size(), 2);
  auto worst = [&](const CscMultilateralGains& x) {
    return design::csc_multilateral_dob_residuals(D.control, x, design::PoleCondition::PerBlock, 0.0).cwiseAbs().maxCoeff();
  };
  EXPECT_LT(worst(g), 1e-9);
  for (int which = 0; which < 4; ++which) {
    CscMultilateralGains x = g;
    if (which == 0) x.k_m(0) *= 1.01;
    if (which == 1) x.k_s(1) *= 1.01;
    if (which == 2) x.r_s(1, 0) *= 1.01;
    if (which == 3) x.G_s(0, 1) *= 1.01;
    EXPECT_GT(worst(x), 1e-4) << which;
  }
  // the printed 4 digits are within rounding of the exact root
  EXPECT_LT(worst(printed_gains(c)), 1e-3);
  // the same gains with a delay in the design model no longer satisfy it
  auto Pt = D.control;
  Pt.T_m.setConstant(0.1);
  Pt.T_s.setConstant(0.1);
  EXPECT_GT(design::csc_multilateral_dob_residuals(Pt, g, design::PoleCondition::PerBlock, 1.0).cwiseAbs().maxCoeff(), 1e-3);
}

TEST(CscMultilateralDob, QubeOneByTwoTaylorDesign) {
  // Sec 12.3: nominal Qube-Servo 2 models Eq (12.32) for the master and both slaves, k_e = 1,
  // T = 0.1 s (slave 1) and 0.2 s (slave 2), p = 27.4, q = (10, 40), observer poles at −30.
  // k_f and α are not stated; k_f = 0.1 (as config/ch6_qube.yaml), α = 1. Eq (12.33) is
  // withheld: the gains are those computed here (and printed by csc-design).
  design::CscMultilateralDobParams D;
  auto& P = D.control;
  const model::JointModel q{0.0, -6.67, 149.34};
  P.masters = {q};
  P.slaves = {q, q};
  P.lambda_m = VectorXd::Ones(1);
  P.lambda_s = VectorXd::Ones(2);
  P.alpha = MatrixXd::Ones(2, 1);
  P.k_e = VectorXd::Ones(2);
  P.k_f = MatrixXd::Constant(1, 2, 0.1);
  P.T_m = MatrixXd(1, 2);
  P.T_m << 0.1, 0.2;
  P.T_s = MatrixXd(2, 1);
  P.T_s << 0.1, 0.2;
  P.p = VectorXd::Constant(1, 27.4);
  P.q = VectorXd(2);
  P.q << 10, 40;
  D.observer_m = {design::ObserverPoly(90, 2700, 27000)};
  D.observer_s = D.observer_m;
  design::CscMultilateralOptions o;
  o.delays = design::DelayModel::Taylor;
  const auto d = design::design_csc_multilateral_dob(D, o);
  ASSERT_FALSE(d.control.solutions.empty());
  for (const auto& s : d.control.solutions) {
    EXPECT_LT(s.residual, 1e-9);
    EXPECT_LT(design::csc_multilateral_dob_residuals(P, s.gains, design::PoleCondition::PerBlock, 1.0).cwiseAbs().maxCoeff(),
              1e-9);
  }
  // Counts: delay-free 2 (= 1!·2!: k_m is fixed, the slaves' 2×2 problem has 2 real roots,
  // both not Hurwitz at the design delays); with the Taylor delays the default Ch 11 search
  // (continuation of both, then the seeded root finder) returns 1; adding 200 random starts
  // of the full 7-unknown system finds the second one (k_s ≈ (−22.94, −7.67)). Completeness
  // is not promised with delays (the search text says so).
  EXPECT_EQ(d.control.solutions.size(), 1u) << d.control.search;
  {
    auto o2 = o;
    o2.random_starts = 200;
    const auto d2 = design::design_csc_multilateral_dob(D, o2);
    ASSERT_EQ(d2.control.solutions.size(), 2u);
    for (const auto& s : d2.control.solutions) EXPECT_LT(s.residual, 1e-9);
    EXPECT_GT((d2.control.solutions[0].gains.k_s - d2.control.solutions[1].gains.k_s).norm(), 1.0);
    auto o3 = o;
    o3.delays = design::DelayModel::Discarded;
    const auto d3 = design::design_csc_multilateral_dob(D, o3);
    ASSERT_EQ(d3.control.solutions.size(), 2u);
    for (const auto& s : d3.control.solutions) EXPECT_FALSE(s.stability.hurwitz);  // why the Taylor design
  }
  const auto& ch = d.control.chosen_solution();
  EXPECT_TRUE(ch.stability.hurwitz) << ch.stability.reason;
  EXPECT_LT(d.control.true_delay_abscissa, 0.0);
  // Eq (12.34): all observers equal, [0.0083 0.2144 2.70] × 10⁴
  for (const auto& L : {d.L_m[0], d.L_s[0], d.L_s[1]}) {
    EXPECT_NEAR(L(0), 83.33, 0.01);
    EXPECT_NEAR(L(1), 2144.2, 0.1);
    EXPECT_NEAR(L(2), 27000, 1e-9);
  }
}

TEST(CscMultilateralDob, Eq12_29ProductConditionAndChoiceOptions) {
  const YAML::Node c = test::reference_case("eq12.29");
  const auto D = params_from(c);
  design::CscMultilateralOptions o;
  o.condition = design::PoleCondition::Product;
  const auto d = design::design_csc_multilateral_dob(D, o);
  EXPECT_TRUE(d.control.complete) << d.control.search;
  // 8: certified by the homotopy (complete): the product (s+2)²(s+4)(s+10) has 6 distinct
  // splits into a11 | a22 blocks, each two 2×2 additive inverse eigenvalue problems (≤ 4 complex
  // solutions per split); 8 of these are real. The 4 per-block ones are among them.
  EXPECT_EQ(d.control.solutions.size(), 8u);
  int printed = 0;
  for (const auto& s : d.control.solutions) {
    EXPECT_LT(s.residual, 1e-9);
    EXPECT_LT(design::csc_multilateral_dob_residuals(D.control, s.gains, design::PoleCondition::Product, 0.0)
                  .cwiseAbs()
                  .maxCoeff(),
              1e-9);
    if (matches(s.gains, printed_gains(c))) ++printed;
  }
  EXPECT_EQ(printed, 1);
  // by index and by initial guess (the printed digits refine to the exact printed root)
  design::CscMultilateralOptions oi;
  oi.choose_index = 3;
  const auto di = design::design_csc_multilateral_dob(D, oi);
  EXPECT_EQ(di.control.chosen, 3u);
  design::CscMultilateralOptions og;
  og.initial_guess = printed_gains(c);
  const auto dg = design::design_csc_multilateral_dob(D, og);
  EXPECT_TRUE(matches(dg.control.chosen_solution().gains, printed_gains(c)));
  EXPECT_LT(dg.control.chosen_solution().residual, 1e-9);
  oi.choose_index = 4;
  EXPECT_THROW(design::design_csc_multilateral_dob(D, oi), design::DesignError);
  // per-node observer polynomials: a count that is neither 1 nor k is refused
  auto Dbad = D;
  Dbad.observer_s = {design::ObserverPoly(90, 2700, 27000), design::ObserverPoly(90, 2700, 27000),
                     design::ObserverPoly(90, 2700, 27000)};
  EXPECT_THROW(design::design_csc_multilateral_dob(Dbad), design::DesignError);
}
