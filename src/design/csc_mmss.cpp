// csc-teleop — MM/SS composite state convergence design (thesis Ch 10). See csc_mmss.hpp.
//
// Misprints of the printed derivation (our derivation from Eq 10.3–10.5 and the matrices of
// the header is the reference; the tests check it against an independently built loop):
//  - Eq (10.3): "−\overline{a_m2 + λ x_m2}" is −(a_m2 + λ) x_m2; the slave's k_s s_s enters
//    with a + sign (Eq 10.4 has ṡ_s = k_s s_s + …).
//  - Eq (10.6): the denominator's "b_m^j s_m^1 r_mj T_mj" must read b_m^j g_mj r_mj T_mj
//    (D = 1 + Σ_j β_j d_j); "F_m^*" is F_m^k.
//  - Eq (10.8): the first term lacks its Σ_j (the index j is free), and the second line
//    multiplies s_s where it must be ṡ_s: ṡ_e = (k_s + Σ_j (β_j + α_j) b_m^j c_j) s_s
//    + b_s Σ_j r_sj s_m^j − Σ_j (β_j + α_j) d_j ṡ_s + Σ_j (b_s g_sj − (β_j + α_j) b_m^j) F_m^j.
//  - Eq (10.9)/(10.10): again the missing Σ_j on (β_j + α_j) b_m^j c_j; with
//    ρ = Σ_j (β_j + α_j) d_j / D the s_s condition is
//    k_s + Σ_j (β_j + α_j) b_m^j c_j − ρ (k_s + Σ_j β_j b_m^j c_j) = −q.
//  - Eq (10.9): the F_m^j coefficient carries a spurious Σ_j (…) inside the per-j term, as in
//    Eq (10.12) below.
//  - Eq (10.11) is right: b_s r_sj (1 − ρ) = α_j q.
//  - Eq (10.12): the denominator's "g_mj T_mj T_mj" is g_mj r_mj T_mj, the right side's
//    "b_s T_sj T_sj" is b_s r_sj T_sj, and the Σ_j in front of (b_s g_sj − β_j b_m^j) must not
//    be there (one condition per master): b_s g_sj − (β_j + α_j) b_m^j − ρ (b_s g_sj − β_j b_m^j) = 0.
//  - Eq (10.13): the second "b_m^k = 0.2729" is the slave's b_s^1.
//  - Ch 10 states no q (nor λ); the scenario uses q = 6, λ = 1 as Ch 6 does for these plants.
//
// Elimination (csc_mmss_elimination): let v = (v_m, v_s) solve E^T v = w, so w^T Ã = v^T A0 and
// w^T B̃ = v^T B0. Then E^T v = w gives v_mj = −α_j − β_j v_s, v_s = (1 − Σ α_j d_j)/D = 1 − ρ.
// v^T B0 = 0: g_sj = −v_mj b_m^j / (b_s v_s). v^T (A0 + q E) = 0, master columns:
// −q α_j + v_s b_s r_sj = 0 → r_sj = q α_j / (b_s v_s) (Eq 10.11), so β_j = q α_j T_sj / v_s
// and v_s D = 1 − Σ α_j d_j becomes v_s = 1 − Σ_j α_j d_j (1 + q T_sj), explicit. The slave
// column gives k_s = −q + Σ_j v_mj (b_m^j c_j + q d_j)/v_s. Every condition is linear once v_s
// is fixed, so the solution is unique when v_s ≠ 0.
#include "design/csc_mmss.hpp"

#include <algorithm>
#include <cmath>
#include <cstdio>
#include <limits>

#include "design/root_finder.hpp"

namespace csc::design {

namespace {

std::string num(double v) {
  char b[40];
  std::snprintf(b, sizeof b, "%.6g", v);
  return b;
}

void check_finite(double v, const std::string& what) {
  if (!std::isfinite(v)) throw DesignError("csc_mmss: " + what + " is not finite");
}

Eigen::VectorXd c_of(const CscMmssGains& g) { return g.g_m.cwiseProduct(g.r_m); }

// Unknowns θ = (k_s, r_s (k), g_s (k)).
Eigen::VectorXd pack(const CscMmssGains& g) {
  const int k = static_cast<int>(g.r_s.size());
  Eigen::VectorXd x(2 * k + 1);
  x(0) = g.k_s;
  x.segment(1, k) = g.r_s;
  x.segment(1 + k, k) = g.g_s;
  return x;
}

CscMmssGains unpack(const CscMmssParams& P, const Eigen::VectorXd& x) {
  const int k = P.k();
  CscMmssGains g;
  g.k_s = x(0);
  g.r_s = x.segment(1, k);
  g.g_s = x.segment(1 + k, k);
  g.r_m = Eigen::VectorXd::Constant(k, P.k_e);
  g.g_m = P.g_m;
  return g;
}

void check_gains(const CscMmssParams& P, const CscMmssGains& g) {
  const auto k = static_cast<Eigen::Index>(P.k());
  if (g.r_s.size() != k || g.g_s.size() != k || g.r_m.size() != k || g.g_m.size() != k)
    throw DesignError("csc_mmss: gains must have k = " + std::to_string(k) + " entries per vector");
}

}  // namespace

void check_csc_mmss_params(const CscMmssParams& P) {
  const int k = P.k();
  if (k < 1) throw DesignError("csc_mmss: at least one master is needed");
  const auto K = static_cast<Eigen::Index>(k);
  if (P.lambda_m.size() != K || P.alpha.size() != K || P.g_m.size() != K || P.T_m.size() != K || P.T_s.size() != K)
    throw DesignError("csc_mmss: lambda_m, alpha, g_m, T_m, T_s must have k = " + std::to_string(k) + " entries");
  for (int j = 0; j < k; ++j) {
    const auto& m = P.masters[static_cast<std::size_t>(j)];
    const std::string J = std::to_string(j + 1);
    check_finite(m.a1, "a_m1 of master " + J);
    check_finite(m.a2, "a_m2 of master " + J);
    check_finite(m.b, "b_m of master " + J);
    if (m.b == 0.0) throw DesignError("csc_mmss: b_m of master " + J + " is 0");
    if (!(P.lambda_m(j) > 0) || !std::isfinite(P.lambda_m(j))) throw DesignError("csc_mmss: lambda_m" + J + " must be > 0");
    check_finite(P.alpha(j), "alpha_1" + J);
    check_finite(P.g_m(j), "g_m" + J);
    if (!(P.T_m(j) >= 0) || !std::isfinite(P.T_m(j))) throw DesignError("csc_mmss: T_m" + J + " must be >= 0");
    if (!(P.T_s(j) >= 0) || !std::isfinite(P.T_s(j))) throw DesignError("csc_mmss: T_s" + J + " must be >= 0");
  }
  check_finite(P.slave.a1, "a_s1");
  check_finite(P.slave.a2, "a_s2");
  check_finite(P.slave.b, "b_s");
  if (P.slave.b == 0.0) throw DesignError("csc_mmss: b_s is 0");
  if (!(P.lambda_s > 0) || !std::isfinite(P.lambda_s)) throw DesignError("csc_mmss: lambda_s must be > 0");
  if (!(P.q > 0) || !std::isfinite(P.q)) throw DesignError("csc_mmss: q must be > 0, got " + num(P.q));
  check_finite(P.k_e, "k_e");
  check_finite(P.b_e, "b_e");
}

CscMmssLoop csc_mmss_loop(const CscMmssParams& P, const CscMmssGains& g, double scale) {
  check_gains(P, g);
  const int k = P.k(), n = k + 1;
  const double b_s = P.slave.b;
  const Eigen::VectorXd c = c_of(g);
  CscMmssLoop L;
  L.E = Eigen::MatrixXd::Identity(n, n);
  L.A0 = Eigen::MatrixXd::Zero(n, n);
  L.B0 = Eigen::MatrixXd::Zero(n, k);
  for (int j = 0; j < k; ++j) {
    const double b_m = P.masters[static_cast<std::size_t>(j)].b;
    // Master j, Eq (10.5): ṡ_m^j = −b_m c_j s_s + b_m c_j T_mj ṡ_s + b_m F_m^j.
    L.E(j, k) = -b_m * c(j) * scale * P.T_m(j);
    L.A0(j, k) = -b_m * c(j);
    L.B0(j, j) = b_m;
    // Slave, Eq (10.5): ṡ_s + Σ b_s r_sj T_sj ṡ_m^j = k_s s_s + b_s Σ r_sj s_m^j + b_s Σ g_sj F_m^j.
    L.E(k, j) = b_s * g.r_s(j) * scale * P.T_s(j);
    L.A0(k, j) = b_s * g.r_s(j);
    L.B0(k, j) = b_s * g.g_s(j);
  }
  L.A0(k, k) = g.k_s;
  const Eigen::FullPivLU<Eigen::MatrixXd> lu(L.E);
  if (!lu.isInvertible() || lu.rcond() < 1e-13)
    throw DesignError("csc_mmss: the Taylor model is singular (1 + Σ_j b_s r_sj T_sj b_m^j g_mj r_mj T_mj = 0)");
  L.A = lu.solve(L.A0);
  L.B = lu.solve(L.B0);
  return L;
}

Eigen::VectorXd csc_mmss_residuals(const CscMmssParams& P, const CscMmssGains& g) {
  const int k = P.k();
  Eigen::VectorXd r(2 * k + 1);
  CscMmssLoop L;
  try {
    L = csc_mmss_loop(P, g, 1.0);
  } catch (const DesignError&) {
    r.setConstant(std::numeric_limits<double>::quiet_NaN());
    return r;
  }
  Eigen::VectorXd w(k + 1);
  w.head(k) = -P.alpha;
  w(k) = 1.0;
  double bmax = std::abs(P.slave.b);
  for (const auto& m : P.masters) bmax = std::max(bmax, std::abs(m.b));
  r.head(k + 1) = (L.A.transpose() * w + P.q * w) / std::max(1.0, P.q);
  r.tail(k) = (L.B.transpose() * w) / bmax;
  return r;
}

CscMmssGains csc_mmss_elimination(const CscMmssParams& P) {
  check_csc_mmss_params(P);
  const int k = P.k();
  const double b_s = P.slave.b, q = P.q;
  CscMmssGains g;
  g.r_m = Eigen::VectorXd::Constant(k, P.k_e);
  g.g_m = P.g_m;
  const Eigen::VectorXd c = c_of(g);
  double v = 1.0;
  for (int j = 0; j < k; ++j) {
    const double d = P.masters[static_cast<std::size_t>(j)].b * c(j) * P.T_m(j);
    v -= P.alpha(j) * d * (1.0 + q * P.T_s(j));
  }
  if (std::abs(v) < 1e-12)
    throw DesignError("csc_mmss: no solution: 1 − Σ_j α_j b_m^j g_mj r_mj T_mj (1 + q T_sj) = 0 (delays too large for q)");
  g.r_s.resize(k);
  g.g_s.resize(k);
  g.k_s = -q;
  for (int j = 0; j < k; ++j) {
    const double b_m = P.masters[static_cast<std::size_t>(j)].b;
    const double fs = 1.0 + q * P.T_s(j), fm = 1.0 + q * P.T_m(j);
    g.r_s(j) = q * P.alpha(j) / (b_s * v);
    g.g_s(j) = b_m * P.alpha(j) * fs / (b_s * v);
    g.k_s -= P.alpha(j) * fs * fm * b_m * c(j) / v;
  }
  return g;
}

CscMmssDesign design_csc_mmss(const CscMmssParams& P, const CscMmssOptions& opt) {
  check_csc_mmss_params(P);
  const int k = P.k();
  CscMmssDesign D;
  const ResidualFn f = [&](const Eigen::VectorXd& x) { return csc_mmss_residuals(P, unpack(P, x)); };
  RootSearch rs;
  rs.random_starts = opt.random_starts;
  rs.seed = opt.seed;
  rs.tolerance = 1e-12;
  std::optional<CscMmssGains> elim;
  try {
    elim = csc_mmss_elimination(P);
  } catch (const DesignError& e) {
    D.warnings.push_back(std::string("elimination: ") + e.what());
  }
  if (opt.initial_guess) {
    CscMmssGains gi = *opt.initial_guess;
    gi.r_m = Eigen::VectorXd::Constant(k, P.k_e);
    gi.g_m = P.g_m;
    check_gains(P, gi);
    rs.seeds.push_back(pack(gi));
  }
  if (elim) rs.seeds.push_back(pack(*elim));
  const std::vector<Root> roots = find_real_roots(f, 2 * k + 1, rs);
  for (const Root& r : roots) {
    CscMmssSolution s;
    s.gains = unpack(P, r.x);
    s.residual = r.residual;
    s.hits = r.hits;
    D.solutions.push_back(s);
  }
  D.search = "Levenberg–Marquardt on the 2k+1 = " + std::to_string(2 * k + 1) +
             " conditions from the exact elimination" + std::string(opt.initial_guess ? " and the given guess" : "") +
             " plus " + std::to_string(opt.random_starts) +
             " seeded random starts (|x| in [1e-3, 1e3]); the elimination shows the solution is unique when it exists";
  if (D.solutions.empty()) throw DesignError("csc_mmss: no real solution of the design conditions was found");
  // Choice: the root the given guess converges to; else the one nearest the elimination
  // (there is only one: any other root would contradict the elimination).
  D.chosen = 0;
  const Eigen::VectorXd target = opt.initial_guess ? rs.seeds.front() : (elim ? pack(*elim) : pack(D.solutions[0].gains));
  double best = INFINITY;
  for (std::size_t i = 0; i < D.solutions.size(); ++i) {
    const double dist = (pack(D.solutions[i].gains) - target).norm();
    if (dist < best) {
      best = dist;
      D.chosen = i;
    }
  }
  D.rule = opt.initial_guess ? "the root the given initial guess converges to"
                             : "the unique root (it agrees with the exact elimination)";
  if (D.solutions.size() > 1)
    D.warnings.push_back(std::to_string(D.solutions.size()) + " roots found although the elimination says one");
  if (elim) {
    const Eigen::VectorXd a = pack(D.gains()), b = pack(*elim);
    D.elimination_gap = (a - b).cwiseAbs().maxCoeff() / std::max(1.0, b.cwiseAbs().maxCoeff());
  }

  const CscMmssLoop L = csc_mmss_loop(P, D.gains(), 1.0);
  D.taylor_poles = L.A.eigenvalues();
  const double scale = std::max(1.0, P.q);
  bool q_seen = false;
  D.mean_pole = std::numeric_limits<double>::quiet_NaN();
  for (Eigen::Index i = 0; i < D.taylor_poles.size(); ++i) {
    const std::complex<double> s = D.taylor_poles(i);
    if (std::abs(s) < 1e-9 * scale) ++D.marginal_modes;
    else if (!q_seen && std::abs(s + P.q) < 1e-7 * scale) q_seen = true;
    else D.mean_pole = s.real();
  }
  if (k > 1)
    D.warnings.push_back("marginal: the master laws have no k_m term (Eq 10.3), so " + std::to_string(D.marginal_modes) +
                         " composite mode(s) sit at s = 0; a rest state exists only when F_m^j/(g_mj r_mj) is equal "
                         "for every master — otherwise the masters drift");
  const double asum = P.alpha.sum();
  if (std::abs(asum - 1.0) > 1e-9)
    D.warnings.push_back("authority weights sum to " + num(asum) + ", not 1: the slave follows a scaled motion");
  return D;
}

std::optional<CscMmssRest> csc_mmss_rest(const CscMmssParams& P, const CscMmssGains& g, const Eigen::VectorXd& F_m) {
  check_gains(P, g);
  const int k = P.k();
  if (F_m.size() != k) throw DesignError("csc_mmss_rest: F_m must have k entries");
  const Eigen::VectorXd c = c_of(g);
  for (int j = 0; j < k; ++j)
    if (c(j) == 0.0) return std::nullopt;
  const double s = F_m(0) / c(0);
  for (int j = 1; j < k; ++j)
    if (std::abs(F_m(j) / c(j) - s) > 1e-9 * std::max(1e-12, std::abs(s))) return std::nullopt;
  CscMmssRest r;
  r.s_s = s;
  r.x_s1 = s / P.lambda_s;
  r.F_e = P.k_e * r.x_s1;
  r.F_r = c * s;
  return r;
}

}  // namespace csc::design
