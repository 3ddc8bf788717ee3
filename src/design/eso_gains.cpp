// csc-teleop — extended state observer gains and discretization (Eq 3.4-3.11, 3.19).
#include "design/eso_gains.hpp"

#include <cmath>
#include <string>

#include <unsupported/Eigen/MatrixFunctions>

namespace csc::design {

namespace {

void check_model(const EsoNominal& m) {
  if (m.order() < 1) throw DesignError("ESO: the plant order must be at least 1");
  if (!m.a.allFinite() || !std::isfinite(m.b)) throw DesignError("ESO: non-finite nominal model");
  if (m.b == 0.0) throw DesignError("ESO: the nominal input gain b must not be 0");
}

// Faddeev–LeVerrier: det(sI − A) = s^n + c[n−1] s^{n−1} + … + c[0].
Eigen::VectorXd char_poly(const Eigen::MatrixXd& A) {
  const auto n = A.rows();
  Eigen::VectorXd c(n);
  Eigen::MatrixXd Mk = Eigen::MatrixXd::Zero(n, n);
  double ck = 1.0;
  for (Eigen::Index k = 1; k <= n; ++k) {
    Mk = A * Mk + ck * Eigen::MatrixXd::Identity(n, n);
    ck = -(A * Mk).trace() / static_cast<double>(k);
    c(n - k) = ck;
  }
  return c;
}

}  // namespace

Eigen::MatrixXd eso_extended_A(const EsoNominal& m) {
  check_model(m);
  const int n = m.order();
  Eigen::MatrixXd A = Eigen::MatrixXd::Zero(n + 1, n + 1);
  for (int i = 0; i < n; ++i) A(i, i + 1) = 1.0;  // x_i' = x_{i+1}; x_n' gets d = x_{n+1}
  for (int i = 0; i < n; ++i) A(n - 1, i) += m.a(i);
  return A;
}

Eigen::VectorXd eso_extended_B(const EsoNominal& m) {
  check_model(m);
  Eigen::VectorXd B = Eigen::VectorXd::Zero(m.order() + 1);
  B(m.order() - 1) = m.b;
  return B;
}

Eigen::VectorXd eso_error_poly(const EsoNominal& m, const Eigen::VectorXd& L) {
  const Eigen::MatrixXd A = eso_extended_A(m);
  if (L.size() != A.rows()) throw DesignError("ESO: the gain vector must have n + 1 entries");
  Eigen::MatrixXd F = A;
  F.col(0) -= L;  // − L C_e with C_e = e_1ᵀ
  return char_poly(F);
}

Eigen::VectorXd eso_gains(const EsoNominal& m, const Eigen::VectorXd& c) {
  check_model(m);
  const int N = m.order() + 1;
  if (c.size() != N)
    throw DesignError("ESO: the observer polynomial must have degree n + 1 = " + std::to_string(N));
  if (!c.allFinite()) throw DesignError("ESO: non-finite observer polynomial");
  {
    Eigen::MatrixXd C = Eigen::MatrixXd::Zero(N, N);
    for (int i = 0; i + 1 < N; ++i) C(i, i + 1) = 1.0;
    for (int i = 0; i < N; ++i) C(N - 1, i) = -c(i);
    const Eigen::VectorXcd ev = C.eigenvalues();
    for (Eigen::Index i = 0; i < ev.size(); ++i)
      if (!(ev(i).real() < 0.0)) throw DesignError("ESO: the observer polynomial is not Hurwitz");
  }
  const Eigen::VectorXd c0 = eso_error_poly(m, Eigen::VectorXd::Zero(N));
  Eigen::MatrixXd J(N, N);
  for (int i = 0; i < N; ++i) J.col(i) = eso_error_poly(m, Eigen::VectorXd::Unit(N, i)) - c0;
  const Eigen::FullPivLU<Eigen::MatrixXd> lu(J);
  if (!lu.isInvertible()) throw DesignError("ESO: the extended model is not observable from y = x_1");
  return lu.solve(c - c0);
}

EsoDiscrete eso_discretize(const EsoNominal& m, const Eigen::VectorXd& L, double h) {
  const Eigen::MatrixXd A = eso_extended_A(m);
  const int N = static_cast<int>(A.rows());
  if (L.size() != N || !L.allFinite()) throw DesignError("ESO: the gain vector must have n + 1 finite entries");
  if (!(h > 0.0) || !std::isfinite(h)) throw DesignError("ESO: the update period must be > 0");
  Eigen::MatrixXd F = A;
  F.col(0) -= L;
  // exp([[F, G], [0, 0]] h) = [[Φ, Γ], [0, I]] with G = [B_e L].
  Eigen::MatrixXd Z = Eigen::MatrixXd::Zero(N + 2, N + 2);
  Z.topLeftCorner(N, N) = F * h;
  Z.block(0, N, N, 1) = eso_extended_B(m) * h;
  Z.block(0, N + 1, N, 1) = L * h;
  const Eigen::MatrixXd E = Z.exp();
  EsoDiscrete d;
  d.Phi = E.topLeftCorner(N, N);
  d.Gu = E.block(0, N, N, 1);
  d.Gy = E.block(0, N + 1, N, 1);
  if (!d.Phi.allFinite() || !d.Gu.allFinite() || !d.Gy.allFinite())
    throw DesignError("ESO: the discretization is not finite (gains too large for the period?)");
  return d;
}

}  // namespace csc::design
