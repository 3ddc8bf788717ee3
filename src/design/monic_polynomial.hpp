// csc-teleop — monic polynomials for the pole-assignment design conditions: characteristic
// polynomials of closed-loop matrices (Faddeev–LeVerrier), polynomials from their roots, and
// products, all as the coefficients c_1..c_n of s^n + c_1 s^(n−1) + … + c_n. Plus the seeded
// generator the design searches draw their starts from (reproducible on every platform).
#pragma once

#include <Eigen/Dense>

#include <cstdint>
#include <vector>

namespace csc::design {

template <class S>
using DynVector = Eigen::Matrix<S, Eigen::Dynamic, 1>;
template <class S>
using DynMatrix = Eigen::Matrix<S, Eigen::Dynamic, Eigen::Dynamic>;

/// det(sI − M) = s^n + c_1 s^(n−1) + … + c_n by Faddeev–LeVerrier and, when `B` is given, the
/// adjugate coefficients adj(sI − M) = Σ_j B_j s^(n−1−j), j = 0…n−1 (for analytic Jacobians).
/// Callers scale M to norm O(1) first (n ≤ 16 here), where the recursion is accurate to a few
/// ulps.
template <class S>
DynVector<S> characteristic_polynomial(const DynMatrix<S>& M, std::vector<DynMatrix<S>>* B = nullptr) {
  const Eigen::Index n = M.rows();
  DynVector<S> c(n);
  DynMatrix<S> Bj = DynMatrix<S>::Identity(n, n);
  if (B) B->assign(1, Bj);
  for (Eigen::Index j = 1; j <= n; ++j) {
    DynMatrix<S> AM = M * Bj;
    c(j - 1) = -AM.trace() / S(static_cast<double>(j));
    Bj = std::move(AM);
    Bj.diagonal().array() += c(j - 1);
    if (B && j < n) B->push_back(Bj);
  }
  return c;
}

/// c_1..c_n of Π (s − z_i).
template <class S>
DynVector<S> polynomial_from_roots(const DynVector<S>& z) {
  const Eigen::Index n = z.size();
  DynVector<S> a = DynVector<S>::Zero(n + 1);
  a(0) = S(1.0);
  for (Eigen::Index i = 0; i < n; ++i)
    for (Eigen::Index j = i + 1; j >= 1; --j) a(j) -= z(i) * a(j - 1);
  return a.tail(n);
}

/// c_1..c_n of Π (s + p_i): the polynomial whose roots are the poles −p_i.
inline Eigen::VectorXd polynomial_of_poles(const Eigen::VectorXd& p) { return polynomial_from_roots<double>(-p); }

/// Coefficients 1..(n+m) of the product of two monic polynomials given by c_1..c_n, d_1..d_m.
inline Eigen::VectorXd monic_product(const Eigen::VectorXd& c, const Eigen::VectorXd& d) {
  const Eigen::Index n = c.size(), m = d.size();
  Eigen::VectorXd a(n + 1), b(m + 1), r = Eigen::VectorXd::Zero(n + m + 1);
  a << 1.0, c;
  b << 1.0, d;
  for (Eigen::Index i = 0; i <= n; ++i)
    for (Eigen::Index j = 0; j <= m; ++j) r(i + j) += a(i) * b(j);
  return r.tail(n + m);
}

/// splitmix64: the seeded starts of the design searches, identical on every platform (the
/// standard library's distributions are not).
struct SplitMix64 {
  std::uint64_t s;
  std::uint64_t next() {
    std::uint64_t z = (s += 0x9E3779B97F4A7C15ull);
    z = (z ^ (z >> 30)) * 0xBF58476D1CE4E5B9ull;
    z = (z ^ (z >> 27)) * 0x94D049BB133111EBull;
    return z ^ (z >> 31);
  }
  /// Uniform in [0, 1) with 53 random bits.
  double uniform() { return static_cast<double>(next() >> 11) * (1.0 / 9007199254740992.0); }
};

}  // namespace csc::design
