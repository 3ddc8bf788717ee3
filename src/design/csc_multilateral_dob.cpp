// csc-teleop — disturbance-observer CSC for k masters × l slaves (thesis Ch 12).
//
// Derivation of the conditions (what csc_multilateral_dob_conditions evaluates). Observer
// errors e = 0 (Sec 12.1: "observer design can be carried out separately"), stacked
// composites, first-order Taylor delays s(t − T) ≈ s − T ṡ per link:
//   ṡ_m = k_m s_m + b_rm s_s − b_rmT ṡ_s + b_m F_m                         (Eq 12.9)
//   ṡ_s = k_s s_s + b_rs s_m − b_rsT ṡ_m + b_sG F_m                        (Eq 12.16)
// (Eq 12.15 prints "− b_s Σ r T s_m"; the Taylor term is ṡ_m, as Eq 12.16 has it.)
// Eliminating ṡ_s resp. ṡ_m:
//   (I − b_rmT b_rsT) ṡ_m = (k_m − b_rmT b_rs) s_m + (b_rm − b_rmT k_s) s_s + (b_m − b_rmT b_sG) F_m   (12.19)
//   (I − b_rsT b_rmT) ṡ_s = (k_s − b_rsT b_rm) s_s + (b_rs − b_rsT k_m) s_m + (b_sG − b_rsT b_m) F_m   (12.20)
// Misprint: Eq (12.20) (and 12.22–12.24 after it) write (I − b_rmT b_rsT)⁻¹, which is k×k and
// cannot multiply the l-row slave terms; the factor is M_s = (I − b_rsT b_rmT)⁻¹ (l×l). With
// M_m = (I − b_rmT b_rsT)⁻¹ and s_e = s_s − α s_m (Eq 12.21):
//   ṡ_m = M_m (k_m − b_rmT b_rs + (b_rm − b_rmT k_s) α) s_m + M_m (b_rm − b_rmT k_s) s_e + …
//   ṡ_e = [M_s (k_s − b_rsT b_rm) − α M_m (b_rm − b_rmT k_s)] s_e
//       + [M_s (k_s − b_rsT b_rm) α − α M_m (b_rm − b_rmT k_s) α + M_s (b_rs − b_rsT k_m)
//          − α M_m (k_m − b_rmT b_rs)] s_m                                              (Eq 12.23: = 0)
//       + [M_s (b_sG − b_rsT b_m) − α M_m (b_m − b_rmT b_sG)] F_m                      (Eq 12.24: = 0)
// Misprints: Eq (12.22) writes k_n for k_s and b_mm for b_m; a11 after Eq (12.25) drops the α
// of (b_rm − b_rmT k_s) α (without it the sum is k×k + k×l); a12 is printed with a "−".
// Eq (12.26)/(12.27) set a11 = −p, a22 = −q entry-wise, which the k + l + 2kl unknowns cannot
// satisfy (a11 has k² entries, a22 l²); read, as gains.yaml's eq12.29 notes and Ch 11 does, as
// eig(a11) = −p, eig(a22) = −q (or the product of the two characteristic polynomials).
//
// Smaller misprints: Eq (12.3) indexes the coupling gain r_mk^j (read r_mi^j); Eq (12.14)'s
// last row has f_s where Eq (12.7) has ḟ (e3' = −l3 e1 + ḟ_s); the law brackets of Eq (12.4),
// see the header.
//
// At T = 0: Eq (12.24) gives G_s = B_s⁻¹ α B_m and Eq (12.23) R_s = B_s⁻¹ (α K_m − K_s α +
// α B_m R_m α) — the structure design_csc_multilateral solves.
#include "design/csc_multilateral_dob.hpp"

#include <algorithm>
#include <cmath>
#include <string>

#include "design/eso_gains.hpp"
#include "design/monic_polynomial.hpp"

namespace csc::design {

namespace {

using Eigen::MatrixXd;
using Eigen::VectorXd;

MatrixXd sized(const MatrixXd& M, int rows, int cols, const char* name) {
  if (M.size() == 0) return MatrixXd::Zero(rows, cols);
  if (M.rows() == rows && M.cols() == cols) return M;
  if (M.size() == 1) return MatrixXd::Constant(rows, cols, M(0, 0));
  throw DesignError(std::string("csc_multilateral_dob: ") + name + " must be " + std::to_string(rows) + "x" +
                    std::to_string(cols));
}


std::vector<ObserverPoly> per_node(const std::vector<ObserverPoly>& v, int n, const char* who) {
  if (v.size() == 1) return std::vector<ObserverPoly>(static_cast<std::size_t>(n), v[0]);
  if (static_cast<int>(v.size()) != n)
    throw DesignError(std::string("csc_multilateral_dob: ") + who + " observer polynomials: expected 1 or " +
                      std::to_string(n) + ", got " + std::to_string(v.size()));
  return v;
}

}  // namespace

Eigen::Vector3d csc_multilateral_dob_observer_gains(const model::JointModel& nominal, const ObserverPoly& poly) {
  EsoNominal m;
  m.a = Eigen::Vector2d(nominal.a1, nominal.a2);
  m.b = nominal.b;
  // eso_gains takes ascending coefficients c[0..2] of s³ + c[2] s² + c[1] s + c[0].
  const VectorXd L = eso_gains(m, Eigen::Vector3d(poly(2), poly(1), poly(0)));
  return Eigen::Vector3d(L(0), L(1), L(2));
}

ObserverPoly csc_multilateral_dob_observer_poly(const model::JointModel& nominal, const Eigen::Vector3d& L) {
  // Eq (12.11): s³ + (l1 − a2) s² + (l2 − a1 − a2 l1) s + l3.
  return ObserverPoly(L(0) - nominal.a2, L(1) - nominal.a1 - nominal.a2 * L(0), L(2));
}

CscMultilateralDobConditions csc_multilateral_dob_conditions(const CscMultilateralParams& p,
                                                             const CscMultilateralGains& g_in, double mu) {
  const int k = p.k(), l = p.l();
  if (k < 1 || l < 1) throw DesignError("csc_multilateral_dob: need at least one master and one slave");
  CscMultilateralGains g = g_in;
  if (g.r_m.size() == 0) g.r_m = csc_multilateral_r_m(p);
  if (g.k_m.size() != k || g.k_s.size() != l || g.r_s.rows() != l || g.r_s.cols() != k || g.G_s.rows() != l ||
      g.G_s.cols() != k || g.r_m.rows() != k || g.r_m.cols() != l)
    throw DesignError("csc_multilateral_dob: gains need k_m (k), k_s (l), r_s and G_s (l x k), r_m (k x l)");
  const MatrixXd alpha = sized(p.alpha, l, k, "alpha");
  const MatrixXd T_m = sized(p.T_m, k, l, "T_m"), T_s = sized(p.T_s, l, k, "T_s");
  VectorXd bm(k), bs(l);
  for (int i = 0; i < k; ++i) bm(i) = p.masters[static_cast<std::size_t>(i)].b;
  for (int i = 0; i < l; ++i) bs(i) = p.slaves[static_cast<std::size_t>(i)].b;
  const MatrixXd b_m = bm.asDiagonal(), K_m = g.k_m.asDiagonal(), K_s = g.k_s.asDiagonal();
  const MatrixXd b_rm = bm.asDiagonal() * g.r_m, b_rs = bs.asDiagonal() * g.r_s, b_sG = bs.asDiagonal() * g.G_s;
  const MatrixXd b_rmT = mu * T_m.cwiseProduct(b_rm), b_rsT = mu * T_s.cwiseProduct(b_rs);
  const MatrixXd Im = MatrixXd::Identity(k, k), Is = MatrixXd::Identity(l, l);
  Eigen::FullPivLU<MatrixXd> lum(Im - b_rmT * b_rsT), lus(Is - b_rsT * b_rmT);
  if (!lum.isInvertible() || !lus.isInvertible())
    throw DesignError("csc_multilateral_dob: I - b_rmT b_rsT of Eq (12.19) is singular");
  const MatrixXd Mm = lum.inverse(), Ms = lus.inverse();
  const MatrixXd ks_term = Ms * (K_s - b_rsT * b_rm);   // M_s (k_s − b_rsT b_rm)
  const MatrixXd rm_term = Mm * (b_rm - b_rmT * K_s);   // M_m (b_rm − b_rmT k_s)
  CscMultilateralDobConditions c;
  c.c23 = ks_term * alpha - alpha * rm_term * alpha + Ms * (b_rs - b_rsT * K_m) - alpha * Mm * (K_m - b_rmT * b_rs);
  c.c24 = Ms * (b_sG - b_rsT * b_m) - alpha * Mm * (b_m - b_rmT * b_sG);
  c.a11 = Mm * (K_m - b_rmT * b_rs) + rm_term * alpha;
  c.a12 = rm_term;
  c.a22 = ks_term - alpha * rm_term;
  return c;
}

Eigen::VectorXd csc_multilateral_dob_residuals(const CscMultilateralParams& p, const CscMultilateralGains& g,
                                               PoleCondition condition, double mu) {
  const int k = p.k(), l = p.l();
  if (p.p.size() != k || p.q.size() != l) throw DesignError("csc_multilateral_dob: need k poles p and l poles q");
  const CscMultilateralDobConditions c = csc_multilateral_dob_conditions(p, g, mu);
  double bmax = 0.0;
  for (const auto& m : p.masters) bmax = std::max(bmax, std::abs(m.b));
  for (const auto& s : p.slaves) bmax = std::max(bmax, std::abs(s.b));
  const double rho = std::max({1.0, p.p.maxCoeff(), p.q.maxCoeff()});
  VectorXd r(k + l + 2 * k * l);
  Eigen::Index o = 0;
  for (int j = 0; j < l; ++j)
    for (int i = 0; i < k; ++i) r(o++) = c.c23(j, i) / rho;
  for (int j = 0; j < l; ++j)
    for (int i = 0; i < k; ++i) r(o++) = c.c24(j, i) / bmax;
  const VectorXd c11 = characteristic_polynomial<double>(c.a11 / rho), c22 = characteristic_polynomial<double>(c.a22 / rho);
  if (condition == PoleCondition::PerBlock) {
    r.segment(o, k) = c11 - polynomial_of_poles(p.p / rho);  // Eq (12.26): eig(a11) = −p
    r.segment(o + k, l) = c22 - polynomial_of_poles(p.q / rho);  // Eq (12.27): eig(a22) = −q
  } else {
    VectorXd all(k + l);
    all << p.p, p.q;
    r.segment(o, k + l) = monic_product(c11, c22) - polynomial_of_poles(all / rho);
  }
  return r;
}

CscMultilateralDobDesign design_csc_multilateral_dob(const CscMultilateralDobParams& params,
                                                     const CscMultilateralOptions& options) {
  CscMultilateralDobDesign D;
  const int k = params.control.k(), l = params.control.l();
  if (k < 1 || l < 1) throw DesignError("csc_multilateral_dob: need at least one master and one slave");
  D.observer_m = per_node(params.observer_m, k, "master");
  D.observer_s = per_node(params.observer_s, l, "slave");
  // Observers first (Eq 12.11/12.18 on the nominal models): independent of the control gains.
  for (int j = 0; j < k; ++j)
    D.L_m.push_back(csc_multilateral_dob_observer_gains(params.control.masters[static_cast<std::size_t>(j)],
                                                        D.observer_m[static_cast<std::size_t>(j)]));
  for (int j = 0; j < l; ++j)
    D.L_s.push_back(csc_multilateral_dob_observer_gains(params.control.slaves[static_cast<std::size_t>(j)],
                                                        D.observer_s[static_cast<std::size_t>(j)]));
  // Control gains: Eq (12.23)/(12.24)/(12.26)/(12.27) = Eq (11.18)/(11.19) on the nominal models.
  D.control = design_csc_multilateral(params.control, options);
  return D;
}

}  // namespace csc::design
