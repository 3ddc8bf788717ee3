#include "control/architectures/sc_extended_dob.hpp"

#include "config/number_text.hpp"

#include <cmath>
#include <optional>

#include "config/section.hpp"
#include "control/architecture_kit.hpp"
#include "control/loop_analysis.hpp"
#include "design/lmi.hpp"
#include "control/operator_law.hpp"

namespace csc::control {

namespace {

using Eigen::MatrixXd;
using Eigen::VectorXd;
using config::g17;

std::size_t Z(int i) { return static_cast<std::size_t>(i); }

design::PhasePlant phase(const model::JointModel& m) {
  design::PhasePlant p;
  p.a = Eigen::Vector2d(m.a1, m.a2);
  p.b = m.b;
  return p;
}

std::string xc(int c) { return "_x" + std::to_string(c + 1); }

design::ScExtendedDobGains read_gains(const config::Section& g, int k, int l, const MatrixXd& R_m_default) {
  design::ScExtendedDobGains G;
  G.K_m.resize(k, 2);
  G.K_s.resize(l, 2);
  G.R_s.resize(l, 2 * k);
  G.G_s.resize(l, k);
  G.R_m.resize(k, 2 * l);
  const config::NumberSpec sp{"", -1e12, 1e12, false, "gain (Eq 5.4/5.5)"};
  for (int j = 0; j < k; ++j)
    for (int c = 0; c < 2; ++c) G.K_m(j, c) = g.number("K_m" + one_based(j) + xc(c), sp);
  for (int j = 0; j < l; ++j)
    for (int c = 0; c < 2; ++c) G.K_s(j, c) = g.number("K_s" + one_based(j) + xc(c), sp);
  for (int j = 0; j < l; ++j)
    for (int i = 0; i < k; ++i) {
      for (int c = 0; c < 2; ++c) G.R_s(j, 2 * i + c) = g.number("R_s" + one_based(j) + one_based(i) + xc(c), sp);
      G.G_s(j, i) = g.number("G_s" + one_based(j) + one_based(i), sp);
    }
  for (int j = 0; j < k; ++j)
    for (int i = 0; i < l; ++i)
      for (int c = 0; c < 2; ++c) G.R_m(j, 2 * i + c) = g.number_or("R_m" + one_based(j) + one_based(i) + xc(c), R_m_default(j, 2 * i + c), sp);
  return G;
}

std::vector<Quantity> gains_of(const design::ScExtendedDobGains& g) {
  std::vector<Quantity> q;
  const int k = static_cast<int>(g.K_m.rows()), l = static_cast<int>(g.K_s.rows());
  for (int j = 0; j < k; ++j)
    for (int c = 0; c < 2; ++c) q.push_back({"K_m" + one_based(j) + xc(c), g.K_m(j, c), ""});
  for (int j = 0; j < l; ++j)
    for (int c = 0; c < 2; ++c) q.push_back({"K_s" + one_based(j) + xc(c), g.K_s(j, c), ""});
  for (int j = 0; j < l; ++j)
    for (int i = 0; i < k; ++i)
      for (int c = 0; c < 2; ++c) q.push_back({"R_s" + one_based(j) + one_based(i) + xc(c), g.R_s(j, 2 * i + c), ""});
  for (int j = 0; j < l; ++j)
    for (int i = 0; i < k; ++i) q.push_back({"G_s" + one_based(j) + one_based(i), g.G_s(j, i), ""});
  for (int j = 0; j < k; ++j)
    for (int i = 0; i < l; ++i)
      for (int c = 0; c < 2; ++c) q.push_back({"R_m" + one_based(j) + one_based(i) + xc(c), g.R_m(j, 2 * i + c), ""});
  return q;
}

void add_L(std::vector<Quantity>& q, const std::string& base, const VectorXd& L) {
  for (Eigen::Index r = 0; r < L.size(); ++r) q.push_back({base + "_" + std::to_string(r + 1), L(r), ""});
}

}  // namespace

std::unique_ptr<Architecture> make_sc_extended_dob_architecture() { return std::make_unique<ScExtendedDobArchitecture>(); }

// ---------------------------------------------------------------------------------------
// Design keys

void ScExtendedDobArchitecture::read(const config::Section& d) {
  const MultilateralNodes nodes = read_multilateral_nodes(d, "the k master systems (nodes master1..k), Eq (5.1)/(5.20)",
                                                          "the l slave systems (nodes slave1..l), Eq (5.1)/(5.20)",
                                                          kScxMaxMasters, kScxMaxSlaves);
  const int k = nodes.k(), l = nodes.l();
  read_nodes(nodes);
  auto& P = params_;
  P.R_m = MatrixXd::Zero(k, 2 * l);
  for (int j = 0; j < k; ++j)
    for (int i = 0; i < l; ++i) {
      P.R_m(j, 2 * i) = k_f_(j, i) * k_e_(i);
      P.R_m(j, 2 * i + 1) = k_f_(j, i) * b_e_(i);
    }
  const auto mp = d.numbers("master_poly", {"", 0, 1e15, true, "master polynomial s^{2k} + c1 s^{2k-1} + … (descending, Eq 5.18)"}, 1, 64, true);
  const auto ep = d.numbers("error_poly", {"", 0, 1e15, true, "error polynomial s^{2l} + … (descending, Eq 5.18)"}, 1, 64, true);
  if (static_cast<int>(mp.size()) != 2 * k) d.fail("master_poly", "expected 2k = " + std::to_string(2 * k) + " coefficients");
  if (static_cast<int>(ep.size()) != 2 * l) d.fail("error_poly", "expected 2l = " + std::to_string(2 * l) + " coefficients");
  P.master_poly = Eigen::Map<const VectorXd>(mp.data(), 2 * k);
  P.error_poly = Eigen::Map<const VectorXd>(ep.data(), 2 * l);
  read_choices(d);
  try {
    (void)design::sc_extended_dob_residuals(P, given_.given() ? given_.value() : design::ScExtendedDobGains{MatrixXd::Zero(k, 2), MatrixXd::Zero(l, 2), MatrixXd::Zero(l, 2 * k), MatrixXd::Zero(l, k), P.R_m},
                                            options_.condition, 0.0);
  } catch (const design::DesignError& e) {
    d.fail_here(e.what());
  }
}

void ScExtendedDobArchitecture::read_nodes(const MultilateralNodes& nodes) {
  const int k = nodes.k(), l = nodes.l();
  auto& P = params_;
  P = {};
  m_joint_.clear();
  s_joint_.clear();
  m_actual_.clear();
  s_actual_.clear();
  actual_given_ = false;
  k_f_.resize(k, l);
  k_e_.resize(l);
  b_e_.resize(l);
  P.T_m.resize(k, l);
  P.T_s.resize(l, k);
  P.alpha.resize(l, k);
  // design.<side>[j].actual: the linearized actual plant the report analyses (default nominal)
  auto actual = [&](const config::Section& s, const model::JointModel& nominal) {
    if (auto a = s.optional_section("actual", {"linearized actual plant for the stability report (default: nominal)"})) {
      actual_given_ = true;
      return read_joint(*a, "Eq 5.1");
    }
    return nominal;
  };
  for (int j = 0; j < k; ++j) {
    const auto& s = nodes.masters[Z(j)];
    m_joint_.push_back(read_joint(s, "Eq 5.1"));
    P.masters.push_back(phase(m_joint_.back()));
    const auto kf = read_per_node(s, "k_f", Z(l), {"", -1e6, 1e6, false, "force-feedback gain per slave i: R_mji = k_fji [k_ei, b_ei]"},
                                  std::nullopt);
    const auto T = read_per_node(s, "T_from_slaves_s", Z(l), {"s", 0, 10, false, "T_mji per slave i: delay slave i → this master"}, 0.0);
    for (int i = 0; i < l; ++i) {
      k_f_(j, i) = kf[Z(i)];
      P.T_m(j, i) = T[Z(i)];
    }
    m_actual_.push_back(actual(s, m_joint_.back()));
  }
  for (int j = 0; j < l; ++j) {
    const auto& s = nodes.slaves[Z(j)];
    s_joint_.push_back(read_joint(s, "Eq 5.1"));
    P.slaves.push_back(phase(s_joint_.back()));
    k_e_(j) = s.number("k_e", {"N·m/rad", 0, 1e6, false, "nominal environment stiffness of this slave (R_m = k_f [k_e, b_e])"});
    b_e_(j) = s.number_or("b_e", 0.0, {"N·m·s/rad", 0, 1e6, false, "nominal environment damping (R_m = k_f [k_e, b_e])"});
    const auto a = read_per_node(s, "alpha", Z(k), {"", -1e3, 1e3, false, "α_ji per master i: authority factors (Eq 5.15)"}, std::nullopt);
    const auto T = read_per_node(s, "T_from_masters_s", Z(k), {"s", 0, 10, false, "T_sji per master i: delay master i → this slave"}, 0.0);
    for (int i = 0; i < k; ++i) {
      P.alpha(j, i) = a[Z(i)];
      P.T_s(j, i) = T[Z(i)];
    }
    s_actual_.push_back(actual(s, s_joint_.back()));
  }
}

void ScExtendedDobArchitecture::read_choices(const config::Section& d) {
  const int k = params_.k(), l = params_.l();
  observer_poly_ = Eigen::Vector3d(90, 2700, 27000);
  from_measurement_ = true;
  if (auto o = d.optional_section("observer", {"extended state observers (Eq 5.3), one per node"})) {
    if (o->has("poly")) {
      const auto c = o->numbers("poly", {"", 0, 1e15, true, "observer polynomial s^3 + c1 s^2 + c2 s + c3 (descending)"}, 3, 3);
      observer_poly_ = Eigen::Map<const VectorXd>(c.data(), 3);
    }
    from_measurement_ = o->boolean_or("start_from_measurement", true, {"x̂_1(0) = y(0), the other estimates 0"});
  }
  options_ = {};
  const std::string cond = d.choice_or("condition", "per_block", {"per_block", "product"},
                                       {"per_block: |sI − Ã11| = master_poly, |sI − Ã22| = error_poly; product: Eq (5.18) as printed"});
  options_.condition = cond == "product" ? design::ScxPoleCondition::Product : design::ScxPoleCondition::PerBlock;
  const std::string dm = d.choice_or("delay_model", "discarded", {"discarded", "taylor"},
                                     {"discarded: delays ignored in the design (Sec 5.3); taylor: Eq (5.11)-(5.17)"});
  options_.delays = dm == "taylor" ? design::ScxDelayModel::Taylor : design::ScxDelayModel::Discarded;
  const auto gains_of_file = [&](const config::Section& g) { return read_gains(g, k, l, params_.R_m); };
  const bool solution_given = read_solution_choice(
      d, options_, gains_of_file, "which solution (default: the rule, stable first then smallest gain norm)");
  given_L_m_.assign(Z(k), VectorXd());
  given_L_s_.assign(Z(l), VectorXd());
  given_.read(d, [&](const config::Section& g) {
    const config::NumberSpec sp{"", -1e12, 1e12, false, "observer gain (Eq 5.3)"};
    auto readL = [&](const std::string& base) {
      if (!g.has(base + "_1")) return VectorXd();
      VectorXd L(3);
      for (int r = 0; r < 3; ++r) L(r) = g.number(base + "_" + std::to_string(r + 1), sp);
      return L;
    };
    const design::ScExtendedDobGains G = gains_of_file(g);
    for (int j = 0; j < k; ++j) given_L_m_[Z(j)] = readL("L_m" + one_based(j) + "e");
    for (int j = 0; j < l; ++j) given_L_s_[Z(j)] = readL("L_s" + one_based(j) + "e");
    return G;
  });
  solution_ignored_ = solution_given && given_.given();
}

void ScExtendedDobArchitecture::solve() {
  const auto& P = params_;
  const int k = P.k(), l = P.l();
  if (given_.given()) {
    design_ = {};
    design::ScExtendedDobSolution s;
    s.gains = given_.value();
    s.residual = design::sc_extended_dob_residuals(P, s.gains, options_.condition,
                                                   options_.delays == design::ScxDelayModel::Taylor ? 1.0 : 0.0)
                     .cwiseAbs()
                     .maxCoeff();
    const auto L = design::sc_extended_dob_loop(P, s.gains, 1.0);
    s.taylor_eigenvalues = L.At.eigenvalues();
    s.taylor_abscissa = s.taylor_eigenvalues.real().maxCoeff();
    s.hurwitz = s.taylor_abscissa < -1e-9;
    design_.solutions.push_back(s);
    design_.rule = kGivenGainsRule;
    design_.search = "none (design.gains)";
    if (solution_ignored_) design_.warnings.push_back("design.solution is ignored: design.gains are given");
    warn_authority_sums(P.alpha, "", design_.warnings);
  } else {
    design_ = design::design_sc_extended_dob(P, options_);
  }
  L_m_.clear();
  L_s_.clear();
  for (int j = 0; j < k; ++j)
    L_m_.push_back(given_L_m_.size() > Z(j) && given_L_m_[Z(j)].size()
                       ? given_L_m_[Z(j)]
                       : design::sc_extended_dob_observer_gains(P.masters[Z(j)], observer_poly_));
  for (int j = 0; j < l; ++j)
    L_s_.push_back(given_L_s_.size() > Z(j) && given_L_s_[Z(j)].size()
                       ? given_L_s_[Z(j)]
                       : design::sc_extended_dob_observer_gains(P.slaves[Z(j)], observer_poly_));
}

// ---------------------------------------------------------------------------------------
// Nodes, ports, links

std::vector<RoleTemplate> ScExtendedDobArchitecture::roles() const {
  return multilateral_roles({"csc_scx_", "state", 2}, params_.k(), params_.l());
}

LinkDelays ScExtendedDobArchitecture::default_links() const { return multilateral_links(params_.T_s, params_.T_m); }

ScxMasterLaw ScExtendedDobArchitecture::master_law(int j) const {
  const auto& g = gains();
  ScxMasterLaw m;
  m.K = {g.K_m(j, 0), g.K_m(j, 1)};
  m.inv_b = 1.0 / params_.masters[Z(j)].b;
  m.l = params_.l();
  for (int i = 0; i < m.l; ++i) m.R_m[Z(i)] = {g.R_m(j, 2 * i), g.R_m(j, 2 * i + 1)};
  return m;
}

ScxSlaveLaw ScExtendedDobArchitecture::slave_law(int j) const {
  const auto& g = gains();
  ScxSlaveLaw s;
  s.K = {g.K_s(j, 0), g.K_s(j, 1)};
  s.inv_b = 1.0 / params_.slaves[Z(j)].b;
  s.k = params_.k();
  for (int i = 0; i < s.k; ++i) {
    s.R_s[Z(i)] = {g.R_s(j, 2 * i), g.R_s(j, 2 * i + 1)};
    s.G_s[Z(i)] = g.G_s(j, i);
    s.alpha[Z(i)] = params_.alpha(j, i);
  }
  return s;
}

ExtendedStateObserver ScExtendedDobArchitecture::master_observer(int j) const {
  const auto& pl = params_.masters[Z(j)];
  return ExtendedStateObserver(design::EsoNominal{pl.a, pl.b}, L_m(j), 0.0);
}

ExtendedStateObserver ScExtendedDobArchitecture::slave_observer(int j) const {
  const auto& pl = params_.slaves[Z(j)];
  return ExtendedStateObserver(design::EsoNominal{pl.a, pl.b}, L_s(j), 0.0);
}

// ---------------------------------------------------------------------------------------
// Report

namespace {

void report_node_parameters(const std::vector<model::JointModel>& m_joint, const std::vector<model::JointModel>& s_joint,
                            const design::ScExtendedDobParams& P, const MatrixXd& k_f, const VectorXd& k_e,
                            const VectorXd& b_e, DesignReport& r) {
  const int k = P.k(), l = P.l();
  for (int j = 0; j < k; ++j) {
    const std::string n = one_based(j);
    r.parameters.push_back({"a_m1_" + n, m_joint[Z(j)].a1, "1/s²"});
    r.parameters.push_back({"a_m2_" + n, m_joint[Z(j)].a2, "1/s"});
    r.parameters.push_back({"b_m_" + n, m_joint[Z(j)].b, ""});
    for (int i = 0; i < l; ++i) {
      r.parameters.push_back({"k_f" + n + one_based(i), k_f(j, i), ""});
      r.parameters.push_back({"T_m" + n + one_based(i), P.T_m(j, i), "s"});
    }
  }
  for (int j = 0; j < l; ++j) {
    const std::string n = one_based(j);
    r.parameters.push_back({"a_s1_" + n, s_joint[Z(j)].a1, "1/s²"});
    r.parameters.push_back({"a_s2_" + n, s_joint[Z(j)].a2, "1/s"});
    r.parameters.push_back({"b_s_" + n, s_joint[Z(j)].b, ""});
    r.parameters.push_back({"k_e_" + n, k_e(j), "N·m/rad"});
    r.parameters.push_back({"b_e_" + n, b_e(j), "N·m·s/rad"});
    for (int i = 0; i < k; ++i) {
      r.parameters.push_back({"alpha" + n + one_based(i), P.alpha(j, i), ""});
      r.parameters.push_back({"T_s" + n + one_based(i), P.T_s(j, i), "s"});
    }
  }
}

void add_poly(std::vector<Quantity>& q, const std::string& base, const VectorXd& c) {
  for (Eigen::Index i = 0; i < c.size(); ++i) q.push_back({base + "_c" + std::to_string(i + 1), c(i), ""});
}

// Every solution with its verdict, the choice and the theorem line; a Lyapunov matrix of the
// chosen solution's Taylor-delayed Ã (Eq 5.17, at the design link delays) is the certificate
// Appendix B gives for Ch 11, or the reason none exists (the thesis certifies Ch 5 by the
// eigenvalues of Ã).
void report_solutions(const design::ScExtendedDobParams& P, const design::ScExtendedDobDesign& D,
                      const design::ScExtendedDobOptions& o, DesignReport& r) {
  const int k = P.k(), l = P.l();
  for (const auto& s : D.solutions) {
    auto q = gains_of(s.gains);
    q.push_back({"residual", s.residual, ""});
    q.push_back({"taylor_abscissa", s.taylor_abscissa, "1/s"});
    q.push_back({"hurwitz", s.hurwitz ? 1.0 : 0.0, ""});
    r.solutions.push_back(std::move(q));
  }
  r.choice_rule = D.rule + " — solution " + std::to_string(D.chosen) + " of " + std::to_string(D.solutions.size());
  r.theorem = "Ch 5: laws Eq (5.4)/(5.5) with one ESO per node (Eq 5.3), n(k+l) + (n+1)kl = " +
              std::to_string(2 * (k + l) + 3 * k * l) + " conditions Eq (5.18) (" +
              (o.condition == design::ScxPoleCondition::PerBlock ? "per block" : "product") + "), delays " +
              (o.delays == design::ScxDelayModel::Taylor ? "by the per-link Taylor model Eq (5.11)-(5.17)" : "ignored in the design") +
              "; search: " + D.search + (D.complete ? " [complete]" : "") +
              "; observer gains from (Eq 5.22 style) s^3 + c1 s^2 + c2 s + c3 on each nominal model";
  try {
    const auto L = design::sc_extended_dob_loop(P, D.chosen_solution().gains, 1.0);
    r.theorem += ". " + design::lyapunov_certificate_text(design::lyapunov_lmi(L.At), "Lyapunov LMI on Ã of Eq 5.17");
  } catch (const design::DesignError& e) {
    r.theorem += std::string(". No Lyapunov certificate: ") + e.what();
  }
  r.warnings = D.warnings;
}

// One node of the observer loop, states o.. o+4: plant x1' = x2, x2' = a1 x1 + a2 x2
// + b (u − k_e x1 − b_e x2) (rows o, o+1), observer x̂' = f(x̂, u, y = x1) (rows o+2..o+4,
// probed), and the probed law u = U·(x̂1, x̂2, d̂, remote values…, forces…).
struct ScxNode {
  int o;
  const model::JointModel* plant;
  double k_e, b_e;
  const ExtendedStateObserver* obs;
};
struct ScxInputs {
  MatrixXd U;                                  ///< 1 × (3 + remote + forces)
  std::vector<std::pair<double, int>> remote;  ///< (delay, column) of each remote value
  int F_first;                                 ///< column of U of the first force
  std::vector<int> F_cols;                     ///< column of B of each force
};
void add_node(const ScxNode& n, const ScxInputs& in, DelayedLoop& loop, MatrixXd& B) {
  const int o = n.o;
  const auto& pl = *n.plant;
  loop.A0()(o, o + 1) += 1.0;
  loop.A0()(o + 1, o) += pl.a1 - pl.b * n.k_e;
  loop.A0()(o + 1, o + 1) += pl.a2 - pl.b * n.b_e;
  VectorXd off;
  const MatrixXd O = probe_affine(
      [&](const VectorXd& v) {
        double dx[ExtendedStateObserver::kMax] = {};
        n.obs->derivative(v.data(), v(3), v(4), dx);
        return VectorXd(Eigen::Map<const VectorXd>(dx, 3));
      },
      5, &off);
  for (int rr = 0; rr < 3; ++rr) {
    for (int c = 0; c < 3; ++c) loop.A0()(o + 2 + rr, o + 2 + c) += O(rr, c);
    loop.A0()(o + 2 + rr, o) += O(rr, 4);  // y = x1
  }
  // u enters the plant (b) and the observer (O column 3)
  auto add_u = [&](double tau, int col, double coef) {
    loop.add(tau, o + 1, col, pl.b * coef);
    for (int rr = 0; rr < 3; ++rr) loop.add(tau, o + 2 + rr, col, O(rr, 3) * coef);
  };
  for (int c = 0; c < 3; ++c) add_u(0.0, o + 2 + c, in.U(0, c));
  for (std::size_t q = 0; q < in.remote.size(); ++q)
    add_u(in.remote[q].first, in.remote[q].second, in.U(0, 3 + static_cast<Eigen::Index>(q)));
  for (std::size_t f = 0; f < in.F_cols.size(); ++f) {
    const int col = in.F_cols[f];
    const double u = in.U(0, in.F_first + static_cast<Eigen::Index>(f));
    B(o + 1, col) += pl.b * u;
    for (int rr = 0; rr < 3; ++rr) B(o + 2 + rr, col) += O(rr, 3) * u;
  }
}

constexpr int kPer = 5;  ///< states per node: x1, x2, x̂1, x̂2, d̂

// Steady state for F_h = 1 at every master, from the loop of the laws: x_s1 → Σ α x_m1
// (x_e = x_s − A x_m → 0, Eq 5.14/5.18), d̂ → the lumped disturbance.
void report_steady_state(const design::ScExtendedDobParams& P, const VectorXd& k_e, const VectorXd& b_e,
                         const std::vector<ScxMasterLaw>& ml, const design::DelaySystem& sys, const MatrixXd& B,
                         DesignReport& r) {
  const int k = P.k(), l = P.l();
  const VectorXd x = loop_steady_state(sys, B * VectorXd::Ones(k));
  VectorXd xm1(k);
  for (int j = 0; j < k; ++j) {
    xm1(j) = x(kPer * j);
    r.steady_state.push_back({"x_m1_master" + one_based(j), x(kPer * j), "rad/N"});
    r.steady_state.push_back({"d_m_hat_master" + one_based(j), x(kPer * j + 4), "rad/s²/N"});
    double xs[2 * kScxMaxSlaves] = {};
    for (int i = 0; i < l; ++i) {
      xs[2 * i] = x(kPer * (k + i) + 2);
      xs[2 * i + 1] = x(kPer * (k + i) + 3);
    }
    r.steady_state.push_back({"F_r_master" + one_based(j), ml[Z(j)].reflected_force(xs), ""});
  }
  const VectorXd ref = P.alpha * xm1;
  for (int j = 0; j < l; ++j) {
    const int o = kPer * (k + j);
    r.steady_state.push_back({"x_s1_slave" + one_based(j), x(o), "rad/N"});
    r.steady_state.push_back({"x_ref_slave" + one_based(j), ref(j), "rad/N (Σ α x_m1)"});
    r.steady_state.push_back({"F_e_slave" + one_based(j), k_e(j) * x(o) + b_e(j) * x(o + 1), ""});
    r.steady_state.push_back({"d_s_hat_slave" + one_based(j), x(o + 4), "rad/s²/N"});
  }
}

// The loop of the laws `ml`, `sl` and the observers of `a` on the analysis plants with the
// nominal environments; B: the operator forces' columns.
design::DelaySystem build_observer_loop(const ScExtendedDobArchitecture& a, const std::vector<ScxMasterLaw>& ml,
                                        const std::vector<ScxSlaveLaw>& sl, const std::vector<model::JointModel>& m_actual,
                                        const std::vector<model::JointModel>& s_actual, const VectorXd& k_e,
                                        const VectorXd& b_e, const LinkDelays& delays, MatrixXd& B) {
  const int k = a.params().k(), l = a.params().l();
  DelayedLoop loop(kPer * (k + l));
  B = MatrixXd::Zero(kPer * (k + l), k);
  for (int j = 0; j < k; ++j) {
    const auto& law = ml[Z(j)];
    ScxInputs in;
    in.U = probe_affine(
        [&](const VectorXd& v) {
          double xs[2 * kScxMaxSlaves] = {};
          for (int i = 0; i < 2 * l; ++i) xs[i] = v(3 + i);
          return VectorXd::Constant(1, law.input(v.data(), xs, v(3 + 2 * l)));
        },
        4 + 2 * l);
    for (int i = 0; i < l; ++i) {
      const double tau = link_delay(delays, "slave" + one_based(i) + "_to_master" + one_based(j));
      const int os = kPer * (k + i);
      in.remote.push_back({tau, os + 2});  // the slave sends x̂_s1, x̂_s2
      in.remote.push_back({tau, os + 3});
    }
    in.F_first = 3 + 2 * l;
    in.F_cols = {j};
    const ExtendedStateObserver obs = a.master_observer(j);
    add_node({kPer * j, &m_actual[Z(j)], 0.0, 0.0, &obs}, in, loop, B);
  }
  for (int j = 0; j < l; ++j) {
    const auto& law = sl[Z(j)];
    ScxInputs in;
    in.U = probe_affine(
        [&](const VectorXd& v) {
          double xm[2 * kScxMaxMasters] = {}, F[kScxMaxMasters] = {};
          for (int i = 0; i < 2 * k; ++i) xm[i] = v(3 + i);
          for (int i = 0; i < k; ++i) F[i] = v(3 + 2 * k + i);
          return VectorXd::Constant(1, law.input(v.data(), xm, F));
        },
        3 + 3 * k);
    for (int i = 0; i < k; ++i) {
      const double tau = link_delay(delays, "master" + one_based(i) + "_to_slave" + one_based(j));
      in.remote.push_back({tau, kPer * i + 2});
      in.remote.push_back({tau, kPer * i + 3});
      in.F_cols.push_back(i);  // constant F_h(t − T): its delay does not matter at rest; in the loop it is an input
    }
    in.F_first = 3 + 2 * k;
    const ExtendedStateObserver obs = a.slave_observer(j);
    add_node({kPer * (k + j), &s_actual[Z(j)], k_e(j), b_e(j), &obs}, in, loop, B);
  }
  return loop.delay_system();
}

}  // namespace

DesignReport ScExtendedDobArchitecture::analyse(const LinkDelays& delays, bool with_delay_margin) const {
  const auto& P = params_;
  const int k = P.k(), l = P.l();
  DesignReport r;
  r.architecture = name();
  const auto& ch = design_.chosen_solution();
  report_node_parameters(m_joint_, s_joint_, P, k_f_, k_e_, b_e_, r);
  add_poly(r.parameters, "master_poly", P.master_poly);
  add_poly(r.parameters, "error_poly", P.error_poly);
  add_poly(r.parameters, "observer_poly", observer_poly_);
  r.gains = gains_of(ch.gains);
  for (int j = 0; j < k; ++j) add_L(r.gains, "L_m" + one_based(j) + "e", L_m(j));
  for (int j = 0; j < l; ++j) add_L(r.gains, "L_s" + one_based(j) + "e", L_s(j));
  report_solutions(P, design_, options_, r);
  if (given_.given()) r.warnings.push_back(given_gains_residual("scaled residual of the design conditions", ch.residual, 6));

  // The independent check: the closed loop of the RUNTIME law and observer objects,
  // z = [per master j: x_m (2), x̂_m (3); per slave j: x_s (2), x̂_s (3)], on the analysis plants
  // (design.*.actual, default the nominal models) with the nominal environments, probed.
  std::vector<ScxMasterLaw> ml;
  std::vector<ScxSlaveLaw> sl;
  for (int j = 0; j < k; ++j) ml.push_back(master_law(j));
  for (int j = 0; j < l; ++j) sl.push_back(slave_law(j));
  MatrixXd B;
  const design::DelaySystem sys = build_observer_loop(*this, ml, sl, m_actual_, s_actual_, k_e_, b_e_, delays, B);
  record_analysed_delays(delays, r);
  analyse_loop(sys, with_delay_margin, r);
  try {
    report_steady_state(P, k_e_, b_e_, ml, sys, B, r);
  } catch (const design::DesignError& e) {
    r.warnings.push_back(std::string("no steady state: ") + e.what());
  }
  r.warnings.push_back(actual_given_
                           ? "the stability report analyses the observer loop on design.*.actual (linearized actual plants) "
                             "with the nominal environments; nonlinear terms are left to the observers"
                           : "the stability report analyses the observer loop on the nominal models with the nominal "
                             "environments (give design.masters[j].actual / slaves[j].actual for the actual plants)");
  const double worst = largest_delay_deviation(delays, P.T_s, P.T_m);
  if (worst > 1e-12)
    r.warnings.push_back("the injected link delays differ from the design delays (T_from_*) by up to " + g6(worst) + " s");
  return r;
}

std::unique_ptr<NodeLaw> ScExtendedDobArchitecture::make_law(const std::string& role, const config::Section& node) const {
  const int k = params_.k(), l = params_.l();
  if (node_index(role, "operator", k) >= 0)
    return make_operator_law(node, 1);
  if (const int j = node_index(role, "master", k); j >= 0)
    return std::make_unique<ScxMasterNodeLaw>(master_law(j), master_observer(j), from_measurement_);
  if (const int j = node_index(role, "slave", l); j >= 0)
    return std::make_unique<ScxSlaveNodeLaw>(slave_law(j), slave_observer(j), from_measurement_);
  fail_unknown_node(node, "sc_extended_dob", role, k, l);
}

std::string ScExtendedDobArchitecture::canonical() const {
  const auto& P = params_;
  std::string c = "sc_extended_dob:k=" + std::to_string(P.k()) + ":l=" + std::to_string(P.l());
  auto add = [&](const auto& M) {
    for (Eigen::Index i = 0; i < M.size(); ++i) c += ":" + g17(M.data()[i]);
    c += "|";
  };
  for (const auto& m : m_joint_) c += ":" + g17(m.a1) + ":" + g17(m.a2) + ":" + g17(m.b);
  for (const auto& s : s_joint_) c += ":" + g17(s.a1) + ":" + g17(s.a2) + ":" + g17(s.b);
  add(P.alpha);
  add(k_e_);
  add(b_e_);
  add(k_f_);
  add(P.T_m);
  add(P.T_s);
  add(P.master_poly);
  add(P.error_poly);
  add(observer_poly_);
  c += options_.condition == design::ScxPoleCondition::Product ? "product" : "per_block";
  c += options_.delays == design::ScxDelayModel::Taylor ? ":taylor" : ":discarded";
  c += from_measurement_ ? ":from_measurement" : ":from_zero";
  const auto& g = gains();
  add(g.K_m);
  add(g.K_s);
  add(g.R_s);
  add(g.G_s);
  add(g.R_m);
  for (const auto& L : L_m_) add(L);
  for (const auto& L : L_s_) add(L);
  return c;
}

const model::JointModel* ScExtendedDobArchitecture::nominal_model(const std::string& role) const {
  if (const int j = node_index(role, "master", params_.k()); j >= 0) return &m_joint_[Z(j)];
  if (const int j = node_index(role, "slave", params_.l()); j >= 0) return &s_joint_[Z(j)];
  return nullptr;
}

// ---------------------------------------------------------------------------------------
// Node laws

std::vector<std::string> ScxMasterNodeLaw::record_columns() const {
  std::vector<std::string> c = {"x_m1", "x_m2", "x_m1_hat", "x_m2_hat", "d_m_hat"};
  for (int i = 0; i < law_.l; ++i) c.push_back("x_s" + one_based(i) + "_1_hat_delayed");
  for (const char* n : {"F_m", "F_r", "u_m"}) c.emplace_back(n);
  return c;
}

void ScxMasterNodeLaw::step(LawStep& io) noexcept {
  const double y = io.device->position[0];
  update_observer(io.t_s, y);
  const auto& xh = obs_.estimates();
  double xs[2 * kScxMaxSlaves] = {};
  for (int i = 0; i < law_.l; ++i) {
    xs[2 * i] = io.in[Z(1 + i)].value(0);
    xs[2 * i + 1] = io.in[Z(1 + i)].value(1);
  }
  const double F = io.in[0].value(0);
  const double u = law_.input(xh.data(), xs, F);  // Eq (5.4)
  const double F_r = law_.reflected_force(xs);
  hold(io.t_s, u, y);
  io.command[0] = u;
  put_output(io, 0, {xh[0], xh[1]});
  put_output(io, 1, {F});
  put_output(io, 2, {F_r});
  double* r = io.record.data();
  int c = 0;
  r[c++] = y;
  r[c++] = io.device->velocity[0];
  r[c++] = xh[0];
  r[c++] = xh[1];
  r[c++] = xh[2];
  for (int i = 0; i < law_.l; ++i) r[c++] = xs[2 * i];
  r[c++] = F;
  r[c++] = F_r;
  r[c++] = u;
}

std::vector<std::string> ScxSlaveNodeLaw::record_columns() const {
  std::vector<std::string> c = {"x_s1", "x_s2", "x_s1_hat", "x_s2_hat", "d_s_hat", "x_s1_ref", "e_x_s1"};
  for (int i = 0; i < law_.k; ++i) {
    c.push_back("x_m" + one_based(i) + "_1_hat_delayed");
    c.push_back("F_m" + one_based(i) + "_delayed");
  }
  c.emplace_back("F_e");
  c.emplace_back("u_s");
  return c;
}

void ScxSlaveNodeLaw::step(LawStep& io) noexcept {
  const double y = io.device->position[0];
  update_observer(io.t_s, y);
  const auto& xh = obs_.estimates();
  double xm[2 * kScxMaxMasters] = {}, F[kScxMaxMasters] = {};
  for (int i = 0; i < law_.k; ++i) {
    xm[2 * i] = io.in[Z(2 * i)].value(0);
    xm[2 * i + 1] = io.in[Z(2 * i)].value(1);
    F[i] = io.in[Z(2 * i + 1)].value(0);
  }
  const double u = law_.input(xh.data(), xm, F);  // Eq (5.5)
  const double ref = law_.reference(xm);
  hold(io.t_s, u, y);
  io.command[0] = u;
  put_output(io, 0, {xh[0], xh[1]});
  double* r = io.record.data();
  int c = 0;
  r[c++] = y;
  r[c++] = io.device->velocity[0];
  r[c++] = xh[0];
  r[c++] = xh[1];
  r[c++] = xh[2];
  r[c++] = ref;
  r[c++] = y - ref;
  for (int i = 0; i < law_.k; ++i) {
    r[c++] = xm[2 * i];
    r[c++] = F[i];
  }
  r[c++] = io.device->force[0];
  r[c++] = u;
}

}  // namespace csc::control
