// csc-teleop — generalized CSC for k masters × l slaves (thesis Ch 11, Appendix B).
//
// Misprint (Eq 11.13): the block inverse of E = [I, D_m; D_s, I] is
//   E⁻¹ = [ (I − D_m D_s)⁻¹,  −(I − D_m D_s)⁻¹ D_m ;  −(I − D_s D_m)⁻¹ D_s,  (I − D_s D_m)⁻¹ ],
// so the second block row of Eq (11.13) reads
//   A21 = −D_s (I − D_m D_s)⁻¹ K_m   + (I − D_s D_m)⁻¹ B_s R_s,
//   A22 = −D_s (I − D_m D_s)⁻¹ B_m R_m + (I − D_s D_m)⁻¹ K_s,
//   B2  = −D_s (I − D_m D_s)⁻¹ B_m   + (I − D_s D_m)⁻¹ B_s G_s
// (the print has "−" before each (I − D_s D_m)⁻¹ term; the first row is right, using
// D_m (I − D_s D_m)⁻¹ = (I − D_m D_s)⁻¹ D_m). With this inverse the eq11.20 gains and the
// Appendix B delays reproduce the matrix of Eq (B.2) (tests/unit/test_csc_multilateral.cpp);
// with the printed signs they do not. This file never uses the printed formulas: E⁻¹A0 is
// computed by LU (csc_multilateral_loop).
//
// Also: Appendix B says Eq (B.2) comes from the gains of Eq (11.21); it comes from Eq (11.20)
// (the 2×2 case; Eq 11.21 is the 1×3 case).
#include "design/csc_multilateral.hpp"

#include <algorithm>
#include <cmath>
#include <complex>
#include <functional>
#include <map>
#include <numeric>
#include <sstream>

#include "design/delay_system.hpp"
#include "design/monic_polynomial.hpp"
#include "design/root_finder.hpp"

namespace csc::design {

namespace {

using cd = std::complex<double>;
using Eigen::MatrixXcd;
using Eigen::MatrixXd;
using Eigen::VectorXcd;
using Eigen::VectorXd;

// ---------------------------------------------------------------------------------------
// Small numerics

using Rng = SplitMix64;

double max_abs(const VectorXd& v) { return v.size() ? v.cwiseAbs().maxCoeff() : 0.0; }

std::string num(double v) {
  std::ostringstream o;
  o.precision(6);
  o << v;
  return o.str();
}

long double factorial(int n) {
  long double f = 1;
  for (int i = 2; i <= n; ++i) f *= i;
  return f;
}

// ---------------------------------------------------------------------------------------
// Parameters

MatrixXd broadcast(const MatrixXd& M, int rows, int cols, const char* name) {
  if (M.rows() == rows && M.cols() == cols) return M;
  if (M.rows() == 1 && M.cols() == 1) return MatrixXd::Constant(rows, cols, M(0, 0));
  throw DesignError(std::string("csc_multilateral: ") + name + " must be " + std::to_string(rows) + "x" +
                    std::to_string(cols) + " (or 1x1), got " + std::to_string(M.rows()) + "x" +
                    std::to_string(M.cols()));
}

VectorXd vec_or_ones(const VectorXd& v, int n, const char* name) {
  if (v.size() == 0) return VectorXd::Ones(n);
  if (v.size() == 1 && n != 1) return VectorXd::Constant(n, v(0));
  if (v.size() != n)
    throw DesignError(std::string("csc_multilateral: ") + name + " must have " + std::to_string(n) +
                      " entries, got " + std::to_string(v.size()));
  return v;
}

/// Validated, broadcast copy of the parameters plus warnings.
CscMultilateralParams normalise(const CscMultilateralParams& in, std::vector<std::string>* warnings) {
  CscMultilateralParams p = in;
  const int k = p.k(), l = p.l();
  if (k < 1 || l < 1) throw DesignError("csc_multilateral: need at least one master and one slave");
  for (int i = 0; i < k; ++i) {
    const auto& m = p.masters[i];
    if (!std::isfinite(m.a1) || !std::isfinite(m.a2) || !std::isfinite(m.b) || m.b == 0.0)
      throw DesignError("csc_multilateral: master " + std::to_string(i + 1) + " needs finite a1, a2 and b != 0");
  }
  for (int i = 0; i < l; ++i) {
    const auto& s = p.slaves[i];
    if (!std::isfinite(s.a1) || !std::isfinite(s.a2) || !std::isfinite(s.b) || s.b == 0.0)
      throw DesignError("csc_multilateral: slave " + std::to_string(i + 1) + " needs finite a1, a2 and b != 0");
  }
  p.lambda_m = vec_or_ones(p.lambda_m, k, "lambda_m");
  p.lambda_s = vec_or_ones(p.lambda_s, l, "lambda_s");
  if ((p.lambda_m.array() <= 0).any() || (p.lambda_s.array() <= 0).any() || !p.lambda_m.allFinite() ||
      !p.lambda_s.allFinite())
    throw DesignError("csc_multilateral: lambda_m, lambda_s must be finite and > 0");
  p.alpha = broadcast(p.alpha, l, k, "alpha (l x k)");
  p.k_e = vec_or_ones(p.k_e, l, "k_e");
  p.k_f = broadcast(p.k_f, k, l, "k_f (k x l)");
  p.T_m = broadcast(p.T_m.size() ? p.T_m : MatrixXd::Zero(1, 1), k, l, "T_m (k x l)");
  p.T_s = broadcast(p.T_s.size() ? p.T_s : MatrixXd::Zero(1, 1), l, k, "T_s (l x k)");
  if (!p.alpha.allFinite() || !p.k_e.allFinite() || !p.k_f.allFinite())
    throw DesignError("csc_multilateral: alpha, k_e and k_f must be finite");
  if (!p.T_m.allFinite() || !p.T_s.allFinite() || (p.T_m.array() < 0).any() || (p.T_s.array() < 0).any())
    throw DesignError("csc_multilateral: delays T_m, T_s must be finite and >= 0");
  if (p.p.size() != k || p.q.size() != l)
    throw DesignError("csc_multilateral: need k = " + std::to_string(k) + " poles p and l = " + std::to_string(l) +
                      " poles q, got " + std::to_string(p.p.size()) + " and " + std::to_string(p.q.size()));
  if (!p.p.allFinite() || !p.q.allFinite() || (p.p.array() <= 0).any() || (p.q.array() <= 0).any())
    throw DesignError("csc_multilateral: poles p, q must be finite and > 0 (s = -p, s = -q)");
  if (warnings) {
    for (int j = 0; j < l; ++j) {
      const double sum = p.alpha.row(j).sum();
      if (std::abs(sum - 1.0) > 1e-9)
        warnings->push_back("authority factors of slave " + std::to_string(j + 1) + " sum to " + num(sum) +
                            ", not 1 (Eq 11.1): the slave tracks a scaled combination of the masters");
    }
  }
  return p;
}

VectorXd b_of(const std::vector<model::JointModel>& js) {
  VectorXd b(static_cast<Eigen::Index>(js.size()));
  for (std::size_t i = 0; i < js.size(); ++i) b(static_cast<Eigen::Index>(i)) = js[i].b;
  return b;
}

double rho_of(const CscMultilateralParams& p) { return std::max({1.0, p.p.maxCoeff(), p.q.maxCoeff()}); }

double bmax_of(const CscMultilateralParams& p) {
  return std::max(b_of(p.masters).cwiseAbs().maxCoeff(), b_of(p.slaves).cwiseAbs().maxCoeff());
}

MatrixXd r_m_of(const CscMultilateralParams& p) {
  return p.k_f.array().rowwise() * p.k_e.transpose().array();
}

/// Gains as given by a caller: sizes checked, r_m filled in (= k_f k_e) when empty.
CscMultilateralGains checked_gains(const CscMultilateralParams& p, CscMultilateralGains g) {
  const int k = p.k(), l = p.l();
  if (g.r_m.size() == 0) g.r_m = r_m_of(p);
  if (g.k_m.size() != k || g.k_s.size() != l || g.r_s.rows() != l || g.r_s.cols() != k || g.G_s.rows() != l ||
      g.G_s.cols() != k || g.r_m.rows() != k || g.r_m.cols() != l || !g.k_m.allFinite() || !g.k_s.allFinite() ||
      !g.r_s.allFinite() || !g.G_s.allFinite() || !g.r_m.allFinite())
    throw DesignError("csc_multilateral: gains need finite k_m (k), k_s (l), r_s and G_s (l x k), r_m (k x l or empty)");
  return g;
}

// ---------------------------------------------------------------------------------------
// The composite loop, Eq (11.12)–(11.17), numerically.

CscMultilateralLoop loop_of(const CscMultilateralParams& p, const CscMultilateralGains& g, double mu) {
  const int k = p.k(), l = p.l(), n = k + l;
  const VectorXd bm = b_of(p.masters), bs = b_of(p.slaves);
  const MatrixXd BmRm = bm.asDiagonal() * g.r_m;   // k×l
  const MatrixXd BsRs = bs.asDiagonal() * g.r_s;   // l×k
  CscMultilateralLoop L;
  L.E = MatrixXd::Identity(n, n);
  L.E.topRightCorner(k, l) = mu * p.T_m.cwiseProduct(BmRm);     // D_m = T_m ∘ (B_m R_m)
  L.E.bottomLeftCorner(l, k) = mu * p.T_s.cwiseProduct(BsRs);   // D_s = T_s ∘ (B_s R_s)
  L.A0 = MatrixXd::Zero(n, n);
  L.A0.topLeftCorner(k, k) = g.k_m.asDiagonal();
  L.A0.topRightCorner(k, l) = BmRm;
  L.A0.bottomLeftCorner(l, k) = BsRs;
  L.A0.bottomRightCorner(l, l) = g.k_s.asDiagonal();
  L.B0 = MatrixXd::Zero(n, k);
  L.B0.topRows(k) = bm.asDiagonal();
  L.B0.bottomRows(l) = bs.asDiagonal() * g.G_s;
  Eigen::FullPivLU<MatrixXd> lu(L.E);
  if (!lu.isInvertible() || std::abs(lu.determinant()) < 1e-12)
    throw DesignError("csc_multilateral: E = [I, T_m∘(B_m R_m); T_s∘(B_s R_s), I] of Eq (11.12) is singular");
  L.A = lu.solve(L.A0);  // Eq (11.13)
  L.B = lu.solve(L.B0);
  MatrixXd T = MatrixXd::Identity(n, n), Ti = MatrixXd::Identity(n, n);  // Eq (11.14)
  T.bottomLeftCorner(l, k) = -p.alpha;
  Ti.bottomLeftCorner(l, k) = p.alpha;
  L.At = T * L.A * Ti;  // Eq (11.16)/(11.17)
  L.Bt = T * L.B;
  return L;
}

VectorXd scaled_charpoly(const MatrixXd& M, double rho) {
  return characteristic_polynomial<double>(M / rho, nullptr);
}

VectorXd target_poly(const VectorXd& poles, double rho) {
  return polynomial_from_roots<double>(VectorXd(-poles / rho));
}

/// The k + l + 2kl conditions (scaled), poles as given.
VectorXd residuals_of(const CscMultilateralParams& p, const CscMultilateralGains& g, PoleCondition cond,
                      const VectorXd& pm, const VectorXd& ps, double mu) {
  const int k = p.k(), l = p.l();
  const double rho = rho_of(p), bmax = bmax_of(p);
  VectorXd r(k + l + 2 * k * l);
  CscMultilateralLoop L;
  try {
    L = loop_of(p, g, mu);
  } catch (const DesignError&) {
    r.setConstant(1e6);
    return r;
  }
  const MatrixXd At21 = L.At.bottomLeftCorner(l, k), Bt2 = L.Bt.bottomRows(l);
  Eigen::Index o = 0;
  for (int j = 0; j < l; ++j)
    for (int i = 0; i < k; ++i) r(o++) = At21(j, i) / rho;
  for (int j = 0; j < l; ++j)
    for (int i = 0; i < k; ++i) r(o++) = Bt2(j, i) / bmax;
  const VectorXd c11 = scaled_charpoly(L.At.topLeftCorner(k, k), rho);
  const VectorXd c22 = scaled_charpoly(L.At.bottomRightCorner(l, l), rho);
  if (cond == PoleCondition::PerBlock) {
    r.segment(o, k) = c11 - target_poly(pm, rho);
    r.segment(o + k, l) = c22 - target_poly(ps, rho);
  } else {
    VectorXd all(k + l);
    all << pm, ps;
    r.segment(o, k + l) = monic_product(c11, c22) - target_poly(all, rho);
  }
  return r;
}

// Packing of the solved gains: [k_m; k_s; r_s row-major; G_s row-major].
VectorXd pack(const CscMultilateralGains& g) {
  const auto k = g.k_m.size(), l = g.k_s.size();
  VectorXd x(k + l + 2 * k * l);
  x << g.k_m, g.k_s, VectorXd::Zero(2 * k * l);
  Eigen::Index o = k + l;
  for (Eigen::Index j = 0; j < l; ++j)
    for (Eigen::Index i = 0; i < k; ++i) x(o++) = g.r_s(j, i);
  for (Eigen::Index j = 0; j < l; ++j)
    for (Eigen::Index i = 0; i < k; ++i) x(o++) = g.G_s(j, i);
  return x;
}

CscMultilateralGains unpack(const VectorXd& x, int k, int l, const MatrixXd& r_m) {
  CscMultilateralGains g;
  g.k_m = x.head(k);
  g.k_s = x.segment(k, l);
  g.r_s.resize(l, k);
  g.G_s.resize(l, k);
  Eigen::Index o = k + l;
  for (int j = 0; j < l; ++j)
    for (int i = 0; i < k; ++i) g.r_s(j, i) = x(o++);
  for (int j = 0; j < l; ++j)
    for (int i = 0; i < k; ++i) g.G_s(j, i) = x(o++);
  g.r_m = r_m;
  return g;
}

/// Ã21 = 0 and B̃2 = 0 solved for R_s and G_s given K_m, K_s (exact, linear):
/// the span of [I; A] is invariant under E⁻¹A0 iff A0 [I; A] = E [I; A] Ã11, i.e.
///   K_m + B_m R_m A = (I + D_m A) Ã11           → Ã11 (independent of K_s, R_s, G_s)
///   B_s R_s + K_s A = (D_s + A) Ã11, D_s = T_s∘(B_s R_s): row j of Y = B_s R_s solves
///   y_j (I − diag(T_s,j) Ã11) = A_j Ã11 − k_s^j A_j;
/// and B̃2 = 0 iff B0 = E [I; A] B̃1: G_s = B_s⁻¹ (D_s + A)(I + D_m A)⁻¹ B_m.
/// At mu = 0: R_s = B_s⁻¹ (A K_m − K_s A + A B_m R_m A), G_s = B_s⁻¹ A B_m.
CscMultilateralGains complete_gains(const CscMultilateralParams& p, const MatrixXd& r_m, const VectorXd& k_m,
                                    const VectorXd& k_s, double mu) {
  const int k = p.k(), l = p.l();
  const VectorXd bm = b_of(p.masters), bs = b_of(p.slaves);
  const MatrixXd& A = p.alpha;
  const MatrixXd BmRm = bm.asDiagonal() * r_m;
  const MatrixXd Dm = mu * p.T_m.cwiseProduct(BmRm);
  const MatrixXd N = MatrixXd::Identity(k, k) + Dm * A;
  Eigen::PartialPivLU<MatrixXd> Nlu(N);
  const MatrixXd At11 = Nlu.solve(MatrixXd(k_m.asDiagonal()) + BmRm * A);
  MatrixXd Y(l, k);
  for (int j = 0; j < l; ++j) {
    const Eigen::RowVectorXd rhs = A.row(j) * At11 - k_s(j) * A.row(j);
    const MatrixXd Mj = MatrixXd::Identity(k, k) - (mu * p.T_s.row(j).transpose()).asDiagonal() * At11;
    Y.row(j) = Mj.transpose().partialPivLu().solve(rhs.transpose()).transpose();
  }
  const MatrixXd Ds = mu * p.T_s.cwiseProduct(Y);
  CscMultilateralGains g;
  g.k_m = k_m;
  g.k_s = k_s;
  g.r_m = r_m;
  g.r_s = bs.cwiseInverse().asDiagonal() * Y;
  g.G_s = bs.cwiseInverse().asDiagonal() * ((Ds + A) * Nlu.solve(MatrixXd(bm.asDiagonal())));
  return g;
}

/// Damped Newton with a central-difference Jacobian (square systems): the continuation's
/// corrector. (The shared root finder's Levenberg–Marquardt steps with forward differences
/// stall near 1e-8 on the 8×8 characteristic-polynomial conditions.)
bool newton_fd(const std::function<VectorXd(const VectorXd&)>& f, VectorXd& x, double tol, int maxit) {
  VectorXd fx = f(x);
  double fn = max_abs(fx);
  for (int it = 0; it < maxit && fn > tol; ++it) {
    MatrixXd J(fx.size(), x.size());
    for (Eigen::Index i = 0; i < x.size(); ++i) {
      const double h = 1e-6 * std::max(1.0, std::abs(x(i)));
      VectorXd xp = x, xm = x;
      xp(i) += h;
      xm(i) -= h;
      J.col(i) = (f(xp) - f(xm)) / (2 * h);
    }
    const VectorXd step = J.fullPivLu().solve(-fx);
    if (!step.allFinite()) return false;
    bool ok = false;
    double a = 1.0;
    for (int ls = 0; ls < 20; ++ls, a *= 0.5) {
      const VectorXd xn = x + a * step;
      const VectorXd fnew = f(xn);
      if (fnew.allFinite() && max_abs(fnew) < fn) {
        x = xn;
        fx = fnew;
        fn = max_abs(fx);
        ok = true;
        break;
      }
    }
    if (!ok) break;
  }
  return fn <= tol && x.allFinite();
}

// ---------------------------------------------------------------------------------------
// Additive inverse eigenvalue problem eig(diag(x) + V) = target.

struct Aiep {
  MatrixXd V;     // scaled
  VectorXd tgt;   // scaled target eigenvalues
  VectorXd ctgt;  // their polynomial
};

/// Real Newton with backtracking; exact Jacobian ∂c_(j+1)/∂x_i = −(B_j)_ii.
bool aiep_newton(const Aiep& P, VectorXd& x, double* res_out) {
  const Eigen::Index n = x.size();
  std::vector<MatrixXd> B;
  auto F = [&](const VectorXd& y, MatrixXd* J) {
    MatrixXd M = P.V;
    M.diagonal() += y;
    const VectorXd c = characteristic_polynomial<double>(M, J ? &B : nullptr);
    if (J) {
      J->resize(n, n);
      for (Eigen::Index j = 0; j < n; ++j) (*J).row(j) = -B[static_cast<std::size_t>(j)].diagonal().transpose();
    }
    return VectorXd(c - P.ctgt);
  };
  MatrixXd J;
  VectorXd f = F(x, &J);
  double fn = max_abs(f);
  for (int it = 0; it < 60 && fn > 1e-14; ++it) {
    Eigen::PartialPivLU<MatrixXd> lu(J);
    const VectorXd step = lu.solve(-f);
    if (!step.allFinite()) break;
    double a = 1.0;
    bool ok = false;
    for (int ls = 0; ls < 30; ++ls, a *= 0.5) {
      const VectorXd xn = x + a * step;
      const VectorXd fnew = F(xn, nullptr);
      if (fnew.allFinite() && max_abs(fnew) < fn * (1 - 1e-4 * a)) {
        x = xn;
        ok = true;
        break;
      }
    }
    if (!ok) break;
    f = F(x, &J);
    fn = max_abs(f);
  }
  if (res_out) *res_out = fn;
  return fn <= 1e-11 && x.allFinite();
}

/// One homotopy path, H(x, t) = c(diag(x) + t V) − c(z(t)), z(t) = (1 − t) z0 + t tgt.
/// Euler predictor, Newton corrector, adaptive step; returns false on failure.
bool track(const Aiep& P, const VectorXcd& z0, VectorXcd& x) {
  const Eigen::Index n = x.size();
  const MatrixXcd Vc = P.V.cast<cd>();
  const VectorXcd dz = P.tgt.cast<cd>() - z0;
  std::vector<MatrixXcd> B;
  auto H = [&](const VectorXcd& y, double t, MatrixXcd* J, VectorXcd* Ht) {
    MatrixXcd M = t * Vc;
    M.diagonal() += y;
    const VectorXcd z = z0 + t * dz;
    const VectorXcd c = characteristic_polynomial<cd>(M, (J || Ht) ? &B : nullptr);
    if (J) {
      J->resize(n, n);
      for (Eigen::Index j = 0; j < n; ++j) J->row(j) = -B[static_cast<std::size_t>(j)].diagonal().transpose();
    }
    if (Ht) {
      Ht->resize(n);
      for (Eigen::Index j = 0; j < n; ++j) (*Ht)(j) = -(B[static_cast<std::size_t>(j)] * Vc).trace();
      // minus d/dt of the coefficients of Π (s − z_i): Σ_i (−z_i') Π_{m≠i} (s − z_m)
      for (Eigen::Index i = 0; i < n; ++i) {
        VectorXcd others(n - 1);
        for (Eigen::Index m = 0, o = 0; m < n; ++m)
          if (m != i) others(o++) = z(m);
        VectorXcd d(n);
        d(0) = 1.0;
        if (n > 1) d.tail(n - 1) = polynomial_from_roots<cd>(others);
        *Ht += dz(i) * d;  // −(−z_i') d
      }
    }
    return VectorXcd(c - polynomial_from_roots<cd>(z));
  };
  double t = 0.0, h = 0.02;
  MatrixXcd J;
  VectorXcd Ht;
  int steps = 0;
  while (t < 1.0) {
    if (++steps > 20000 || h < 1e-10) return false;
    const double dt = std::min(h, 1.0 - t);
    H(x, t, &J, &Ht);
    Eigen::PartialPivLU<MatrixXcd> lu(J);
    const VectorXcd tangent = lu.solve(-Ht);
    VectorXcd y = x + dt * tangent;
    const double t1 = (dt == 1.0 - t) ? 1.0 : t + dt;
    bool ok = false;
    int its = 0;
    double first = 0;
    for (; its < 4; ++its) {
      const VectorXcd f = H(y, t1, &J, nullptr);
      const VectorXcd d = Eigen::PartialPivLU<MatrixXcd>(J).solve(-f);
      if (!d.allFinite()) break;
      const double dn = d.norm(), scale = 1.0 + y.norm();
      if (its == 0) first = dn;
      y += d;
      if (its == 0 && dn > 0.1 * scale) break;  // too far: possible path jump
      if (dn < 1e-10 * scale) {
        ok = true;
        break;
      }
      if (its > 0 && dn > 0.5 * first) break;   // not contracting
    }
    if (ok && y.allFinite() && y.norm() < 1e8) {
      x = y;
      t = t1;
      if (its <= 1) h = std::min(2.0 * h, 0.1);
    } else {
      h *= 0.5;
    }
  }
  // end game: Newton at t = 1
  for (int its = 0; its < 30; ++its) {
    const VectorXcd f = H(x, 1.0, &J, nullptr);
    const VectorXcd d = Eigen::PartialPivLU<MatrixXcd>(J).solve(-f);
    if (!d.allFinite()) return false;
    x += d;
    if (d.norm() < 1e-14 * (1.0 + x.norm())) break;
  }
  return x.allFinite();
}

}  // namespace

AiepResult additive_inverse_eigenvalues(const MatrixXd& V, const VectorXd& eigenvalues, bool exhaustive, int starts,
                                        std::uint64_t seed) {
  const Eigen::Index n = V.rows();
  if (V.cols() != n || eigenvalues.size() != n || n < 1)
    throw DesignError("additive_inverse_eigenvalues: V must be square and match the eigenvalues");
  const double rho = std::max({1.0, eigenvalues.cwiseAbs().maxCoeff(), V.cwiseAbs().maxCoeff()});
  Aiep P{V / rho, eigenvalues / rho, VectorXd()};
  P.ctgt = polynomial_from_roots<double>(P.tgt);
  AiepResult out;
  std::vector<VectorXd> found;  // scaled
  auto add_real = [&](VectorXd x) {
    for (const auto& f : found)
      if ((f - x).norm() <= 1e-7 * std::max(1.0, f.norm())) return;
    found.push_back(std::move(x));
  };
  Rng rng{seed * 0x9E3779B97F4A7C15ull + 17};
  if (exhaustive) {
    VectorXcd z0(n);
    for (Eigen::Index i = 0; i < n; ++i) z0(i) = cd(2.0 * rng.uniform() - 1.0, 2.0 * rng.uniform() - 1.0);
    std::vector<int> perm(static_cast<std::size_t>(n));
    std::iota(perm.begin(), perm.end(), 0);
    std::vector<VectorXcd> endpoints;
    bool all_ok = true;
    do {
      VectorXcd x(n);
      for (Eigen::Index i = 0; i < n; ++i) x(i) = z0(perm[static_cast<std::size_t>(i)]);
      ++out.paths;
      if (!track(P, z0, x)) {
        all_ok = false;
        continue;
      }
      bool dup = false;
      for (const auto& e : endpoints)
        if ((e - x).norm() <= 1e-6 * std::max(1.0, e.norm())) dup = true;
      if (dup) {
        all_ok = false;  // two paths met: a singular endpoint or a path jump
        continue;
      }
      endpoints.push_back(x);
      if (x.imag().norm() <= 1e-7 * std::max(1.0, x.norm())) {
        VectorXd xr = x.real();
        if (aiep_newton(P, xr, nullptr)) add_real(xr);
      }
    } while (std::next_permutation(perm.begin(), perm.end()));
    out.finite_endpoints = static_cast<int>(endpoints.size());
    out.complete = all_ok && static_cast<long double>(endpoints.size()) == factorial(static_cast<int>(n));
  } else {
    std::vector<int> perm(static_cast<std::size_t>(n));
    std::iota(perm.begin(), perm.end(), 0);
    for (int s = 0; s < std::max(1, starts); ++s) {
      if (s > 0)  // Fisher–Yates
        for (Eigen::Index i = n - 1; i > 0; --i)
          std::swap(perm[static_cast<std::size_t>(i)],
                    perm[static_cast<std::size_t>(rng.next() % static_cast<std::uint64_t>(i + 1))]);
      VectorXd x(n);
      for (Eigen::Index i = 0; i < n; ++i) x(i) = P.tgt(perm[static_cast<std::size_t>(i)]) - P.V(i, i);
      ++out.paths;
      if (aiep_newton(P, x, nullptr)) add_real(x);
    }
    out.finite_endpoints = static_cast<int>(found.size());
    out.complete = false;
  }
  for (auto& f : found) out.real.push_back(f * rho);
  std::sort(out.real.begin(), out.real.end(), [](const VectorXd& a, const VectorXd& b) { return a.norm() < b.norm(); });
  return out;
}

Eigen::MatrixXd csc_multilateral_r_m(const CscMultilateralParams& params) {
  return r_m_of(normalise(params, nullptr));
}

CscMultilateralLoop csc_multilateral_loop(const CscMultilateralParams& params, const CscMultilateralGains& gains,
                                          double delay_scale) {
  const CscMultilateralParams p = normalise(params, nullptr);
  return loop_of(p, checked_gains(p, gains), delay_scale);
}

Eigen::VectorXd csc_multilateral_residuals(const CscMultilateralParams& params, const CscMultilateralGains& gains,
                                           PoleCondition condition, double delay_scale) {
  const CscMultilateralParams p = normalise(params, nullptr);
  return residuals_of(p, checked_gains(p, gains), condition, p.p, p.q, delay_scale);
}

namespace {

CscMultilateralStability stability_of(const CscMultilateralParams& p, const CscMultilateralGains& g, bool with_lmi,
                                      const LmiOptions& lmi) {
  CscMultilateralStability st;
  try {
    st.At = loop_of(p, g, 1.0).At;
  } catch (const DesignError& e) {
    st.hurwitz = false;
    st.spectral_abscissa = std::numeric_limits<double>::infinity();
    st.reason = std::string("no Taylor model: ") + e.what();
    return st;
  }
  st.eigenvalues = Eigen::EigenSolver<MatrixXd>(st.At, false).eigenvalues();
  st.spectral_abscissa = st.eigenvalues.real().maxCoeff();
  st.hurwitz = st.spectral_abscissa < -1e-9;
  st.reason = std::string(st.hurwitz ? "Hurwitz" : "not Hurwitz") + ": max Re eig Ã = " + num(st.spectral_abscissa) +
              " (Taylor-delayed Eq 11.17 at the link delays)";
  if (with_lmi) {
    st.lmi = lyapunov_lmi(st.At, lmi);  // Eq (B.1)
    st.reason += std::string("; LMI (B.1) ") + (st.lmi->feasible ? "feasible" : "infeasible") + ": " + st.lmi->reason;
  }
  return st;
}

bool is_stable(const CscMultilateralStability& s) { return s.hurwitz && (!s.lmi || s.lmi->feasible); }

double gain_norm(const CscMultilateralGains& g) { return pack(g).norm(); }

/// Eigenvalues of a block as positive pole numbers, sorted (real parts; complex → NaN-free).
VectorXd poles_of(const MatrixXd& M) {
  const VectorXcd e = Eigen::EigenSolver<MatrixXd>(M, false).eigenvalues();
  VectorXd p = -e.real();
  std::sort(p.data(), p.data() + p.size());
  return p;
}

/// Distinct sub-multisets of size k of `all` (sorted), each with its complement.
std::vector<std::pair<VectorXd, VectorXd>> splits_of(const VectorXd& all_in, int k) {
  VectorXd all = all_in;
  std::sort(all.data(), all.data() + all.size());
  const int n = static_cast<int>(all.size());
  std::vector<std::pair<VectorXd, VectorXd>> out;
  std::vector<bool> pick(static_cast<std::size_t>(n), false);
  std::fill(pick.begin(), pick.begin() + k, true);
  do {
    VectorXd a(k), b(n - k);
    for (int i = 0, ia = 0, ib = 0; i < n; ++i) (pick[static_cast<std::size_t>(i)] ? a(ia++) : b(ib++)) = all(i);
    bool dup = false;
    for (const auto& s : out)
      if ((s.first - a).norm() == 0.0) dup = true;
    if (!dup) out.emplace_back(a, b);
  } while (std::prev_permutation(pick.begin(), pick.end()));
  return out;
}

}  // namespace

CscMultilateralStability csc_multilateral_stability(const CscMultilateralParams& params,
                                                    const CscMultilateralGains& gains, bool with_lmi,
                                                    const LmiOptions& lmi) {
  const CscMultilateralParams p = normalise(params, nullptr);
  return stability_of(p, checked_gains(p, gains), with_lmi, lmi);
}

CscMultilateralSteadyState csc_multilateral_steady_state(const CscMultilateralParams& params,
                                                         const CscMultilateralGains& gains_in, const VectorXd& F_m) {
  const CscMultilateralParams p = normalise(params, nullptr);
  const CscMultilateralGains gains = checked_gains(p, gains_in);
  const int k = p.k(), l = p.l();
  if (F_m.size() != k) throw DesignError("csc_multilateral_steady_state: F_m needs k entries");
  // Equilibria do not depend on the delays: 0 = A0 s + B0 F_m (Eq 11.12 with s' = 0).
  const CscMultilateralLoop L = loop_of(p, gains, 0.0);
  Eigen::FullPivLU<MatrixXd> lu(L.A0);
  if (!lu.isInvertible()) throw DesignError("csc_multilateral_steady_state: A0 is singular (no unique equilibrium)");
  const VectorXd s = lu.solve(-L.B0 * F_m);
  CscMultilateralSteadyState ss;
  ss.s_m = s.head(k);
  ss.s_s = s.tail(l);
  ss.x_m1 = ss.s_m.cwiseQuotient(p.lambda_m);  // x2 = 0 at rest: s = λ x1
  ss.x_s1 = ss.s_s.cwiseQuotient(p.lambda_s);
  ss.F_e = p.k_e.cwiseProduct(ss.x_s1);
  ss.F_r = gains.r_m * ss.s_s;  // Σ_i r_mj^i s_s^i
  return ss;
}

CscMultilateralDesign design_csc_multilateral(const CscMultilateralParams& params,
                                              const CscMultilateralOptions& opt) {
  CscMultilateralDesign D;
  const CscMultilateralParams p = normalise(params, &D.warnings);
  const int k = p.k(), l = p.l();
  const VectorXd bm = b_of(p.masters);
  const MatrixXd r_m = r_m_of(p);
  const MatrixXd& A = p.alpha;
  const double mu = opt.delays == DelayModel::Taylor ? 1.0 : 0.0;
  const bool taylor = mu > 0.0 && (p.T_m.maxCoeff() > 0.0 || p.T_s.maxCoeff() > 0.0);

  // Pole assignments: per block one split (p | q); product: every distinct split of p ∪ q.
  std::vector<std::pair<VectorXd, VectorXd>> splits;
  long double N = 0;
  if (opt.condition == PoleCondition::PerBlock) {
    splits.emplace_back(p.p, p.q);
    N = factorial(k) * factorial(l);
  } else {
    VectorXd all(k + l);
    all << p.p, p.q;
    splits = splits_of(all, k);
    N = factorial(k + l);
  }
  const bool exhaustive = N <= static_cast<long double>(opt.exhaustive_limit);
  if (!exhaustive && opt.condition == PoleCondition::Product) {
    splits.assign(1, {p.p, p.q});  // documented reduction, see `search`
  }

  // Delay-free stage (Eq 11.18 solved exactly, Eq 11.19 as two AIEPs).
  const MatrixXd Vm = bm.asDiagonal() * r_m * A;    // Ã11 = K_m + B_m R_m A
  const MatrixXd Vs = -A * bm.asDiagonal() * r_m;   // Ã22 = K_s − A B_m R_m
  struct Cand {
    CscMultilateralGains g;
    VectorXd pm, ps;
  };
  std::vector<Cand> free_cands;
  bool complete = exhaustive;
  int paths = 0, endpoints_m = 0, endpoints_s = 0;
  for (std::size_t si = 0; si < splits.size(); ++si) {
    const auto& [pm, ps] = splits[si];
    const AiepResult am = additive_inverse_eigenvalues(Vm, -pm, exhaustive, opt.search_starts, opt.seed + 2 * si);
    const AiepResult as = additive_inverse_eigenvalues(Vs, -ps, exhaustive, opt.search_starts, opt.seed + 2 * si + 1);
    complete = complete && am.complete && as.complete;
    paths += am.paths + as.paths;
    endpoints_m += am.finite_endpoints;
    endpoints_s += as.finite_endpoints;
    for (const auto& km : am.real)
      for (const auto& ks : as.real) free_cands.push_back({complete_gains(p, r_m, km, ks, 0.0), pm, ps});
  }

  std::ostringstream search;
  if (exhaustive) {
    search << "exhaustive: " << splits.size() << " pole assignment(s) of "
           << (opt.condition == PoleCondition::PerBlock ? "per-block" : "product") << " conditions, "
           << "homotopy continuation with " << paths << " paths (k! + l! per assignment; "
           << (complete ? "every path ended at a distinct regular point: all real solutions of the delay-free "
                          "conditions are listed"
                        : "NOT certified: some paths failed or met, the list may be incomplete")
           << ")";
  } else {
    search << "search (size " << k << "x" << l << " beyond the exhaustive limit N = "
           << static_cast<double>(N) << " > " << opt.exhaustive_limit << "): "
           << (opt.condition == PoleCondition::Product ? "product condition restricted to the split (p | q); " : "")
           << "damped Newton on each additive inverse eigenvalue problem from " << opt.search_starts
           << " first-order seeds x = -sigma(p) - diag V (identity and random permutations sigma, seed " << opt.seed
           << "); real solutions found: " << endpoints_m << " for K_m, " << endpoints_s
           << " for K_s; other real solutions may exist";
  }

  // Taylor stage: continuation in the delay scale, then the full system.
  std::vector<Cand> cands;
  if (!taylor) {
    cands = free_cands;
  } else {
    complete = false;
    int lost = 0;
    // Continue the delay-free solutions of smallest gain norm first, at most max_continued.
    std::vector<std::size_t> order(free_cands.size());
    std::iota(order.begin(), order.end(), std::size_t{0});
    std::vector<double> norms(free_cands.size());
    for (std::size_t i = 0; i < free_cands.size(); ++i) norms[i] = gain_norm(free_cands[i].g);
    std::stable_sort(order.begin(), order.end(), [&](std::size_t a, std::size_t b) { return norms[a] < norms[b]; });
    if (opt.max_continued >= 0 && order.size() > static_cast<std::size_t>(opt.max_continued))
      order.resize(static_cast<std::size_t>(opt.max_continued));
    std::vector<const Cand*> lost_seeds;
    for (const std::size_t ci : order) {
      const Cand& c = free_cands[ci];
      VectorXd x(k + l);
      x << c.g.k_m, c.g.k_s;
      auto reduced = [&](double m) {
        return [&, m](const VectorXd& y) {
          const CscMultilateralGains g = complete_gains(p, r_m, y.head(k), y.tail(l), m);
          const VectorXd r = residuals_of(p, g, PoleCondition::PerBlock, c.pm, c.ps, m);
          return VectorXd(r.tail(k + l));
        };
      };
      double m = 0.0, h = 0.25;
      VectorXd prev = x;
      double mprev = 0.0;
      bool ok = true;
      while (m < 1.0) {
        const double m1 = std::min(1.0, m + h);
        VectorXd y = x;
        if (m > 0.0) y = x + (x - prev) * ((m1 - m) / (m - mprev));  // secant predictor
        // loose on the way, tight at the end (the path only has to be followed)
        if (newton_fd(reduced(m1), y, m1 < 1.0 ? 1e-8 : 1e-12, 30)) {
          prev = x;
          mprev = m;
          x = y;
          m = m1;
          h = std::min(0.5, 1.5 * h);
        } else if ((h *= 0.5) < 1.0 / 1024) {
          ok = false;
          break;
        }
      }
      if (!ok) {
        ++lost;
        lost_seeds.push_back(&c);
        continue;
      }
      cands.push_back({complete_gains(p, r_m, x.head(k), x.tail(l), 1.0), c.pm, c.ps});
    }
    // The full k + l + 2kl system by the multi-start root finder, seeded by the continued
    // solutions (verified and polished there) and by the delay-free solutions whose
    // continuation was lost (they may still lead to a root of the delayed system).
    const int nfull = k + l + 2 * k * l;
    RootSearch fs;
    for (const auto& c : cands) fs.seeds.push_back(pack(c.g));
    for (const Cand* c : lost_seeds) fs.seeds.push_back(pack(c->g));
    cands.clear();
    fs.random_starts = opt.random_starts;
    fs.box_min = 1e-2;
    fs.box_max = 1e2;
    fs.seed = opt.seed;
    fs.tolerance = 1e-11;
    fs.max_iterations = 200;
    const auto full = [&](const VectorXd& x) {
      return residuals_of(p, unpack(x, k, l, r_m), opt.condition, p.p, p.q, 1.0);
    };
    for (const Root& r : find_real_roots(full, nfull, fs)) {
      const CscMultilateralGains g = unpack(r.x, k, l, r_m);
      try {
        const CscMultilateralLoop L = loop_of(p, g, 1.0);
        cands.push_back({g, poles_of(L.At.topLeftCorner(k, k)), poles_of(L.At.bottomRightCorner(l, l))});
      } catch (const DesignError&) {
      }
    }
    search << "; Taylor delays: " << order.size() << " of " << free_cands.size()
           << " delay-free solution(s) (smallest gain norm first, at most max_continued = " << opt.max_continued
           << ") continued in the delay scale 0 -> 1 (" << lost << " lost at a turning point), then the full " << nfull
           << "-unknown system solved by the multi-start root finder seeded by the continued and the lost ones"
           << (opt.random_starts ? " and " + std::to_string(opt.random_starts) + " random starts" : std::string())
           << "; completeness is not promised with delays";
  }

  // Residuals on the design model, distinct solutions.
  int rejected = 0;
  std::vector<VectorXd> packed;  // of D.solutions
  for (auto& c : cands) {
    CscMultilateralSolution s;
    s.gains = c.g;
    s.residual = max_abs(residuals_of(p, c.g, opt.condition, p.p, p.q, mu));
    if (!(s.residual < 1e-9)) {
      ++rejected;
      continue;
    }
    // R_s and G_s are functions of (K_m, K_s) (complete_gains), so (K_m, K_s) identifies a
    // solution; compared entry-wise with early exit (thousands of solutions beyond 4×4).
    VectorXd x(k + l);
    x << c.g.k_m, c.g.k_s;
    const double tol = 1e-6 * std::max(1.0, x.cwiseAbs().maxCoeff());
    bool dup = false;
    for (const auto& o : packed) {
      Eigen::Index i = 0;
      while (i < x.size() && std::abs(o(i) - x(i)) <= tol) ++i;
      if (i == x.size()) {
        dup = true;
        break;
      }
    }
    if (dup) continue;
    packed.push_back(std::move(x));
    s.poles_m = c.pm;
    s.poles_s = c.ps;
    std::sort(s.poles_m.data(), s.poles_m.data() + s.poles_m.size());
    std::sort(s.poles_s.data(), s.poles_s.data() + s.poles_s.size());
    s.gain_norm = gain_norm(c.g);
    D.solutions.push_back(std::move(s));
  }
  if (rejected)
    D.warnings.push_back(std::to_string(rejected) + " candidate(s) rejected: design-model residual >= 1e-9");

  // Initial guess: refine on the full design system.
  std::optional<VectorXd> guess_root;
  if (opt.initial_guess) {
    CscMultilateralGains g0 = *opt.initial_guess;
    g0.r_m = r_m;
    g0 = checked_gains(p, g0);
    VectorXd x = pack(g0);
    RootSearch gs;
    gs.tolerance = 1e-11;
    gs.max_iterations = 300;
    const auto full = [&](const VectorXd& y) {
      return residuals_of(p, unpack(y, k, l, r_m), opt.condition, p.p, p.q, mu);
    };
    if (!refine_root(full, x, gs))
      throw DesignError("csc_multilateral: the initial guess does not converge to a solution of the design conditions");
    const CscMultilateralGains g = unpack(x, k, l, r_m);
    bool known = false;
    for (const auto& o : D.solutions)
      if ((pack(o.gains) - x).norm() <= 1e-6 * std::max(1.0, x.norm())) known = true;
    if (!known) {
      CscMultilateralSolution s;
      s.gains = g;
      s.residual = max_abs(full(x));
      const CscMultilateralLoop L = loop_of(p, g, mu);
      s.poles_m = poles_of(L.At.topLeftCorner(k, k));
      s.poles_s = poles_of(L.At.bottomRightCorner(l, l));
      s.gain_norm = gain_norm(g);
      D.solutions.push_back(std::move(s));
    }
    guess_root = x;
  }
  if (D.solutions.empty())
    throw DesignError("csc_multilateral: no real solution of the design conditions found (" + search.str() + ")");

  // Stability at the link delays, then the rule.
  const bool lmi_all = static_cast<int>(D.solutions.size()) <= opt.lmi_all_max;
  for (auto& s : D.solutions) s.stability = stability_of(p, s.gains, lmi_all, opt.lmi);
  std::stable_sort(D.solutions.begin(), D.solutions.end(),
                   [](const CscMultilateralSolution& a, const CscMultilateralSolution& b) {
                     const bool sa = is_stable(a.stability), sb = is_stable(b.stability);
                     if (sa != sb) return sa;
                     return a.gain_norm < b.gain_norm;
                   });
  D.rule = "stable first (Taylor-delayed composite master-error matrix of Eq 11.17 Hurwitz at the link delays" +
           std::string(lmi_all ? " and Lyapunov LMI of Eq B.1 feasible" : "") +
           "), then the smallest Euclidean norm of (k_m, k_s, r_s, G_s)";
  D.chosen = 0;
  if (guess_root) {
    for (std::size_t i = 0; i < D.solutions.size(); ++i)
      if ((pack(D.solutions[i].gains) - *guess_root).norm() <= 1e-6 * std::max(1.0, guess_root->norm())) D.chosen = i;
    D.rule = "the root the initial guess converged to (the rule order is: " + D.rule + ")";
  } else if (opt.choose_index) {
    if (*opt.choose_index < 0 || *opt.choose_index >= static_cast<int>(D.solutions.size()))
      throw DesignError("csc_multilateral: choose_index " + std::to_string(*opt.choose_index) + " is out of range (" +
                        std::to_string(D.solutions.size()) + " solutions)");
    D.chosen = static_cast<std::size_t>(*opt.choose_index);
    D.rule = "solution " + std::to_string(D.chosen) + " chosen by index (the rule order is: " + D.rule + ")";
  }
  auto& ch = D.solutions[D.chosen];
  if (!ch.stability.lmi) ch.stability = stability_of(p, ch.gains, true, opt.lmi);
  if (!is_stable(ch.stability))
    D.warnings.push_back("the chosen solution is not stable at the link delays: " + ch.stability.reason);

  // True delayed composite loop (Eq 11.6/11.7 with per-link delays), grouped by delay value.
  if (opt.true_delay_roots) {
    const VectorXd bs = b_of(p.slaves);
    DelaySystem sys;
    sys.A0 = MatrixXd::Zero(k + l, k + l);
    sys.A0.topLeftCorner(k, k) = ch.gains.k_m.asDiagonal();
    sys.A0.bottomRightCorner(l, l) = ch.gains.k_s.asDiagonal();
    std::map<double, MatrixXd> by_delay;
    auto put = [&](double tau, int r, int c, double v) {
      if (tau == 0.0) {
        sys.A0(r, c) += v;
        return;
      }
      auto it = by_delay.try_emplace(tau, MatrixXd::Zero(k + l, k + l)).first;
      it->second(r, c) += v;
    };
    for (int j = 0; j < k; ++j)
      for (int i = 0; i < l; ++i) put(p.T_m(j, i), j, k + i, bm(j) * r_m(j, i));
    for (int j = 0; j < l; ++j)
      for (int i = 0; i < k; ++i) put(p.T_s(j, i), k + j, i, bs(j) * ch.gains.r_s(j, i));
    for (auto& [tau, M] : by_delay) sys.delayed.push_back({tau, M});
    try {
      const CharacteristicRoots cr = rightmost_roots(sys, 6);
      D.true_delay_roots = cr.roots;
      D.true_delay_abscissa = cr.spectral_abscissa;
      if (cr.spectral_abscissa >= 0)
        D.warnings.push_back("the true delayed composite loop of the chosen solution is not stable: abscissa " +
                             num(cr.spectral_abscissa));
    } catch (const DesignError& e) {
      D.warnings.push_back(std::string("true delayed roots not computed: ") + e.what());
    }
  }
  D.complete = complete;
  D.search = search.str();
  return D;
}

}  // namespace csc::design
