#include "control/architectures/csc_multilateral.hpp"

#include "config/number_text.hpp"

#include <cmath>
#include <cstdio>
#include <map>
#include <optional>

#include "config/section.hpp"
#include "control/loop_analysis.hpp"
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

std::string I(int i) { return std::to_string(i + 1); }  // 1-based node and gain indices

model::JointModel read_joint(const config::Section& s) {
  model::JointModel m;
  m.a1 = s.number("a1", {"1/s²", -1e6, 1e6, false, "x2' = a1 x1 + a2 x2 + b u (Eq 11.2)"});
  m.a2 = s.number("a2", {"1/s", -1e6, 1e6, false, "x2' = a1 x1 + a2 x2 + b u (Eq 11.2)"});
  m.b = s.number("b", {"(rad/s²)/input", -1e6, 1e6, false, "input gain, non-zero (Eq 11.2)"});
  if (m.b == 0.0) s.fail("b", "the input gain must not be 0");
  return m;
}

/// n numbers, or one number meaning n equal ones.
std::vector<double> read_n(const config::Section& s, const std::string& key, std::size_t n, const config::NumberSpec& spec,
                           std::optional<double> fallback) {
  std::vector<double> v;
  // absent with a default: read through number_or, so the key is in the schema
  if (fallback && !s.has(key)) return std::vector<double>(n, s.number_or(key, *fallback, spec));
  v = s.numbers(key, spec, 1, n, true);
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

/// design.gains / solution.initial_guess: scalar keys named as the report names the gains.
design::CscMultilateralGains read_gains(const config::Section& g, int k, int l, const Eigen::MatrixXd& r_m_default) {
  design::CscMultilateralGains G;
  G.k_m.resize(k);
  G.k_s.resize(l);
  G.r_s.resize(l, k);
  G.G_s.resize(l, k);
  G.r_m.resize(k, l);
  for (int j = 0; j < k; ++j) G.k_m(j) = g.number("k_m" + I(j), {"1/s", -1e9, 1e9, false, "master composite feedback k_m^j"});
  for (int j = 0; j < l; ++j) G.k_s(j) = g.number("k_s" + I(j), {"1/s", -1e9, 1e9, false, "slave composite feedback k_s^j"});
  for (int j = 0; j < l; ++j)
    for (int i = 0; i < k; ++i) {
      G.r_s(j, i) = g.number("r_s" + I(j) + "_" + I(i), {"", -1e9, 1e9, false, "r_sj^i: master i's composite into slave j"});
      G.G_s(j, i) = g.number("G_s" + I(j) + "_" + I(i), {"", -1e9, 1e9, false, "G_sj^i: operator i's force into slave j"});
    }
  for (int j = 0; j < k; ++j)
    for (int i = 0; i < l; ++i)
      G.r_m(j, i) = g.number_or("r_m" + I(j) + "_" + I(i), r_m_default(j, i),
                                {"", -1e9, 1e9, false, "r_mj^i: slave i's composite into master j (default k_fj^i k_e^i)"});
  return G;
}

std::vector<Quantity> gains_of(const design::CscMultilateralGains& g) {
  std::vector<Quantity> q;
  const int k = static_cast<int>(g.k_m.size()), l = static_cast<int>(g.k_s.size());
  for (int j = 0; j < k; ++j) q.push_back({"k_m" + I(j), g.k_m(j), "1/s"});
  for (int j = 0; j < l; ++j) q.push_back({"k_s" + I(j), g.k_s(j), "1/s"});
  for (int j = 0; j < l; ++j)
    for (int i = 0; i < k; ++i) q.push_back({"r_s" + I(j) + "_" + I(i), g.r_s(j, i), ""});
  for (int j = 0; j < l; ++j)
    for (int i = 0; i < k; ++i) q.push_back({"G_s" + I(j) + "_" + I(i), g.G_s(j, i), ""});
  for (int j = 0; j < k; ++j)
    for (int i = 0; i < l; ++i) q.push_back({"r_m" + I(j) + "_" + I(i), g.r_m(j, i), ""});
  return q;
}

}  // namespace

std::unique_ptr<Architecture> make_csc_multilateral_architecture() {
  return std::make_unique<CscMultilateralArchitecture>();
}

// ---------------------------------------------------------------------------------------
// Design keys

void CscMultilateralArchitecture::read(const config::Section& d) {
  const auto ms = d.sections("masters", {"the k master joints (nodes master1..k), Eq (11.2)"});
  const auto ss = d.sections("slaves", {"the l slave joints (nodes slave1..l), Eq (11.2)"});
  const int k = static_cast<int>(ms.size()), l = static_cast<int>(ss.size());
  if (k < 1 || k > kMlMaxMasters)
    d.fail("masters", "expected 1 to " + std::to_string(kMlMaxMasters) + " masters (a slave node has 2k inputs, at most " +
                          std::to_string(kMaxPorts) + "), got " + std::to_string(k));
  if (l < 1 || l > kMlMaxSlaves)
    d.fail("slaves", "expected 1 to " + std::to_string(kMlMaxSlaves) + " slaves (a master node has 1 + l inputs, at most " +
                         std::to_string(kMaxPorts) + "), got " + std::to_string(l));
  auto& P = params_;
  P = {};
  P.lambda_m.resize(k);
  P.lambda_s.resize(l);
  P.k_f.resize(k, l);
  P.T_m.resize(k, l);
  P.alpha.resize(l, k);
  P.T_s.resize(l, k);
  P.k_e.resize(l);
  b_e_.resize(l);
  for (int j = 0; j < k; ++j) {
    const auto& s = ms[static_cast<std::size_t>(j)];
    P.masters.push_back(read_joint(s));
    P.lambda_m(j) = s.number_or("lambda", 1.0, {"1/s", 0, 1e4, true, "composite s_m = x_m2 + λ_m x_m1 (Eq 11.3)"});
    const auto kf = read_n(s, "k_f", static_cast<std::size_t>(l),
                           {"", -1e6, 1e6, false, "k_fj^i per slave i: force-feedback gain slave i → this master, r_mj^i = k_fj^i k_e^i"},
                           std::nullopt);
    const auto T = read_n(s, "T_from_slaves_s", static_cast<std::size_t>(l),
                          {"s", 0, 10, false, "T_mj^i per slave i: delay slave i → this master (design and default link delay)"},
                          0.0);
    for (int i = 0; i < l; ++i) {
      P.k_f(j, i) = kf[static_cast<std::size_t>(i)];
      P.T_m(j, i) = T[static_cast<std::size_t>(i)];
    }
  }
  for (int j = 0; j < l; ++j) {
    const auto& s = ss[static_cast<std::size_t>(j)];
    P.slaves.push_back(read_joint(s));
    P.lambda_s(j) = s.number_or("lambda", 1.0, {"1/s", 0, 1e4, true, "composite s_s = x_s2 + λ_s x_s1 (Eq 11.3)"});
    P.k_e(j) = s.number("k_e", {"N·m/rad", 0, 1e6, false, "environment stiffness of this slave (nominal, compensated)"});
    b_e_(j) = s.number_or("b_e", 0.0, {"N·m·s/rad", 0, 1e6, false, "nominal environment damping (compensated)"});
    const auto a = read_n(s, "alpha", static_cast<std::size_t>(k),
                          {"", -1e3, 1e3, false, "α_sj^i per master i: authority factors (Eq 11.1/11.15), Σ = 1"},
                          std::nullopt);
    const auto T = read_n(s, "T_from_masters_s", static_cast<std::size_t>(k),
                          {"s", 0, 10, false, "T_sj^i per master i: delay master i → this slave (design and default link delay)"},
                          0.0);
    for (int i = 0; i < k; ++i) {
      P.alpha(j, i) = a[static_cast<std::size_t>(i)];
      P.T_s(j, i) = T[static_cast<std::size_t>(i)];
    }
  }
  const auto p = d.numbers("p", {"1/s", 0, 1e5, true, "k composite-master poles s = −p (Eq 11.19)"}, 1, 64, true);
  const auto q = d.numbers("q", {"1/s", 0, 1e5, true, "l composite-error poles s = −q (Eq 11.19)"}, 1, 64, true);
  if (static_cast<int>(p.size()) != k) d.fail("p", "expected " + std::to_string(k) + " poles (one per master), got " + std::to_string(p.size()));
  if (static_cast<int>(q.size()) != l) d.fail("q", "expected " + std::to_string(l) + " poles (one per slave), got " + std::to_string(q.size()));
  P.p = Eigen::Map<const VectorXd>(p.data(), k);
  P.q = Eigen::Map<const VectorXd>(q.data(), l);

  options_ = {};
  const std::string cond = d.choice_or("condition", "per_block", {"per_block", "product"},
                                       {"per_block: eig(Ã11) = −p, eig(Ã22) = −q; product: Eq (11.19) as printed"});
  options_.condition = cond == "product" ? design::PoleCondition::Product : design::PoleCondition::PerBlock;
  const std::string dm = d.choice_or("delay_model", "discarded", {"discarded", "taylor"},
                                     {"discarded: design with T = 0 as the thesis does; taylor: Eq (11.8)-(11.17)"});
  options_.delays = dm == "taylor" ? design::DelayModel::Taylor : design::DelayModel::Discarded;
  const Eigen::MatrixXd r_m = P.k_f.array().rowwise() * P.k_e.transpose().array();
  bool solution_given = false;
  if (auto sol = d.optional_section("solution", {"which solution to use (default: the rule, stable first then smallest gain norm)"})) {
    solution_given = true;
    const bool has_i = sol->has("index"), has_g = sol->has("initial_guess");
    if (has_i && has_g) sol->fail_here("give either index or initial_guess, not both");
    if (has_i)
      options_.choose_index = static_cast<int>(sol->integer("index", {"", 0, 1e6, false, "index into the listed solutions"}));
    if (auto ig = sol->optional_section("initial_guess", {"gains (names as design.gains) refined to the nearest solution"}))
      options_.initial_guess = read_gains(*ig, k, l, r_m);
    if (!has_i && !has_g) sol->fail_here("expected index or initial_guess");
  }
  gains_given_ = false;
  solution_ignored_ = false;
  if (auto g = d.optional_section("gains", {"explicit gains (e.g. from a tuner): the conditions are then not solved"})) {
    gains_given_ = true;
    given_ = read_gains(*g, k, l, r_m);
    // A tuner writes design.gains into a file that chooses a solution: the gains win.
    if (solution_given) solution_ignored_ = true;
  }
}

void CscMultilateralArchitecture::solve() {
  if (gains_given_) {
    design_ = {};
    design::CscMultilateralSolution s;
    s.gains = given_;
    s.residual = design::csc_multilateral_residuals(params_, given_, options_.condition,
                                                    options_.delays == design::DelayModel::Taylor ? 1.0 : 0.0)
                     .cwiseAbs()
                     .maxCoeff();
    s.stability = design::csc_multilateral_stability(params_, given_, true, options_.lmi);
    s.gain_norm = 0;
    design_.solutions.push_back(s);
    design_.chosen = 0;
    design_.rule = "given in the trial file (design.gains); the design conditions were not solved";
    design_.search = "none (design.gains)";
    if (solution_ignored_) design_.warnings.push_back("design.solution is ignored: design.gains are given");
    for (int j = 0; j < params_.l(); ++j) {
      const double sum = params_.alpha.row(j).sum();
      if (std::abs(sum - 1.0) > 1e-9)
        design_.warnings.push_back("authority factors of slave " + I(j) + " sum to " + g6(sum) + ", not 1 (Eq 11.1)");
    }
    return;
  }
  options_.true_delay_roots = false;  // the report computes them from the runtime laws
  design_ = design::design_csc_multilateral(params_, options_);
}

// ---------------------------------------------------------------------------------------
// Nodes, ports, links

std::vector<RoleTemplate> CscMultilateralArchitecture::roles() const {
  using K = seam::StreamKind;
  const int k = params_.k(), l = params_.l();
  std::vector<RoleTemplate> r;
  const std::string pre = "csc_ml_";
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
      t.inputs.push_back({"slave" + I(i) + "_composite", pre + "slave_composite", K::Composite, "slave" + I(i), 1, true});
    t.outputs = {{"master_composite", pre + "master_composite", K::Composite, "", 1, true},
                 {"master_force", pre + "master_force", K::Force, "", 1, true},
                 {"reflected_force", pre + "master_reflected_force", K::Force, "", 1, true}};
    r.push_back(t);
  }
  for (int j = 0; j < l; ++j) {
    RoleTemplate t;
    t.role = "slave";
    t.name = "slave" + I(j);
    for (int i = 0; i < k; ++i) {
      t.inputs.push_back({"master" + I(i) + "_composite", pre + "master_composite", K::Composite, "master" + I(i), 1, true});
      t.inputs.push_back({"master" + I(i) + "_force", pre + "master_force", K::Force, "master" + I(i), 1, true});
    }
    t.outputs = {{"slave_composite", pre + "slave_composite", K::Composite, "", 1, true}};
    r.push_back(t);
  }
  return r;
}

LinkDelays CscMultilateralArchitecture::default_links() const {
  LinkDelays d;
  const auto& P = params_;
  for (int j = 0; j < P.k(); ++j) {
    d["operator" + I(j) + "_to_master" + I(j)] = 0.0;
    d["master" + I(j) + "_to_operator" + I(j)] = 0.0;
  }
  for (int j = 0; j < P.l(); ++j)
    for (int i = 0; i < P.k(); ++i) {
      d["master" + I(i) + "_to_slave" + I(j)] = P.T_s(j, i);  // T_sj^i
      d["slave" + I(j) + "_to_master" + I(i)] = P.T_m(i, j);  // T_mi^j
    }
  return d;
}

CscMlMasterLaw CscMultilateralArchitecture::master_law(int j) const {
  const auto& P = params_;
  const auto& g = gains();
  CscMlMasterLaw m;
  m.nominal = P.masters[static_cast<std::size_t>(j)];
  m.lambda = P.lambda_m(j);
  m.k_m = g.k_m(j);
  m.inv_b = 1.0 / m.nominal.b;
  m.l = P.l();
  for (int i = 0; i < P.l(); ++i) m.r_m[static_cast<std::size_t>(i)] = g.r_m(j, i);
  return m;
}

CscMlSlaveLaw CscMultilateralArchitecture::slave_law(int j) const {
  const auto& P = params_;
  const auto& g = gains();
  CscMlSlaveLaw s;
  s.nominal = P.slaves[static_cast<std::size_t>(j)];
  s.lambda = P.lambda_s(j);
  s.k_s = g.k_s(j);
  s.inv_b = 1.0 / s.nominal.b;
  s.k_e = P.k_e(j);
  s.b_e = b_e_(j);
  s.k = P.k();
  for (int i = 0; i < P.k(); ++i) {
    s.r_s[static_cast<std::size_t>(i)] = g.r_s(j, i);
    s.G_s[static_cast<std::size_t>(i)] = g.G_s(j, i);
    s.alpha[static_cast<std::size_t>(i)] = P.alpha(j, i);
  }
  return s;
}

// ---------------------------------------------------------------------------------------
// Report

DesignReport CscMultilateralArchitecture::analyse(const LinkDelays& delays, bool with_delay_margin) const {
  const auto& P = params_;
  const int k = P.k(), l = P.l();
  DesignReport r;
  r.architecture = name();
  const bool taylor = options_.delays == design::DelayModel::Taylor;
  const auto& ch = design_.chosen_solution();

  for (int j = 0; j < k; ++j) {
    const std::string n = I(j);
    r.parameters.push_back({"a_m1_" + n, P.masters[static_cast<std::size_t>(j)].a1, "1/s²"});
    r.parameters.push_back({"a_m2_" + n, P.masters[static_cast<std::size_t>(j)].a2, "1/s"});
    r.parameters.push_back({"b_m_" + n, P.masters[static_cast<std::size_t>(j)].b, ""});
    r.parameters.push_back({"lambda_m_" + n, P.lambda_m(j), "1/s"});
    r.parameters.push_back({"p_" + n, P.p(j), "1/s"});
    for (int i = 0; i < l; ++i) {
      r.parameters.push_back({"k_f" + n + "_" + I(i), P.k_f(j, i), ""});
      r.parameters.push_back({"T_m" + n + "_" + I(i), P.T_m(j, i), "s"});
    }
  }
  for (int j = 0; j < l; ++j) {
    const std::string n = I(j);
    r.parameters.push_back({"a_s1_" + n, P.slaves[static_cast<std::size_t>(j)].a1, "1/s²"});
    r.parameters.push_back({"a_s2_" + n, P.slaves[static_cast<std::size_t>(j)].a2, "1/s"});
    r.parameters.push_back({"b_s_" + n, P.slaves[static_cast<std::size_t>(j)].b, ""});
    r.parameters.push_back({"lambda_s_" + n, P.lambda_s(j), "1/s"});
    r.parameters.push_back({"k_e_" + n, P.k_e(j), "N·m/rad"});
    r.parameters.push_back({"b_e_" + n, b_e_(j), "N·m·s/rad"});
    r.parameters.push_back({"q_" + n, P.q(j), "1/s"});
    for (int i = 0; i < k; ++i) {
      r.parameters.push_back({"alpha_s" + n + "_" + I(i), P.alpha(j, i), ""});
      r.parameters.push_back({"T_s" + n + "_" + I(i), P.T_s(j, i), "s"});
    }
  }

  r.gains = gains_of(ch.gains);
  for (const auto& s : design_.solutions) {
    auto q = gains_of(s.gains);
    q.push_back({"residual", s.residual, ""});
    q.push_back({"taylor_abscissa", s.stability.spectral_abscissa, "1/s"});
    q.push_back({"hurwitz", s.stability.hurwitz ? 1.0 : 0.0, ""});
    if (s.stability.lmi) {
      q.push_back({"lmi_feasible", s.stability.lmi->feasible ? 1.0 : 0.0, ""});
      q.push_back({"lmi_margin", s.stability.lmi->margin, ""});
    }
    r.solutions.push_back(std::move(q));
  }
  r.choice_rule = design_.rule + " — solution " + std::to_string(design_.chosen) + " of " +
                  std::to_string(design_.solutions.size());

  // Theorem line: conditions, search, the chosen solution's verdict and its LMI certificate.
  std::string th = "Ch 11: laws Eq (11.4)/(11.5), k + l + 2kl = " + std::to_string(k + l + 2 * k * l) +
                   " conditions Eq (11.18)/(11.19) (" +
                   (options_.condition == design::PoleCondition::PerBlock ? "per block" : "product") + "), delays " +
                   (taylor ? "by the per-link Taylor model Eq (11.8)-(11.17)" : "discarded in the design") +
                   "; search: " + design_.search + (design_.complete ? " [complete]" : "") +
                   ". Chosen solution at the design delays: " + ch.stability.reason;
  if (ch.stability.lmi) th += ". " + design::lyapunov_certificate_text(*ch.stability.lmi, "Eq B.1");
  r.theorem = th;
  r.warnings = design_.warnings;
  if (gains_given_)
    r.warnings.push_back("given gains: largest scaled residual of the design conditions " + g6(ch.residual));

  // The independent check: the full-state closed loop of the RUNTIME law objects on the
  // nominal plants and environments, x = [x_m^1 (x1, x2), …, x_s^l (x1, x2)], with the
  // injected link delays, probed (probe_affine) rather than taken from Eq (11.12).
  const int n = 2 * (k + l);
  auto delay_of = [&](const std::string& link) {
    auto it = delays.find(link);
    return it == delays.end() ? 0.0 : it->second;
  };
  design::DelaySystem sys;
  sys.A0 = MatrixXd::Zero(n, n);
  std::map<double, MatrixXd> by_delay;
  auto put = [&](double tau, int row, int col, double v) {
    if (tau <= 0.0) {
      sys.A0(row, col) += v;
      return;
    }
    auto it = by_delay.try_emplace(tau, MatrixXd::Zero(n, n)).first;
    it->second(row, col) += v;
  };
  MatrixXd B = MatrixXd::Zero(n, k);
  VectorXd c = VectorXd::Zero(n);
  std::vector<CscMlMasterLaw> ml;
  std::vector<CscMlSlaveLaw> sl;
  for (int j = 0; j < k; ++j) ml.push_back(master_law(j));
  for (int j = 0; j < l; ++j) sl.push_back(slave_law(j));
  // Composites as the senders compute them: s = S·(x1, x2) + s0.
  auto comp_probe = [](auto& law, Eigen::Vector2d* S, double* s0) {
    VectorXd off;
    const MatrixXd J = probe_affine([&](const VectorXd& v) { return VectorXd::Constant(1, law.composite(v(0), v(1))); }, 2, &off);
    *S = J.row(0).transpose();
    *s0 = off(0);
  };
  std::vector<Eigen::Vector2d> Sm(static_cast<std::size_t>(k)), Ss(static_cast<std::size_t>(l));
  std::vector<double> sm0(static_cast<std::size_t>(k)), ss0(static_cast<std::size_t>(l));
  for (int j = 0; j < k; ++j) comp_probe(ml[static_cast<std::size_t>(j)], &Sm[static_cast<std::size_t>(j)], &sm0[static_cast<std::size_t>(j)]);
  for (int j = 0; j < l; ++j) comp_probe(sl[static_cast<std::size_t>(j)], &Ss[static_cast<std::size_t>(j)], &ss0[static_cast<std::size_t>(j)]);
  for (int j = 0; j < k; ++j) {
    const auto& law = ml[static_cast<std::size_t>(j)];
    const auto& pl = P.masters[static_cast<std::size_t>(j)];
    // u(x1, x2, s_s^1..l, F_m)
    VectorXd u0;
    const MatrixXd U = probe_affine(
        [&](const VectorXd& v) {
          double sd[kMlMaxSlaves] = {};
          for (int i = 0; i < l; ++i) sd[i] = v(2 + i);
          return VectorXd::Constant(1, law.input(v(0), v(1), sd, v(2 + l)));
        },
        3 + l, &u0);
    const int r1 = 2 * j, r2 = 2 * j + 1;
    sys.A0(r1, r2) += 1.0;
    sys.A0(r2, r1) += pl.a1 + pl.b * U(0, 0);
    sys.A0(r2, r2) += pl.a2 + pl.b * U(0, 1);
    double off = u0(0);
    for (int i = 0; i < l; ++i) {
      const double tau = delay_of("slave" + I(i) + "_to_master" + I(j));
      const int col = 2 * (k + i);
      put(tau, r2, col, pl.b * U(0, 2 + i) * Ss[static_cast<std::size_t>(i)](0));
      put(tau, r2, col + 1, pl.b * U(0, 2 + i) * Ss[static_cast<std::size_t>(i)](1));
      off += U(0, 2 + i) * ss0[static_cast<std::size_t>(i)];
    }
    B(r2, j) = pl.b * U(0, 2 + l);
    c(r2) = pl.b * off;
  }
  for (int j = 0; j < l; ++j) {
    const auto& law = sl[static_cast<std::size_t>(j)];
    const auto& pl = P.slaves[static_cast<std::size_t>(j)];
    VectorXd u0;
    const MatrixXd U = probe_affine(
        [&](const VectorXd& v) {
          double sd[kMlMaxMasters] = {}, fd[kMlMaxMasters] = {};
          for (int i = 0; i < k; ++i) {
            sd[i] = v(2 + i);
            fd[i] = v(2 + k + i);
          }
          return VectorXd::Constant(1, law.input(v(0), v(1), sd, fd));
        },
        2 + 2 * k, &u0);
    const int r1 = 2 * (k + j), r2 = r1 + 1;
    sys.A0(r1, r2) += 1.0;
    // nominal environment F_e = k_e x1 + b_e x2 enters as b (u − F_e)
    sys.A0(r2, r1) += pl.a1 + pl.b * (U(0, 0) - P.k_e(j));
    sys.A0(r2, r2) += pl.a2 + pl.b * (U(0, 1) - b_e_(j));
    double off = u0(0);
    for (int i = 0; i < k; ++i) {
      const double tau = delay_of("master" + I(i) + "_to_slave" + I(j));
      const int col = 2 * i;
      put(tau, r2, col, pl.b * U(0, 2 + i) * Sm[static_cast<std::size_t>(i)](0));
      put(tau, r2, col + 1, pl.b * U(0, 2 + i) * Sm[static_cast<std::size_t>(i)](1));
      off += U(0, 2 + i) * sm0[static_cast<std::size_t>(i)];
      B(r2, i) += pl.b * U(0, 2 + k + i);  // constant F_m^i(t − T): its delay does not matter at rest
    }
    c(r2) = pl.b * off;
  }
  for (auto& [tau, M] : by_delay) sys.delayed.push_back({tau, M});
  for (const auto& [link, T] : delays) r.analysed_delays.push_back({"T_" + link, T, "s"});
  analyse_loop(sys, with_delay_margin, r);

  // Steady state for F_m^j = 1 at every master, from the loop of the laws, with the
  // invariants of Sec 11.2 and the design code's composite-model prediction beside it.
  const VectorXd x = loop_steady_state(sys, B * VectorXd::Ones(k) + c);
  VectorXd s_m(k), s_s(l);
  for (int j = 0; j < k; ++j) s_m(j) = ml[static_cast<std::size_t>(j)].composite(x(2 * j), x(2 * j + 1));
  for (int j = 0; j < l; ++j) s_s(j) = sl[static_cast<std::size_t>(j)].composite(x(2 * (k + j)), x(2 * (k + j) + 1));
  design::CscMultilateralSteadyState dss;
  bool have_dss = true;
  try {
    dss = design::csc_multilateral_steady_state(P, ch.gains, VectorXd::Ones(k));
  } catch (const design::DesignError& e) {
    have_dss = false;
    r.warnings.push_back(std::string("design steady state: ") + e.what());
  }
  double sum_Fe = 0;
  for (int j = 0; j < k; ++j) {
    r.steady_state.push_back({"x_m1_master" + I(j), x(2 * j), "rad/N"});
    r.steady_state.push_back({"s_m_master" + I(j), s_m(j), "rad/s/N"});
    r.steady_state.push_back({"F_r_master" + I(j), ml[static_cast<std::size_t>(j)].reflected_force(s_s.data()), ""});
  }
  const VectorXd s_ref = P.alpha * s_m;
  const VectorXd x_ref = P.lambda_s.cwiseInverse().asDiagonal() * P.alpha * P.lambda_m.asDiagonal() *
                         Eigen::Map<const VectorXd, 0, Eigen::InnerStride<2>>(x.data(), k);
  for (int j = 0; j < l; ++j) {
    const double xs = x(2 * (k + j)), Fe = P.k_e(j) * xs + b_e_(j) * x(2 * (k + j) + 1);
    sum_Fe += Fe;
    r.steady_state.push_back({"x_s1_slave" + I(j), xs, "rad/N"});
    r.steady_state.push_back({"x_ref_slave" + I(j), x_ref(j), "rad/N (λ_s⁻¹ A λ_m x_m)"});
    r.steady_state.push_back({"s_s_slave" + I(j), s_s(j), "rad/s/N"});
    r.steady_state.push_back({"alpha_s_m_slave" + I(j), s_ref(j), "rad/s/N"});
    r.steady_state.push_back({"F_e_slave" + I(j), Fe, ""});
  }
  r.steady_state.push_back({"sum_F_e", sum_Fe, ""});
  if (have_dss) {
    const double dev = std::max((dss.x_m1 - Eigen::Map<const VectorXd, 0, Eigen::InnerStride<2>>(x.data(), k)).cwiseAbs().maxCoeff(),
                                (dss.x_s1 - Eigen::Map<const VectorXd, 0, Eigen::InnerStride<2>>(x.data() + 2 * k, l)).cwiseAbs().maxCoeff());
    r.steady_state.push_back({"deviation_from_design_steady_state", dev, "rad/N"});
    if (dev > 1e-9 * std::max(1.0, x.cwiseAbs().maxCoeff()))
      r.warnings.push_back("the loop of the laws rests elsewhere than the design's composite model predicts (by " + g6(dev) + ")");
  }
  // Injected delays against the design delays.
  double worst = 0;
  for (int j = 0; j < l; ++j)
    for (int i = 0; i < k; ++i) {
      worst = std::max(worst, std::abs(delay_of("master" + I(i) + "_to_slave" + I(j)) - P.T_s(j, i)));
      worst = std::max(worst, std::abs(delay_of("slave" + I(j) + "_to_master" + I(i)) - P.T_m(i, j)));
    }
  if (worst > 1e-12)
    r.warnings.push_back("the injected link delays differ from the design delays (T_from_*) by up to " + g6(worst) +
                         " s; the LMI certificate above is for the design delays, the delayed-loop verdict for the injected ones");
  return r;
}

std::unique_ptr<NodeLaw> CscMultilateralArchitecture::make_law(const std::string& role, const config::Section& node) const {
  const int k = params_.k(), l = params_.l();
  if (node_index(role, "operator", k) >= 0)
    return make_operator_law(node, 1);
  if (const int j = node_index(role, "master", k); j >= 0) return std::make_unique<CscMlMasterNodeLaw>(master_law(j));
  if (const int j = node_index(role, "slave", l); j >= 0) return std::make_unique<CscMlSlaveNodeLaw>(slave_law(j));
  node.fail_here("csc_multilateral has no node '" + role + "' (nodes: operator1.." + I(k - 1) + ", master1.." + I(k - 1) +
                 ", slave1.." + I(l - 1) + ")");
}

std::string CscMultilateralArchitecture::canonical() const {
  const auto& P = params_;
  std::string c = "csc_multilateral:k=" + std::to_string(P.k()) + ":l=" + std::to_string(P.l());
  auto add = [&](const auto& M) {
    for (Eigen::Index i = 0; i < M.size(); ++i) c += ":" + g17(M.data()[i]);
    c += "|";
  };
  for (const auto& m : P.masters) c += ":" + g17(m.a1) + ":" + g17(m.a2) + ":" + g17(m.b);
  for (const auto& s : P.slaves) c += ":" + g17(s.a1) + ":" + g17(s.a2) + ":" + g17(s.b);
  add(P.lambda_m);
  add(P.lambda_s);
  add(P.alpha);
  add(P.k_e);
  add(b_e_);
  add(P.k_f);
  add(P.T_m);
  add(P.T_s);
  add(P.p);
  add(P.q);
  c += options_.condition == design::PoleCondition::Product ? "product" : "per_block";
  c += options_.delays == design::DelayModel::Taylor ? ":taylor" : ":discarded";
  const auto& g = gains();
  add(g.k_m);
  add(g.k_s);
  add(g.r_s);
  add(g.G_s);
  add(g.r_m);
  return c;
}

const model::JointModel* CscMultilateralArchitecture::nominal_model(const std::string& role) const {
  if (const int j = node_index(role, "master", params_.k()); j >= 0) return &params_.masters[static_cast<std::size_t>(j)];
  if (const int j = node_index(role, "slave", params_.l()); j >= 0) return &params_.slaves[static_cast<std::size_t>(j)];
  return nullptr;
}

// ---------------------------------------------------------------------------------------
// Node laws

std::vector<std::string> CscMlMasterNodeLaw::record_columns() const {
  std::vector<std::string> c = {"x_m1", "x_m2", "s_m"};
  for (int i = 0; i < law_.l; ++i) c.push_back("s_s" + I(i) + "_delayed");
  for (const char* n : {"F_m", "F_r", "u_m"}) c.emplace_back(n);
  return c;
}

void CscMlMasterNodeLaw::step(LawStep& io) noexcept {
  const double x1 = io.device->position[0], x2 = io.device->velocity[0];
  const double F_m = io.in[0].value(0);
  double s_s_d[kMlMaxSlaves] = {};
  for (int i = 0; i < law_.l; ++i) s_s_d[i] = io.in[static_cast<std::size_t>(1 + i)].value(0);
  const double s_m = law_.composite(x1, x2);
  const double u = law_.input(x1, x2, s_s_d, F_m);  // Eq (11.4)
  const double F_r = law_.reflected_force(s_s_d);
  io.command[0] = u;
  for (std::size_t o = 0; o < 3; ++o) {
    io.out[o].n = 1;
    io.out[o].n_extra = 0;
  }
  io.out[0].v[0] = s_m;
  io.out[1].v[0] = F_m;
  io.out[2].v[0] = F_r;
  double* r = io.record.data();
  int c = 0;
  r[c++] = x1;
  r[c++] = x2;
  r[c++] = s_m;
  for (int i = 0; i < law_.l; ++i) r[c++] = s_s_d[i];
  r[c++] = F_m;
  r[c++] = F_r;
  r[c++] = u;
}

std::vector<std::string> CscMlSlaveNodeLaw::record_columns() const {
  std::vector<std::string> c = {"x_s1", "x_s2", "s_s", "s_s_ref", "x_s1_ref", "e_s", "e_x_s1"};
  for (int i = 0; i < law_.k; ++i) {
    c.push_back("s_m" + I(i) + "_delayed");
    c.push_back("F_m" + I(i) + "_delayed");
  }
  c.emplace_back("F_e");
  c.emplace_back("u_s");
  return c;
}

void CscMlSlaveNodeLaw::step(LawStep& io) noexcept {
  const double x1 = io.device->position[0], x2 = io.device->velocity[0];
  double s_m_d[kMlMaxMasters] = {}, F_m_d[kMlMaxMasters] = {};
  for (int i = 0; i < law_.k; ++i) {
    s_m_d[i] = io.in[static_cast<std::size_t>(2 * i)].value(0);
    F_m_d[i] = io.in[static_cast<std::size_t>(2 * i + 1)].value(0);
  }
  const double s_s = law_.composite(x1, x2);
  const double u = law_.input(x1, x2, s_m_d, F_m_d);  // Eq (11.5) with (6.26)
  const double s_ref = law_.reference(s_m_d);
  // x_ref' = −λ_s x_ref + s_ref, s_ref held over the period (exact).
  if (started_) {
    const double h = io.t_s - t_prev_;
    const double e = std::exp(-law_.lambda * h);
    x_ref_ = e * x_ref_ + (1.0 - e) / law_.lambda * s_ref_prev_;
  }
  started_ = true;
  t_prev_ = io.t_s;
  s_ref_prev_ = s_ref;
  io.command[0] = u;
  io.out[0].n = 1;
  io.out[0].n_extra = 0;
  io.out[0].v[0] = s_s;
  double* r = io.record.data();
  int c = 0;
  r[c++] = x1;
  r[c++] = x2;
  r[c++] = s_s;
  r[c++] = s_ref;
  r[c++] = x_ref_;
  r[c++] = s_s - s_ref;
  r[c++] = x1 - x_ref_;
  for (int i = 0; i < law_.k; ++i) {
    r[c++] = s_m_d[i];
    r[c++] = F_m_d[i];
  }
  r[c++] = io.device->force[0];  // measured contact force where the device has a sensor
  r[c++] = u;
}

}  // namespace csc::control
