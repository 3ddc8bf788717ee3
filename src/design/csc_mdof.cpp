#include "design/csc_mdof.hpp"

#include <cmath>
#include <cstdio>
#include <functional>

namespace csc::design {

namespace {

std::string g6(double v) {
  char b[32];
  std::snprintf(b, sizeof b, "%.6g", v);
  return b;
}

// Z = Tz (s_m, s_s) with Tz = [[I, 0], [I, −I]] (Eq 8.13); Tz is its own inverse.
Eigen::MatrixXd similarity(int n) {
  Eigen::MatrixXd T = Eigen::MatrixXd::Zero(2 * n, 2 * n);
  T.topLeftCorner(n, n).setIdentity();
  T.bottomLeftCorner(n, n).setIdentity();
  T.bottomRightCorner(n, n) = -Eigen::MatrixXd::Identity(n, n);
  return T;
}

// One joint's composite loop in (s_m, s_s) (Eq 8.11/8.12 at T = 0), gains (k_m, k_s, r_s, G2).
struct JointLoop {
  Eigen::Matrix2d A;
  Eigen::Vector2d B;
};

JointLoop joint_loop(double b_m, double b_s, double r_m, const Eigen::Vector4d& g) {
  const double k_m = g(0), k_s = g(1), r_s = g(2), G2 = g(3);
  JointLoop L;
  L.A << k_m, b_m * r_m,  // s_m' = k_m s_m + b_m r_m s_s + b_m F_m
      b_s * r_s, k_s;     // s_s' = k_s s_s + b_s r_s s_m + b_s G2 F_m
  L.B << b_m, b_s * G2;
  return L;
}

// Theorem 8.1's four conditions on one joint, from its loop in Z = (s_m, s_e).
Eigen::Vector4d joint_conditions(double b_m, double b_s, double r_m, double p, double q, const Eigen::Vector4d& g) {
  const JointLoop L = joint_loop(b_m, b_s, r_m, g);
  const Eigen::Matrix2d T = similarity(1);
  const Eigen::Matrix2d AZ = T * L.A * T;  // T⁻¹ = T
  const Eigen::Vector2d BZ = T * L.B;
  // s_m pole at −p; s_e pole at −q; s_e autonomous (no s_m term) and unforced (no F_m term).
  return Eigen::Vector4d(AZ(0, 0) + p, AZ(1, 1) + q, AZ(1, 0), BZ(1));
}

Eigen::Vector4d joint_gains(const CscMdofGains& g, int j) { return Eigen::Vector4d(g.K_m(j), g.K_s(j), g.R_s(j), g.G2(j)); }

}  // namespace

void validate(const CscMdofParams& P) {
  const int n = P.joints();
  if (n < 1) throw DesignError("csc_mdof: no joints (p is empty)");
  const std::pair<const char*, const Eigen::VectorXd*> all[] = {{"B_m", &P.B_m}, {"B_s", &P.B_s}, {"k_e", &P.k_e},
                                                                 {"k_f", &P.k_f}, {"lambda_m", &P.lambda_m},
                                                                 {"lambda_s", &P.lambda_s}, {"p", &P.p}, {"q", &P.q}};
  for (const auto& [name, v] : all) {
    if (v->size() != n)
      throw DesignError(std::string("csc_mdof: ") + name + " has " + std::to_string(v->size()) + " entries, expected " +
                        std::to_string(n) + " (one per joint)");
    if (!v->allFinite()) throw DesignError(std::string("csc_mdof: ") + name + " has non-finite entries");
  }
  for (int j = 0; j < n; ++j) {
    const std::string J = " of joint " + std::to_string(j + 1);
    if (P.B_s(j) == 0.0) throw DesignError("csc_mdof: B_s" + J + " is 0; Eq 8.19 needs B_s⁻¹");
    if (!(P.p(j) > 0.0)) throw DesignError("csc_mdof: p" + J + " = " + g6(P.p(j)) + " must be > 0 (P > 0)");
    if (!(P.q(j) > 0.0)) throw DesignError("csc_mdof: q" + J + " = " + g6(P.q(j)) + " must be > 0 (Q > 0)");
    if (!(P.lambda_m(j) > 0.0) || !(P.lambda_s(j) > 0.0)) throw DesignError("csc_mdof: λ" + J + " must be > 0");
  }
  if (!(std::isfinite(P.T) && P.T >= 0.0)) throw DesignError("csc_mdof: the design delay T must be finite and ≥ 0");
}

Eigen::MatrixXd csc_mdof_residuals(const CscMdofParams& P, const CscMdofGains& g) {
  const int n = P.joints();
  const Eigen::VectorXd R_m = g.R_m;
  Eigen::MatrixXd r(n, 4);
  for (int j = 0; j < n; ++j)
    r.row(j) = joint_conditions(P.B_m(j), P.B_s(j), R_m(j), P.p(j), P.q(j), joint_gains(g, j)).transpose();
  return r;
}

CscMdofCompositeSystem csc_mdof_composite_system(const CscMdofParams& P, const CscMdofGains& g) {
  const int n = P.joints();
  // (s_m, s_s) coordinates, Eq 8.21/8.22 with the cancellation: s_m' = K_m s_m + B_m R_m s_s(t − T_sm),
  // s_s' = K_s s_s + B_s R_s s_m(t − T_ms).
  Eigen::MatrixXd A = Eigen::MatrixXd::Zero(2 * n, 2 * n), Asm = A, Ams = A;
  for (int j = 0; j < n; ++j) {
    A(j, j) = g.K_m(j);
    A(n + j, n + j) = g.K_s(j);
    Asm(j, n + j) = P.B_m(j) * g.R_m(j);
    Ams(n + j, j) = P.B_s(j) * g.R_s(j);
  }
  const Eigen::MatrixXd T = similarity(n);
  // Z = T (s_m, s_s): Z' = T A T⁻¹ Z + … (this gives Eq 8.23 with A = [[K_m, 0], [K_m − K_s, K_s]];
  // the print's diag(K_m, K_s) is a misprint).
  return {T * A * T, T * Asm * T, T * Ams * T};
}

LmiResult csc_mdof_lmi(const CscMdofCompositeSystem& sys, bool split_delays, const LmiOptions& options) {
  if (split_delays) return delay_independent_lmi(sys.A, {sys.A_sm, sys.A_ms}, options);
  return delay_independent_lmi(sys.A, {sys.A_d()}, options);
}

CscMdofDesign design_csc_mdof(const CscMdofParams& P) {
  validate(P);
  const int n = P.joints();
  CscMdofGains g;
  g.R_m = P.R_m();
  g.K_m.resize(n);
  g.K_s.resize(n);
  g.R_s.resize(n);
  g.G2.resize(n);
  for (int j = 0; j < n; ++j) {
    // The conditions are affine in (k_m, k_s, r_s, G2): probe them at 0 and the unit vectors,
    // solve J x = −f(0), and check the residual at the solution.
    const std::function<Eigen::Vector4d(const Eigen::Vector4d&)> f = [&](const Eigen::Vector4d& x) {
      return joint_conditions(P.B_m(j), P.B_s(j), g.R_m(j), P.p(j), P.q(j), x);
    };
    const Eigen::Vector4d f0 = f(Eigen::Vector4d::Zero());
    Eigen::Matrix4d J;
    for (int i = 0; i < 4; ++i) J.col(i) = f(Eigen::Vector4d::Unit(i)) - f0;
    Eigen::FullPivLU<Eigen::Matrix4d> lu(J);
    if (lu.rank() < 4)
      throw DesignError("csc_mdof: Theorem 8.1's conditions of joint " + std::to_string(j + 1) +
                        " do not determine the gains (rank " + std::to_string(lu.rank()) + " of 4)");
    const Eigen::Vector4d x = lu.solve(-f0);
    const double res = f(x).cwiseAbs().maxCoeff();
    const double size = 1.0 + x.cwiseAbs().maxCoeff() + f0.cwiseAbs().maxCoeff();
    if (!(res <= 1e-12 * size))
      throw DesignError("csc_mdof: the elimination of joint " + std::to_string(j + 1) + " leaves residual " + g6(res));
    g.K_m(j) = x(0);
    g.K_s(j) = x(1);
    g.R_s(j) = x(2);
    g.G2(j) = x(3);
  }
  CscMdofDesign d = analyse_csc_mdof_gains(P, g);
  d.rule = "Theorem 8.1 per joint: four affine conditions in (k_m, k_s, r_s, G2), unique solution by exact elimination";
  return d;
}

CscMdofDesign analyse_csc_mdof_gains(const CscMdofParams& P, const CscMdofGains& g) {
  validate(P);
  const int n = P.joints();
  for (const Eigen::VectorXd* v : {&g.K_m, &g.K_s, &g.R_s, &g.G2, &g.R_m})
    if (v->size() != n || !v->allFinite()) throw DesignError("csc_mdof: every gain needs one finite value per joint");
  CscMdofDesign d;
  d.gains = g;
  d.system = csc_mdof_composite_system(P, g);
  d.lmi = csc_mdof_lmi(d.system, false);
  return d;
}

Eigen::MatrixXd csc_mdof_steady_composites(const CscMdofParams& P, const CscMdofGains& g) {
  const int n = P.joints();
  Eigen::MatrixXd s(n, 2);
  for (int j = 0; j < n; ++j) {
    const JointLoop L = joint_loop(P.B_m(j), P.B_s(j), g.R_m(j), joint_gains(g, j));
    Eigen::FullPivLU<Eigen::Matrix2d> lu(L.A);
    if (!lu.isInvertible())
      throw DesignError("csc_mdof: joint " + std::to_string(j + 1) + " has no unique steady state");
    s.row(j) = lu.solve(-L.B).transpose();
  }
  return s;
}

}  // namespace csc::design
