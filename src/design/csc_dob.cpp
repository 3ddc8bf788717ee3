// csc-teleop — the Ch 9 design conditions, derived numerically from the law structure.
#include "design/csc_dob.hpp"

#include <algorithm>
#include <cmath>
#include <sstream>

#include "design/root_finder.hpp"

namespace csc::design {
namespace {

// A root with |det(I + T R)| below this (relative to 1 + |T² β γ|) lies on the singular set.
constexpr double kSingularTol = 1e-8;

std::string fmt(double v) {
  std::ostringstream os;
  os.precision(10);
  os << v;
  return os.str();
}

void require(bool ok, const std::string& what) {
  if (!ok) throw DesignError("csc_dob design: " + what);
}

void validate(const CscDobParams& P) {
  const double all[] = {P.master.a1, P.master.a2, P.master.b, P.slave.a1, P.slave.a2, P.slave.b, P.k_e, P.b_e,
                        P.k_f,       P.lambda_m,  P.lambda_s, P.T,        P.p,        P.q};
  for (double v : all) require(std::isfinite(v), "all parameters must be finite numbers");
  require(P.master.b != 0.0, "master input gain b_m must be non-zero (got 0)");
  require(P.slave.b != 0.0, "slave input gain b_s must be non-zero (got 0)");
  require(P.p > 0.0, "composite-slave pole p must be > 0 (got " + fmt(P.p) + ")");
  require(P.q > 0.0, "composite-error pole q must be > 0 (got " + fmt(P.q) + ")");
  require(P.T >= 0.0, "delay T must be >= 0 (got " + fmt(P.T) + ")");
  require(P.lambda_m > 0.0, "lambda_m must be > 0 (got " + fmt(P.lambda_m) + ")");
  require(P.lambda_s > 0.0, "lambda_s must be > 0 (got " + fmt(P.lambda_s) + ")");
}

// S of Eq (9.17) on (s_s, s_m): (s_s, s_e = s_s − s_m). S⁻¹ = S.
Eigen::Matrix2d transformation() {
  Eigen::Matrix2d S;
  S << 1.0, 0.0, 1.0, -1.0;
  return S;
}

CscDobGains from_unknowns(const Eigen::VectorXd& x, double r_m) {
  CscDobGains g;
  g.k_m = x(0);
  g.k_s = x(1);
  g.r_s = x(2);
  g.G2 = x(3);
  g.r_m = r_m;
  return g;
}

// Faddeev–LeVerrier for 3×3: det(sI − F) = s³ + c0 s² + c1 s + c2.
Eigen::Vector3d char_poly3(const Eigen::Matrix3d& F) {
  const double t1 = F.trace();
  const double t2 = (F * F).trace();
  return {-t1, 0.5 * (t1 * t1 - t2), -F.determinant()};
}

double gain_norm(const CscDobGains& g) {
  return std::sqrt(g.G2 * g.G2 + g.k_m * g.k_m + g.k_s * g.k_s + g.r_s * g.r_s);
}

std::string describe(const CscDobGains& g) {
  return "G2 = " + fmt(g.G2) + ", k_m = " + fmt(g.k_m) + ", k_s = " + fmt(g.k_s) + ", r_s = " + fmt(g.r_s);
}

}  // namespace

CscDobCompositeLoop csc_dob_composite_loop(const CscDobParams& P, const CscDobGains& g) noexcept {
  // Eq (9.11)/(9.12): derivative of s_z = x̂_z2 + λ_z x̂_z1 along the observer model
  // x̂_z1' = x̂_z2, x̂_z2' = x̂_z3 + b_z u_z (zero observer error) under Eq (9.9)/(9.10):
  //   s_z' = x̂_z3 + b_z u_z + λ_z x̂_z2 = k_z s_z + b_z (r_z s_other(t − T) + G_z F_m(·)),
  // the −d̂_z − λ_z x̂_z2 terms of the laws cancelling x̂_z3 + λ_z x̂_z2 (G_m = 1, G_s = G2).
  CscDobCompositeLoop L;
  const double bm = P.master.b, bs = P.slave.b;
  // state order (s_s, s_m)
  L.K(0, 0) = g.k_s;
  L.K(1, 1) = g.k_m;
  L.R(0, 1) = bs * g.r_s;  // s_m(t − T) into the slave
  L.R(1, 0) = bm * g.r_m;  // s_s(t − T) into the master
  L.Bf(0) = bs * g.G2;     // F_m(t − T) ≈ F_m (constant operator force)
  L.Bf(1) = bm;
  return L;
}

CscDobTaylor csc_dob_taylor(const CscDobParams& P, const CscDobGains& g) {
  const CscDobCompositeLoop L = csc_dob_composite_loop(P, g);
  // x(t − T) ≈ x − T x'  ⇒  (I + T R) s' = (K + R) s + Bf F_m
  const Eigen::Matrix2d M = Eigen::Matrix2d::Identity() + P.T * L.R;
  CscDobTaylor t;
  t.det = M.determinant();
  const double scale = 1.0 + std::abs(P.T * P.T * L.R(0, 1) * L.R(1, 0));
  if (!(std::abs(t.det) > kSingularTol * scale))
    throw DesignError("csc_dob: 1 − T² b_m r_m b_s r_s = " + fmt(t.det) + ": the Taylor model (Eq 9.15) is undefined");
  t.A = M.inverse() * (L.K + L.R);
  t.B = M.inverse() * L.Bf;
  const Eigen::Matrix2d S = transformation();
  t.At = S * t.A * S;  // S⁻¹ = S
  t.Bt = S * t.B;
  return t;
}

Eigen::Vector4d csc_dob_residuals(const CscDobParams& P, const CscDobGains& g) {
  const CscDobTaylor t = csc_dob_taylor(P, g);
  return {t.At(1, 0), t.Bt(1), t.At(0, 0) + P.p, t.At(1, 1) + P.q};
}

std::array<double, 3> csc_dob_observer_gains(const ObserverPolynomial& poly) {
  for (double c : poly) require(std::isfinite(c), "observer polynomial coefficients must be finite");
  // Hurwitz test of s³ + a s² + b s + c: a, b, c > 0 and a b > c.
  require(poly[0] > 0 && poly[1] > 0 && poly[2] > 0 && poly[0] * poly[1] > poly[2],
          "observer polynomial s^3 + " + fmt(poly[0]) + " s^2 + " + fmt(poly[1]) + " s + " + fmt(poly[2]) +
              " is not Hurwitz (Eq 9.21 needs a stable observer)");
  // ESO model of Eq (9.5): chain of integrators, output C = [1 0 0].
  Eigen::Matrix3d A = Eigen::Matrix3d::Zero();
  A(0, 1) = 1.0;
  A(1, 2) = 1.0;
  const Eigen::RowVector3d C(1.0, 0.0, 0.0);
  auto coeffs = [&](const Eigen::Vector3d& L) { return char_poly3(A - L * C); };
  const Eigen::Vector3d c0 = coeffs(Eigen::Vector3d::Zero());
  Eigen::Matrix3d J;
  for (int i = 0; i < 3; ++i) J.col(i) = coeffs(Eigen::Vector3d::Unit(i)) - c0;
  Eigen::FullPivLU<Eigen::Matrix3d> lu(J);
  require(lu.isInvertible(), "observer gains: the coefficient map of Eq (9.21) is singular");
  const Eigen::Vector3d want(poly[0], poly[1], poly[2]);
  const Eigen::Vector3d L = lu.solve(want - c0);
  const Eigen::Vector3d check = coeffs(L) - want;
  require(check.cwiseAbs().maxCoeff() <= 1e-9 * (1.0 + want.cwiseAbs().maxCoeff()),
          "observer gains: the coefficients are not affine in L (residual " + fmt(check.cwiseAbs().maxCoeff()) + ")");
  return {L(0), L(1), L(2)};
}

CscDobDesign design_csc_dob(const CscDobParams& P) {
  validate(P);
  const double r_m = P.k_f * P.k_e;
  const double beta = P.master.b * r_m;
  const CscDobParams Pc = P;

  // Conditions Eq (9.19)/(9.20) multiplied by det(I + T R) — polynomial in the unknowns
  // x = (k_m, k_s, r_s, G2), so roots on the singular set show up and can be reported.
  auto cleared = [&Pc, r_m](const Eigen::VectorXd& x) {
    const CscDobGains g = from_unknowns(x, r_m);
    const CscDobCompositeLoop L = csc_dob_composite_loop(Pc, g);
    const Eigen::Matrix2d M = Eigen::Matrix2d::Identity() + Pc.T * L.R;
    Eigen::Matrix2d adj;
    adj << M(1, 1), -M(0, 1), -M(1, 0), M(0, 0);
    const double det = M.determinant();
    const Eigen::Matrix2d S = transformation();
    const Eigen::Matrix2d At = S * (adj * (L.K + L.R)) * S;  // det · Ã
    const Eigen::Vector2d Bt = S * (adj * L.Bf);             // det · B̃
    Eigen::VectorXd f(4);
    f << At(1, 0), Bt(1), At(0, 0) + Pc.p * det, At(1, 1) + Pc.q * det;
    return f;
  };
  RootSearch search;
  // The delay-free solution (T = 0: k_m = −p − β, k_s = β − q, b_s r_s = q − p − β,
  // G2 = b_m / b_s) seeds the search; random starts cover the rest.
  Eigen::VectorXd seed(4);
  seed << -P.p - beta, beta - P.q, (P.q - P.p - beta) / P.slave.b, P.master.b / P.slave.b;
  search.seeds = {seed};
  if (P.T > 0) {
    Eigen::VectorXd s2(4);
    s2 << 1.0 / P.T, 1.0 / P.T, 1.0, 1.0;  // near the known singular root
    search.seeds.push_back(s2);
  }
  search.random_starts = 300;
  search.box_min = 1e-3;
  search.box_max = 1e3;
  search.tolerance = 1e-9 * (1.0 + P.p + P.q + std::abs(beta));
  const std::vector<Root> roots = find_real_roots(cleared, 4, search);

  CscDobDesign out;
  out.search = "Levenberg–Marquardt on Eq (9.19)/(9.20) times det(I + T R), unknowns (k_m, k_s, r_s, G2): " +
               std::to_string(search.seeds.size()) + " seeds (the T = 0 solution" +
               std::string(P.T > 0 ? ", (1/T, 1/T, 1, 1)" : "") + ") and " + std::to_string(search.random_starts) +
               " seeded random starts, magnitudes log-uniform in [1e-3, 1e3]; " + std::to_string(roots.size()) +
               " distinct real root(s) found";
  const auto L_m = csc_dob_observer_gains(P.master_observer);
  const auto L_s = csc_dob_observer_gains(P.slave_observer);
  for (const Root& r : roots) {
    CscDobGains g = from_unknowns(r.x, r_m);
    g.L_m = L_m;
    g.L_s = L_s;
    const double tbg = P.T * P.T * beta * P.slave.b * g.r_s;
    const double det = 1.0 - tbg;
    if (!(std::isfinite(g.G2) && std::isfinite(g.k_m) && std::isfinite(g.k_s) && std::isfinite(g.r_s))) {
      out.discarded.push_back({g, "non-finite gains"});
      continue;
    }
    if (std::abs(det) <= kSingularTol * (1.0 + std::abs(tbg))) {
      out.discarded.push_back(
          {g, "on the singular set 1 − T² b_m r_m b_s r_s = 0 (value " + fmt(det) +
                  "): the Taylor model Eq (9.15) is undefined there; an artefact of clearing D (k_m = " + fmt(g.k_m) +
                  ", k_s = " + fmt(g.k_s) + ", 1/T = " + fmt(P.T > 0 ? 1.0 / P.T : INFINITY) + ")"});
      continue;
    }
    const Eigen::Vector4d res = csc_dob_residuals(P, g);
    if (res.cwiseAbs().maxCoeff() > 1e-7 * (1.0 + P.p + P.q)) {
      out.discarded.push_back({g, "Eq (9.19)/(9.20) not satisfied on substitution (residual " +
                                      fmt(res.cwiseAbs().maxCoeff()) + ")"});
      continue;
    }
    out.regular.push_back(g);
  }
  if (out.regular.empty()) {
    std::string msg = "no regular real root of Eq (9.19)/(9.20) (" + out.search + ")";
    for (const auto& d : out.discarded) msg += "; discarded [" + describe(d.gains) + "]: " + d.reason;
    throw DesignError("csc_dob design: " + msg);
  }
  const auto best = std::min_element(out.regular.begin(), out.regular.end(),
                                     [](const CscDobGains& a, const CscDobGains& b) { return gain_norm(a) < gain_norm(b); });
  out.gains = *best;
  out.rule = out.regular.size() == 1 ? "unique regular real root of Eq (9.19)/(9.20) found"
                                     : "smallest Euclidean norm of (G2, k_m, k_s, r_s) among " +
                                           std::to_string(out.regular.size()) + " regular real roots";
  return out;
}

double csc_dob_reflected_force_ratio(const CscDobParams& P) {
  validate(P);
  const double beta = P.master.b * P.k_f * P.k_e;
  require(1.0 + P.T * beta != 0.0, "reflected_force_ratio: 1 + T b_m r_m = 0");
  return beta / (P.p * (1.0 + P.T * beta));
}

}  // namespace csc::design
