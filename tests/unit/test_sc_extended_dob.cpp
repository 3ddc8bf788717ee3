// Disturbance-observer-based extended state convergence for k masters × l slaves (thesis Ch 5):
// the published gains eq5.21 (unique: false) and observer gains eq5.22 of
// tests/reference/gains.yaml; the design conditions re-derived HERE from the closed loop of
// Eq (5.6)/(5.7) (built from the plants and the laws, not from the design code) and checked
// at the returned solutions; the number of real solutions under the per-block and product
// conditions; the Taylor-delayed design of the 2 × 1 set-up (Sec 5.3, 1 ms); choice by index
// and initial guess; perturbed gains that must fail.
#include <gtest/gtest.h>
#include <yaml-cpp/yaml.h>

#include <Eigen/Dense>
#include <algorithm>
#include <cmath>
#include <iostream>
#include <map>
#include <string>
#include <vector>

#include "config/value.hpp"
#include "design/eso_gains.hpp"
#include "design/sc_extended_dob.hpp"
#include "runtime/trial.hpp"
#include "support/reference.hpp"

using namespace csc;
using design::ScExtendedDobGains;
using design::ScExtendedDobParams;
using Eigen::MatrixXd;
using Eigen::VectorXd;

namespace {

VectorXd vec(const YAML::Node& n) {
  VectorXd v(static_cast<Eigen::Index>(n.size()));
  for (std::size_t i = 0; i < n.size(); ++i) v(static_cast<Eigen::Index>(i)) = n[i].as<double>();
  return v;
}

design::PhasePlant plant(double a1, double a2, double b) {
  design::PhasePlant p;
  p.a = Eigen::Vector2d(a1, a2);
  p.b = b;
  return p;
}

/// eq5.21's parameters, read from gains.yaml.
ScExtendedDobParams eq521_params() {
  const YAML::Node c = test::reference_case("eq5.21");
  EXPECT_EQ(c["architecture"].as<std::string>(), "sc_extended_dob");
  const YAML::Node p = c["params"];
  ScExtendedDobParams P;
  const VectorXd bm = vec(p["b_m"]), bs = vec(p["b_s"]), Rm = vec(p["R_mkl"]);
  for (std::size_t i = 0; i < p["A_m"].size(); ++i) {
    const VectorXd a = vec(p["A_m"][i]);
    P.masters.push_back(plant(a(0), a(1), bm(static_cast<Eigen::Index>(i))));
  }
  for (std::size_t i = 0; i < p["A_s"].size(); ++i) {
    const VectorXd a = vec(p["A_s"][i]);
    P.slaves.push_back(plant(a(0), a(1), bs(static_cast<Eigen::Index>(i))));
  }
  const int k = P.k(), l = P.l();
  P.alpha.resize(l, k);
  for (int j = 0; j < l; ++j) P.alpha.row(j) = vec(p["alpha"][static_cast<std::size_t>(j)]).transpose();
  P.R_m.resize(k, 2 * l);
  for (int j = 0; j < k; ++j)
    for (int i = 0; i < l; ++i) P.R_m.block(j, 2 * i, 1, 2) = Rm.transpose();
  P.T_m = MatrixXd::Constant(k, l, p["T"].as<double>());
  P.T_s = MatrixXd::Constant(l, k, p["T"].as<double>());
  P.master_poly = vec(p["master_poly"]);
  P.error_poly = vec(p["error_poly"]);
  return P;
}

/// The printed gains as a map name → values.
std::map<std::string, VectorXd> printed_521() {
  const YAML::Node g = test::reference_case("eq5.21")["gains"];
  std::map<std::string, VectorXd> m;
  for (const auto& kv : g) {
    const std::string n = kv.first.as<std::string>();
    if (n == "G_s") {
      for (std::size_t j = 0; j < kv.second.size(); ++j)
        for (std::size_t i = 0; i < kv.second[j].size(); ++i)
          m["G_s" + std::to_string(j + 1) + std::to_string(i + 1)] = VectorXd::Constant(1, kv.second[j][i].as<double>());
    } else {
      m[n] = vec(kv.second);
    }
  }
  return m;
}

std::map<std::string, VectorXd> named(const ScExtendedDobGains& g) {
  std::map<std::string, VectorXd> m;
  for (int j = 0; j < g.K_m.rows(); ++j) m["K_m" + std::to_string(j + 1)] = g.K_m.row(j).transpose();
  for (int j = 0; j < g.K_s.rows(); ++j) m["K_s" + std::to_string(j + 1)] = g.K_s.row(j).transpose();
  for (int j = 0; j < g.R_s.rows(); ++j)
    for (int i = 0; i < g.G_s.cols(); ++i) {
      m["R_s" + std::to_string(j + 1) + std::to_string(i + 1)] = g.R_s.block(j, 2 * i, 1, 2).transpose();
      m["G_s" + std::to_string(j + 1) + std::to_string(i + 1)] = VectorXd::Constant(1, g.G_s(j, i));
    }
  return m;
}

bool matches(const std::map<std::string, VectorXd>& printed, const ScExtendedDobGains& g) {
  const auto got = named(g);
  for (const auto& [n, v] : printed) {
    const VectorXd& w = got.at(n);
    for (Eigen::Index i = 0; i < v.size(); ++i)
      if (std::abs(w(i) - v(i)) > 1e-3 * std::abs(v(i)) + 1e-3) return false;  // rel 1e-3, abs 1e-3 near 0
  }
  return true;
}

/// Independent re-derivation of the conditions (delay-free): the closed loop of Eq (5.6)/(5.7)
/// with exact estimates, assembled here node by node from x_z2' = a1 x1 + a2 x2 + b u and the
/// laws u_mj = K_mj x_mj + Σ R_mji x_si + F_hj, u_sj = K_sj x_sj + Σ R_sji x_mi + Σ G_sji F_hi;
/// then x_e = x_s − A x_m. Returns (max |Ã21|, max |B̃2|, char. coefficients of Ã11 and Ã22).
struct Derived {
  double At21 = 0, Bt2 = 0;
  VectorXd c11, c22;
};
VectorXd charpoly(const MatrixXd& M) {  // coefficients from the eigenvalues (independent of Faddeev)
  const Eigen::VectorXcd z = M.eigenvalues();
  Eigen::VectorXcd a = Eigen::VectorXcd::Zero(z.size() + 1);
  a(0) = 1;
  for (Eigen::Index i = 0; i < z.size(); ++i)
    for (Eigen::Index j = i + 1; j >= 1; --j) a(j) -= z(i) * a(j - 1);
  return a.tail(z.size()).real();
}
Derived derive(const ScExtendedDobParams& P, const ScExtendedDobGains& g) {
  const int k = P.k(), l = P.l(), N = 2 * (k + l);
  MatrixXd A = MatrixXd::Zero(N, N), B = MatrixXd::Zero(N, k);
  for (int j = 0; j < k; ++j) {
    const auto& m = P.masters[static_cast<std::size_t>(j)];
    const int r = 2 * j;
    A(r, r + 1) = 1;
    A(r + 1, r) = m.a(0) + m.b * g.K_m(j, 0);
    A(r + 1, r + 1) = m.a(1) + m.b * g.K_m(j, 1);
    for (int i = 0; i < l; ++i) {
      A(r + 1, 2 * (k + i)) += m.b * P.R_m(j, 2 * i);
      A(r + 1, 2 * (k + i) + 1) += m.b * P.R_m(j, 2 * i + 1);
    }
    B(r + 1, j) = m.b;
  }
  for (int j = 0; j < l; ++j) {
    const auto& s = P.slaves[static_cast<std::size_t>(j)];
    const int r = 2 * (k + j);
    A(r, r + 1) = 1;
    A(r + 1, r) = s.a(0) + s.b * g.K_s(j, 0);
    A(r + 1, r + 1) = s.a(1) + s.b * g.K_s(j, 1);
    for (int i = 0; i < k; ++i) {
      A(r + 1, 2 * i) += s.b * g.R_s(j, 2 * i);
      A(r + 1, 2 * i + 1) += s.b * g.R_s(j, 2 * i + 1);
      B(r + 1, i) += s.b * g.G_s(j, i);
    }
  }
  MatrixXd T = MatrixXd::Identity(N, N), Ti = MatrixXd::Identity(N, N);
  for (int j = 0; j < l; ++j)
    for (int i = 0; i < k; ++i)
      for (int c = 0; c < 2; ++c) {
        T(2 * (k + j) + c, 2 * i + c) = -P.alpha(j, i);
        Ti(2 * (k + j) + c, 2 * i + c) = P.alpha(j, i);
      }
  const MatrixXd At = T * A * Ti, Bt = T * B;
  Derived d;
  d.At21 = At.bottomLeftCorner(2 * l, 2 * k).cwiseAbs().maxCoeff();
  d.Bt2 = Bt.bottomRows(2 * l).cwiseAbs().maxCoeff();
  d.c11 = charpoly(At.topLeftCorner(2 * k, 2 * k));
  d.c22 = charpoly(At.bottomRightCorner(2 * l, 2 * l));
  return d;
}

double rel_err(const VectorXd& a, const VectorXd& b) { return (a - b).cwiseAbs().maxCoeff() / b.cwiseAbs().maxCoeff(); }

}  // namespace

TEST(ScExtendedDob, Eq521PrintedSetIsAmongTheFourPerBlockSolutions) {
  const ScExtendedDobParams P = eq521_params();
  const auto D = design::design_sc_extended_dob(P);
  std::cout << "eq5.21 search: " << D.search << "\n";
  // Each pole block is a decentralized pole-placement problem with Bézout number 8: 2 paths
  // go to infinity, 6 finite (complex) solutions, 2 of them real, for K_m and for K_s alike;
  // R_s, G_s follow uniquely, so 2 × 2 = 4 real solutions (the notes say "at least 4").
  ASSERT_EQ(D.solutions.size(), 4u);
  EXPECT_TRUE(D.complete);
  const auto printed = printed_521();
  int found = 0;
  for (std::size_t i = 0; i < D.solutions.size(); ++i) {
    const auto& s = D.solutions[i];
    EXPECT_LT(s.residual, 1e-9);
    EXPECT_TRUE(s.hurwitz);  // delays ignored: Ã = design matrix, poles of the two polynomials
    if (matches(printed, s.gains)) ++found;
    for (std::size_t j = 0; j < i; ++j) {
      const auto& o = D.solutions[j].gains;
      const double d = std::max((o.K_m - s.gains.K_m).cwiseAbs().maxCoeff(), (o.K_s - s.gains.K_s).cwiseAbs().maxCoeff());
      EXPECT_GT(d, 1e-3) << "solutions " << i << " and " << j << " coincide";
    }
    // The independent derivation agrees with the design model at every solution.
    const Derived dv = derive(P, s.gains);
    EXPECT_LT(dv.At21, 1e-8);
    EXPECT_LT(dv.Bt2, 1e-12);
    EXPECT_LT(rel_err(dv.c11, P.master_poly), 1e-9);
    EXPECT_LT(rel_err(dv.c22, P.error_poly), 1e-9);
  }
  EXPECT_EQ(found, 1);
  // The printed set is the smallest-norm one: the rule (all stable) picks it.
  EXPECT_TRUE(matches(printed, D.chosen_solution().gains));
  EXPECT_EQ(D.chosen, 0u);
  // G_s = B_s⁺ A B_m: G_sji = α_ji b_mi / b_sj.
  for (int j = 0; j < 2; ++j)
    for (int i = 0; i < 2; ++i)
      EXPECT_NEAR(D.chosen_solution().gains.G_s(j, i), P.alpha(j, i) * P.masters[i].b / P.slaves[j].b, 1e-12);
}

TEST(ScExtendedDob, PerturbedPrintedGainsViolateTheConditions) {
  const ScExtendedDobParams P = eq521_params();
  const auto D = design::design_sc_extended_dob(P);
  const ScExtendedDobGains g = D.chosen_solution().gains;
  // The printed 4-5 digits already satisfy the conditions to about 1e-4 …
  const Derived d0 = derive(P, g);
  EXPECT_LT(rel_err(d0.c11, P.master_poly), 1e-9);
  // … a 1 % change of one gain does not.
  for (int which = 0; which < 4; ++which) {
    ScExtendedDobGains h = g;
    if (which == 0) h.K_m(0, 0) *= 1.01;
    if (which == 1) h.K_s(1, 1) *= 1.01;
    if (which == 2) h.R_s(0, 2) *= 1.01;
    if (which == 3) h.G_s(1, 0) *= 1.01;
    const Derived d = derive(P, h);
    const double bad = std::max({rel_err(d.c11, P.master_poly), rel_err(d.c22, P.error_poly), d.At21, d.Bt2 * 100});
    EXPECT_GT(bad, 1e-3) << "perturbation " << which;
    EXPECT_GT(design::sc_extended_dob_residuals(P, h, design::ScxPoleCondition::PerBlock, 0.0).cwiseAbs().maxCoeff(), 1e-4)
        << "perturbation " << which;
  }
}

TEST(ScExtendedDob, ProductConditionAdmitsMoreSolutions) {
  const ScExtendedDobParams P = eq521_params();
  design::ScExtendedDobOptions o;
  o.condition = design::ScxPoleCondition::Product;
  const auto D = design::design_sc_extended_dob(P, o);
  // Roots {−6 ×4, −8 ×2, −9, −10} split into (4 | 4) in 12 distinct ways (per-block is one
  // of them); each split is two decentralized pole-placement problems (≤ 6 complex solutions
  // each, every path certified); their real solutions multiply: 96 real solutions in all.
  std::cout << "product: " << D.search << "\n";
  EXPECT_EQ(D.solutions.size(), 96u);
  EXPECT_TRUE(D.complete);
  const auto printed = printed_521();
  int found = 0;
  for (const auto& s : D.solutions) {
    EXPECT_LT(s.residual, 1e-9);
    if (matches(printed, s.gains)) ++found;
    const Derived dv = derive(P, s.gains);
    EXPECT_LT(dv.At21, 1e-8);
    // product condition checked independently
    VectorXd c(8), a(5), b(5);
    a << 1, dv.c11;
    b << 1, dv.c22;
    VectorXd pa(5), pb(5), prod = VectorXd::Zero(9), want = VectorXd::Zero(9);
    pa << 1, P.master_poly;
    pb << 1, P.error_poly;
    for (int i = 0; i < 5; ++i)
      for (int j = 0; j < 5; ++j) {
        prod(i + j) += a(i) * b(j);
        want(i + j) += pa(i) * pb(j);
      }
    EXPECT_LT(rel_err(prod, want), 1e-9);
  }
  EXPECT_EQ(found, 1);
}

TEST(ScExtendedDob, ChoiceByIndexAndByInitialGuess) {
  const ScExtendedDobParams P = eq521_params();
  design::ScExtendedDobOptions o;
  o.choose_index = 3;
  const auto D = design::design_sc_extended_dob(P, o);
  EXPECT_EQ(D.chosen, 3u);
  EXPECT_FALSE(matches(printed_521(), D.chosen_solution().gains));
  // initial guess: the printed set (4 digits) refined to the exact root
  ScExtendedDobGains g;
  const auto pr = printed_521();
  g.K_m.resize(2, 2);
  g.K_s.resize(2, 2);
  g.R_s.resize(2, 4);
  g.G_s.resize(2, 2);
  for (int j = 0; j < 2; ++j) {
    g.K_m.row(j) = pr.at("K_m" + std::to_string(j + 1)).transpose();
    g.K_s.row(j) = pr.at("K_s" + std::to_string(j + 1)).transpose();
    for (int i = 0; i < 2; ++i) {
      g.R_s.block(j, 2 * i, 1, 2) = pr.at("R_s" + std::to_string(j + 1) + std::to_string(i + 1)).transpose();
      g.G_s(j, i) = pr.at("G_s" + std::to_string(j + 1) + std::to_string(i + 1))(0);
    }
  }
  design::ScExtendedDobOptions o2;
  o2.initial_guess = g;
  const auto D2 = design::design_sc_extended_dob(P, o2);
  EXPECT_EQ(D2.solutions.size(), 4u);
  EXPECT_TRUE(matches(pr, D2.chosen_solution().gains));
  EXPECT_LT(D2.chosen_solution().residual, 1e-9);
  o.choose_index = 4;
  EXPECT_THROW(design::design_sc_extended_dob(P, o), design::DesignError);
}

TEST(ScExtendedDob, Eq522ObserverGains) {
  const YAML::Node c = test::reference_case("eq5.22");
  EXPECT_EQ(c["architecture"].as<std::string>(), "eso_gains");
  const VectorXd a2 = vec(c["params"]["a2"]), poly = vec(c["params"]["observer_poly"]);
  const char* names[] = {"L_m1e", "L_m2e", "L_s1e", "L_s2e"};
  const double b[] = {0.2, 0.1, 0.4, 0.3};  // b does not enter L (Eq 5.20)
  for (int i = 0; i < 4; ++i) {
    const VectorXd want = vec(c["gains"][names[i]]);
    const VectorXd L = design::sc_extended_dob_observer_gains(plant(0, a2(i), b[i]), poly);
    for (int r = 0; r < 3; ++r) EXPECT_NEAR(L(r), want(r), 1e-3 * std::abs(want(r))) << names[i] << " " << r;
    // independent: the error polynomial of A_e − L C_e is (s + 30)^3
    design::EsoNominal m{Eigen::Vector2d(0, a2(i)), b[i]};
    const VectorXd e = design::eso_error_poly(m, L);  // ascending c0, c1, c2
    EXPECT_NEAR(e(0), 27000, 1e-6);
    EXPECT_NEAR(e(1), 2700, 1e-8);
    EXPECT_NEAR(e(2), 90, 1e-10);
    VectorXd Lbad = L;
    Lbad(1) *= 1.01;
    EXPECT_GT(std::abs(design::eso_error_poly(m, Lbad)(1) - 2700), 1.0);
  }
  // Eq (5.24), the 2 × 1 nominal models, same polynomial
  const VectorXd L = design::sc_extended_dob_observer_gains(plant(0, -9.2858, 0.3187), poly);
  EXPECT_NEAR(L(0), 80.71, 1e-2);
  EXPECT_NEAR(L(1), 1950.5, 0.5);
  EXPECT_NEAR(L(2), 27000, 1e-6);
}

TEST(ScExtendedDob, TaylorDesignOfTheTwoByOneSetUp) {
  ScExtendedDobParams P;  // Eq (5.23), R_m = k_f k_e [1 0] = [2 0], 1 ms on every link
  P.masters = {plant(0, -9.2858, 0.3187), plant(0, -8.5715, 0.3187)};
  P.slaves = {plant(0, -5.0, 0.2183)};
  P.alpha = MatrixXd(1, 2);
  P.alpha << 0.6, 0.4;
  P.R_m = MatrixXd(2, 2);
  P.R_m << 2, 0, 2, 0;
  P.T_m = MatrixXd::Constant(2, 1, 0.001);
  P.T_s = MatrixXd::Constant(1, 2, 0.001);
  P.master_poly = Eigen::Vector4d(13, 58.25, 110, 75);
  P.error_poly = Eigen::Vector2d(15, 54);
  const auto D0 = design::design_sc_extended_dob(P);
  design::ScExtendedDobOptions o;
  o.delays = design::ScxDelayModel::Taylor;
  const auto D = design::design_sc_extended_dob(P, o);
  std::cout << "2x1 delay-free: " << D0.solutions.size() << " solutions; Taylor: " << D.solutions.size() << " ("
            << D.search << ")\n";
  ASSERT_GE(D.solutions.size(), 1u);
  EXPECT_EQ(D.solutions.size(), D0.solutions.size());  // every delay-free solution continued
  EXPECT_FALSE(D.complete);
  for (const auto& s : D.solutions) {
    EXPECT_LT(s.residual, 1e-9);
    // at 1 ms the delayed design stays close to the delay-free one, but is not equal to it
    EXPECT_GT(design::sc_extended_dob_residuals(P, s.gains, design::ScxPoleCondition::PerBlock, 0.0).cwiseAbs().maxCoeff(), 1e-6);
    // Taylor-delayed Ã (Eq 5.17) at the design delays: the design's poles
    const auto L = design::sc_extended_dob_loop(P, s.gains, 1.0);
    EXPECT_LT(L.At.bottomLeftCorner(2, 4).cwiseAbs().maxCoeff(), 1e-8);
    EXPECT_LT(rel_err(charpoly(L.At.topLeftCorner(4, 4)), P.master_poly), 1e-9);
    EXPECT_LT(rel_err(charpoly(L.At.bottomRightCorner(2, 2)), P.error_poly), 1e-9);
  }
  // G_s is still α b_m / b_s to first order in T
  EXPECT_NEAR(D.chosen_solution().gains.G_s(0, 0), 0.6 * 0.3187 / 0.2183, 5e-2);
}

TEST(ScExtendedDob, BadInputIsRejected) {
  ScExtendedDobParams P = eq521_params();
  P.master_poly = Eigen::Vector3d(1, 2, 3);
  EXPECT_THROW(design::design_sc_extended_dob(P), design::DesignError);
  P = eq521_params();
  P.error_poly = Eigen::Vector4d(-31, 354, 1764, 3240);  // not Hurwitz
  EXPECT_THROW(design::design_sc_extended_dob(P), design::DesignError);
  P = eq521_params();
  P.masters[0].b = 0;
  EXPECT_THROW(design::design_sc_extended_dob(P), design::DesignError);
  // authority rows not summing to one: a warning, not an error
  P = eq521_params();
  P.alpha(0, 0) = 0.5;
  const auto D = design::design_sc_extended_dob(P);
  ASSERT_FALSE(D.warnings.empty());
  EXPECT_NE(D.warnings[0].find("sum to 0.9"), std::string::npos);
}

// Sec 5.4 (Eq 5.25/5.26, withheld in this copy): 1 master × 2 identical Qube slaves, k_e = 1,
// k_f = 0.1, α = 1, T = 0, p = (s+5)^2, q = (s+10)^4. Bézout 1 for the single master row
// (K_m unique), 8 paths for K_s (6 finite, 2 real): 2 solutions, the two slaves' roles swapped.
TEST(ScExtendedDob, Eq526WithheldQubeGains) {
  ScExtendedDobParams P;
  P.masters = {plant(0, -8.6710, 179.208)};
  P.slaves = {plant(0, -6.67, 149.34), plant(0, -6.67, 149.34)};
  P.alpha = MatrixXd::Ones(2, 1);
  P.R_m = MatrixXd(1, 4);
  P.R_m << 0.1, 0, 0.1, 0;
  P.master_poly = Eigen::Vector2d(10, 25);
  P.error_poly = Eigen::Vector4d(40, 600, 4000, 10000);
  const auto D = design::design_sc_extended_dob(P);
  ASSERT_EQ(D.solutions.size(), 2u);
  EXPECT_TRUE(D.complete);
  const auto &a = D.solutions[0].gains, &b = D.solutions[1].gains;
  std::cout << "Eq 5.26: K_m1 = " << a.K_m << "; K_s1 = " << a.K_s.row(0) << "; K_s2 = " << a.K_s.row(1)
            << "; R_s11 = " << a.R_s.row(0) << "; R_s21 = " << a.R_s.row(1) << "; G_s = " << a.G_s.transpose() << "\n";
  EXPECT_LT((a.K_m - b.K_m).cwiseAbs().maxCoeff(), 1e-9);           // K_m unique
  EXPECT_LT((a.K_s.row(0) - b.K_s.row(1)).cwiseAbs().maxCoeff(), 1e-9);  // slaves swapped
  EXPECT_GT((a.K_s.row(0) - b.K_s.row(0)).cwiseAbs().maxCoeff(), 1e-3);
  for (const auto& s : D.solutions) {
    EXPECT_LT(s.residual, 1e-9);
    EXPECT_TRUE(s.hurwitz);
    const Derived dv = derive(P, s.gains);
    EXPECT_LT(dv.At21, 1e-8);
    EXPECT_LT(dv.Bt2, 1e-12);
    EXPECT_LT(rel_err(dv.c11, P.master_poly), 1e-9);
    EXPECT_LT(rel_err(dv.c22, P.error_poly), 1e-9);
    EXPECT_NEAR(s.gains.G_s(0, 0), 179.208 / 149.34, 1e-12);
  }
  // with one master the master loop is (s+5)^2 on its own row: b K_m + [0, a2] + b R_m Σα = companion of (s+5)^2
  EXPECT_NEAR(179.208 * (a.K_m(0, 0) + 0.2), -25, 1e-9);
  EXPECT_NEAR(-8.671 + 179.208 * a.K_m(0, 1), -10, 1e-9);
  const VectorXd Lm = design::sc_extended_dob_observer_gains(P.masters[0], Eigen::Vector3d(90, 2700, 27000));
  EXPECT_NEAR(Lm(0), 90 - 8.671, 1e-9);                     // l1 = 90 + a2
  EXPECT_NEAR(Lm(1), 2700 + (-8.671) * Lm(0), 1e-6);         // l2 = 2700 + a2 l1
  EXPECT_NEAR(Lm(2), 27000, 1e-6);
}

// Bad trial files are reported as config::ConfigError naming the key.
TEST(ScExtendedDob, BadTrialKeysAreConfigErrors) {
  const std::string f = test::source_path("config/ch5_2x2.yaml");
  auto expect_error = [&](const std::string& set, const std::string& key) {
    try {
      (void)runtime::load_trial(f, {set});
      ADD_FAILURE() << set << ": no error";
    } catch (const config::ConfigError& e) {
      EXPECT_NE(std::string(e.what()).find(key), std::string::npos) << e.what();
    }
  };
  expect_error("design.master_poly=[28, 292, 1344]", "design.master_poly");
  expect_error("design.observer.poly=[90, 2700]", "design.observer.poly");
  expect_error("design.condition=both", "design.condition");
  expect_error("design.solution.index=7", "design");  // 4 solutions: out of range (design error)
}
