// csc-teleop — design conditions of the nonlinear CSC (thesis Ch 7), built numerically from
// the composite loop and solved by a seeded multi-start root search (see the header).
#include "design/csc_nonlinear.hpp"

#include <algorithm>
#include <cmath>
#include <sstream>

#include "design/root_finder.hpp"

namespace csc::design {
namespace {

// |det M| / (1 + T² |r_m r_s|) below this: the root lies on the singular set of Eq (7.26).
constexpr double kSingularTol = 1e-8;
// Accepted relative residual of a root, and pole tolerance (relative to p, q).
constexpr double kResidualTol = 1e-9;
constexpr double kPoleTol = 1e-6;

std::string fmt(double v) {
  std::ostringstream os;
  os.precision(10);
  os << v;
  return os.str();
}

std::string describe(const CscNonlinearGains& g) {
  return "G2 = " + fmt(g.G2) + ", k_m = " + fmt(g.k_m) + ", k_s = " + fmt(g.k_s) + ", r_s = " + fmt(g.r_s);
}

void require(bool ok, const std::string& what) {
  if (!ok) throw DesignError("csc_nonlinear design: " + what);
}

void validate_pendulum(const PendulumModel& m, const char* who) {
  const std::string w(who);
  for (double v : {m.J, m.b, m.m, m.l, m.g}) require(std::isfinite(v), w + " pendulum parameters must be finite");
  require(m.J > 0.0, w + " inertia J must be > 0 (got " + fmt(m.J) + ")");
}

void validate(const CscNonlinearParams& P) {
  validate_pendulum(P.master, "master");
  validate_pendulum(P.slave, "slave");
  for (double v : {P.k_e, P.b_e, P.k_f, P.lambda_m, P.lambda_s, P.T, P.p, P.q})
    require(std::isfinite(v), "all parameters must be finite numbers");
  require(P.p > 0.0, "slave-composite pole p must be > 0 (got " + fmt(P.p) + ")");
  require(P.q > 0.0, "composite-error pole q must be > 0 (got " + fmt(P.q) + ")");
  require(P.T >= 0.0, "delay T must be >= 0 (got " + fmt(P.T) + ")");
  require(P.lambda_m > 0.0, "lambda_m must be > 0 (got " + fmt(P.lambda_m) + ")");
  require(P.lambda_s > 0.0, "lambda_s must be > 0 (got " + fmt(P.lambda_s) + ")");
  const double r_m = P.k_f * P.k_e;
  require(std::abs(1.0 + P.T * r_m) > 1e-12,
          "1 + T r_m = 0 (T = " + fmt(P.T) + ", r_m = k_f k_e = " + fmt(r_m) + "): Eq (7.18) has no solution for G2");
}

Eigen::Vector4d pack(const CscNonlinearGains& g) { return {g.G2, g.k_m, g.k_s, g.r_s}; }

CscNonlinearGains unpack(const Eigen::VectorXd& x, double r_m) { return {x(0), x(1), x(2), x(3), r_m}; }

double residual_scale(const CscNonlinearParams& P, double r_m) { return 1.0 + P.p + P.q + std::abs(r_m); }

bool singular(const CscNonlinearGains& g, double T) {
  const double d = 1.0 - T * T * g.r_m * g.r_s;
  return std::abs(d) <= kSingularTol * (1.0 + T * T * std::abs(g.r_m * g.r_s));
}

}  // namespace

CompositeLoop csc_nonlinear_composite_loop(const CscNonlinearGains& g, double T_ms, double T_sm) {
  require(std::isfinite(T_ms) && std::isfinite(T_sm) && T_ms >= 0.0 && T_sm >= 0.0,
          "link delays must be finite and >= 0");
  // Eq (7.24): s_m' = k_m s_m + r_m s_s(t − T_sm) + F_m, s_s' = k_s s_s + r_s s_m(t − T_ms) + G2 F_m(t − T_ms).
  CompositeLoop L;
  Eigen::MatrixXd A0 = Eigen::MatrixXd::Zero(2, 2);
  A0(0, 0) = g.k_m;
  A0(1, 1) = g.k_s;
  Eigen::MatrixXd A_ms = Eigen::MatrixXd::Zero(2, 2);  // s_m(t − T_ms) into the slave
  A_ms(1, 0) = g.r_s;
  Eigen::MatrixXd A_sm = Eigen::MatrixXd::Zero(2, 2);  // s_s(t − T_sm) into the master
  A_sm(0, 1) = g.r_m;
  L.system.A0 = A0;
  L.system.delayed = {{T_ms, A_ms}, {T_sm, A_sm}};
  L.B_now = {1.0, 0.0};
  L.B_delayed = {0.0, g.G2};
  return L;
}

SlaveErrorTaylor csc_nonlinear_slave_error_taylor(const CscNonlinearGains& g, double T) {
  const CompositeLoop L = csc_nonlinear_composite_loop(g, T, T);
  // Eq (7.25): s(t − T) ≈ s − T s', F_m(t − T) ≈ F_m (constant operator force):
  //   M s' = N s + b F_m,  M = I + Σ T_k A_k,  N = A0 + Σ A_k,  b = B_now + B_delayed.
  Eigen::Matrix2d M = Eigen::Matrix2d::Identity();
  Eigen::Matrix2d N = L.system.A0;
  for (const auto& d : L.system.delayed) {
    M += d.tau * d.A;
    N += d.A;
  }
  const Eigen::Vector2d b = L.B_now + L.B_delayed;
  // adj(M) = det(M) M⁻¹, so det(M) s' = adj(M) (N s + b F_m) — free of the denominator.
  Eigen::Matrix2d adj;
  adj << M(1, 1), -M(0, 1), -M(1, 0), M(0, 0);
  // z = [s_s, s_e] = P s with s_e = s_s − s_m (Ch 7's sign).
  Eigen::Matrix2d P;
  P << 0.0, 1.0, -1.0, 1.0;
  SlaveErrorTaylor r;
  r.det_M = M.determinant();
  r.A = P * adj * N * P.inverse();
  r.b = P * adj * b;
  return r;
}

Eigen::Vector4d csc_nonlinear_conditions(const CscNonlinearParams& P, const CscNonlinearGains& g) {
  const SlaveErrorTaylor t = csc_nonlinear_slave_error_taylor(g, P.T);
  // Error autonomous (Eq 7.18, 7.19), then poles a11/det M = −p, a22/det M = −q (Eq 7.20,
  // 7.21 corrected: see the header).
  return {t.b(1), t.A(1, 0), t.A(0, 0) + P.p * t.det_M, t.A(1, 1) + P.q * t.det_M};
}

double csc_nonlinear_relative_residual(const CscNonlinearParams& P, const CscNonlinearGains& g) {
  const double scale = residual_scale(P, g.r_m) + pack(g).cwiseAbs().sum();
  return csc_nonlinear_conditions(P, g).cwiseAbs().maxCoeff() / scale;
}

CscNonlinearGains csc_nonlinear_closed_form(const CscNonlinearParams& P) {
  validate(P);
  const double T = P.T, r = P.k_f * P.k_e, p = P.p, q = P.q;
  const double den = (1.0 + T * r) * (1.0 + p * T) + T * r * (1.0 + q * T);
  require(std::abs(den) > 1e-12, "the eliminated condition degenerates ((1 + T r_m)(1 + pT) + T r_m (1 + qT) = 0)");
  CscNonlinearGains g;
  g.r_m = r;
  g.r_s = (q - r - p * (1.0 + T * r)) / den;
  require(std::abs(1.0 + T * g.r_s) > 1e-12, "1 + T r_s = 0 at the eliminated root");
  g.k_m = (g.r_s * (1.0 + T * r + q * T * T * r) - q) / (1.0 + T * g.r_s);           // (C4)
  g.k_s = -p * (1.0 - T * T * r * g.r_s) - g.r_s + T * g.r_s * r + T * g.r_s * g.k_m;  // (C3)
  g.G2 = (1.0 + T * g.r_s) / (1.0 + T * r);                                            // (C1)
  return g;
}

CscNonlinearDesign design_csc_nonlinear(const CscNonlinearParams& P) {
  validate(P);
  const double r_m = P.k_f * P.k_e;
  const double scale = residual_scale(P, r_m);
  const ResidualFn f = [&](const Eigen::VectorXd& x) -> Eigen::VectorXd {
    return csc_nonlinear_conditions(P, unpack(x, r_m)) / scale;
  };

  RootSearch search;
  search.tolerance = 1e-12;
  search.random_starts = P.T > 0 ? 200 : 20;
  // Seeds: the elimination's regular root and, for T > 0, its singular root r_s = 1/(T² r_m).
  try {
    search.seeds.push_back(pack(csc_nonlinear_closed_form(P)));
  } catch (const DesignError&) {
    // no regular root of the eliminated form: the random starts still run
  }
  if (P.T > 0 && r_m != 0.0) {
    CscNonlinearGains s;
    s.r_m = r_m;
    s.r_s = 1.0 / (P.T * P.T * r_m);
    if (std::abs(1.0 + P.T * s.r_s) > 1e-12) {
      s.k_m = s.r_s * (1.0 + P.T * r_m) / (1.0 + P.T * s.r_s);
      s.k_s = -s.r_s + P.T * s.r_s * r_m + P.T * s.r_s * s.k_m;
      s.G2 = (1.0 + P.T * s.r_s) / (1.0 + P.T * r_m);
      search.seeds.push_back(pack(s));
    }
  }
  const std::vector<Root> roots = find_real_roots(f, 4, search);

  CscNonlinearDesign d;
  std::ostringstream srch;
  srch << "Levenberg-Marquardt multi-start on the 4 cleared conditions: " << search.seeds.size()
       << " elimination seed(s) + " << search.random_starts << " random starts (|x| log-uniform in ["
       << search.box_min << ", " << search.box_max << "]), " << roots.size() << " distinct real root(s)";
  d.search = srch.str();
  for (const Root& root : roots) {
    const CscNonlinearGains g = unpack(root.x, r_m);
    if (singular(g, P.T)) {
      d.discarded.push_back({g, "on the singular set 1 - T^2 r_m r_s = 0, where the Taylor model (Eq 7.26-7.28) is "
                                "undefined (an artefact of clearing that denominator)"});
      continue;
    }
    if (csc_nonlinear_relative_residual(P, g) > kResidualTol) {
      d.discarded.push_back({g, "residual " + fmt(csc_nonlinear_relative_residual(P, g)) + " too large"});
      continue;
    }
    // Every regular root must give the Taylor poles −p, −q (independent of the clearing).
    const SlaveErrorTaylor t = csc_nonlinear_slave_error_taylor(g, P.T);
    const double pole_s = t.A(0, 0) / t.det_M, pole_e = t.A(1, 1) / t.det_M;
    if (std::abs(pole_s + P.p) > kPoleTol * P.p || std::abs(pole_e + P.q) > kPoleTol * P.q) {
      d.discarded.push_back({g, "Taylor poles " + fmt(pole_s) + ", " + fmt(pole_e) + " are not -p, -q"});
      continue;
    }
    d.regular.push_back(g);
  }
  if (d.regular.empty()) {
    std::string msg = "no regular real solution of the design conditions (" + d.search + ")";
    for (const auto& x : d.discarded) msg += "; discarded " + describe(x.gains) + ": " + x.reason;
    throw DesignError("csc_nonlinear design: " + msg);
  }
  std::size_t best = 0;
  for (std::size_t i = 1; i < d.regular.size(); ++i)
    if (pack(d.regular[i]).norm() < pack(d.regular[best]).norm()) best = i;
  d.gains = d.regular[best];
  if (d.regular.size() == 1)
    d.rule = P.T > 0 ? "the unique regular root (Theorem 7.3 corrected; the singular root is discarded)"
                     : "the unique root (Theorem 7.2, linear conditions)";
  else
    d.rule = "smallest Euclidean norm of (G2, k_m, k_s, r_s) among " + std::to_string(d.regular.size()) +
             " regular roots";
  return d;
}

double csc_nonlinear_full_reflection_pole(double r_m, double T) { return r_m / (1.0 + T * r_m); }

double csc_nonlinear_reflected_force_ratio(const CscNonlinearParams& P) {
  const double r_m = P.k_f * P.k_e;
  return r_m / (P.p * (1.0 + P.T * r_m));
}

}  // namespace csc::design
