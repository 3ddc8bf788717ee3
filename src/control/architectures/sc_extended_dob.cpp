#include "control/architectures/sc_extended_dob.hpp"

#include "config/number_text.hpp"

#include <cmath>
#include <cstdio>
#include <map>
#include <optional>

#include "config/section.hpp"
#include "control/loop_analysis.hpp"
#include "design/lmi.hpp"
#include "control/operator_law.hpp"

namespace csc::control {

namespace {

using Eigen::MatrixXd;
using Eigen::VectorXd;
using config::g17;

std::string g6(double v) {
  char b[40];
  std::snprintf(b, sizeof b, "%.6g", v);
  return b;
}

std::string I(int i) { return std::to_string(i + 1); }
std::size_t Z(int i) { return static_cast<std::size_t>(i); }

model::JointModel read_joint(const config::Section& s, const char* /*what*/) {
  model::JointModel m;
  m.a1 = s.number("a1", {"1/s²", -1e6, 1e6, false, "x2' = a1 x1 + a2 x2 + b u (Eq 5.1)"});
  m.a2 = s.number("a2", {"1/s", -1e6, 1e6, false, "x2' = a1 x1 + a2 x2 + b u (Eq 5.1)"});
  m.b = s.number("b", {"(rad/s²)/input", -1e6, 1e6, false, "input gain, non-zero (Eq 5.1)"});
  if (m.b == 0.0) s.fail("b", "the input gain must not be 0");
  return m;
}

std::vector<double> read_n(const config::Section& s, const std::string& key, std::size_t n, const config::NumberSpec& spec,
                           std::optional<double> fallback) {
  if (fallback && !s.has(key)) return std::vector<double>(n, s.number_or(key, *fallback, spec));
  std::vector<double> v = s.numbers(key, spec, 1, n, true);
  if (v.size() == 1 && n > 1) v.assign(n, v[0]);
  if (v.size() != n)
    s.fail(key, "expected " + std::to_string(n) + " numbers (or one for all), got " + std::to_string(v.size()));
  return v;
}

int node_index(const std::string& name, const std::string& prefix, int count) {
  if (name.rfind(prefix, 0) != 0) return -1;
  const std::string rest = name.substr(prefix.size());
  if (rest.empty() || rest.size() > 2) return -1;
  for (char c : rest)
    if (c < '0' || c > '9') return -1;
  const int i = std::stoi(rest) - 1;
  return i >= 0 && i < count && rest[0] != '0' ? i : -1;
}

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
    for (int c = 0; c < 2; ++c) G.K_m(j, c) = g.number("K_m" + I(j) + xc(c), sp);
  for (int j = 0; j < l; ++j)
    for (int c = 0; c < 2; ++c) G.K_s(j, c) = g.number("K_s" + I(j) + xc(c), sp);
  for (int j = 0; j < l; ++j)
    for (int i = 0; i < k; ++i) {
      for (int c = 0; c < 2; ++c) G.R_s(j, 2 * i + c) = g.number("R_s" + I(j) + I(i) + xc(c), sp);
      G.G_s(j, i) = g.number("G_s" + I(j) + I(i), sp);
    }
  for (int j = 0; j < k; ++j)
    for (int i = 0; i < l; ++i)
      for (int c = 0; c < 2; ++c) G.R_m(j, 2 * i + c) = g.number_or("R_m" + I(j) + I(i) + xc(c), R_m_default(j, 2 * i + c), sp);
  return G;
}

std::vector<Quantity> gains_of(const design::ScExtendedDobGains& g) {
  std::vector<Quantity> q;
  const int k = static_cast<int>(g.K_m.rows()), l = static_cast<int>(g.K_s.rows());
  for (int j = 0; j < k; ++j)
    for (int c = 0; c < 2; ++c) q.push_back({"K_m" + I(j) + xc(c), g.K_m(j, c), ""});
  for (int j = 0; j < l; ++j)
    for (int c = 0; c < 2; ++c) q.push_back({"K_s" + I(j) + xc(c), g.K_s(j, c), ""});
  for (int j = 0; j < l; ++j)
    for (int i = 0; i < k; ++i)
      for (int c = 0; c < 2; ++c) q.push_back({"R_s" + I(j) + I(i) + xc(c), g.R_s(j, 2 * i + c), ""});
  for (int j = 0; j < l; ++j)
    for (int i = 0; i < k; ++i) q.push_back({"G_s" + I(j) + I(i), g.G_s(j, i), ""});
  for (int j = 0; j < k; ++j)
    for (int i = 0; i < l; ++i)
      for (int c = 0; c < 2; ++c) q.push_back({"R_m" + I(j) + I(i) + xc(c), g.R_m(j, 2 * i + c), ""});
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
  const auto ms = d.sections("masters", {"the k master systems (nodes master1..k), Eq (5.1)/(5.20)"});
  const auto ss = d.sections("slaves", {"the l slave systems (nodes slave1..l), Eq (5.1)/(5.20)"});
  const int k = static_cast<int>(ms.size()), l = static_cast<int>(ss.size());
  if (k < 1 || k > kScxMaxMasters)
    d.fail("masters", "expected 1 to " + std::to_string(kScxMaxMasters) + " masters (a slave node has 2k inputs, at most " +
                          std::to_string(kMaxPorts) + "), got " + std::to_string(k));
  if (l < 1 || l > kScxMaxSlaves)
    d.fail("slaves", "expected 1 to " + std::to_string(kScxMaxSlaves) + " slaves (a master node has 1 + l inputs, at most " +
                         std::to_string(kMaxPorts) + "), got " + std::to_string(l));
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
  for (int j = 0; j < k; ++j) {
    const auto& s = ms[Z(j)];
    m_joint_.push_back(read_joint(s, "nominal master"));
    P.masters.push_back(phase(m_joint_.back()));
    const auto kf = read_n(s, "k_f", Z(l), {"", -1e6, 1e6, false, "force-feedback gain per slave i: R_mji = k_fji [k_ei, b_ei]"},
                           std::nullopt);
    const auto T = read_n(s, "T_from_slaves_s", Z(l), {"s", 0, 10, false, "T_mji per slave i: delay slave i → this master"}, 0.0);
    for (int i = 0; i < l; ++i) {
      k_f_(j, i) = kf[Z(i)];
      P.T_m(j, i) = T[Z(i)];
    }
    if (auto a = s.optional_section("actual", {"linearized actual plant for the stability report (default: nominal)"})) {
      actual_given_ = true;
      m_actual_.push_back(read_joint(*a, "actual master"));
    } else {
      m_actual_.push_back(m_joint_.back());
    }
  }
  for (int j = 0; j < l; ++j) {
    const auto& s = ss[Z(j)];
    s_joint_.push_back(read_joint(s, "nominal slave"));
    P.slaves.push_back(phase(s_joint_.back()));
    k_e_(j) = s.number("k_e", {"N·m/rad", 0, 1e6, false, "nominal environment stiffness of this slave (R_m = k_f [k_e, b_e])"});
    b_e_(j) = s.number_or("b_e", 0.0, {"N·m·s/rad", 0, 1e6, false, "nominal environment damping (R_m = k_f [k_e, b_e])"});
    const auto a = read_n(s, "alpha", Z(k), {"", -1e3, 1e3, false, "α_ji per master i: authority factors (Eq 5.15)"}, std::nullopt);
    const auto T = read_n(s, "T_from_masters_s", Z(k), {"s", 0, 10, false, "T_sji per master i: delay master i → this slave"}, 0.0);
    for (int i = 0; i < k; ++i) {
      P.alpha(j, i) = a[Z(i)];
      P.T_s(j, i) = T[Z(i)];
    }
    if (auto ac = s.optional_section("actual", {"linearized actual plant for the stability report (default: nominal)"})) {
      actual_given_ = true;
      s_actual_.push_back(read_joint(*ac, "actual slave"));
    } else {
      s_actual_.push_back(s_joint_.back());
    }
  }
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
  bool solution_given = false;
  if (auto sol = d.optional_section("solution", {"which solution (default: the rule, stable first then smallest gain norm)"})) {
    solution_given = true;
    const bool has_i = sol->has("index"), has_g = sol->has("initial_guess");
    if (has_i && has_g) sol->fail_here("give either index or initial_guess, not both");
    if (has_i) options_.choose_index = static_cast<int>(sol->integer("index", {"", 0, 1e6, false, "index into the listed solutions"}));
    if (auto ig = sol->optional_section("initial_guess", {"gains (names as design.gains) refined to the nearest solution"}))
      options_.initial_guess = read_gains(*ig, k, l, P.R_m);
    if (!has_i && !has_g) sol->fail_here("expected index or initial_guess");
  }
  gains_given_ = false;
  solution_ignored_ = false;
  given_L_m_.assign(Z(k), VectorXd());
  given_L_s_.assign(Z(l), VectorXd());
  if (auto g = d.optional_section("gains", {"explicit gains (e.g. from a tuner): the conditions are then not solved"})) {
    gains_given_ = true;
    given_ = read_gains(*g, k, l, P.R_m);
    if (solution_given) solution_ignored_ = true;
    const config::NumberSpec sp{"", -1e12, 1e12, false, "observer gain (Eq 5.3)"};
    auto readL = [&](const std::string& base) {
      if (!g->has(base + "_1")) return VectorXd();
      VectorXd L(3);
      for (int r = 0; r < 3; ++r) L(r) = g->number(base + "_" + std::to_string(r + 1), sp);
      return L;
    };
    for (int j = 0; j < k; ++j) given_L_m_[Z(j)] = readL("L_m" + I(j) + "e");
    for (int j = 0; j < l; ++j) given_L_s_[Z(j)] = readL("L_s" + I(j) + "e");
  }
  try {
    (void)design::sc_extended_dob_residuals(P, gains_given_ ? given_ : design::ScExtendedDobGains{MatrixXd::Zero(k, 2), MatrixXd::Zero(l, 2), MatrixXd::Zero(l, 2 * k), MatrixXd::Zero(l, k), P.R_m},
                                            options_.condition, 0.0);
  } catch (const design::DesignError& e) {
    d.fail_here(e.what());
  }
}

void ScExtendedDobArchitecture::solve() {
  const auto& P = params_;
  const int k = P.k(), l = P.l();
  if (gains_given_) {
    design_ = {};
    design::ScExtendedDobSolution s;
    s.gains = given_;
    s.residual = design::sc_extended_dob_residuals(P, given_, options_.condition,
                                                   options_.delays == design::ScxDelayModel::Taylor ? 1.0 : 0.0)
                     .cwiseAbs()
                     .maxCoeff();
    const auto L = design::sc_extended_dob_loop(P, given_, 1.0);
    s.taylor_eigenvalues = L.At.eigenvalues();
    s.taylor_abscissa = s.taylor_eigenvalues.real().maxCoeff();
    s.hurwitz = s.taylor_abscissa < -1e-9;
    design_.solutions.push_back(s);
    design_.rule = "given in the trial file (design.gains); the design conditions were not solved";
    design_.search = "none (design.gains)";
    if (solution_ignored_) design_.warnings.push_back("design.solution is ignored: design.gains are given");
    for (int j = 0; j < l; ++j) {
      const double sum = P.alpha.row(j).sum();
      if (std::abs(sum - 1.0) > 1e-9)
        design_.warnings.push_back("authority factors of slave " + I(j) + " sum to " + g6(sum) + ", not 1");
    }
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
  using K = seam::StreamKind;
  const int k = params_.k(), l = params_.l();
  std::vector<RoleTemplate> r;
  const std::string pre = "csc_scx_";
  for (int j = 0; j < k; ++j) {
    RoleTemplate t;
    t.role = "operator";
    t.name = "operator" + I(j);
    t.inputs = {{"reflected_force", pre + "master_reflected_force", K::Force, "master" + I(j), 1, true}};
    t.outputs = {{"operator_force", pre + "operator_force", K::Force, "", 1, true}};
    r.push_back(t);
  }
  for (int j = 0; j < k; ++j) {
    RoleTemplate t;
    t.role = "master";
    t.name = "master" + I(j);
    t.inputs.push_back({"operator_force", pre + "operator_force", K::Force, "operator" + I(j), 1, true});
    for (int i = 0; i < l; ++i)
      t.inputs.push_back({"slave" + I(i) + "_state", pre + "slave_state", K::Composite, "slave" + I(i), 2, true});
    t.outputs = {{"master_state", pre + "master_state", K::Composite, "", 2, true},
                 {"master_force", pre + "master_force", K::Force, "", 1, true},
                 {"reflected_force", pre + "master_reflected_force", K::Force, "", 1, true}};
    r.push_back(t);
  }
  for (int j = 0; j < l; ++j) {
    RoleTemplate t;
    t.role = "slave";
    t.name = "slave" + I(j);
    for (int i = 0; i < k; ++i) {
      t.inputs.push_back({"master" + I(i) + "_state", pre + "master_state", K::Composite, "master" + I(i), 2, true});
      t.inputs.push_back({"master" + I(i) + "_force", pre + "master_force", K::Force, "master" + I(i), 1, true});
    }
    t.outputs = {{"slave_state", pre + "slave_state", K::Composite, "", 2, true}};
    r.push_back(t);
  }
  return r;
}

LinkDelays ScExtendedDobArchitecture::default_links() const {
  LinkDelays d;
  const auto& P = params_;
  for (int j = 0; j < P.k(); ++j) {
    d["operator" + I(j) + "_to_master" + I(j)] = 0.0;
    d["master" + I(j) + "_to_operator" + I(j)] = 0.0;
  }
  for (int j = 0; j < P.l(); ++j)
    for (int i = 0; i < P.k(); ++i) {
      d["master" + I(i) + "_to_slave" + I(j)] = P.T_s(j, i);
      d["slave" + I(j) + "_to_master" + I(i)] = P.T_m(i, j);
    }
  return d;
}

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

DesignReport ScExtendedDobArchitecture::analyse(const LinkDelays& delays, bool with_delay_margin) const {
  const auto& P = params_;
  const int k = P.k(), l = P.l();
  DesignReport r;
  r.architecture = name();
  const auto& ch = design_.chosen_solution();
  for (int j = 0; j < k; ++j) {
    const std::string n = I(j);
    r.parameters.push_back({"a_m1_" + n, m_joint_[Z(j)].a1, "1/s²"});
    r.parameters.push_back({"a_m2_" + n, m_joint_[Z(j)].a2, "1/s"});
    r.parameters.push_back({"b_m_" + n, m_joint_[Z(j)].b, ""});
    for (int i = 0; i < l; ++i) {
      r.parameters.push_back({"k_f" + n + I(i), k_f_(j, i), ""});
      r.parameters.push_back({"T_m" + n + I(i), P.T_m(j, i), "s"});
    }
  }
  for (int j = 0; j < l; ++j) {
    const std::string n = I(j);
    r.parameters.push_back({"a_s1_" + n, s_joint_[Z(j)].a1, "1/s²"});
    r.parameters.push_back({"a_s2_" + n, s_joint_[Z(j)].a2, "1/s"});
    r.parameters.push_back({"b_s_" + n, s_joint_[Z(j)].b, ""});
    r.parameters.push_back({"k_e_" + n, k_e_(j), "N·m/rad"});
    r.parameters.push_back({"b_e_" + n, b_e_(j), "N·m·s/rad"});
    for (int i = 0; i < k; ++i) {
      r.parameters.push_back({"alpha" + n + I(i), P.alpha(j, i), ""});
      r.parameters.push_back({"T_s" + n + I(i), P.T_s(j, i), "s"});
    }
  }
  for (Eigen::Index i = 0; i < P.master_poly.size(); ++i) r.parameters.push_back({"master_poly_c" + std::to_string(i + 1), P.master_poly(i), ""});
  for (Eigen::Index i = 0; i < P.error_poly.size(); ++i) r.parameters.push_back({"error_poly_c" + std::to_string(i + 1), P.error_poly(i), ""});
  for (Eigen::Index i = 0; i < observer_poly_.size(); ++i) r.parameters.push_back({"observer_poly_c" + std::to_string(i + 1), observer_poly_(i), ""});

  r.gains = gains_of(ch.gains);
  for (int j = 0; j < k; ++j) add_L(r.gains, "L_m" + I(j) + "e", L_m(j));
  for (int j = 0; j < l; ++j) add_L(r.gains, "L_s" + I(j) + "e", L_s(j));
  for (const auto& s : design_.solutions) {
    auto q = gains_of(s.gains);
    q.push_back({"residual", s.residual, ""});
    q.push_back({"taylor_abscissa", s.taylor_abscissa, "1/s"});
    q.push_back({"hurwitz", s.hurwitz ? 1.0 : 0.0, ""});
    r.solutions.push_back(std::move(q));
  }
  r.choice_rule = design_.rule + " — solution " + std::to_string(design_.chosen) + " of " + std::to_string(design_.solutions.size());
  r.theorem = "Ch 5: laws Eq (5.4)/(5.5) with one ESO per node (Eq 5.3), n(k+l) + (n+1)kl = " +
              std::to_string(2 * (k + l) + 3 * k * l) + " conditions Eq (5.18) (" +
              (options_.condition == design::ScxPoleCondition::PerBlock ? "per block" : "product") + "), delays " +
              (options_.delays == design::ScxDelayModel::Taylor ? "by the per-link Taylor model Eq (5.11)-(5.17)" : "ignored in the design") +
              "; search: " + design_.search + (design_.complete ? " [complete]" : "") +
              "; observer gains from (Eq 5.22 style) s^3 + c1 s^2 + c2 s + c3 on each nominal model";
  // The thesis certifies Ch 5 by the eigenvalues of Ã; a Lyapunov matrix of the chosen
  // solution's Taylor-delayed Ã (Eq 5.17, at the design link delays) is the certificate
  // Appendix B gives for Ch 11, or the reason none exists.
  try {
    const auto L = design::sc_extended_dob_loop(params_, ch.gains, 1.0);
    r.theorem += ". " + design::lyapunov_certificate_text(design::lyapunov_lmi(L.At), "Lyapunov LMI on Ã of Eq 5.17");
  } catch (const design::DesignError& e) {
    r.theorem += std::string(". No Lyapunov certificate: ") + e.what();
  }
  r.warnings = design_.warnings;
  if (gains_given_) r.warnings.push_back("given gains: largest scaled residual of the design conditions " + g6(ch.residual));

  // The independent check: the closed loop of the RUNTIME law and observer objects,
  // z = [per master j: x_m (2), x̂_m (3); per slave j: x_s (2), x̂_s (3)], on the analysis plants
  // (design.*.actual, default the nominal models) with the nominal environments, probed.
  const int per = 5, dim = per * (k + l);
  auto delay_of = [&](const std::string& link) {
    auto it = delays.find(link);
    return it == delays.end() ? 0.0 : it->second;
  };
  design::DelaySystem sys;
  sys.A0 = MatrixXd::Zero(dim, dim);
  std::map<double, MatrixXd> by_delay;
  auto put = [&](double tau, int row, int col, double v) {
    if (tau <= 0.0) {
      sys.A0(row, col) += v;
      return;
    }
    auto it = by_delay.try_emplace(tau, MatrixXd::Zero(dim, dim)).first;
    it->second(row, col) += v;
  };
  MatrixXd B = MatrixXd::Zero(dim, k);
  // node blocks: plant rows o, o+1; observer rows o+2..o+4
  auto add_node = [&](int o, const model::JointModel& pl, double ke, double be, const ExtendedStateObserver& obs,
                      const MatrixXd& U, int n_in, const std::vector<std::pair<double, int>>& remote_cols, int F_first,
                      int F_count, const std::vector<int>& F_map) {
    // U: probe of u(x̂1, x̂2, d̂, remote values…, forces…) (1 × (3 + n_in + F_count))
    // plant: x1' = x2, x2' = a1 x1 + a2 x2 + b (u − k_e x1 − b_e x2)
    sys.A0(o, o + 1) += 1.0;
    sys.A0(o + 1, o) += pl.a1 - pl.b * ke;
    sys.A0(o + 1, o + 1) += pl.a2 - pl.b * be;
    // observer: x̂' = f(x̂, u, y): probe
    VectorXd off;
    const MatrixXd O = probe_affine(
        [&](const VectorXd& v) {
          double dx[ExtendedStateObserver::kMax] = {};
          obs.derivative(v.data(), v(3), v(4), dx);
          return VectorXd(Eigen::Map<const VectorXd>(dx, 3));
        },
        5, &off);
    for (int rr = 0; rr < 3; ++rr) {
      for (int c = 0; c < 3; ++c) sys.A0(o + 2 + rr, o + 2 + c) += O(rr, c);
      sys.A0(o + 2 + rr, o) += O(rr, 4);  // y = x1
    }
    // u enters the plant (b) and the observer (O column 3)
    auto add_u = [&](double tau, int col, double coef) {
      put(tau, o + 1, col, pl.b * coef);
      for (int rr = 0; rr < 3; ++rr) put(tau, o + 2 + rr, col, O(rr, 3) * coef);
    };
    for (int c = 0; c < 3; ++c) add_u(0.0, o + 2 + c, U(0, c));
    for (int q = 0; q < n_in; ++q) add_u(remote_cols[Z(q)].first, remote_cols[Z(q)].second, U(0, 3 + q));
    for (int f = 0; f < F_count; ++f) {
      const int col = F_map[Z(f)];
      B(o + 1, col) += pl.b * U(0, F_first + f);
      for (int rr = 0; rr < 3; ++rr) B(o + 2 + rr, col) += O(rr, 3) * U(0, F_first + f);
    }
  };
  std::vector<ScxMasterLaw> ml;
  std::vector<ScxSlaveLaw> sl;
  for (int j = 0; j < k; ++j) ml.push_back(master_law(j));
  for (int j = 0; j < l; ++j) sl.push_back(slave_law(j));
  for (int j = 0; j < k; ++j) {
    const auto& law = ml[Z(j)];
    const MatrixXd U = probe_affine(
        [&](const VectorXd& v) {
          double xs[2 * kScxMaxSlaves] = {};
          for (int i = 0; i < 2 * l; ++i) xs[i] = v(3 + i);
          return VectorXd::Constant(1, law.input(v.data(), xs, v(3 + 2 * l)));
        },
        4 + 2 * l);
    std::vector<std::pair<double, int>> cols;
    for (int i = 0; i < l; ++i) {
      const double tau = delay_of("slave" + I(i) + "_to_master" + I(j));
      const int os = per * (k + i);
      cols.push_back({tau, os + 2});  // the slave sends x̂_s1, x̂_s2
      cols.push_back({tau, os + 3});
    }
    add_node(per * j, m_actual_[Z(j)], 0.0, 0.0, master_observer(j), U, 2 * l, cols, 3 + 2 * l, 1, {j});
  }
  for (int j = 0; j < l; ++j) {
    const auto& law = sl[Z(j)];
    const MatrixXd U = probe_affine(
        [&](const VectorXd& v) {
          double xm[2 * kScxMaxMasters] = {}, F[kScxMaxMasters] = {};
          for (int i = 0; i < 2 * k; ++i) xm[i] = v(3 + i);
          for (int i = 0; i < k; ++i) F[i] = v(3 + 2 * k + i);
          return VectorXd::Constant(1, law.input(v.data(), xm, F));
        },
        3 + 3 * k);
    std::vector<std::pair<double, int>> cols;
    std::vector<int> fm;
    for (int i = 0; i < k; ++i) {
      const double tau = delay_of("master" + I(i) + "_to_slave" + I(j));
      cols.push_back({tau, per * i + 2});
      cols.push_back({tau, per * i + 3});
      fm.push_back(i);  // constant F_h(t − T): its delay does not matter at rest; in the loop it is an input
    }
    add_node(per * (k + j), s_actual_[Z(j)], k_e_(j), b_e_(j), slave_observer(j), U, 2 * k, cols, 3 + 2 * k, k, fm);
  }
  for (auto& [tau, M] : by_delay) sys.delayed.push_back({tau, M});
  for (const auto& [link, T] : delays) r.analysed_delays.push_back({"T_" + link, T, "s"});
  analyse_loop(sys, with_delay_margin, r);

  // Steady state for F_h = 1 at every master, from the loop of the laws: x_s1 → Σ α x_m1
  // (x_e = x_s − A x_m → 0, Eq 5.14/5.18), d̂ → the lumped disturbance.
  try {
    const VectorXd x = loop_steady_state(sys, B * VectorXd::Ones(k));
    VectorXd xm1(k);
    for (int j = 0; j < k; ++j) {
      xm1(j) = x(per * j);
      r.steady_state.push_back({"x_m1_master" + I(j), x(per * j), "rad/N"});
      r.steady_state.push_back({"d_m_hat_master" + I(j), x(per * j + 4), "rad/s²/N"});
      double xs[2 * kScxMaxSlaves] = {};
      for (int i = 0; i < l; ++i) {
        xs[2 * i] = x(per * (k + i) + 2);
        xs[2 * i + 1] = x(per * (k + i) + 3);
      }
      r.steady_state.push_back({"F_r_master" + I(j), ml[Z(j)].reflected_force(xs), ""});
    }
    const VectorXd ref = P.alpha * xm1;
    for (int j = 0; j < l; ++j) {
      const int o = per * (k + j);
      r.steady_state.push_back({"x_s1_slave" + I(j), x(o), "rad/N"});
      r.steady_state.push_back({"x_ref_slave" + I(j), ref(j), "rad/N (Σ α x_m1)"});
      r.steady_state.push_back({"F_e_slave" + I(j), k_e_(j) * x(o) + b_e_(j) * x(o + 1), ""});
      r.steady_state.push_back({"d_s_hat_slave" + I(j), x(o + 4), "rad/s²/N"});
    }
  } catch (const design::DesignError& e) {
    r.warnings.push_back(std::string("no steady state: ") + e.what());
  }
  r.warnings.push_back(actual_given_
                           ? "the stability report analyses the observer loop on design.*.actual (linearized actual plants) "
                             "with the nominal environments; nonlinear terms are left to the observers"
                           : "the stability report analyses the observer loop on the nominal models with the nominal "
                             "environments (give design.masters[j].actual / slaves[j].actual for the actual plants)");
  double worst = 0;
  for (int j = 0; j < l; ++j)
    for (int i = 0; i < k; ++i) {
      worst = std::max(worst, std::abs(delay_of("master" + I(i) + "_to_slave" + I(j)) - P.T_s(j, i)));
      worst = std::max(worst, std::abs(delay_of("slave" + I(j) + "_to_master" + I(i)) - P.T_m(i, j)));
    }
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
  node.fail_here("sc_extended_dob has no node '" + role + "' (nodes: operator1.." + I(k - 1) + ", master1.." + I(k - 1) +
                 ", slave1.." + I(l - 1) + ")");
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

namespace {
template <class Obs>
void advance_observer(Obs& obs, bool& started, bool from_measurement, double y, double t, double t_prev, double u_prev,
                      double y_prev) noexcept {
  if (!started) {
    obs.reset();
    if (from_measurement) {
      std::array<double, ExtendedStateObserver::kMax> x0{};
      x0[0] = y;
      obs.reset(x0.data());
    }
    started = true;
  } else {
    obs.advance(u_prev, y_prev, t - t_prev);  // ZOH of the last period's input and output
  }
}
}  // namespace

std::vector<std::string> ScxMasterNodeLaw::record_columns() const {
  std::vector<std::string> c = {"x_m1", "x_m2", "x_m1_hat", "x_m2_hat", "d_m_hat"};
  for (int i = 0; i < law_.l; ++i) c.push_back("x_s" + I(i) + "_1_hat_delayed");
  for (const char* n : {"F_m", "F_r", "u_m"}) c.emplace_back(n);
  return c;
}

void ScxMasterNodeLaw::step(LawStep& io) noexcept {
  const double y = io.device->position[0];
  advance_observer(obs_, started_, from_measurement_, y, io.t_s, t_prev_, u_prev_, y_prev_);
  const auto& xh = obs_.estimates();
  double xs[2 * kScxMaxSlaves] = {};
  for (int i = 0; i < law_.l; ++i) {
    xs[2 * i] = io.in[Z(1 + i)].value(0);
    xs[2 * i + 1] = io.in[Z(1 + i)].value(1);
  }
  const double F = io.in[0].value(0);
  const double u = law_.input(xh.data(), xs, F);  // Eq (5.4)
  const double F_r = law_.reflected_force(xs);
  u_prev_ = u;
  y_prev_ = y;
  t_prev_ = io.t_s;
  io.command[0] = u;
  io.out[0].n = 2;
  io.out[0].n_extra = 0;
  io.out[0].v[0] = xh[0];
  io.out[0].v[1] = xh[1];
  io.out[1].n = 1;
  io.out[1].n_extra = 0;
  io.out[1].v[0] = F;
  io.out[2].n = 1;
  io.out[2].n_extra = 0;
  io.out[2].v[0] = F_r;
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
    c.push_back("x_m" + I(i) + "_1_hat_delayed");
    c.push_back("F_m" + I(i) + "_delayed");
  }
  c.emplace_back("F_e");
  c.emplace_back("u_s");
  return c;
}

void ScxSlaveNodeLaw::step(LawStep& io) noexcept {
  const double y = io.device->position[0];
  advance_observer(obs_, started_, from_measurement_, y, io.t_s, t_prev_, u_prev_, y_prev_);
  const auto& xh = obs_.estimates();
  double xm[2 * kScxMaxMasters] = {}, F[kScxMaxMasters] = {};
  for (int i = 0; i < law_.k; ++i) {
    xm[2 * i] = io.in[Z(2 * i)].value(0);
    xm[2 * i + 1] = io.in[Z(2 * i)].value(1);
    F[i] = io.in[Z(2 * i + 1)].value(0);
  }
  const double u = law_.input(xh.data(), xm, F);  // Eq (5.5)
  const double ref = law_.reference(xm);
  u_prev_ = u;
  y_prev_ = y;
  t_prev_ = io.t_s;
  io.command[0] = u;
  io.out[0].n = 2;
  io.out[0].n_extra = 0;
  io.out[0].v[0] = xh[0];
  io.out[0].v[1] = xh[1];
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
