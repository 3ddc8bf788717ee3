// csc-teleop — disturbance-observer-based extended state convergence, k × l (thesis Ch 5).
//
// Misprints:
//  - Eq (5.13): the block inverse of E = [I, D_m; D_s, I] is
//      [ (I − D_m D_s)⁻¹, −(I − D_m D_s)⁻¹ D_m ; −(I − D_s D_m)⁻¹ D_s, (I − D_s D_m)⁻¹ ],
//    so A21 = −D_s (I − D_m D_s)⁻¹ Ā_m + (I − D_s D_m)⁻¹ B_s R_s and A22 = −D_s (I − D_m D_s)⁻¹
//    B_m R_m + (I − D_s D_m)⁻¹ Ā_s, B2 = −D_s(I − D_m D_s)⁻¹ B_m + (I − D_s D_m)⁻¹ B_s G_s (the
//    print has "−" before each (I − D_s D_m)⁻¹ term, as Eq 11.13 does). Eq (5.13) also writes
//    K_m, K_s where A_m + B_m K_m, A_s + B_s K_s are meant. This file computes E⁻¹A0 by LU.
//  - Eq (5.9) writes B_s = diag(B_s1 … B_sk) (l blocks are meant) and A_k for A_s.
//  - Sec 5.3 states R_mkl = [0.1 0]; the printed gains (5.21) need R_mkl = k_f k_e [1 0] = [1 0]
//    (tests/reference/gains.yaml, eq5.21 notes).
//  - Eq (5.18) states the pole condition as a product; the printed set satisfies the per-block
//    conditions (master polynomial (s+6)²(s+8)², error polynomial (s+6)²(s+9)(s+10)).
#include "design/sc_extended_dob.hpp"

#include <algorithm>
#include <cmath>
#include <complex>
#include <functional>
#include <numeric>
#include <sstream>

#include "design/eso_gains.hpp"
#include "design/monic_polynomial.hpp"
#include "design/root_finder.hpp"

namespace csc::design {

namespace {

using cd = std::complex<double>;
using Eigen::MatrixXcd;
using Eigen::MatrixXd;
using Eigen::VectorXcd;
using Eigen::VectorXd;

using Rng = SplitMix64;

VectorXcd poly_roots(const VectorXd& c) {  // monic, descending c_1..c_N
  const Eigen::Index N = c.size();
  MatrixXd C = MatrixXd::Zero(N, N);
  for (Eigen::Index i = 0; i < N; ++i) C(0, i) = -c(i);
  for (Eigen::Index i = 1; i < N; ++i) C(i, i - 1) = 1.0;
  return C.eigenvalues();
}

/// Scale of a polynomial: ρ = max(1, max |root|).
double rho_of(const VectorXd& c) { return std::max(1.0, poly_roots(c).cwiseAbs().maxCoeff()); }

VectorXd scale_poly(const VectorXd& c, double rho) {
  VectorXd r = c;
  for (Eigen::Index j = 0; j < c.size(); ++j) r(j) /= std::pow(rho, static_cast<double>(j + 1));
  return r;
}

double max_abs(const VectorXd& v) { return v.size() ? v.cwiseAbs().maxCoeff() : 0.0; }

std::string num(double v) {
  std::ostringstream o;
  o.precision(6);
  o << v;
  return o.str();
}

MatrixXd broadcast(const MatrixXd& M, int rows, int cols, const char* name) {
  if (M.size() == 0) return MatrixXd::Zero(rows, cols);
  if (M.rows() == rows && M.cols() == cols) return M;
  if (M.size() == 1) return MatrixXd::Constant(rows, cols, M(0, 0));
  throw DesignError(std::string("sc_extended_dob: ") + name + " must be " + std::to_string(rows) + "x" +
                    std::to_string(cols) + " (or 1x1), got " + std::to_string(M.rows()) + "x" + std::to_string(M.cols()));
}

ScExtendedDobParams normalise(const ScExtendedDobParams& in, std::vector<std::string>* warnings) {
  ScExtendedDobParams p = in;
  const int k = p.k(), l = p.l();
  if (k < 1 || l < 1) throw DesignError("sc_extended_dob: need at least one master and one slave");
  const int n = p.n();
  if (n < 1) throw DesignError("sc_extended_dob: plant order n must be >= 1");
  auto check = [&](const PhasePlant& z, const std::string& what) {
    if (z.order() != n) throw DesignError("sc_extended_dob: " + what + " has order " + std::to_string(z.order()) +
                                          ", the others " + std::to_string(n));
    if (!z.a.allFinite() || !std::isfinite(z.b) || z.b == 0.0)
      throw DesignError("sc_extended_dob: " + what + " needs finite a and b != 0");
  };
  for (int i = 0; i < k; ++i) check(p.masters[static_cast<std::size_t>(i)], "master " + std::to_string(i + 1));
  for (int i = 0; i < l; ++i) check(p.slaves[static_cast<std::size_t>(i)], "slave " + std::to_string(i + 1));
  p.alpha = broadcast(p.alpha, l, k, "alpha (l x k)");
  p.T_m = broadcast(p.T_m, k, l, "T_m (k x l)");
  p.T_s = broadcast(p.T_s, l, k, "T_s (l x k)");
  if (p.R_m.rows() != k || p.R_m.cols() != n * l)
    throw DesignError("sc_extended_dob: R_m must be k x (n l) = " + std::to_string(k) + "x" + std::to_string(n * l));
  if (!p.alpha.allFinite() || !p.R_m.allFinite()) throw DesignError("sc_extended_dob: alpha and R_m must be finite");
  if (!p.T_m.allFinite() || !p.T_s.allFinite() || (p.T_m.array() < 0).any() || (p.T_s.array() < 0).any())
    throw DesignError("sc_extended_dob: delays T_m, T_s must be finite and >= 0");
  if (p.master_poly.size() != n * k || p.error_poly.size() != n * l)
    throw DesignError("sc_extended_dob: the master polynomial needs n k = " + std::to_string(n * k) +
                      " coefficients and the error polynomial n l = " + std::to_string(n * l) + ", got " +
                      std::to_string(p.master_poly.size()) + " and " + std::to_string(p.error_poly.size()));
  if (!p.master_poly.allFinite() || !p.error_poly.allFinite())
    throw DesignError("sc_extended_dob: polynomial coefficients must be finite");
  if (poly_roots(p.master_poly).real().maxCoeff() >= 0 || poly_roots(p.error_poly).real().maxCoeff() >= 0)
    throw DesignError("sc_extended_dob: the master and error polynomials must be Hurwitz");
  if (warnings)
    for (int j = 0; j < l; ++j) {
      const double sum = p.alpha.row(j).sum();
      if (std::abs(sum - 1.0) > 1e-9)
        warnings->push_back("authority factors of slave " + std::to_string(j + 1) + " sum to " + num(sum) +
                            ", not 1: the slave tracks a scaled combination of the masters");
    }
  return p;
}

// ---------------------------------------------------------------------------------------
// Matrices of Eq (5.9)–(5.11)

struct Blocks {
  int k, l, n;
  MatrixXd Am, Bm, As, Bs, Aa;  ///< A_m, B_m, A_s, B_s, authority matrix A (Eq 5.15)
  MatrixXd Tm, Ts;               ///< per-link delays expanded to n×n blocks
  VectorXd bm, bs;
};

Blocks blocks_of(const ScExtendedDobParams& p) {
  Blocks b{p.k(), p.l(), p.n(), {}, {}, {}, {}, {}, {}, {}, {}, {}};
  const int k = b.k, l = b.l, n = b.n;
  b.Am = MatrixXd::Zero(n * k, n * k);
  b.Bm = MatrixXd::Zero(n * k, k);
  b.As = MatrixXd::Zero(n * l, n * l);
  b.Bs = MatrixXd::Zero(n * l, l);
  b.bm.resize(k);
  b.bs.resize(l);
  for (int i = 0; i < k; ++i) {
    b.Am.block(n * i, n * i, n, n) = p.masters[static_cast<std::size_t>(i)].A();
    b.Bm.block(n * i, i, n, 1) = p.masters[static_cast<std::size_t>(i)].B();
    b.bm(i) = p.masters[static_cast<std::size_t>(i)].b;
  }
  for (int i = 0; i < l; ++i) {
    b.As.block(n * i, n * i, n, n) = p.slaves[static_cast<std::size_t>(i)].A();
    b.Bs.block(n * i, i, n, 1) = p.slaves[static_cast<std::size_t>(i)].B();
    b.bs(i) = p.slaves[static_cast<std::size_t>(i)].b;
  }
  b.Aa = MatrixXd::Zero(n * l, n * k);
  b.Tm = MatrixXd::Zero(n * k, n * l);
  b.Ts = MatrixXd::Zero(n * l, n * k);
  for (int j = 0; j < l; ++j)
    for (int i = 0; i < k; ++i) {
      b.Aa.block(n * j, n * i, n, n) = p.alpha(j, i) * MatrixXd::Identity(n, n);
      b.Ts.block(n * j, n * i, n, n).setConstant(p.T_s(j, i));
      b.Tm.block(n * i, n * j, n, n).setConstant(p.T_m(i, j));
    }
  return b;
}

/// blockdiag(B_i K_i): m×n gains into the (n m)×(n m) feedback.
MatrixXd feedback(const MatrixXd& Bblk, const MatrixXd& K, int n) {
  const int m = static_cast<int>(K.rows());
  MatrixXd F = MatrixXd::Zero(n * m, n * m);
  for (int i = 0; i < m; ++i) F.block(n * i, n * i, n, n) = Bblk.block(n * i, i, n, 1) * K.row(i);
  return F;
}

/// A k×(n l)-style gain row matrix (row per receiver, n columns per sender) as the stacked
/// (n recv)×(n send) input matrix B_recv·R.
MatrixXd input_times(const MatrixXd& Bblk, const MatrixXd& R) { return Bblk * R; }

void check_gains(const ScExtendedDobParams& p, const ScExtendedDobGains& g) {
  const int k = p.k(), l = p.l(), n = p.n();
  if (g.K_m.rows() != k || g.K_m.cols() != n || g.K_s.rows() != l || g.K_s.cols() != n || g.R_s.rows() != l ||
      g.R_s.cols() != n * k || g.G_s.rows() != l || g.G_s.cols() != k || !g.K_m.allFinite() || !g.K_s.allFinite() ||
      !g.R_s.allFinite() || !g.G_s.allFinite())
    throw DesignError("sc_extended_dob: gains need finite K_m (k x n), K_s (l x n), R_s (l x nk), G_s (l x k)");
}

ScExtendedDobLoop loop_of(const ScExtendedDobParams& p, const Blocks& b, const ScExtendedDobGains& g, double mu) {
  const int k = b.k, l = b.l, n = b.n, N = n * (k + l);
  const MatrixXd BmRm = input_times(b.Bm, p.R_m), BsRs = input_times(b.Bs, g.R_s);
  ScExtendedDobLoop L;
  L.E = MatrixXd::Identity(N, N);
  L.E.topRightCorner(n * k, n * l) = mu * b.Tm.cwiseProduct(BmRm);     // D_m = T_m ∘ (B_m R_m)
  L.E.bottomLeftCorner(n * l, n * k) = mu * b.Ts.cwiseProduct(BsRs);   // D_s = T_s ∘ (B_s R_s)
  L.A0 = MatrixXd::Zero(N, N);
  L.A0.topLeftCorner(n * k, n * k) = b.Am + feedback(b.Bm, g.K_m, n);
  L.A0.topRightCorner(n * k, n * l) = BmRm;
  L.A0.bottomLeftCorner(n * l, n * k) = BsRs;
  L.A0.bottomRightCorner(n * l, n * l) = b.As + feedback(b.Bs, g.K_s, n);
  L.B0 = MatrixXd::Zero(N, k);
  L.B0.topRows(n * k) = b.Bm;
  L.B0.bottomRows(n * l) = b.Bs * g.G_s;
  Eigen::FullPivLU<MatrixXd> lu(L.E);
  if (!lu.isInvertible() || std::abs(lu.determinant()) < 1e-12)
    throw DesignError("sc_extended_dob: E = [I, T_m∘(B_m R_m); T_s∘(B_s R_s), I] of Eq (5.11) is singular");
  L.A = lu.solve(L.A0);  // Eq (5.12)/(5.13)
  L.B = lu.solve(L.B0);
  MatrixXd T = MatrixXd::Identity(N, N), Ti = MatrixXd::Identity(N, N);  // Eq (5.14)
  T.bottomLeftCorner(n * l, n * k) = -b.Aa;
  Ti.bottomLeftCorner(n * l, n * k) = b.Aa;
  L.At = T * L.A * Ti;  // Eq (5.16)/(5.17)
  L.Bt = T * L.B;
  return L;
}

struct Scales {
  double rho_m, rho_s, rho, bmax;
};
Scales scales_of(const ScExtendedDobParams& p, const Blocks& b) {
  Scales s{rho_of(p.master_poly), rho_of(p.error_poly), 0, 0};
  s.rho = std::max(s.rho_m, s.rho_s);
  s.bmax = std::max(b.bm.cwiseAbs().maxCoeff(), b.bs.cwiseAbs().maxCoeff());
  return s;
}

VectorXd residuals_of(const ScExtendedDobParams& p, const Blocks& b, const Scales& sc, const ScExtendedDobGains& g,
                      ScxPoleCondition cond, const VectorXd& pm, const VectorXd& pe, double mu) {
  const int k = b.k, l = b.l, n = b.n;
  VectorXd r(n * (k + l) + (n + 1) * k * l);
  ScExtendedDobLoop L;
  try {
    L = loop_of(p, b, g, mu);
  } catch (const DesignError&) {
    r.setConstant(1e6);
    return r;
  }
  Eigen::Index o = 0;
  // Ã21: the last row of every n×n block (the others vanish identically: x_e1' = x_e2 …)
  for (int j = 0; j < l; ++j)
    for (int c = 0; c < n * k; ++c)
      r(o++) = L.At(n * k + n * j + n - 1, c) / std::pow(sc.rho, static_cast<double>(n - c % n));
  for (int j = 0; j < l; ++j)
    for (int i = 0; i < k; ++i) r(o++) = L.Bt(n * k + n * j + n - 1, i) / sc.bmax;
  if (cond == ScxPoleCondition::PerBlock) {
    r.segment(o, n * k) = characteristic_polynomial<double>(L.At.topLeftCorner(n * k, n * k) / sc.rho_m) - scale_poly(pm, sc.rho_m);
    r.segment(o + n * k, n * l) =
        characteristic_polynomial<double>(L.At.bottomRightCorner(n * l, n * l) / sc.rho_s) - scale_poly(pe, sc.rho_s);
  } else {
    const VectorXd c = monic_product(characteristic_polynomial<double>(L.At.topLeftCorner(n * k, n * k) / sc.rho),
                                characteristic_polynomial<double>(L.At.bottomRightCorner(n * l, n * l) / sc.rho));
    r.segment(o, n * (k + l)) = c - scale_poly(monic_product(pm, pe), sc.rho);
  }
  return r;
}

/// Ã21 = 0 and B̃2 = 0 solved for R_s and G_s given K_m, K_s (exact, linear): the span of
/// [I; A] is invariant under E⁻¹A0 iff A0 [I; A] = E [I; A] Ã11:
///   top:    (I + D_m A) Ã11 = A_m + B_m K_m + B_m R_m A      → Ã11 (K_m only)
///   bottom: Y − (T_s∘Y) Ã11 = A Ã11 − (A_s + B_s K_s) A,  Y = B_s R_s: row by row,
///           y_r (I − diag(t_r) Ã11) = rhs_r for the last row r of each slave block;
/// and B̃2 = 0 iff B0 = E [I; A] B̃1: B_s G_s = (D_s + A)(I + D_m A)⁻¹ B_m.
/// At mu = 0: B_s R_s = A Ã11 − (A_s + B_s K_s) A, G_s(j, i) = α_ji b_mi / b_sj.
ScExtendedDobGains complete_gains(const ScExtendedDobParams& p, const Blocks& b, const MatrixXd& K_m,
                                  const MatrixXd& K_s, double mu) {
  const int k = b.k, l = b.l, n = b.n;
  const MatrixXd BmRm = input_times(b.Bm, p.R_m);
  const MatrixXd Dm = mu * b.Tm.cwiseProduct(BmRm);
  const MatrixXd Nm = MatrixXd::Identity(n * k, n * k) + Dm * b.Aa;
  Eigen::PartialPivLU<MatrixXd> Nlu(Nm);
  const MatrixXd At11 = Nlu.solve(b.Am + feedback(b.Bm, K_m, n) + BmRm * b.Aa);
  const MatrixXd rhs = b.Aa * At11 - (b.As + feedback(b.Bs, K_s, n)) * b.Aa;
  ScExtendedDobGains g;
  g.K_m = K_m;
  g.K_s = K_s;
  g.R_m = p.R_m;
  g.R_s.resize(l, n * k);
  MatrixXd Y = MatrixXd::Zero(n * l, n * k);
  for (int j = 0; j < l; ++j) {
    const int r = n * j + n - 1;
    const MatrixXd Mj = MatrixXd::Identity(n * k, n * k) - (mu * b.Ts.row(r).transpose()).asDiagonal() * At11;
    const Eigen::RowVectorXd y = Mj.transpose().partialPivLu().solve(rhs.row(r).transpose()).transpose();
    Y.row(r) = y;
    g.R_s.row(j) = y / b.bs(j);
  }
  const MatrixXd Ds = mu * b.Ts.cwiseProduct(Y);
  const MatrixXd BsGs = (Ds + b.Aa) * Nlu.solve(b.Bm);
  g.G_s.resize(l, k);
  for (int j = 0; j < l; ++j) g.G_s.row(j) = BsGs.row(n * j + n - 1) / b.bs(j);
  return g;
}

double gain_norm(const ScExtendedDobGains& g) {
  return std::sqrt(g.K_m.squaredNorm() + g.K_s.squaredNorm() + g.R_s.squaredNorm() + g.G_s.squaredNorm());
}

// Packing of the unknowns: K_m, K_s, R_s, G_s, each row-major.
VectorXd pack(const ScExtendedDobGains& g) {
  std::vector<double> v;
  for (const MatrixXd* M : {&g.K_m, &g.K_s, &g.R_s, &g.G_s})
    for (Eigen::Index r = 0; r < M->rows(); ++r)
      for (Eigen::Index c = 0; c < M->cols(); ++c) v.push_back((*M)(r, c));
  return Eigen::Map<VectorXd>(v.data(), static_cast<Eigen::Index>(v.size()));
}

ScExtendedDobGains unpack(const VectorXd& x, int k, int l, int n, const MatrixXd& R_m) {
  ScExtendedDobGains g;
  g.K_m.resize(k, n);
  g.K_s.resize(l, n);
  g.R_s.resize(l, n * k);
  g.G_s.resize(l, k);
  Eigen::Index o = 0;
  for (MatrixXd* M : {&g.K_m, &g.K_s, &g.R_s, &g.G_s})
    for (Eigen::Index r = 0; r < M->rows(); ++r)
      for (Eigen::Index c = 0; c < M->cols(); ++c) (*M)(r, c) = x(o++);
  g.R_m = R_m;
  return g;
}

// ---------------------------------------------------------------------------------------
// Decentralized pole placement by total-degree homotopy

struct PoleProblem {
  MatrixXcd Ninv_M0, Ninv_B;  ///< N⁻¹M0 / ρ, N⁻¹ times the input rows (scaled)
  int m, n;
  VectorXd target;  ///< scaled c_j / ρ^j
  VectorXd bscale;  ///< variable scale: K(i, c) = z · ρ^{n−c} / b_i
  double rho;
};

/// f(z) = charpoly(N⁻¹(M0 + B K(z)) / ρ) − target.
VectorXcd pole_f(const PoleProblem& P, const VectorXcd& z) {
  const int m = P.m, n = P.n;
  MatrixXcd F = MatrixXcd::Zero(n * m, n * m);  // B K / ρ, block-diagonal rank one
  for (int i = 0; i < m; ++i)
    for (int c = 0; c < n; ++c) F(n * i + n - 1, n * i + c) = z(n * i + c);  // b_i K / ρ^{n−c+1}·… scaled
  // N⁻¹ B K: column structure kept general through Ninv_B (n m × n m acting on F's rows).
  const MatrixXcd M = P.Ninv_M0 + P.Ninv_B * F;
  return characteristic_polynomial<cd>(M) - P.target.cast<cd>();
}

/// Jacobian: f is affine in each single variable, so ∂f/∂z_v = f(z + e_v) − f(z) exactly.
MatrixXcd pole_J(const PoleProblem& P, const VectorXcd& z, const VectorXcd& fz) {
  const Eigen::Index N = z.size();
  MatrixXcd J(N, N);
  for (Eigen::Index v = 0; v < N; ++v) {
    VectorXcd zv = z;
    zv(v) += 1.0;
    J.col(v) = pole_f(P, zv) - fz;
  }
  return J;
}

/// The problem with variables z scaled so that M/ρ is O(1): F(n i + n − 1, n i + c) = z means
/// b_i K(i, c) / ρ^{n − c} = z (the (n i + n − 1, n i + c) entry of M/ρ is b_i K / ρ · ρ^{…}).
/// We build M/ρ with the similarity diag(ρ^{c}) so every entry is dimensionless: with
/// x̃_c = x_c ρ^{−c} (c = 0 … n−1) the companion block becomes ρ·(scaled companion).
PoleProblem make_problem(const MatrixXd& N, const MatrixXd& M0, const VectorXd& b, int n, const VectorXd& target,
                         double rho) {
  const int m = static_cast<int>(b.size());
  // similarity S = blockdiag(diag(ρ^0, ρ^1, …, ρ^{n−1})): S M S⁻¹ / ρ has O(1) entries
  VectorXd sdiag(n * m);
  for (int i = 0; i < m; ++i)
    for (int c = 0; c < n; ++c) sdiag(n * i + c) = std::pow(rho, -static_cast<double>(c));
  const MatrixXd S = sdiag.asDiagonal(), Si = sdiag.cwiseInverse().asDiagonal();
  const MatrixXd Ninv = N.partialPivLu().inverse();
  PoleProblem P;
  P.m = m;
  P.n = n;
  P.rho = rho;
  P.Ninv_M0 = (S * Ninv * M0 * Si / rho).cast<cd>();
  // B K enters as rows n i + n − 1 of (B K); in the scaled frame entry (r, c) of S (BK) S⁻¹/ρ
  // = ρ^{−(n−1)} b_i K(i, c) ρ^{c} / ρ = b_i K(i, c) ρ^{c − n}; z is that entry.
  P.Ninv_B = (S * Ninv * Si).cast<cd>();
  P.target = scale_poly(target, rho);
  P.bscale = VectorXd(n * m);
  for (int i = 0; i < m; ++i)
    for (int c = 0; c < n; ++c) P.bscale(n * i + c) = std::pow(rho, static_cast<double>(n - c)) / b(i);
  return P;
}

MatrixXd to_K(const PoleProblem& P, const VectorXd& z) {
  MatrixXd K(P.m, P.n);
  for (int i = 0; i < P.m; ++i)
    for (int c = 0; c < P.n; ++c) K(i, c) = z(P.n * i + c) * P.bscale(P.n * i + c);
  return K;
}

bool newton_complex(const PoleProblem& P, VectorXcd& z, int maxit, double tol) {
  for (int it = 0; it < maxit; ++it) {
    const VectorXcd f = pole_f(P, z);
    if (f.cwiseAbs().maxCoeff() < tol) return true;
    const VectorXcd dz = pole_J(P, z, f).fullPivLu().solve(-f);
    if (!dz.allFinite()) return false;
    z += dz;
    if (dz.cwiseAbs().maxCoeff() < 1e-15 * (1.0 + z.cwiseAbs().maxCoeff())) break;
  }
  return pole_f(P, z).cwiseAbs().maxCoeff() < tol;
}

}  // namespace

PolePlacementResult decentralized_pole_placement(const MatrixXd& N, const MatrixXd& M0, const VectorXd& b, int n,
                                                 const VectorXd& target, bool exhaustive, int starts,
                                                 std::uint64_t seed) {
  const int m = static_cast<int>(b.size()), D = n * m;
  if (N.rows() != D || N.cols() != D || M0.rows() != D || M0.cols() != D || target.size() != D)
    throw DesignError("decentralized_pole_placement: sizes disagree");
  const double rho = rho_of(target);
  const PoleProblem P = make_problem(N, M0, b, n, target, rho);
  PolePlacementResult R;
  std::vector<VectorXcd> ends;
  auto add_end = [&](const VectorXcd& z) {
    for (const auto& e : ends)
      if ((e - z).cwiseAbs().maxCoeff() < 1e-6 * (1.0 + z.cwiseAbs().maxCoeff())) return;
    ends.push_back(z);
  };
  Rng rng{seed * 0x9E3779B97F4A7C15ull + 7};
  if (exhaustive) {
    // start system g_j(z) = z_j^{d_j} − 1, d_j = min(j, m) = the degree of coefficient c_j
    std::vector<int> d(static_cast<std::size_t>(D));
    for (int j = 0; j < D; ++j) d[static_cast<std::size_t>(j)] = std::min(j + 1, m);
    const double th = 2.0 * M_PI * rng.uniform();
    const cd gamma = std::polar(1.0, th);
    long total = 1;
    for (int j : d) total *= j;
    R.paths = static_cast<int>(total);
    bool all_ok = true;
    auto H = [&](const VectorXcd& z, double t, VectorXcd* Hz, MatrixXcd* Hx, VectorXcd* Ht) {
      const VectorXcd f = pole_f(P, z);
      VectorXcd g(D);
      for (int j = 0; j < D; ++j) g(j) = std::pow(z(j), d[static_cast<std::size_t>(j)]) - 1.0;
      *Hz = (1.0 - t) * gamma * g + t * f;
      if (Hx) {
        *Hx = t * pole_J(P, z, f);
        for (int j = 0; j < D; ++j)
          (*Hx)(j, j) += (1.0 - t) * gamma * static_cast<double>(d[static_cast<std::size_t>(j)]) *
                         std::pow(z(j), d[static_cast<std::size_t>(j)] - 1);
      }
      if (Ht) *Ht = f - gamma * g;
    };
    for (long path = 0; path < total; ++path) {
      VectorXcd z(D);
      long rem = path;
      for (int j = 0; j < D; ++j) {
        const int dj = d[static_cast<std::size_t>(j)];
        z(j) = std::polar(1.0, 2.0 * M_PI * static_cast<double>(rem % dj) / dj);
        rem /= dj;
      }
      double t = 0.0, h = 0.02;
      bool diverged = false, failed = false;
      int steps = 0;
      while (t < 1.0 && !failed && !diverged) {
        if (++steps > 20000) {
          failed = true;
          break;
        }
        const double t1 = std::min(1.0, t + h);
        VectorXcd Hz, Ht;
        MatrixXcd Hx;
        H(z, t, &Hz, &Hx, &Ht);
        Eigen::PartialPivLU<MatrixXcd> lu(Hx);
        VectorXcd zp = z - (t1 - t) * lu.solve(Ht);  // Euler predictor
        bool ok = zp.allFinite();
        for (int it = 0; ok && it < 4; ++it) {  // Newton corrector at t1
          H(zp, t1, &Hz, &Hx, nullptr);
          const VectorXcd dz = Hx.partialPivLu().solve(-Hz);
          if (!dz.allFinite()) {
            ok = false;
            break;
          }
          zp += dz;
          if (dz.cwiseAbs().maxCoeff() < 1e-10 * (1.0 + zp.cwiseAbs().maxCoeff())) break;
          if (it == 3) ok = dz.cwiseAbs().maxCoeff() < 1e-7 * (1.0 + zp.cwiseAbs().maxCoeff());
        }
        if (ok && (zp - z).cwiseAbs().maxCoeff() > 0.3 * (1.0 + z.cwiseAbs().maxCoeff())) ok = false;  // path jump guard
        if (ok) {
          z = zp;
          t = t1;
          h = std::min(0.05, h * 1.4);
          if (z.cwiseAbs().maxCoeff() > 1e8) diverged = true;
        } else if ((h *= 0.5) < 1e-12) {
          // a path going to infinity needs ever smaller steps near t = 1
          if (z.cwiseAbs().maxCoeff() > 1e4) diverged = true;
          else failed = true;
        }
      }
      if (diverged) {
        ++R.diverged;
        continue;
      }
      if (failed || !newton_complex(P, z, 30, 1e-12)) {
        all_ok = false;
        continue;
      }
      const Eigen::Index before = static_cast<Eigen::Index>(ends.size());
      add_end(z);
      if (static_cast<Eigen::Index>(ends.size()) == before) all_ok = false;  // two paths met: singular endpoint
    }
    R.complete = all_ok;
  } else {
    R.paths = starts;
    for (int s = 0; s < starts; ++s) {
      VectorXcd z(D);
      for (int j = 0; j < D; ++j) z(j) = cd(4.0 * rng.uniform() - 2.0, 0.0);
      if (newton_complex(P, z, 100, 1e-12)) add_end(z);
    }
  }
  R.finite_endpoints = static_cast<int>(ends.size());
  std::vector<VectorXd> reals;
  for (const auto& z : ends) {
    if (z.imag().cwiseAbs().maxCoeff() > 1e-7 * (1.0 + z.cwiseAbs().maxCoeff())) continue;
    VectorXcd zr = z.real().cast<cd>();
    if (!newton_complex(P, zr, 10, 1e-13)) continue;
    reals.push_back(zr.real());
  }
  std::sort(reals.begin(), reals.end(), [](const VectorXd& a, const VectorXd& c) { return a.norm() < c.norm(); });
  for (const auto& z : reals) R.real.push_back(to_K(P, z));
  return R;
}

Eigen::VectorXd sc_extended_dob_observer_gains(const PhasePlant& nominal, const Eigen::VectorXd& observer_poly) {
  const int n = nominal.order();
  if (observer_poly.size() != n + 1)
    throw DesignError("sc_extended_dob: the observer polynomial needs n + 1 = " + std::to_string(n + 1) + " coefficients");
  EsoNominal m{nominal.a, nominal.b};
  return eso_gains(m, observer_poly.reverse());  // eso_gains takes ascending coefficients
}

ScExtendedDobLoop sc_extended_dob_loop(const ScExtendedDobParams& params, const ScExtendedDobGains& gains,
                                       double delay_scale) {
  const ScExtendedDobParams p = normalise(params, nullptr);
  check_gains(p, gains);
  ScExtendedDobGains g = gains;
  g.R_m = p.R_m;
  return loop_of(p, blocks_of(p), g, delay_scale);
}

Eigen::VectorXd sc_extended_dob_residuals(const ScExtendedDobParams& params, const ScExtendedDobGains& gains,
                                          ScxPoleCondition condition, double delay_scale) {
  const ScExtendedDobParams p = normalise(params, nullptr);
  check_gains(p, gains);
  ScExtendedDobGains g = gains;
  g.R_m = p.R_m;
  const Blocks b = blocks_of(p);
  return residuals_of(p, b, scales_of(p, b), g, condition, p.master_poly, p.error_poly, delay_scale);
}

namespace {

/// Distinct splits of the roots of P·Q into (nk | nl) closed under conjugation, as
/// polynomial coefficient pairs.
std::vector<std::pair<VectorXd, VectorXd>> splits_of(const VectorXd& pm, const VectorXd& pe) {
  // Roots of each factor separately (more accurate), repeated roots replaced by their cluster
  // mean (a root of multiplicity m is computed with an error ~ eps^(1/m); the mean is exact).
  VectorXcd roots(pm.size() + pe.size());
  roots << poly_roots(pm), poly_roots(pe);
  {
    std::vector<bool> done(static_cast<std::size_t>(roots.size()), false);
    for (Eigen::Index i = 0; i < roots.size(); ++i) {
      if (done[static_cast<std::size_t>(i)]) continue;
      std::vector<Eigen::Index> cl;
      for (Eigen::Index j = i; j < roots.size(); ++j)
        if (!done[static_cast<std::size_t>(j)] && std::abs(roots(j) - roots(i)) < 1e-2 * (1.0 + std::abs(roots(i)))) cl.push_back(j);
      cd mean = 0;
      for (auto j : cl) mean += roots(j);
      mean /= static_cast<double>(cl.size());
      if (std::abs(mean.imag()) < 1e-9 * (1.0 + std::abs(mean))) mean = mean.real();
      for (auto j : cl) {
        roots(j) = mean;
        done[static_cast<std::size_t>(j)] = true;
      }
    }
  }
  const int N = static_cast<int>(roots.size()), a = static_cast<int>(pm.size());
  std::vector<std::pair<VectorXd, VectorXd>> out;
  for (long mask = 0; mask < (1L << N); ++mask) {
    if (__builtin_popcountl(static_cast<unsigned long>(mask)) != a) continue;
    VectorXcd r1(a), r2(N - a);
    int i1 = 0, i2 = 0;
    for (int i = 0; i < N; ++i) (mask >> i & 1 ? r1(i1++) : r2(i2++)) = roots(i);
    const VectorXcd c1 = polynomial_from_roots<cd>(r1), c2 = polynomial_from_roots<cd>(r2);
    if (c1.imag().cwiseAbs().maxCoeff() > 1e-8 * (1.0 + c1.cwiseAbs().maxCoeff()) ||
        c2.imag().cwiseAbs().maxCoeff() > 1e-8 * (1.0 + c2.cwiseAbs().maxCoeff()))
      continue;  // not closed under conjugation
    const VectorXd d1 = c1.real(), d2 = c2.real();
    bool dup = false;
    for (const auto& [e1, e2] : out)
      if ((e1 - d1).cwiseAbs().maxCoeff() < 1e-8 * (1.0 + d1.cwiseAbs().maxCoeff())) dup = true;
    if (!dup) out.emplace_back(d1, d2);
  }
  return out;
}

long bezout(int m, int n) {
  long t = 1;
  for (int j = 1; j <= n * m; ++j) t *= std::min(j, m);
  return t;
}

}  // namespace

ScExtendedDobDesign design_sc_extended_dob(const ScExtendedDobParams& params, const ScExtendedDobOptions& opt) {
  ScExtendedDobDesign D;
  const ScExtendedDobParams p = normalise(params, &D.warnings);
  const int k = p.k(), l = p.l(), n = p.n();
  const Blocks b = blocks_of(p);
  const Scales sc = scales_of(p, b);
  const double mu = opt.delays == ScxDelayModel::Taylor ? 1.0 : 0.0;
  const bool taylor = mu > 0.0 && (p.T_m.maxCoeff() > 0.0 || p.T_s.maxCoeff() > 0.0);

  std::vector<std::pair<VectorXd, VectorXd>> splits;
  if (opt.condition == ScxPoleCondition::PerBlock) splits.emplace_back(p.master_poly, p.error_poly);
  else splits = splits_of(p.master_poly, p.error_poly);
  const bool ex_m = static_cast<double>(bezout(k, n)) <= opt.exhaustive_limit;
  const bool ex_s = static_cast<double>(bezout(l, n)) <= opt.exhaustive_limit;

  // Ã11 (K_m only, exact also with Taylor delays) and the delay-free Ã22 (K_s only).
  const MatrixXd BmRm = b.Bm * p.R_m;
  const MatrixXd Nm = MatrixXd::Identity(n * k, n * k) + (mu * b.Tm.cwiseProduct(BmRm)) * b.Aa;
  const MatrixXd M0m = b.Am + BmRm * b.Aa;
  const MatrixXd M0s = b.As - b.Aa * BmRm;
  struct Cand {
    ScExtendedDobGains g;
    VectorXd pm, pe;
  };
  std::vector<Cand> cands;
  bool complete = ex_m && ex_s;
  int paths = 0, div = 0, fin_m = 0, fin_s = 0;
  int lost = 0;
  for (std::size_t si = 0; si < splits.size(); ++si) {
    // Named references, not a structured binding: a lambda below captures them, which clang
    // before 16 refuses for structured bindings (the clang fuzz build, bench/fuzz).
    const VectorXd& pm = splits[si].first;
    const VectorXd& pe = splits[si].second;
    const PolePlacementResult rm =
        decentralized_pole_placement(Nm, M0m, b.bm, n, pm, ex_m, opt.search_starts, opt.seed + 2 * si);
    const PolePlacementResult rs = decentralized_pole_placement(MatrixXd::Identity(n * l, n * l), M0s, b.bs, n, pe,
                                                                ex_s, opt.search_starts, opt.seed + 2 * si + 1);
    complete = complete && rm.complete && rs.complete;
    paths += rm.paths + rs.paths;
    div += rm.diverged + rs.diverged;
    fin_m += rm.finite_endpoints;
    fin_s += rs.finite_endpoints;
    for (const auto& Km : rm.real)
      for (const auto& Ks0 : rs.real) {
        MatrixXd Ks = Ks0;
        if (taylor) {
          // continue K_s in the delay scale 0 → 1 on the Ã22 condition (R_s, G_s exact)
          const auto red = [&, Km](double s) {
            return [&, Km, s](const VectorXd& y) {
              const MatrixXd K = Eigen::Map<const Eigen::Matrix<double, Eigen::Dynamic, Eigen::Dynamic, Eigen::RowMajor>>(
                  y.data(), l, n);
              ScExtendedDobParams ps = p;
              ps.T_m *= s;
              ps.T_s *= s;
              const Blocks bs = blocks_of(ps);
              const ScExtendedDobGains g = complete_gains(ps, bs, Km, K, 1.0);
              const VectorXd r = residuals_of(ps, bs, sc, g, ScxPoleCondition::PerBlock, pm, pe, 1.0);
              return VectorXd(r.tail(n * l));
            };
          };
          Eigen::Matrix<double, Eigen::Dynamic, Eigen::Dynamic, Eigen::RowMajor> Kr = Ks;
          VectorXd y = Eigen::Map<VectorXd>(Kr.data(), n * l);
          RootSearch rs2;
          rs2.random_starts = 0;
          rs2.tolerance = 1e-12;
          rs2.max_iterations = 100;
          bool ok = true;
          for (int step = 1; step <= 8 && ok; ++step) ok = refine_root(red(step / 8.0), y, rs2);
          if (!ok) {
            ++lost;
            continue;
          }
          Kr = Eigen::Map<Eigen::Matrix<double, Eigen::Dynamic, Eigen::Dynamic, Eigen::RowMajor>>(y.data(), l, n);
          Ks = Kr;
        }
        cands.push_back({complete_gains(p, b, Km, Ks, mu), pm, pe});
      }
  }
  std::ostringstream search;
  search << (opt.condition == ScxPoleCondition::PerBlock ? "per-block" : "product") << " conditions, "
         << splits.size() << " pole split(s); decentralized pole placement for K_m (" << k << " rows, "
         << (ex_m ? "total-degree homotopy, Bezout " + std::to_string(bezout(k, n)) + " paths"
                  : std::to_string(opt.search_starts) + " random Newton starts")
         << ") and K_s (" << l << " rows, "
         << (ex_s ? "total-degree homotopy, Bezout " + std::to_string(bezout(l, n)) + " paths"
                  : std::to_string(opt.search_starts) + " random Newton starts")
         << "); " << paths << " paths, " << div << " diverged, " << fin_m << "/" << fin_s
         << " finite endpoints (complex included) for K_m/K_s";
  if (taylor) {
    complete = false;
    search << "; Taylor delays: K_s continued in the delay scale 0 -> 1 (" << lost
           << " lost), then every candidate polished on the full system by the root finder; completeness not promised";
  } else {
    search << (complete ? "; every path converged or diverged: all real solutions are listed"
                        : "; NOT certified complete");
  }

  // Polish on the full n(k+l) + (n+1)kl system (root finder), residuals, distinct solutions.
  const auto full = [&](const VectorXd& x) {
    return residuals_of(p, b, sc, unpack(x, k, l, n, p.R_m), opt.condition, p.master_poly, p.error_poly, mu);
  };
  RootSearch fs;
  fs.random_starts = 0;
  fs.tolerance = 1e-12;
  fs.max_iterations = 50;
  int rejected = 0;
  std::vector<VectorXd> seen;
  auto admit = [&](const ScExtendedDobGains& g0, bool polish) -> int {
    ScExtendedDobGains g = g0;
    if (polish) {
      VectorXd x = pack(g);
      if (max_abs(full(x)) > 1e-12) refine_root(full, x, fs);
      g = unpack(x, k, l, n, p.R_m);
    }
    ScExtendedDobSolution s;
    s.gains = g;
    s.residual = max_abs(full(pack(g)));
    if (!(s.residual < 1e-9)) {
      ++rejected;
      return -1;
    }
    VectorXd x = pack(g);
    const double tol = 1e-6 * std::max(1.0, x.cwiseAbs().maxCoeff());
    for (std::size_t i = 0; i < seen.size(); ++i)
      if ((seen[i] - x).cwiseAbs().maxCoeff() <= tol) return static_cast<int>(i);
    seen.push_back(x);
    s.gain_norm = gain_norm(g);
    D.solutions.push_back(std::move(s));
    return static_cast<int>(D.solutions.size() - 1);
  };
  for (const auto& c : cands) admit(c.g, true);
  if (rejected)
    D.warnings.push_back(std::to_string(rejected) + " candidate(s) rejected: design-model residual >= 1e-9");

  std::optional<VectorXd> guess;
  if (opt.initial_guess) {
    ScExtendedDobGains g0 = *opt.initial_guess;
    g0.R_m = p.R_m;
    check_gains(p, g0);
    VectorXd x = pack(g0);
    RootSearch gs;
    gs.random_starts = 0;
    gs.tolerance = 1e-12;
    gs.max_iterations = 300;
    if (!refine_root(full, x, gs))
      throw DesignError("sc_extended_dob: the initial guess does not converge to a solution of the design conditions");
    const int at = admit(unpack(x, k, l, n, p.R_m), false);
    if (at < 0) throw DesignError("sc_extended_dob: the initial guess converged to a point with residual >= 1e-9");
    guess = seen[static_cast<std::size_t>(at)];
  }
  if (D.solutions.empty())
    throw DesignError("sc_extended_dob: no real solution of the design conditions found (" + search.str() + ")");

  // Stability of the Taylor-delayed Ã at the link delays, then the rule.
  for (auto& s : D.solutions) {
    try {
      const ScExtendedDobLoop L = loop_of(p, b, s.gains, 1.0);
      s.taylor_eigenvalues = L.At.eigenvalues();
      s.taylor_abscissa = s.taylor_eigenvalues.real().maxCoeff();
      s.hurwitz = s.taylor_abscissa < -1e-9;
    } catch (const DesignError&) {
      s.taylor_abscissa = INFINITY;
      s.hurwitz = false;
    }
  }
  std::vector<std::size_t> order(D.solutions.size());
  std::iota(order.begin(), order.end(), std::size_t{0});
  std::stable_sort(order.begin(), order.end(), [&](std::size_t a, std::size_t c) {
    const auto &sa = D.solutions[a], &sb = D.solutions[c];
    if (sa.hurwitz != sb.hurwitz) return sa.hurwitz;
    return sa.gain_norm < sb.gain_norm;
  });
  std::vector<ScExtendedDobSolution> sorted;
  std::vector<VectorXd> seen_sorted;
  for (std::size_t i : order) {
    sorted.push_back(D.solutions[i]);
    seen_sorted.push_back(seen[i]);
  }
  D.solutions = std::move(sorted);
  D.rule = "stable first (Taylor-delayed master-error matrix of Eq 5.17 Hurwitz at the link delays), then the "
           "smallest Euclidean norm of (K_m, K_s, R_s, G_s)";
  D.chosen = 0;
  if (guess) {
    for (std::size_t i = 0; i < seen_sorted.size(); ++i)
      if ((seen_sorted[i] - *guess).cwiseAbs().maxCoeff() <= 1e-9 * (1.0 + guess->cwiseAbs().maxCoeff())) D.chosen = i;
    D.rule = "the root the initial guess converged to (the rule order is: " + D.rule + ")";
  } else if (opt.choose_index) {
    if (*opt.choose_index < 0 || *opt.choose_index >= static_cast<int>(D.solutions.size()))
      throw DesignError("sc_extended_dob: choose_index " + std::to_string(*opt.choose_index) + " is out of range (" +
                        std::to_string(D.solutions.size()) + " solutions)");
    D.chosen = static_cast<std::size_t>(*opt.choose_index);
    D.rule = "solution " + std::to_string(D.chosen) + " chosen by index (the rule order is: " + D.rule + ")";
  }
  if (!D.chosen_solution().hurwitz)
    D.warnings.push_back("the chosen solution's Taylor-delayed master-error matrix is not Hurwitz at the link delays "
                         "(abscissa " + num(D.chosen_solution().taylor_abscissa) + ")");
  D.complete = complete;
  D.search = search.str();
  return D;
}

}  // namespace csc::design
