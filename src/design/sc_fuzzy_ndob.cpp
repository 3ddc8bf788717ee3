// csc-teleop — design conditions of the TS-fuzzy NDOB state convergence scheme (thesis Ch 4),
// derived numerically from the closed-loop structure and the Taylor model of the delay.
#include "design/sc_fuzzy_ndob.hpp"

#include <algorithm>
#include <cmath>
#include <sstream>

#include "design/root_finder.hpp"

namespace csc::design {
namespace {

constexpr int kUnknowns = 7;  // c_m1, c_m2, c_s1, c_s2, r_s1, r_s2, g2
constexpr double kRootTol = 1e-10;
// |D| below this fraction of J_mn J_sn + T² |r_m2 r_s2| is the singular set of the Taylor model.
constexpr double kSingularTol = 1e-9;

std::string fmt(double v) {
  std::ostringstream os;
  os.precision(7);
  os << v;
  return os.str();
}

// "s² + a s + b" with the signs written out.
std::string poly(double a, double b) {
  auto term = [](double v, const char* what) {
    return std::string(v < 0 ? " − " : " + ") + fmt(std::abs(v)) + what;
  };
  return "s²" + term(a, " s") + term(b, "");
}

void require(bool ok, const std::string& what) {
  if (!ok) throw DesignError("sc_fuzzy_ndob design: " + what);
}

ScFuzzyNdobGains unpack(const ScFuzzyNdobParams& P, const Eigen::VectorXd& x) {
  ScFuzzyNdobGains g;
  g.c_m1 = x(0);
  g.c_m2 = x(1);
  g.c_s1 = x(2);
  g.c_s2 = x(3);
  g.r_s1 = x(4);
  g.r_s2 = x(5);
  g.g2 = x(6);
  g.r_m1 = P.k_f * P.k_e;
  g.r_m2 = P.k_f * P.b_e;
  return g;
}

Eigen::VectorXd pack(const ScFuzzyNdobGains& g) {
  Eigen::VectorXd x(kUnknowns);
  x << g.c_m1, g.c_m2, g.c_s1, g.c_s2, g.r_s1, g.r_s2, g.g2;
  return x;
}

void validate(const ScFuzzyNdobParams& P) {
  const double all[] = {P.master.J, P.master.B, P.master.m, P.master.l, P.master.g, P.slave.J, P.slave.B, P.slave.m,
                        P.slave.l,  P.slave.g,  P.z_min,    P.z_max,    P.k_e,      P.b_e,     P.k_f,     P.T,
                        P.p1,       P.p2,       P.q1,       P.q2,       P.lambda_m, P.lambda_s};
  for (double v : all) require(std::isfinite(v), "all parameters must be finite numbers");
  require(P.master.J > 0 && P.slave.J > 0, "the nominal inertias J_mn, J_sn must be > 0");
  require(P.T >= 0, "the delay T must be >= 0 (got " + fmt(P.T) + ")");
  require(P.z_min < P.z_max, "the scheduling sector needs z_min < z_max (got " + fmt(P.z_min) + ", " + fmt(P.z_max) + ")");
  // s² + a s + b is Hurwitz iff a > 0 and b > 0: anything else has no stable design.
  require(P.p1 > 0 && P.p2 > 0,
          "the slave polynomial " + poly(P.p2, P.p1) + " is not Hurwitz (both coefficients must be > 0)");
  require(P.q1 > 0 && P.q2 > 0,
          "the error polynomial " + poly(P.q2, P.q1) + " is not Hurwitz (both coefficients must be > 0)");
  require(P.lambda_m < 0 && P.lambda_s < 0, "the NDOB constants λ_m, λ_s must be < 0 (Eq 4.5)");
}

// (x_m, x_s) = P (x_s, e) with e = x_m − x_s.
Eigen::Matrix4d to_state_convergence_coordinates() {
  Eigen::Matrix4d P;
  P << 1, 0, 1, 0,  //
      0, 1, 0, 1,   //
      1, 0, 0, 0,   //
      0, 1, 0, 0;
  return P;
}

// Seeds exact in everything but r_s2: for fixed r_s2 both condition sets are affine in the
// other six unknowns (the Taylor model's left matrix depends on r_s2 and r_m2 only), so
// probing at 0 and the unit vectors gives them exactly; least squares solves them.
std::vector<Eigen::VectorXd> affine_seeds(const ResidualFn& f) {
  std::vector<double> grid{0.0};
  for (int k = -12; k <= 20; ++k) {
    const double v = std::pow(10.0, 0.25 * k);
    grid.push_back(v);
    grid.push_back(-v);
  }
  std::vector<Eigen::VectorXd> seeds;
  for (double rho : grid) {
    Eigen::VectorXd x = Eigen::VectorXd::Zero(kUnknowns);
    x(5) = rho;
    const Eigen::VectorXd f0 = f(x);
    if (!f0.allFinite()) continue;
    Eigen::MatrixXd A(f0.size(), 6);
    for (int i = 0; i < 6; ++i) {
      Eigen::VectorXd xi = x;
      xi(i < 5 ? i : 6) = 1.0;
      A.col(i) = f(xi) - f0;
    }
    if (!A.allFinite()) continue;
    const Eigen::VectorXd th = A.colPivHouseholderQr().solve(-f0);
    if (!th.allFinite()) continue;
    for (int i = 0; i < 6; ++i) x(i < 5 ? i : 6) = th(i);
    seeds.push_back(x);
  }
  return seeds;
}

std::vector<Root> search(const ResidualFn& f, RootSearch& s) {
  s.seeds = affine_seeds(f);
  s.random_starts = 40;
  s.box_min = 1e-2;
  s.box_max = 1e4;
  s.tolerance = kRootTol;
  s.max_iterations = 200;
  s.distinct = 1e-6;
  return find_real_roots(f, kUnknowns, s);
}

bool same_root(const Eigen::VectorXd& a, const Eigen::VectorXd& b) {
  return (a - b).norm() <= 1e-6 * (1.0 + a.norm());
}

bool singular(const ScFuzzyNdobParams& P, const ScFuzzyNdobGains& g) {
  const double D = sc_fuzzy_denominator(P, g);
  return std::abs(D) <= kSingularTol * (P.master.J * P.slave.J + P.T * P.T * std::abs(g.r_m2 * g.r_s2));
}

}  // namespace

double sc_fuzzy_denominator(const ScFuzzyNdobParams& P, const ScFuzzyNdobGains& g) noexcept {
  return P.master.J * P.slave.J - P.T * P.T * g.r_m2 * g.r_s2;
}

FuzzyImplementalGains fuzzy_implemental_gains(const ScFuzzyNdobParams& P, const ScFuzzyNdobGains& g) noexcept {
  // Eq (4.21): c_j = d_ij − a_ij, a_i1 = m_n g l_n z_i / J_n, a_i2 = B_n / J_n.
  const model::FuzzyTsLink m(P.master, P.z_min, P.z_max), s(P.slave, P.z_min, P.z_max);
  FuzzyImplementalGains d;
  d.d_m[0][0] = g.c_m1 + m.a11;
  d.d_m[1][0] = g.c_m1 + m.a21;
  d.d_m[0][1] = d.d_m[1][1] = g.c_m2 + m.a2;
  d.d_s[0][0] = g.c_s1 + s.a11;
  d.d_s[1][0] = g.c_s1 + s.a21;
  d.d_s[0][1] = d.d_s[1][1] = g.c_s2 + s.a2;
  return d;
}

ScFuzzyDesignLoop sc_fuzzy_design_loop(const ScFuzzyNdobParams& P, const ScFuzzyNdobGains& g, double T_ms,
                                       double T_sm) {
  const double Jm = P.master.J, Js = P.slave.J;
  ScFuzzyDesignLoop L;
  Eigen::MatrixXd A0 = Eigen::MatrixXd::Zero(4, 4);
  A0(0, 1) = 1.0;
  A0(1, 0) = g.c_m1;
  A0(1, 1) = g.c_m2;
  A0(2, 3) = 1.0;
  A0(3, 2) = g.c_s1;
  A0(3, 3) = g.c_s2;
  Eigen::MatrixXd A_ms = Eigen::MatrixXd::Zero(4, 4);  // x_m(t − T_ms) into the slave, R_s
  A_ms(3, 0) = g.r_s1 / Js;
  A_ms(3, 1) = g.r_s2 / Js;
  Eigen::MatrixXd A_sm = Eigen::MatrixXd::Zero(4, 4);  // x_s(t − T_sm) into the master, R_m
  A_sm(1, 2) = g.r_m1 / Jm;
  A_sm(1, 3) = g.r_m2 / Jm;
  L.system.A0 = A0;
  L.system.delayed = {{T_ms, A_ms}, {T_sm, A_sm}};
  L.B(1) = 1.0 / Jm;  // F_m
  L.B(3) = g.g2 / Js; // g2 F_m(t − T_ms), constant F_m
  return L;
}

ScFuzzyTaylorForm sc_fuzzy_taylor_form(const ScFuzzyNdobParams& P, const ScFuzzyNdobGains& g) {
  const ScFuzzyDesignLoop L = sc_fuzzy_design_loop(P, g, P.T, P.T);
  // Taylor model x(t − τ) ≈ x − τ x':  (I + Σ τ A_k) x' = (A0 + Σ A_k) x + B F  (the same
  // left matrix design::taylor_matrix inverts; we need the input column as well).
  Eigen::Matrix4d E = Eigen::Matrix4d::Identity();
  Eigen::Matrix4d A = L.system.A0;
  for (const auto& d : L.system.delayed) {
    E += d.tau * d.A;
    A += d.A;
  }
  ScFuzzyTaylorForm r;
  r.D = sc_fuzzy_denominator(P, g);
  if (singular(P, g))
    throw DesignError("sc_fuzzy_ndob: the Taylor model is singular (J_mn J_sn − T² r_m2 r_s2 = " + fmt(r.D) + ")");
  const Eigen::PartialPivLU<Eigen::Matrix4d> lu(E);
  const Eigen::Matrix4d M = lu.solve(A);
  const Eigen::Vector4d b = lu.solve(L.B);
  const Eigen::Matrix4d T = to_state_convergence_coordinates();
  const Eigen::Matrix4d Tinv = T.inverse();
  const Eigen::Matrix4d Mz = Tinv * M * T;  // z = (x_s1, x_s2, e1, e2)
  const Eigen::Vector4d bz = Tinv * b;
  r.slave_p1 = -Mz(1, 0);
  r.slave_p2 = -Mz(1, 1);
  r.error_q1 = -Mz(3, 2);
  r.error_q2 = -Mz(3, 3);
  r.e_from_xs1 = Mz(3, 0);
  r.e_from_xs2 = Mz(3, 1);
  r.e_from_F = bz(3);
  return r;
}

Eigen::VectorXd sc_fuzzy_conditions(const ScFuzzyNdobParams& P, const ScFuzzyNdobGains& g) {
  const ScFuzzyTaylorForm t = sc_fuzzy_taylor_form(P, g);
  const double S = 1.0 + std::abs(P.p1) + std::abs(P.p2) + std::abs(P.q1) + std::abs(P.q2);
  Eigen::VectorXd r(7);
  r << t.e_from_F * P.master.J,  // Eq (4.22)
      t.e_from_xs1 / S,          // Eq (4.23)
      t.e_from_xs2 / S,          // Eq (4.24)
      (t.slave_p1 - P.p1) / S,   // Eq (4.25), derived form (see the header: the print lacks −T r_m1 r_s2)
      (t.slave_p2 - P.p2) / S,   // Eq (4.26)
      (t.error_q1 - P.q1) / S,   // Eq (4.27)
      (t.error_q2 - P.q2) / S;   // Eq (4.28)
  return r;
}

Eigen::VectorXd sc_fuzzy_printed_conditions(const ScFuzzyNdobParams& P, const ScFuzzyNdobGains& g) noexcept {
  const double Jm = P.master.J, Js = P.slave.J, T = P.T;
  const double D = sc_fuzzy_denominator(P, g);
  const double bm = Jm + T * g.r_m2, bs = Js + T * g.r_s2;
  const double S = Jm * Js * (1.0 + std::abs(P.p1) + std::abs(P.p2) + std::abs(P.q1) + std::abs(P.q2));
  Eigen::VectorXd r(7);
  r(0) = (g.g2 * bm - bs) / Js;                                                                    // (4.22)
  r(1) = (bm * (g.r_s1 + g.c_s1 * Js) - bs * (g.r_m1 + g.c_m1 * Jm)) / S;                          // (4.23)
  r(2) = (bm * (g.r_s2 + g.c_s2 * Js) - bs * (g.r_m2 + g.c_m2 * Jm) - T * bm * g.r_s1 + T * bs * g.r_m1) / S;  // (4.24)
  r(3) = (Jm * (g.r_s1 + Js * g.c_s1 - T * g.r_s2 * g.c_m1) + P.p1 * D) / S;                       // (4.25) as printed
  r(4) = (Jm * g.r_s2 - T * g.r_s2 * g.r_m2 + Jm * Js * g.c_s2 - T * Jm * g.r_s2 * g.c_m2 - T * Jm * g.r_s1 +
          T * T * g.r_s2 * g.r_m1 + P.p2 * D) / S;                                                 // (4.26)
  r(5) = (bm * g.r_s1 - Jm * bs * g.c_m1 - P.q1 * D) / S;                                          // (4.27)
  r(6) = (bm * (g.r_s2 - T * g.r_s1) - Jm * bs * g.c_m2 - P.q2 * D) / S;                           // (4.28)
  return r;
}

ScFuzzyNdobDesign design_sc_fuzzy_ndob(const ScFuzzyNdobParams& P) {
  validate(P);
  ScFuzzyNdobDesign out;

  const ResidualFn derived = [&P](const Eigen::VectorXd& x) -> Eigen::VectorXd {
    try {
      return sc_fuzzy_conditions(P, unpack(P, x));
    } catch (const DesignError&) {
      return Eigen::VectorXd::Constant(7, 1e6);  // on the singular set D = 0: no root there
    }
  };
  const ResidualFn printed = [&P](const Eigen::VectorXd& x) -> Eigen::VectorXd {
    return sc_fuzzy_printed_conditions(P, unpack(P, x));
  };

  RootSearch sd, sp;
  const std::vector<Root> rd = search(derived, sd);
  const std::vector<Root> rp = search(printed, sp);

  for (const Root& r : rd) {
    const ScFuzzyNdobGains g = unpack(P, r.x);
    if (singular(P, g))
      out.discarded.push_back({g, "on the singular set J_mn J_sn − T² r_m2 r_s2 = 0 of the Taylor model"});
    else
      out.regular.push_back(g);
  }
  int printed_only = 0;
  for (const Root& r : rp) {
    const ScFuzzyNdobGains g = unpack(P, r.x);
    out.printed_roots.push_back(g);
    bool also_derived = false;
    for (const auto& reg : out.regular) also_derived = also_derived || same_root(pack(reg), r.x);
    if (also_derived) continue;
    // Discard rule. A root of the printed Eq (4.22)-(4.28) that does not solve the conditions
    // derived from the laws is not a design: the conditions are only the means to give the
    // Taylor closed loop of Eq (4.17)/(4.19) an F_m-free autonomous error with the slave and
    // error polynomials s² + p2 s + p1, s² + q2 s + q1, and for such a root that loop has
    // other polynomials (the reason below prints them; tests/unit/test_sc_fuzzy_ndob.cpp
    // checks it). The two sets differ only in Eq (4.25): expanding x_s2' of the Taylor model
    // (header comment) gives the x_s1 coefficient
    //   −[J_mn (r_s1 + J_sn c_s1 − T r_s2 c_m1) − T r_m1 r_s2] / D,
    // whose −T r_m1 r_s2 the print drops, while it keeps the analogous T² r_s2 r_m1 of Eq (4.26)
    // (the x_s2 coefficient) — a misprint, not another model. With Eq (4.29)'s r_s2 = 0 both
    // sets share the root that reproduces the print; the printed set's second real root has
    // r_s2 ≈ −3582, where the dropped term is 179 and the slave polynomial becomes s² + 20 s − 303
    // (unstable), so it is rejected.
    if (++printed_only > 8) continue;  // keep the report readable
    std::string why = "root of the printed Eq (4.22)-(4.28) only";
    if (singular(P, g)) {
      why += ", on their singular set J_mn J_sn − T² r_m2 r_s2 = 0";
    } else {
      const ScFuzzyTaylorForm t = sc_fuzzy_taylor_form(P, g);
      why += ": the printed Eq (4.25) lacks the term −T r_m1 r_s2 (= " + fmt(-P.T * g.r_m1 * g.r_s2) +
             ") of the condition derived from the laws, and with these gains the Taylor closed loop has the slave "
             "polynomial " + poly(t.slave_p2, t.slave_p1) + " and the error polynomial " + poly(t.error_q2, t.error_q1) +
             " instead of " + poly(P.p2, P.p1) + " and " + poly(P.q2, P.q1);
    }
    out.discarded.push_back({g, why});
  }
  if (printed_only > 8)
    out.discarded.push_back({ScFuzzyNdobGains{}, "… and " + std::to_string(printed_only - 8) +
                                                     " more roots of the printed conditions only"});

  std::ostringstream srch;
  srch << "Levenberg-Marquardt from " << sd.seeds.size() << " seeds (r_s2 = 0, ±10^(k/4), k = -12..20; the other six "
       << "unknowns solved exactly for each) and " << sd.random_starts
       << " seeded random starts (|x| in [1e-2, 1e4]); derived conditions: " << rd.size()
       << " real root(s), printed Eq (4.22)-(4.28): " << rp.size() << " real root(s)";
  out.search = srch.str();

  require(!out.regular.empty(), "the conditions derived from Eq (4.17)-(4.21) have no regular real root (" +
                                    out.search + ")");
  if (out.regular.size() == 1) {
    out.gains = out.regular.front();
    out.rule = "the only regular real root of the derived conditions (they reduce to one equation linear in r_s2)";
  } else {
    // Prefer roots whose design loop is stable with the true delay, then the smallest gains.
    auto score = [&P](const ScFuzzyNdobGains& g) {
      const ScFuzzyDesignLoop L = sc_fuzzy_design_loop(P, g, P.T, P.T);
      const bool stable = rightmost_roots(L.system, 4).spectral_abscissa < 0.0;
      return std::make_pair(stable ? 0 : 1, pack(g).norm());
    };
    auto best = out.regular.front();
    auto best_score = score(best);
    for (const auto& g : out.regular) {
      const auto s = score(g);
      if (s < best_score) {
        best = g;
        best_score = s;
      }
    }
    out.gains = best;
    out.rule = "among " + std::to_string(out.regular.size()) +
               " regular real roots: a truly stable design loop at T first, then the smallest norm of "
               "(c_m1, c_m2, c_s1, c_s2, r_s1, r_s2, g2)";
  }
  out.implemental = fuzzy_implemental_gains(P, out.gains);
  return out;
}

}  // namespace csc::design
