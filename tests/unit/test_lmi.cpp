// The DSDP LMI wrapper (design/lmi.hpp): feasibility decided by DSDP, certificates checked here
// with Eigen's eigenvalue solver, and answers compared with closed-form stability facts:
// A'P + PA < 0 is feasible iff A is Hurwitz; the Krasovskii LMI of a scalar x' = a x + b x(t−τ)
// is feasible iff a < −|b| (its 2×2 determinant condition), which is also the exact
// delay-independent stability region of that equation.
#include <gtest/gtest.h>

#include <cmath>

#include <Eigen/Dense>

#include "design/lmi.hpp"

using namespace csc;

namespace {

double min_eig(const Eigen::MatrixXd& M) {
  return Eigen::SelfAdjointEigenSolver<Eigen::MatrixXd>(0.5 * (M + M.transpose())).eigenvalues().minCoeff();
}
double max_eig(const Eigen::MatrixXd& M) {
  return Eigen::SelfAdjointEigenSolver<Eigen::MatrixXd>(0.5 * (M + M.transpose())).eigenvalues().maxCoeff();
}

// A matrix with the given real eigenvalues and a non-normal coupling (so P = I does not work).
Eigen::MatrixXd with_eigenvalues(const Eigen::VectorXd& lambda, double coupling) {
  const auto n = lambda.size();
  Eigen::MatrixXd U = Eigen::MatrixXd::Identity(n, n);
  for (Eigen::Index i = 0; i + 1 < n; ++i) U(i, i + 1) = coupling;
  return U * lambda.asDiagonal() * U.inverse();
}

}  // namespace

TEST(Lmi, LyapunovFeasibleForAHurwitzMatrixWithAnIndependentlyCheckedCertificate) {
  Eigen::VectorXd lam(3);
  lam << -0.5, -2.0, -7.0;
  const Eigen::MatrixXd A = with_eigenvalues(lam, 3.0);
  // I is not a certificate here: the symmetric part of A is indefinite.
  ASSERT_GT(max_eig(A + A.transpose()), 0.0);
  const design::LmiResult r = design::lyapunov_lmi(A);
  ASSERT_TRUE(r.feasible) << r.reason << " / " << r.solver_status;
  ASSERT_EQ(r.X.size(), 1u);
  const Eigen::MatrixXd& P = r.X[0];
  EXPECT_LT((P - P.transpose()).cwiseAbs().maxCoeff(), 1e-12);
  EXPECT_GT(min_eig(P), 0.0);
  EXPECT_LT(max_eig(A.transpose() * P + P * A), 0.0);
  EXPECT_GT(r.margin, 1e-6);
  // The reported eigenvalues are those of the returned certificate.
  EXPECT_NEAR(r.min_eig_X[0], min_eig(P), 1e-9);
  EXPECT_NEAR(r.max_eig_F[0], max_eig(A.transpose() * P + P * A), 1e-9);
}

TEST(Lmi, LyapunovInfeasibleForUnstableAndMarginalMatrices) {
  Eigen::VectorXd lam(3);
  lam << -0.5, 0.1, -7.0;  // one unstable eigenvalue
  const design::LmiResult u = design::lyapunov_lmi(with_eigenvalues(lam, 3.0));
  EXPECT_FALSE(u.feasible);
  // The best normalised point is on the boundary: P = v vᵀ with v a left eigenvector of a
  // stable eigenvalue gives AᵀP + PA = 2λ v vᵀ ⪯ 0 with P singular, so t* = 0.
  EXPECT_LE(u.margin, design::LmiOptions{}.tolerance) << u.reason;
  EXPECT_NE(u.reason.find("infeasible"), std::string::npos) << u.reason;
  lam << 0.5, 0.1, 7.0;  // every eigenvalue unstable: no P ⪰ 0 but 0 has AᵀP + PA ⪯ 0
  const design::LmiResult all = design::lyapunov_lmi(with_eigenvalues(lam, 3.0));
  EXPECT_FALSE(all.feasible);
  EXPECT_LT(all.margin, -1e-6) << all.reason;  // robustly infeasible: a negative margin
  lam << -0.5, 0.0, -7.0;  // marginally stable: not strictly feasible
  const design::LmiResult m = design::lyapunov_lmi(with_eigenvalues(lam, 3.0));
  EXPECT_FALSE(m.feasible) << m.reason;
  EXPECT_LE(m.margin, design::LmiOptions{}.tolerance);
}

TEST(Lmi, ScalarKrasovskiiLmiIsFeasibleExactlyWhenAIsBelowMinusAbsB) {
  // [[2 a l1 + l2, l1 b], [b l1, −l2]] < 0 has a solution iff a < −|b|.
  for (double b : {-1.9, -1.0, 0.5, 1.9, 2.1, -2.1, 3.0}) {
    const double a = -2.0;
    Eigen::MatrixXd A(1, 1), Ad(1, 1);
    A << a;
    Ad << b;
    const design::LmiResult r = design::delay_independent_lmi(A, {Ad});
    const bool expected = a < -std::abs(b);
    EXPECT_EQ(r.feasible, expected) << "b = " << b << ": " << r.reason;
    if (r.feasible) {
      const double l1 = r.X[0](0, 0), l2 = r.X[1](0, 0);
      Eigen::Matrix2d M;
      M << 2 * a * l1 + l2, l1 * b, b * l1, -l2;
      EXPECT_GT(l1, 0.0);
      EXPECT_GT(l2, 0.0);
      EXPECT_LT(max_eig(M), 0.0);
    } else {
      EXPECT_LT(r.margin, -1e-4) << "b = " << b;
    }
  }
}

TEST(Lmi, KrasovskiiWithSeveralDelaysHasTheBlockStructure) {
  Eigen::MatrixXd A(2, 2), A1(2, 2), A2(2, 2);
  A << -3, 0.5, 0, -4;
  A1 << 0.5, 0, 0.2, 0;
  A2 << 0, -0.3, 0.4, 0.1;
  const design::LmiResult r = design::delay_independent_lmi(A, {A1, A2});
  ASSERT_TRUE(r.feasible) << r.reason;
  ASSERT_EQ(r.X.size(), 3u);
  // Assemble the LMI here, block by block.
  const Eigen::MatrixXd &L1 = r.X[0], &L21 = r.X[1], &L22 = r.X[2];
  Eigen::MatrixXd M = Eigen::MatrixXd::Zero(6, 6);
  M.block(0, 0, 2, 2) = A.transpose() * L1 + L1 * A + L21 + L22;
  M.block(0, 2, 2, 2) = L1 * A1;
  M.block(0, 4, 2, 2) = L1 * A2;
  M.block(2, 0, 2, 2) = (L1 * A1).transpose();
  M.block(4, 0, 2, 2) = (L1 * A2).transpose();
  M.block(2, 2, 2, 2) = -L21;
  M.block(4, 4, 2, 2) = -L22;
  EXPECT_LT(max_eig(M), 0.0);
  EXPECT_GT(min_eig(L1), 0.0);
  EXPECT_GT(min_eig(L21), 0.0);
  EXPECT_GT(min_eig(L22), 0.0);
  EXPECT_LT((design::krasovskii_matrix(A, {A1, A2}, L1, {L21, L22}) - M).cwiseAbs().maxCoeff(), 1e-12);
  // A delayed term that makes the loop unstable already at zero delays (A + A1' + A2 has a
  // positive determinant-sign change: det < 0): no certificate can exist.
  Eigen::MatrixXd A1b(2, 2);
  A1b << 4, 0, 0, 0;
  ASSERT_LT((A + A1b + A2).determinant(), 0.0);
  const design::LmiResult bad = design::delay_independent_lmi(A, {A1b, A2});
  EXPECT_FALSE(bad.feasible) << bad.reason;
  EXPECT_LT(bad.margin, 0.0);
}

TEST(Lmi, MalformedProblemsAreRefused) {
  design::LmiProblem p;
  p.variable_names = {"X"};
  p.variable_sizes = {2};
  p.constraints.push_back({"affine", 2, [](const std::vector<Eigen::MatrixXd>& X) -> Eigen::MatrixXd {
                             return X[0] + Eigen::MatrixXd::Identity(2, 2);  // F(0) ≠ 0
                           }});
  EXPECT_THROW(design::solve_lmi(p), design::DesignError);
  p.constraints[0] = {"size", 3, [](const std::vector<Eigen::MatrixXd>& X) -> Eigen::MatrixXd { return X[0]; }};
  EXPECT_THROW(design::solve_lmi(p), design::DesignError);
  p.constraints[0] = {"asym", 2, [](const std::vector<Eigen::MatrixXd>& X) -> Eigen::MatrixXd {
                        Eigen::MatrixXd M = X[0];
                        M(0, 1) += 3 * X[0](0, 0);
                        return M;
                      }};
  EXPECT_THROW(design::solve_lmi(p), design::DesignError);
  EXPECT_THROW(design::lyapunov_lmi(Eigen::MatrixXd(2, 3)), design::DesignError);
  EXPECT_THROW(design::delay_independent_lmi(Eigen::MatrixXd::Identity(2, 2), {Eigen::MatrixXd::Identity(3, 3)}),
               design::DesignError);
}
