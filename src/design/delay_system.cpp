// csc-teleop — Taylor model, spectral collocation of the infinitesimal generator, Newton
// refinement and delay margins of linear retarded delay systems.
#include "design/delay_system.hpp"

#include <algorithm>
#include <cmath>
#include <numbers>
#include <sstream>

namespace csc::design {
namespace {

using cd = std::complex<double>;

// Refined roots must satisfy sigma_min(Delta(s)) / scale(s) below this.
constexpr double kAcceptResidual = 1e-9;
// Two refined roots closer than this (relative to 1 + |s|) are the same root.
constexpr double kSameRoot = 1e-8;
// A collocation eigenvalue this close (relative) to a refined root counts toward its
// multiplicity.
constexpr double kMultiplicityRadius = 1e-4;
// Largest generator dimension n + r N tried (r = rank of the stacked delayed matrices).
constexpr int kMaxGeneratorSize = 1600;
// From this generator dimension on, agreeing spectral abscissas end a search whose root lists
// keep disagreeing (multiple roots, see roots_of).
constexpr int kClusterFallbackSize = 256;

void check_system(const DelaySystem& sys) {
  const auto n = sys.A0.rows();
  if (n == 0 || sys.A0.cols() != n) throw DesignError("delay system: A0 must be square and non-empty");
  if (!sys.A0.allFinite()) throw DesignError("delay system: A0 has non-finite entries");
  for (const auto& d : sys.delayed) {
    if (d.A.rows() != n || d.A.cols() != n)
      throw DesignError("delay system: every A_k must be " + std::to_string(n) + "x" + std::to_string(n));
    if (!d.A.allFinite()) throw DesignError("delay system: A_k has non-finite entries");
    if (!(std::isfinite(d.tau) && d.tau >= 0.0))
      throw DesignError("delay system: delays must be finite and >= 0");
  }
}

double opnorm(const Eigen::MatrixXd& A) {
  if (A.size() == 0) return 0.0;
  Eigen::JacobiSVD<Eigen::MatrixXd> svd(A);
  return svd.singularValues()(0);
}

/// The system with zero delays folded into A0, and norms for residual scaling.
struct Prepared {
  Eigen::MatrixXd A0;
  std::vector<DelayTerm> delayed;  // tau > 0 only
  double norm_A0 = 0.0;
  std::vector<double> norm_A;
  double tau_max = 0.0;
  // The delayed terms only see y = W^T x, W an orthonormal basis of the row space of the
  // stacked A_k (rank r <= n): A_k x = (A_k W) y. The generator keeps the history of y only.
  Eigen::MatrixXd W;               // n x r
  std::vector<Eigen::MatrixXd> AW;  // A_k W, n x r
};

Prepared prepare(const DelaySystem& sys) {
  check_system(sys);
  Prepared P;
  P.A0 = sys.A0;
  for (const auto& d : sys.delayed) {
    if (d.tau == 0.0) {
      P.A0 += d.A;
    } else if (!d.A.isZero(0.0)) {
      P.delayed.push_back(d);
      P.tau_max = std::max(P.tau_max, d.tau);
    }
  }
  P.norm_A0 = opnorm(P.A0);
  for (const auto& d : P.delayed) P.norm_A.push_back(opnorm(d.A));
  if (!P.delayed.empty()) {
    const auto n = P.A0.rows();
    Eigen::MatrixXd stacked(n * static_cast<Eigen::Index>(P.delayed.size()), n);
    for (std::size_t k = 0; k < P.delayed.size(); ++k)
      stacked.middleRows(static_cast<Eigen::Index>(k) * n, n) = P.delayed[k].A;
    Eigen::JacobiSVD<Eigen::MatrixXd> svd(stacked, Eigen::ComputeFullV);
    const auto& sv = svd.singularValues();
    Eigen::Index r = 0;
    while (r < sv.size() && sv(r) > 1e-13 * sv(0)) ++r;
    P.W = svd.matrixV().leftCols(r);
    for (const auto& d : P.delayed) P.AW.push_back(d.A * P.W);
  }
  return P;
}

Eigen::MatrixXcd delta(const Prepared& P, cd s) {
  const auto n = P.A0.rows();
  Eigen::MatrixXcd D = s * Eigen::MatrixXcd::Identity(n, n) - P.A0.cast<cd>();
  for (const auto& d : P.delayed) D -= std::exp(-s * d.tau) * d.A.cast<cd>();
  return D;
}

double residual_scale(const Prepared& P, cd s) {
  double sc = std::abs(s) + P.norm_A0;
  for (std::size_t k = 0; k < P.delayed.size(); ++k)
    sc += P.norm_A[k] * std::abs(std::exp(-s * P.delayed[k].tau));
  return sc > 0.0 ? sc : 1.0;
}

double relative_residual(const Prepared& P, cd s) {
  const Eigen::MatrixXcd D = delta(P, s);
  if (!D.allFinite()) return INFINITY;
  // Bidiagonalisation then divide and conquer: same values as Jacobi, several times faster on
  // the 20–40-state loops of the multilateral architectures (delay-margin scans call this a lot).
  Eigen::BDCSVD<Eigen::MatrixXcd> svd(D);
  return svd.singularValues()(svd.singularValues().size() - 1) / residual_scale(P, s);
}

/// Newton on f(s) = det Delta(s): f'/f = tr(Delta^-1 Delta'), Delta' = I + sum tau A e^{-s tau}.
/// Converges linearly to multiple roots; near one, the solve with an almost singular Delta
/// can throw the iterate away, so the iterate of smallest residual is kept. Returns false if
/// that is not an accepted root.
bool newton_refine(const Prepared& P, cd& s_io) {
  const auto n = P.A0.rows();
  const Eigen::MatrixXcd I = Eigen::MatrixXcd::Identity(n, n);
  cd s = s_io, best = s_io;
  double best_res = relative_residual(P, s);
  bool evaluated = true;  // s's residual has been compared with best_res
  const auto consider = [&] {
    if (evaluated) return;
    evaluated = true;
    const double res = relative_residual(P, s);
    if (res < best_res) {
      best_res = res;
      best = s;
    }
  };
  for (int it = 0; it < 80; ++it) {
    Eigen::MatrixXcd D = s * I - P.A0.cast<cd>();
    Eigen::MatrixXcd dD = I;
    for (const auto& d : P.delayed) {
      const cd e = std::exp(-s * d.tau);
      D -= e * d.A.cast<cd>();
      dD += (d.tau * e) * d.A.cast<cd>();
    }
    if (!D.allFinite() || !dD.allFinite()) break;
    Eigen::FullPivLU<Eigen::MatrixXcd> lu(D);
    if (lu.rank() < n) break;  // numerically singular: s is a root
    const cd t = (lu.solve(dD)).trace();
    if (!(std::isfinite(t.real()) && std::isfinite(t.imag())) || t == cd(0.0)) break;
    const cd step = 1.0 / t;
    s -= step;
    if (!(std::isfinite(s.real()) && std::isfinite(s.imag()))) break;
    evaluated = false;
    // The residual (an SVD) only where the iterate can be a root: after a small step, and
    // at the end. Far from a root it could not be accepted anyway.
    if (std::abs(step) <= 1e-3 * (1.0 + std::abs(s))) consider();
    if (std::abs(step) <= 1e-12 * (1.0 + std::abs(s))) break;
  }
  consider();
  s_io = best;
  return best_res <= kAcceptResidual;
}

/// Chebyshev collocation of the infinitesimal generator with N + 1 nodes on [-tau_max, 0].
/// Unknowns: x = phi(0) (n) and y_j = W^T phi(theta_j), j = 1..N (r each); y_0 = W^T x.
Eigen::MatrixXd generator(const Prepared& P, int N) {
  const auto n = P.A0.rows();
  const auto r = P.W.cols();
  const double tau = P.tau_max;
  Eigen::VectorXd x(N + 1), w(N + 1);
  for (int j = 0; j <= N; ++j) {
    x(j) = std::cos(std::numbers::pi * j / N);  // theta_j = tau (x_j - 1) / 2
    w(j) = ((j % 2) ? -1.0 : 1.0) * ((j == 0 || j == N) ? 0.5 : 1.0);  // barycentric weights
  }
  // Chebyshev differentiation matrix in x (Trefethen, Spectral Methods in MATLAB, cheb.m),
  // diagonal by the negative-sum trick; d/dtheta = (2 / tau) d/dx.
  Eigen::MatrixXd Dx = Eigen::MatrixXd::Zero(N + 1, N + 1);
  for (int i = 0; i <= N; ++i) {
    double sum = 0.0;
    for (int j = 0; j <= N; ++j) {
      if (i == j) continue;
      const double ci = (i == 0 || i == N) ? 2.0 : 1.0, cj = (j == 0 || j == N) ? 2.0 : 1.0;
      const double sgn = ((i + j) % 2) ? -1.0 : 1.0;
      Dx(i, j) = ci / cj * sgn / (x(i) - x(j));
      sum += Dx(i, j);
    }
    Dx(i, i) = -sum;
  }
  const double scale = 2.0 / tau;
  const Eigen::Index dim = n + r * N;
  auto ycol = [&](int j) { return n + r * (j - 1); };  // column of y_j, j >= 1
  Eigen::MatrixXd M = Eigen::MatrixXd::Zero(dim, dim);
  // Rows of x': the DDE at theta = 0, phi(-tau_k) by barycentric Lagrange interpolation.
  M.topLeftCorner(n, n) = P.A0;
  for (std::size_t k = 0; k < P.delayed.size(); ++k) {
    const double xs = 1.0 - 2.0 * P.delayed[k].tau / tau;  // node coordinate of -tau_k
    Eigen::VectorXd ell = Eigen::VectorXd::Zero(N + 1);
    int hit = -1;
    for (int j = 0; j <= N; ++j)
      if (std::abs(xs - x(j)) <= 1e-15) hit = j;
    if (hit >= 0) {
      ell(hit) = 1.0;
    } else {
      double den = 0.0;
      for (int j = 0; j <= N; ++j) {
        ell(j) = w(j) / (xs - x(j));
        den += ell(j);
      }
      ell /= den;
    }
    M.topLeftCorner(n, n) += ell(0) * P.AW[k] * P.W.transpose();
    for (int j = 1; j <= N; ++j)
      if (ell(j) != 0.0) M.block(0, ycol(j), n, r) += ell(j) * P.AW[k];
  }
  // Rows of y_i', i = 1..N: the derivative of the history at theta_i.
  const Eigen::MatrixXd Ir = Eigen::MatrixXd::Identity(r, r);
  for (int i = 1; i <= N; ++i) {
    M.block(ycol(i), 0, r, n) = (scale * Dx(i, 0)) * P.W.transpose();
    for (int j = 1; j <= N; ++j) M.block(ycol(i), ycol(j), r, r) = (scale * Dx(i, j)) * Ir;
  }
  return M;
}

bool root_order(cd a, cd b) {
  if (a.real() != b.real()) return a.real() > b.real();
  return a.imag() > b.imag();
}

/// Refined, deduplicated roots (with multiplicity) from a set of eigenvalue approximations.
std::vector<cd> refine_all(const Prepared& P, const Eigen::VectorXcd& ev) {
  std::vector<cd> uniq;
  for (Eigen::Index i = 0; i < ev.size(); ++i) {
    cd s = ev(i);
    if (s.imag() < 0.0) continue;  // real system: handle the upper half plane, mirror later
    if (!(std::isfinite(s.real()) && std::isfinite(s.imag()))) continue;
    if (!newton_refine(P, s)) continue;
    if (std::abs(s.imag()) <= 1e-12 * (1.0 + std::abs(s))) {
      // Real root: make it exactly real if that is as good.
      const cd r(s.real(), 0.0);
      if (relative_residual(P, r) <= kAcceptResidual) s = r;
    }
    if (s.imag() < 0.0) s = std::conj(s);
    bool dup = false;
    for (const cd& u : uniq)
      if (std::abs(u - s) <= kSameRoot * (1.0 + std::abs(s))) dup = true;
    if (!dup) uniq.push_back(s);
  }
  std::vector<cd> out;
  for (const cd& r : uniq) {
    int mult = 0;
    for (Eigen::Index i = 0; i < ev.size(); ++i) {
      if (r.imag() != 0.0 && ev(i).imag() < 0.0) continue;  // count a pair once
      if (std::abs(ev(i) - r) <= kMultiplicityRadius * (1.0 + std::abs(r))) ++mult;
    }
    mult = std::max(mult, 1);
    for (int m = 0; m < mult; ++m) {
      out.push_back(r);
      if (r.imag() != 0.0) out.push_back(std::conj(r));
    }
  }
  std::sort(out.begin(), out.end(), root_order);
  return out;
}

bool same_roots(const std::vector<cd>& a, const std::vector<cd>& b) {
  if (a.size() != b.size()) return false;
  std::vector<bool> used(b.size(), false);
  for (const cd& x : a) {
    bool found = false;
    for (std::size_t j = 0; j < b.size() && !found; ++j) {
      if (!used[j] && std::abs(x - b[j]) <= 1e-7 * (1.0 + std::abs(x))) {
        used[j] = true;
        found = true;
      }
    }
    if (!found) return false;
  }
  return true;
}

CharacteristicRoots finish(const Prepared& P, std::vector<cd> roots, int count, int N) {
  if (roots.empty())  // never report "no root" as a spectral abscissa of -inf (= stable)
    throw DesignError("rightmost_roots: no characteristic root could be refined (N = " +
                      std::to_string(N) + ")");
  if (static_cast<int>(roots.size()) > count) roots.resize(count);
  CharacteristicRoots r;
  r.roots = std::move(roots);
  r.collocation_points = N;
  r.spectral_abscissa = r.roots.empty() ? -INFINITY : r.roots.front().real();
  for (const cd& s : r.roots) r.max_residual = std::max(r.max_residual, relative_residual(P, s));
  return r;
}

/// Work account of a search that solves many generators (delay_margin); roots_of() throws
/// WorkExhausted instead of starting a solve that would exceed `limit`.
struct WorkBudget {
  double spent = 0.0;
  double limit = INFINITY;
};
struct WorkExhausted {};

CharacteristicRoots roots_of(const Prepared& P, int count, WorkBudget* budget = nullptr) {
  const auto n = static_cast<int>(P.A0.rows());
  if (P.delayed.empty()) {
    Eigen::EigenSolver<Eigen::MatrixXd> es(P.A0, false);
    std::vector<cd> roots(es.eigenvalues().data(), es.eigenvalues().data() + n);
    std::sort(roots.begin(), roots.end(), root_order);
    return finish(P, std::move(roots), count, 0);
  }
  // Starting resolution from the bound |s| <= ||A0|| + sum ||A_k|| for roots in Re s >= 0:
  // Chebyshev interpolation of exp(s theta) on an interval of length tau needs about
  // |s| tau / 2 nodes.
  double R = P.norm_A0;
  for (double a : P.norm_A) R += a;
  const auto r = static_cast<int>(P.W.cols());
  const int n_cap = std::max(16, (kMaxGeneratorSize - n) / r);
  int N = static_cast<int>(std::clamp(std::ceil(0.5 * P.tau_max * R) + 8.0, 12.0, 64.0));
  N = std::min(N, n_cap);
  std::vector<cd> prev;
  int prev_N = 0;
  int disagreements = 0;
  double abscissa[2] = {NAN, NAN};  // of the two previous resolutions
  for (;;) {
    if (budget) {
      const double dim = n + static_cast<double>(r) * N;
      if (budget->spent + dim * dim * dim > budget->limit) throw WorkExhausted{};
      budget->spent += dim * dim * dim;
    }
    Eigen::EigenSolver<Eigen::MatrixXd> es(generator(P, N), false);
    std::vector<cd> cur = refine_all(P, es.eigenvalues());
    if (static_cast<int>(cur.size()) > count) cur.resize(count);
    if (prev_N > 0 && !cur.empty() && same_roots(cur, prev)) return finish(P, std::move(cur), count, N);
    if (N >= n_cap) return finish(P, std::move(cur), count, N);  // best effort
    // A multiple root (the double pole -λ of a composite pair, …) refines to a slightly different
    // cluster at each resolution (-1 twice, then -1 ± 1e-10 j as a pair counted twice), so the
    // lists may never agree and N grow to n_cap: tens of seconds of eigen-solves (a csc-tune
    // candidate took 26 s). Once the generator is large, after two disagreements, three
    // resolutions agreeing on the spectral abscissa end the search (the verdict depends on it
    // alone); a search that converges on smaller generators is not affected.
    if (prev_N > 0) ++disagreements;
    const double a = cur.empty() ? NAN : cur.front().real();
    auto agrees = [&](double b) { return std::abs(a - b) <= 1e-7 * (1.0 + std::abs(a)); };
    if (n + r * N >= kClusterFallbackSize && disagreements >= 2 && agrees(abscissa[0]) && agrees(abscissa[1]))
      return finish(P, std::move(cur), count, N);
    abscissa[1] = abscissa[0];
    abscissa[0] = a;
    prev = std::move(cur);
    prev_N = N;
    N = std::min(N + N / 2, n_cap);
  }
}

DelaySystem scaled(const DelaySystem& sys, double factor) {
  DelaySystem s = sys;
  for (auto& d : s.delayed) d.tau *= factor;
  return s;
}

}  // namespace

Eigen::MatrixXd taylor_matrix(const DelaySystem& sys) {
  check_system(sys);
  const auto n = sys.A0.rows();
  Eigen::MatrixXd L = Eigen::MatrixXd::Identity(n, n);
  Eigen::MatrixXd R = sys.A0;
  for (const auto& d : sys.delayed) {
    L += d.tau * d.A;
    R += d.A;
  }
  Eigen::FullPivLU<Eigen::MatrixXd> lu(L);
  if (!lu.isInvertible() || lu.rcond() < 1e-12) {
    std::ostringstream os;
    os << "Taylor model: I + sum tau_k A_k is singular (rcond " << lu.rcond()
       << "); the first-order delay approximation has no explicit form";
    throw DesignError(os.str());
  }
  return lu.solve(R);
}

Eigen::VectorXcd taylor_eigenvalues(const DelaySystem& sys) {
  Eigen::EigenSolver<Eigen::MatrixXd> es(taylor_matrix(sys), false);
  Eigen::VectorXcd ev = es.eigenvalues();
  std::sort(ev.data(), ev.data() + ev.size(), root_order);
  return ev;
}

CharacteristicRoots rightmost_roots(const DelaySystem& sys, int count) {
  if (count < 1) throw DesignError("rightmost_roots: count must be >= 1");
  return roots_of(prepare(sys), count);
}

std::complex<double> characteristic_determinant(const DelaySystem& sys, std::complex<double> s) {
  return delta(prepare(sys), s).determinant();
}

DelayMargin delay_margin(const DelaySystem& sys, double max_factor, double work_limit) {
  if (!(std::isfinite(max_factor) && max_factor > 1.0))
    throw DesignError("delay_margin: max_factor must be finite and > 1");
  check_system(sys);
  const int count = std::max(4, static_cast<int>(sys.A0.rows()));
  WorkBudget budget;
  budget.limit = work_limit;
  auto unstable = [&](double f) {
    return roots_of(prepare(scaled(sys, f)), count, &budget).spectral_abscissa >= 0.0;
  };
  // `verified`: the largest factor known to bound the answer from below, returned if the
  // budget runs out.
  double verified = 0.0;
  auto bisect = [&](double lo, double hi) {  // lo stable, hi unstable
    while (hi - lo > 1e-6 * hi) {
      const double mid = 0.5 * (lo + hi);
      (unstable(mid) ? hi : lo) = mid;
      verified = lo;
    }
    return 0.5 * (lo + hi);
  };
  auto result = [&](bool unbounded, double factor) {
    return DelayMargin{unbounded, factor, true, budget.spent};
  };
  try {
    if (!unstable(1.0)) {
      double lo = 1.0;
      verified = lo;
      for (;;) {
        const double f = std::min(lo * 1.1, max_factor);
        if (unstable(f)) return result(false, bisect(lo, f));
        if (f >= max_factor) return result(true, max_factor);
        lo = f;
        verified = lo;
      }
    }
    if (unstable(0.0)) return result(false, 0.0);
    double lo = 0.0;
    for (int i = 1; i <= 20; ++i) {
      const double f = 0.05 * i;
      if (unstable(f)) return result(false, bisect(lo, f));
      lo = f;
      verified = lo;
    }
    return result(false, bisect(0.95, 1.0));  // not reached: unstable(1) holds
  } catch (const WorkExhausted&) {
    return DelayMargin{false, verified, false, budget.spent};
  }
}

Verdict verdict(double spectral_abscissa, double tol) {
  if (spectral_abscissa < -tol) return Verdict::Stable;
  if (spectral_abscissa > tol) return Verdict::Unstable;
  return Verdict::Marginal;
}

const char* to_string(Verdict v) noexcept {
  switch (v) {
    case Verdict::Stable: return "stable";
    case Verdict::Marginal: return "marginal";
    case Verdict::Unstable: return "unstable";
  }
  return "?";
}

}  // namespace csc::design
