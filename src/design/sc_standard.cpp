// csc-teleop — standard state convergence design (Sec 2.3, 3.1, Eq 2.3-2.6).
#include "design/sc_standard.hpp"

#include <algorithm>
#include <cmath>
#include <cstdio>
#include <limits>

#include "design/root_finder.hpp"

namespace csc::design {

namespace {

constexpr double kNaN = std::numeric_limits<double>::quiet_NaN();
// |det(I − T² B_s R_s B_m R_m)| below this: the root lies on the singular set of Eq 2.5.
constexpr double kSingular = 1e-8;
// A polished root is accepted when every scaled condition is below this.
constexpr double kAccept = 1e-9;

std::string g6(double v) {
  char b[32];
  std::snprintf(b, sizeof b, "%.6g", v);
  return b;
}

std::string vec_text(const Eigen::VectorXd& v) {
  std::string s = "[";
  for (Eigen::Index i = 0; i < v.size(); ++i) s += (i ? ", " : "") + g6(v(i));
  return s + "]";
}

bool hurwitz(const Eigen::VectorXd& c) {
  const auto n = c.size();
  Eigen::MatrixXd C = Eigen::MatrixXd::Zero(n, n);
  for (Eigen::Index i = 0; i + 1 < n; ++i) C(i, i + 1) = 1.0;
  for (Eigen::Index i = 0; i < n; ++i) C(n - 1, i) = -c(i);
  const Eigen::VectorXcd ev = C.eigenvalues();
  for (Eigen::Index i = 0; i < n; ++i)
    if (!(ev(i).real() < 0.0)) return false;
  return true;
}

}  // namespace

Eigen::MatrixXd PhasePlant::A() const {
  const int n = order();
  Eigen::MatrixXd M = Eigen::MatrixXd::Zero(n, n);
  for (int i = 0; i + 1 < n; ++i) M(i, i + 1) = 1.0;
  for (int i = 0; i < n; ++i) M(n - 1, i) = a(i);
  return M;
}

Eigen::VectorXd PhasePlant::B() const {
  Eigen::VectorXd v = Eigen::VectorXd::Zero(order());
  v(order() - 1) = b;
  return v;
}

Eigen::VectorXd sc_environment_row(const ScStandardParams& P) {
  Eigen::VectorXd K = Eigen::VectorXd::Zero(P.slave.order());
  if (K.size() >= 1) K(0) = P.k_e;
  if (K.size() >= 2) K(1) = P.b_e;
  return K;
}

Eigen::VectorXd sc_force_feedback_row(const ScStandardParams& P) { return P.k_f * sc_environment_row(P); }

void validate_sc_params(const ScStandardParams& P) {
  const int n = P.master.order();
  if (n < 1) throw DesignError("standard SC: the plant order must be at least 1");
  if (P.slave.order() != n)
    throw DesignError("standard SC: master and slave must have the same order (master " + std::to_string(n) +
                      ", slave " + std::to_string(P.slave.order()) + ")");
  if (P.p.size() != n || P.q.size() != n)
    throw DesignError("standard SC: the slave and error polynomials must have degree n = " + std::to_string(n));
  if (!P.master.a.allFinite() || !P.slave.a.allFinite() || !P.p.allFinite() || !P.q.allFinite() ||
      !std::isfinite(P.master.b) || !std::isfinite(P.slave.b) || !std::isfinite(P.k_e) || !std::isfinite(P.b_e) ||
      !std::isfinite(P.k_f) || !std::isfinite(P.T))
    throw DesignError("standard SC: non-finite parameter");
  if (P.master.b == 0.0 || P.slave.b == 0.0) throw DesignError("standard SC: the input gains b_m, b_s must not be 0");
  if (P.T < 0.0) throw DesignError("standard SC: the delay T must be >= 0, got " + g6(P.T));
  if (n == 1 && P.b_e != 0.0) throw DesignError("standard SC: a first-order slave has no velocity state for b_e");
  if (!hurwitz(P.p)) throw DesignError("standard SC: the slave polynomial " + vec_text(P.p) + " is not Hurwitz");
  if (!hurwitz(P.q)) throw DesignError("standard SC: the error polynomial " + vec_text(P.q) + " is not Hurwitz");
}

ScLoop sc_loop(const ScStandardParams& P, const ScGains& g, double T_ms, double T_sm) {
  const int n = P.master.order();
  const Eigen::MatrixXd As = P.slave.A(), Am = P.master.A();
  const Eigen::VectorXd Bs = P.slave.B(), Bm = P.master.B();
  const Eigen::VectorXd Ke = sc_environment_row(P);
  ScLoop L;
  // Slave rows: x_s' = A_s x_s + B_s (K_s x_s + R_s x_m(t − T_ms) + G2 F_m − K_e x_s).
  // Master rows: x_m' = A_m x_m + B_m (K_m x_m + R_m x_s(t − T_sm) + F_m).
  Eigen::MatrixXd A0 = Eigen::MatrixXd::Zero(2 * n, 2 * n);
  A0.topLeftCorner(n, n) = As + Bs * (g.K_s - Ke).transpose();
  A0.bottomRightCorner(n, n) = Am + Bm * g.K_m.transpose();
  Eigen::MatrixXd A_ms = Eigen::MatrixXd::Zero(2 * n, 2 * n);
  A_ms.topRightCorner(n, n) = Bs * g.R_s.transpose();
  Eigen::MatrixXd A_sm = Eigen::MatrixXd::Zero(2 * n, 2 * n);
  A_sm.bottomLeftCorner(n, n) = Bm * g.R_m.transpose();
  L.system.A0 = A0;
  L.system.delayed = {{T_ms, A_ms}, {T_sm, A_sm}};
  L.B = Eigen::VectorXd::Zero(2 * n);
  L.B.head(n) = Bs * g.G2;
  L.B.tail(n) = Bm;
  return L;
}

ScErrorSystem sc_error_system(const ScStandardParams& P, const ScGains& g) {
  const int n = P.master.order();
  const ScLoop L = sc_loop(P, g, P.T, P.T);
  // Taylor model: (I + T A_ms + T A_sm) x' = (A0 + A_ms + A_sm) x + B F_m. Inverting the left
  // matrix gives S = (I − T² B_s R_s B_m R_m)⁻¹ on the slave rows and
  // M = (I − T² B_m R_m B_s R_s)⁻¹ on the master rows (Eq 2.6 prints them swapped).
  Eigen::MatrixXd E = Eigen::MatrixXd::Identity(2 * n, 2 * n);
  Eigen::MatrixXd A = L.system.A0;
  for (const auto& d : L.system.delayed) {
    E += d.tau * d.A;
    A += d.A;
  }
  ScErrorSystem r;
  const Eigen::FullPivLU<Eigen::MatrixXd> lu(E);
  if (!(std::abs(lu.determinant()) > 1e-14)) {
    const Eigen::MatrixXd nan = Eigen::MatrixXd::Constant(n, n, kNaN);
    r.A11 = r.A12 = r.A21 = r.A22 = nan;
    r.B1 = r.B2 = Eigen::VectorXd::Constant(n, kNaN);
    return r;
  }
  const Eigen::MatrixXd F = lu.solve(A);
  const Eigen::VectorXd b = lu.solve(L.B);
  const Eigen::MatrixXd F11 = F.topLeftCorner(n, n), F12 = F.topRightCorner(n, n);
  const Eigen::MatrixXd F21 = F.bottomLeftCorner(n, n), F22 = F.bottomRightCorner(n, n);
  // x_e = x_s − x_m (Eq 3.16).
  r.A11 = F11 + F12;
  r.A12 = -F12;
  r.A21 = F11 - F21 + F12 - F22;
  r.A22 = F22 - F12;
  r.B1 = b.head(n);
  r.B2 = b.head(n) - b.tail(n);
  return r;
}

Eigen::VectorXd sc_char_poly(const Eigen::MatrixXd& A) {
  const auto n = A.rows();
  Eigen::VectorXd c(n);
  Eigen::MatrixXd Mk = Eigen::MatrixXd::Zero(n, n);
  double ck = 1.0;  // coefficient of s^(n−k+1)
  for (Eigen::Index k = 1; k <= n; ++k) {
    Mk = A * Mk + ck * Eigen::MatrixXd::Identity(n, n);
    ck = -(A * Mk).trace() / static_cast<double>(k);
    c(n - k) = ck;
  }
  return c;
}

Eigen::VectorXd sc_conditions(const ScStandardParams& P, const ScGains& g) {
  const int n = P.master.order();
  const ScErrorSystem e = sc_error_system(P, g);
  Eigen::VectorXd r(3 * n + 1);
  r.head(n) = e.A21.row(n - 1).transpose();
  r(n) = e.B2(n - 1);
  if (!e.A11.allFinite() || !e.A22.allFinite()) {
    r.setConstant(kNaN);
    return r;
  }
  const Eigen::VectorXd cp = sc_char_poly(e.A11), cq = sc_char_poly(e.A22);
  for (int i = 0; i < n; ++i) {
    r(n + 1 + i) = (cp(i) - P.p(i)) / std::max(1.0, std::abs(P.p(i)));
    r(2 * n + 1 + i) = (cq(i) - P.q(i)) / std::max(1.0, std::abs(P.q(i)));
  }
  return r;
}

Eigen::VectorXd sc_pack(const ScGains& g) {
  const auto n = g.K_m.size();
  Eigen::VectorXd t(3 * n + 1);
  t(0) = g.G2;
  t.segment(1, n) = g.K_m;
  t.segment(1 + n, n) = g.K_s;
  t.segment(1 + 2 * n, n) = g.R_s;
  return t;
}

ScGains sc_unpack(const ScStandardParams& P, const Eigen::VectorXd& t) {
  const int n = P.master.order();
  ScGains g;
  g.G2 = t(0);
  g.K_m = t.segment(1, n);
  g.K_s = t.segment(1 + n, n);
  g.R_s = t.segment(1 + 2 * n, n);
  g.R_m = sc_force_feedback_row(P);
  return g;
}

ScGains sc_standard_no_delay(const ScStandardParams& P) {
  validate_sc_params(P);
  ScGains g;
  g.R_m = sc_force_feedback_row(P);
  const Eigen::VectorXd Ke = sc_environment_row(P);
  const double bm = P.master.b, bs = P.slave.b;
  g.G2 = bm / bs;
  g.K_m = (-P.p - P.master.a) / bm - g.R_m;
  g.R_s = (P.q - P.p - bm * g.R_m) / bs;
  g.K_s = (-P.p - P.slave.a) / bs + Ke - g.R_s;
  return g;
}

double sc_taylor_determinant(const ScStandardParams& P, const ScGains& g) {
  const int n = P.master.order();
  return 1.0 - P.T * P.T * P.slave.b * P.master.b * g.R_s(n - 1) * g.R_m(n - 1);
}

ScStandardDesign design_sc_standard(const ScStandardParams& P) {
  validate_sc_params(P);
  const int n = P.master.order();
  const int N = 3 * n + 1;
  ScStandardDesign D;
  const ScGains g0 = sc_standard_no_delay(P);
  if (P.T == 0.0) {
    D.gains = g0;
    D.regular = {g0};
    D.rule = "T = 0: the conditions are linear with one solution (closed form)";
    D.search = "closed form";
  } else {
    const ResidualFn f = [&](const Eigen::VectorXd& th) { return sc_conditions(P, sc_unpack(P, th)); };
    RootSearch rs;
    rs.tolerance = kAccept;
    rs.max_iterations = 200;
    rs.distinct = 1e-6;
    std::vector<Eigen::VectorXd> seeds;

    // 1. Scan of ρ = r_s,n: with ρ fixed the conditions are affine in the other 3n unknowns;
    //    they are consistent iff det[J(ρ) | f0(ρ)] = 0.
    const int rho_idx = N - 1;
    auto affine_at = [&](double rho, Eigen::MatrixXd& J, Eigen::VectorXd& f0) {
      Eigen::VectorXd th = Eigen::VectorXd::Zero(N);
      th(rho_idx) = rho;
      f0 = f(th);
      J.resize(N, N - 1);
      for (int i = 0; i < N - 1; ++i) {
        Eigen::VectorXd ti = th;
        ti(i) = 1.0;
        J.col(i) = f(ti) - f0;
      }
    };
    auto consistency = [&](double rho) {
      Eigen::MatrixXd J;
      Eigen::VectorXd f0;
      affine_at(rho, J, f0);
      Eigen::MatrixXd Aug(N, N);
      Aug << J, f0;
      if (!Aug.allFinite()) return kNaN;
      return Aug.fullPivLu().determinant();
    };
    auto solve_at = [&](double rho) {
      Eigen::MatrixXd J;
      Eigen::VectorXd f0;
      affine_at(rho, J, f0);
      Eigen::VectorXd th(N);
      if (!J.allFinite() || !f0.allFinite()) return Eigen::VectorXd(Eigen::VectorXd::Constant(N, kNaN));
      th.head(N - 1) = J.colPivHouseholderQr().solve(-f0);
      th(rho_idx) = rho;
      return th;
    };
    std::vector<double> grid;
    const int per_decade = 120;
    for (int k = -6 * per_decade; k <= 6 * per_decade; ++k) {
      const double m = std::pow(10.0, static_cast<double>(k) / per_decade);
      grid.push_back(-m);
      grid.push_back(m);
    }
    grid.push_back(0.0);
    std::sort(grid.begin(), grid.end());
    double prev_r = grid.front(), prev_g = consistency(prev_r);
    for (std::size_t k = 1; k < grid.size(); ++k) {
      const double r = grid[k], gv = consistency(r);
      if (std::isfinite(gv) && std::isfinite(prev_g) && (gv == 0.0 || (gv > 0) != (prev_g > 0))) {
        double lo = prev_r, hi = r, glo = prev_g;
        for (int it = 0; it < 80 && hi - lo > 1e-15 * std::max(1.0, std::abs(lo)); ++it) {
          const double mid = 0.5 * (lo + hi), gm = consistency(mid);
          if (!std::isfinite(gm)) break;
          if ((gm > 0) == (glo > 0)) {
            lo = mid;
            glo = gm;
          } else {
            hi = mid;
          }
        }
        seeds.push_back(solve_at(0.5 * (lo + hi)));
      }
      prev_r = r;
      prev_g = gv;
    }
    // 2. Continuation of the T = 0 solution in T.
    {
      ScStandardParams Pk = P;
      Eigen::VectorXd th = sc_pack(g0);
      const int steps = 40;
      bool ok = true;
      for (int k = 1; k <= steps && ok; ++k) {
        Pk.T = P.T * k / steps;
        const ResidualFn fk = [&](const Eigen::VectorXd& t) { return sc_conditions(Pk, sc_unpack(Pk, t)); };
        ok = refine_root(fk, th, rs);
      }
      if (ok) seeds.push_back(th);
    }
    seeds.push_back(sc_pack(g0));
    // 3. Seeded random starts around the scale of the delay-free gains.
    rs.seeds = seeds;
    rs.random_starts = 40;
    rs.box_min = 1e-2;
    rs.box_max = std::max(10.0, 10.0 * sc_pack(g0).cwiseAbs().maxCoeff());
    rs.seed = 7;
    const std::vector<Root> roots = find_real_roots(f, N, rs);
    char b[200];
    std::snprintf(b, sizeof b,
                  "scan of r_s,n over ±[1e-6, 1e6] (%d points per decade) with the affine elimination, "
                  "continuation of the T = 0 closed form, %d random starts; %zu real root(s)",
                  per_decade, rs.random_starts, roots.size());
    D.search = b;
    for (const auto& r : roots) {
      const ScGains g = sc_unpack(P, r.x);
      const double det = sc_taylor_determinant(P, g);
      if (std::abs(det) < kSingular) {
        D.discarded.push_back({g, "on the singular set 1 − T² b_s b_m r_s,n r_m,n = 0 (Eq 2.6 undefined)"});
        continue;
      }
      D.regular.push_back(g);
    }
    if (D.regular.empty())
      throw DesignError("standard SC: the 3n + 1 conditions (Eq 2.3 with Eq 2.5) have no regular real root for T = " +
                        g6(P.T) + " s, p = " + vec_text(P.p) + ", q = " + vec_text(P.q));
  }
  // True delayed loop of each regular root (nominal plants, both links at T).
  for (const auto& g : D.regular) {
    double a = std::numeric_limits<double>::infinity();
    try {
      a = rightmost_roots(sc_loop(P, g, P.T, P.T).system, 1).spectral_abscissa;
    } catch (const DesignError&) {
    }
    D.regular_abscissa.push_back(a);
  }
  std::size_t best = 0;
  for (std::size_t i = 1; i < D.regular.size(); ++i) {
    const bool si = D.regular_abscissa[i] < 0, sb = D.regular_abscissa[best] < 0;
    if (si != sb ? si : sc_pack(D.regular[i]).norm() < sc_pack(D.regular[best]).norm()) best = i;
  }
  D.gains = D.regular[best];
  if (P.T > 0.0)
    D.rule = D.regular.size() == 1 ? "the only regular real root"
                                   : "truly stable roots first (rightmost root of the delayed nominal loop), then the "
                                     "smallest Euclidean norm of (G2, K_m, K_s, R_s)";
  return D;
}

}  // namespace csc::design
