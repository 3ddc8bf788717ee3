#include "control/architectures/csc_mmss.hpp"

#include "config/number_text.hpp"

#include <algorithm>
#include <cmath>
#include <cstdio>

#include "config/section.hpp"
#include "control/architecture_kit.hpp"
#include "control/loop_analysis.hpp"
#include "design/lmi.hpp"
#include "control/operator_law.hpp"

namespace csc::control {

namespace {

using config::g17;

// k numbers, or one number for all k (when `scalar_ok`).
Eigen::VectorXd read_k(const config::Section& d, const std::string& key, int k, const config::NumberSpec& spec,
                       bool scalar_ok, const double* fallback = nullptr) {
  if (fallback && !d.has(key)) return Eigen::VectorXd::Constant(k, *fallback);
  const std::vector<double> v = d.numbers(key, spec, 1, static_cast<std::size_t>(kMmssMaxMasters), scalar_ok);
  if (v.size() == 1 && scalar_ok) return Eigen::VectorXd::Constant(k, v[0]);
  if (static_cast<int>(v.size()) != k)
    d.fail(key, "expected " + std::to_string(k) + " values (one per master), got " + std::to_string(v.size()));
  return Eigen::Map<const Eigen::VectorXd>(v.data(), k);
}

}  // namespace

std::unique_ptr<Architecture> make_csc_mmss_architecture() { return std::make_unique<CscMmssArchitecture>(); }

MmssMasterLaw make_mmss_master_law(const design::CscMmssParams& P, const design::CscMmssGains& g, int j) {
  MmssMasterLaw m;
  m.nominal = P.masters.at(static_cast<std::size_t>(j));
  m.lambda = P.lambda_m(j);
  m.c = g.g_m(j) * g.r_m(j);
  m.inv_b = 1.0 / m.nominal.b;
  return m;
}

MmssSlaveLaw make_mmss_slave_law(const design::CscMmssParams& P, const design::CscMmssGains& g) {
  MmssSlaveLaw s;
  s.nominal = P.slave;
  s.lambda = P.lambda_s;
  s.k_s = g.k_s;
  s.k_e = P.k_e;
  s.b_e = P.b_e;
  s.inv_b = 1.0 / P.slave.b;
  s.k = P.k();
  for (int j = 0; j < s.k; ++j) {
    const auto u = static_cast<std::size_t>(j);
    s.r_s[u] = g.r_s(j);
    s.g_s[u] = g.g_s(j);
    s.alpha[u] = P.alpha(j);
  }
  return s;
}

MmssLoop build_mmss_loop(const std::vector<MmssMasterLaw>& masters, const MmssSlaveLaw& slave,
                         const design::CscMmssParams& P, const Eigen::VectorXd& T_m, const Eigen::VectorXd& T_s) {
  const int k = static_cast<int>(masters.size());
  if (k != slave.k || T_m.size() != k || T_s.size() != k) throw design::DesignError("mmss loop: sizes disagree");
  for (int j = 0; j < k; ++j)
    if (!(T_m(j) >= 0 && T_s(j) >= 0 && std::isfinite(T_m(j)) && std::isfinite(T_s(j))))
      throw design::DesignError("mmss loop: link delays must be finite and >= 0");
  const int n = 2 * k + 2, xs = 2 * k;
  MmssLoop L;
  L.system.A0 = Eigen::MatrixXd::Zero(n, n);
  L.B = Eigen::MatrixXd::Zero(n, k);
  // Probe the laws (affine in their arguments) with unit vectors.
  const double ss0 = slave.composite(0, 0);
  const double ss_x1 = slave.composite(1, 0) - ss0, ss_x2 = slave.composite(0, 1) - ss0;
  std::array<double, kMmssMaxMasters> zs{}, zf{};
  const double us0 = slave.input(0, 0, zs.data(), zf.data());
  const double us_x1 = slave.input(1, 0, zs.data(), zf.data()) - us0;
  const double us_x2 = slave.input(0, 1, zs.data(), zf.data()) - us0;
  const model::JointModel& sa = P.slave;
  L.system.A0(xs, xs + 1) = 1.0;
  // Nominal environment F_e = k_e x_s1 + b_e x_s2 enters as b_s (u_s − F_e).
  L.system.A0(xs + 1, xs) = sa.a1 + sa.b * (us_x1 - P.k_e);
  L.system.A0(xs + 1, xs + 1) = sa.a2 + sa.b * (us_x2 - P.b_e);
  for (int j = 0; j < k; ++j) {
    const MmssMasterLaw& m = masters[static_cast<std::size_t>(j)];
    const model::JointModel& ma = P.masters.at(static_cast<std::size_t>(j));
    const int r = 2 * j;
    const double um0 = m.input(0, 0, 0, 0);
    L.system.A0(r, r + 1) = 1.0;
    L.system.A0(r + 1, r) = ma.a1 + ma.b * (m.input(1, 0, 0, 0) - um0);
    L.system.A0(r + 1, r + 1) = ma.a2 + ma.b * (m.input(0, 1, 0, 0) - um0);
    L.B(r + 1, j) = ma.b * (m.input(0, 0, 0, 1) - um0);
    const double um_ss = m.input(0, 0, 1, 0) - um0;
    Eigen::MatrixXd Am = Eigen::MatrixXd::Zero(n, n);  // s_s(t − T_mj) into master j
    Am(r + 1, xs) = ma.b * um_ss * ss_x1;
    Am(r + 1, xs + 1) = ma.b * um_ss * ss_x2;
    L.system.delayed.push_back({T_m(j), Am});
    // s_m^j(t − T_sj) and F_m^j(t − T_sj) into the slave.
    const double sm0 = m.composite(0, 0);
    const double sm_x1 = m.composite(1, 0) - sm0, sm_x2 = m.composite(0, 1) - sm0;
    std::array<double, kMmssMaxMasters> e{};
    e[static_cast<std::size_t>(j)] = 1.0;
    const double us_sm = slave.input(0, 0, e.data(), zf.data()) - us0;
    const double us_F = slave.input(0, 0, zs.data(), e.data()) - us0;
    Eigen::MatrixXd As = Eigen::MatrixXd::Zero(n, n);
    As(xs + 1, r) = sa.b * us_sm * sm_x1;
    As(xs + 1, r + 1) = sa.b * us_sm * sm_x2;
    L.system.delayed.push_back({T_s(j), As});
    L.B(xs + 1, j) = sa.b * us_F;
  }
  return L;
}

void CscMmssArchitecture::read(const config::Section& d) {
  auto& P = params_;
  const std::vector<config::Section> ms = d.sections("masters", {"k nominal master joints {a1, a2, b} (Eq 10.1)"});
  if (ms.empty() || static_cast<int>(ms.size()) > kMmssMaxMasters)
    d.fail("masters", "expected 1 to " + std::to_string(kMmssMaxMasters) + " masters (the slave has " +
                          std::to_string(kMaxPorts) + " input ports, two per master), got " + std::to_string(ms.size()));
  P.masters.clear();
  for (const auto& m : ms) P.masters.push_back(read_joint(m, "Eq 10.1", "input gain, non-zero"));
  const int k = P.k();
  P.slave = read_joint(d.section("slave", {"nominal slave joint model (Eq 10.1)"}), "Eq 10.1", "input gain, non-zero");
  const config::Section env = d.section("environment", {"nominal environment F_e = k_e x + b_e ẋ"});
  P.k_e = env.number("k_e", {"N·m/rad", 0, 1e6, false, "environment stiffness; r_mj = k_e (Sec 10.1)"});
  P.b_e = env.number_or("b_e", 0.0, {"N·m·s/rad", 0, 1e6, false, "environment damping (compensated in the slave law)"});
  const double one = 1.0;
  P.g_m = read_k(d, "g_m", k, {"", -1e6, 1e6, false, "force-reflection gains g_mj^1 (Eq 10.3), one per master or one for all"},
                 true, &one);
  P.alpha = read_k(d, "alpha", k, {"", -1e3, 1e3, false, "authority weights α_1j (Eq 10.7), one per master"}, false);
  P.lambda_m = read_k(d, "lambda_m", k, {"1/s", 0, 1e4, true, "master composites s_m^j = ẋ + λ_mj x"}, true, &one);
  P.lambda_s = d.number_or("lambda_s", 1.0, {"1/s", 0, 1e4, true, "slave composite s_s = ẋ + λ_s x"});
  P.T_m = read_k(d, "T_m", k, {"s", 0, 10, false, "design delays slave → master j (T_mj^1, Eq 10.13)"}, true);
  P.T_s = read_k(d, "T_s", k, {"s", 0, 10, false, "design delays master j → slave (T_s1^j, Eq 10.13)"}, true);
  P.q = d.number("q", {"1/s", 0, 1e5, true, "composite-error pole s = −q (Ch 10 does not state it)"});
  given_.read(d, [&](const config::Section& gs) {
    const config::Section* g = &gs;
    const config::NumberSpec any{"", -1e9, 1e9, false, "gain"};
    design::CscMmssGains G;
    G.k_s = g->number("k_s", any);
    // Either a list (r_s: [..]) or the report's names one by one (r_s1, r_s2, …: csc-tune).
    auto vec = [&](const std::string& key) {
      bool any_single = false;
      for (int j = 0; j < k; ++j) any_single = any_single || g->has(key + one_based(j));
      if (g->has(key) && any_single) g->fail(key, "give " + key + " as a list or as " + key + "1.." + key + std::to_string(k) + ", not both");
      if (!any_single) return read_k(*g, key, k, any, false);
      Eigen::VectorXd v(k);
      for (int j = 0; j < k; ++j) v(j) = g->number(key + one_based(j), any);
      return v;
    };
    G.r_s = vec("r_s");
    G.g_s = vec("g_s");
    G.r_m = Eigen::VectorXd::Constant(k, P.k_e);
    G.g_m = P.g_m;
    return G;
  });
  try {
    design::check_csc_mmss_params(P);
  } catch (const design::DesignError& e) {
    d.fail_here(e.what());
  }
}

void CscMmssArchitecture::solve() {
  if (given_.given()) {
    try {
      design_ = design::design_csc_mmss(params_);  // for the report only
    } catch (const design::DesignError& e) {
      design_ = {};
      design_.warnings.push_back(std::string("the design conditions have no solution here: ") + e.what());
    }
    gains_ = given_.value();
    return;
  }
  design_ = design::design_csc_mmss(params_);
  gains_ = design_.gains();
}

std::vector<RoleTemplate> CscMmssArchitecture::roles() const {
  using K = seam::StreamKind;
  const int k = params_.k();
  std::vector<RoleTemplate> r;
  for (int j = 0; j < k; ++j) {
    const std::string op = "operator" + one_based(j), ma = "master" + one_based(j);
    RoleTemplate t;
    t.role = "operator";
    t.name = op;
    t.inputs = {{"reflected_force", "csc_mmss_master_reflected_force", K::Force, ma, 1, true}};
    t.outputs = {{"operator_force", "csc_mmss_operator_force", K::Force, "", 1, true}};
    r.push_back(t);
  }
  for (int j = 0; j < k; ++j) {
    const std::string op = "operator" + one_based(j), ma = "master" + one_based(j);
    RoleTemplate t;
    t.role = "master";
    t.name = ma;
    t.inputs = {{"operator_force", "csc_mmss_operator_force", K::Force, op, 1, true},
                {"slave_composite", "csc_mmss_slave_composite", K::Composite, "slave", 1, true}};
    t.outputs = {{"master_composite", "csc_mmss_master_composite", K::Composite, "", 1, true},
                 {"master_force", "csc_mmss_master_force", K::Force, "", 1, true},
                 {"reflected_force", "csc_mmss_master_reflected_force", K::Force, "", 1, true}};
    r.push_back(t);
  }
  RoleTemplate s;
  s.role = "slave";
  s.name = "slave";
  for (int j = 0; j < k; ++j) {
    const std::string ma = "master" + one_based(j);
    s.inputs.push_back({ma + "_composite", "csc_mmss_master_composite", K::Composite, ma, 1, true});
    s.inputs.push_back({ma + "_force", "csc_mmss_master_force", K::Force, ma, 1, true});
  }
  s.outputs = {{"slave_composite", "csc_mmss_slave_composite", K::Composite, "", 1, true}};
  r.push_back(s);
  return r;
}

LinkDelays CscMmssArchitecture::default_links() const {
  LinkDelays l;
  for (int j = 0; j < params_.k(); ++j) {
    const std::string op = "operator" + one_based(j), ma = "master" + one_based(j);
    l[op + "_to_" + ma] = 0.0;
    l[ma + "_to_" + op] = 0.0;
    l[ma + "_to_slave"] = params_.T_s(j);
    l["slave_to_" + ma] = params_.T_m(j);
  }
  return l;
}

namespace {

void report_parameters(const design::CscMmssParams& P, DesignReport& r) {
  const int k = P.k();
  for (int j = 0; j < k; ++j) {
    const auto& m = P.masters[static_cast<std::size_t>(j)];
    r.parameters.push_back({"a_m1_" + one_based(j), m.a1, "1/s²"});
    r.parameters.push_back({"a_m2_" + one_based(j), m.a2, "1/s"});
    r.parameters.push_back({"b_m_" + one_based(j), m.b, ""});
  }
  r.parameters.insert(r.parameters.end(), {{"a_s1", P.slave.a1, "1/s²"}, {"a_s2", P.slave.a2, "1/s"}, {"b_s", P.slave.b, ""},
                                           {"k_e", P.k_e, "N·m/rad"}, {"b_e", P.b_e, "N·m·s/rad"}});
  for (int j = 0; j < k; ++j) {
    r.parameters.push_back({"alpha_1" + one_based(j), P.alpha(j), ""});
    r.parameters.push_back({"g_m" + one_based(j), P.g_m(j), ""});
    r.parameters.push_back({"lambda_m" + one_based(j), P.lambda_m(j), "1/s"});
    r.parameters.push_back({"T_m" + one_based(j), P.T_m(j), "s"});
    r.parameters.push_back({"T_s" + one_based(j), P.T_s(j), "s"});
  }
  r.parameters.push_back({"lambda_s", P.lambda_s, "1/s"});
  r.parameters.push_back({"q", P.q, "1/s"});
}

// Verdict with the k − 1 marginal modes: they are exact (det Δ(s) = s^(k−1) h(s) for the
// composite loop, Eq 10.6), so classify the roots other than the k − 1 nearest s = 0.
// Returns how many roots sit at s = 0; `rest` is the abscissa of the others.
int classify_marginal(std::vector<std::complex<double>> roots, int k, std::string& verdict, double& rest) {
  std::sort(roots.begin(), roots.end(), [](auto a, auto b) { return std::abs(a) < std::abs(b); });
  int zeros = 0;
  rest = -INFINITY;
  for (const auto& s : roots) {
    if (zeros < k - 1 && std::abs(s) < 1e-6) ++zeros;
    else rest = std::max(rest, s.real());
  }
  if (k > 1 && zeros == k - 1 && rest < -kLoopVerdictTol)
    verdict = "marginal";
  else if (rest > kLoopVerdictTol || (zeros < k - 1 && k > 1))
    verdict = "unstable";
  else if (k == 1 && rest < -kLoopVerdictTol)
    verdict = "stable";
  return zeros;
}

void report_marginal_verdicts(int k, DesignReport& r) {
  double taylor_rest = 0, delayed_rest = 0;
  const int tz = classify_marginal(r.taylor_poles, k, r.taylor_verdict, taylor_rest);
  const int dz = classify_marginal(r.delayed_roots, k, r.delayed_verdict, delayed_rest);
  r.truly_unstable = (r.taylor_verdict == "stable" || r.taylor_verdict == "marginal") && r.delayed_verdict == "unstable";
  if (k > 1) {
    char b[320];
    std::snprintf(b, sizeof b,
                  "verdict 'marginal': %d Taylor and %d true delayed roots at s = 0 (expected k − 1 = %d, no k_m in "
                  "Eq 10.3); the other roots: Taylor abscissa %.6g, delayed %.6g 1/s",
                  tz, dz, k - 1, taylor_rest, delayed_rest);
    r.warnings.push_back(b);
  }
}

// Rest state for equal forces F_m^j/(g_mj r_mj) (F_m^1 = 1 N): the probed loop has a
// (k − 1)-dimensional family of rest states; take the least-norm one and check it solves.
void report_rest_state(const design::CscMmssParams& P, const design::CscMmssGains& g, const std::vector<MmssMasterLaw>& ms,
                       const MmssSlaveLaw& sl, const MmssLoop& loop, DesignReport& r) {
  const int k = P.k();
  Eigen::VectorXd F(k);
  for (int j = 0; j < k; ++j) F(j) = (g.g_m(j) * g.r_m(j)) / (g.g_m(0) * g.r_m(0));
  Eigen::MatrixXd A = loop.system.A0;
  for (const auto& d : loop.system.delayed) A += d.A;
  const Eigen::VectorXd x = A.completeOrthogonalDecomposition().solve(-loop.B * F);
  const double res = (A * x + loop.B * F).cwiseAbs().maxCoeff();
  const int xs = 2 * k;
  r.steady_state.push_back({"x_s1_per_N (equal forces)", x(xs), "rad/N"});
  r.steady_state.push_back({"F_e_per_N", P.k_e * x(xs) + P.b_e * x(xs + 1), ""});
  double wsum = 0;
  for (int j = 0; j < k; ++j) {
    r.steady_state.push_back({"F_m" + one_based(j) + "_per_N", F(j), ""});
    r.steady_state.push_back({"F_r" + one_based(j) + "_per_N", ms[static_cast<std::size_t>(j)].reflected_force(sl.composite(x(xs), x(xs + 1))), ""});
    wsum += P.alpha(j) * ms[static_cast<std::size_t>(j)].composite(x(2 * j), x(2 * j + 1));
  }
  r.steady_state.push_back({"sum_alpha_s_m_minus_s_s", wsum - sl.composite(x(xs), x(xs + 1)), ""});
  r.steady_state.push_back({"rest_residual", res, ""});
  if (res > 1e-9) r.warnings.push_back("no rest state under equal forces (residual " + g17(res) + ")");
}

}  // namespace

DesignReport CscMmssArchitecture::analyse(const LinkDelays& delays, bool with_delay_margin) const {
  const auto& P = params_;
  const auto& g = gains_;
  const int k = P.k();
  DesignReport r;
  r.architecture = name();
  r.theorem = "Ch 10, Eq (10.3)-(10.12) derived numerically (printed Eq 10.10-10.12 have index misprints)";
  // Lyapunov certificate of the Taylor-delayed composite Ã (Eq 10.6) at the design delays, as
  // Appendix B gives for Ch 11: with k > 1 its k − 1 marginal modes admit none, and the reason
  // says so (the margin t* is ~0, not negative).
  try {
    r.theorem += ". " + design::lyapunov_certificate_text(design::lyapunov_lmi(design::csc_mmss_loop(P, g, 1.0).A),
                                                          "Lyapunov LMI on Ã of Eq 10.6");
  } catch (const design::DesignError& e) {
    r.theorem += std::string(". No Lyapunov certificate: ") + e.what();
  }
  report_parameters(P, r);
  auto gains_of = [&](const design::CscMmssGains& x) {
    std::vector<Quantity> v{{"k_s", x.k_s, "1/s"}};
    for (int j = 0; j < k; ++j) v.push_back({"r_s" + one_based(j), x.r_s(j), ""});
    for (int j = 0; j < k; ++j) v.push_back({"g_s" + one_based(j), x.g_s(j), ""});
    for (int j = 0; j < k; ++j) v.push_back({"r_m" + one_based(j), x.r_m(j), ""});
    return v;
  };
  r.gains = gains_of(g);
  for (const auto& s : design_.solutions) r.solutions.push_back(gains_of(s.gains));
  r.choice_rule = given_.given() ? kGivenGainsRule : design_.rule + "; search: " + design_.search;
  r.warnings = design_.warnings;
  if (given_.given())
    r.warnings.push_back(given_gains_residual("residual of the 2k+1 design conditions",
                                              design::csc_mmss_residuals(P, g).cwiseAbs().maxCoeff()));

  Eigen::VectorXd T_m(k), T_s(k);
  bool differ = false;
  for (int j = 0; j < k; ++j) {
    T_m(j) = delays.at("slave_to_master" + one_based(j));
    T_s(j) = delays.at("master" + one_based(j) + "_to_slave");
    r.analysed_delays.push_back({"T_slave_to_master" + one_based(j), T_m(j), "s"});
    r.analysed_delays.push_back({"T_master" + one_based(j) + "_to_slave", T_s(j), "s"});
    differ = differ || std::abs(T_m(j) - P.T_m(j)) > 1e-12 || std::abs(T_s(j) - P.T_s(j)) > 1e-12;
  }
  if (differ) r.warnings.push_back("the injected delays differ from the design delays");
  std::vector<MmssMasterLaw> ms;
  for (int j = 0; j < k; ++j) ms.push_back(make_mmss_master_law(P, g, j));
  const MmssSlaveLaw sl = make_mmss_slave_law(P, g);
  // The loop built by probing the runtime law objects with the nominal plants.
  const MmssLoop loop = build_mmss_loop(ms, sl, P, T_m, T_s);
  // The delay margin scans for roots reaching the imaginary axis: with k > 1 the k − 1
  // marginal roots are on it at every delay factor, so it is not computed then.
  analyse_loop(loop.system, with_delay_margin && k == 1, r, 8 + k);
  if (with_delay_margin && k > 1)
    r.warnings.push_back("delay margin not computed: k − 1 roots sit at s = 0 for every delay (marginal modes)");
  report_marginal_verdicts(k, r);
  report_rest_state(P, g, ms, sl, loop, r);
  return r;
}

std::unique_ptr<NodeLaw> CscMmssArchitecture::make_law(const std::string& node, const config::Section& section) const {
  if (node_index(node, "operator", params_.k()) >= 0) return make_operator_law(section, 1);
  if (const int j = node_index(node, "master", params_.k()); j >= 0)
    return std::make_unique<MmssMasterNodeLaw>(make_mmss_master_law(params_, gains_, j));
  if (node == "slave") return std::make_unique<MmssSlaveNodeLaw>(make_mmss_slave_law(params_, gains_));
  section.fail_here("csc_mmss has no node '" + node + "' (operator1..k, master1..k, slave)");
}

std::string CscMmssArchitecture::canonical() const {
  const auto& P = params_;
  std::string c = "csc_mmss:k=" + std::to_string(P.k());
  auto add = [&](double v) { c += ":" + g17(v); };
  for (const auto& m : P.masters) {
    add(m.a1);
    add(m.a2);
    add(m.b);
  }
  for (double v : {P.slave.a1, P.slave.a2, P.slave.b, P.k_e, P.b_e, P.lambda_s, P.q, gains_.k_s}) add(v);
  for (int j = 0; j < P.k(); ++j)
    for (double v : {P.alpha(j), P.g_m(j), P.lambda_m(j), P.T_m(j), P.T_s(j), gains_.r_s(j), gains_.g_s(j), gains_.r_m(j)}) add(v);
  return c;
}

const model::JointModel* CscMmssArchitecture::nominal_model(const std::string& node) const {
  if (const int j = node_index(node, "master", params_.k()); j >= 0) return &params_.masters[static_cast<std::size_t>(j)];
  if (node == "slave") return &params_.slave;
  return nullptr;
}

std::vector<std::string> MmssMasterNodeLaw::record_columns() const { return composite_master_columns(); }

void MmssMasterNodeLaw::step(LawStep& io) noexcept { composite_master_step(law_, io); }  // Eq (10.3)

std::vector<std::string> MmssSlaveNodeLaw::record_columns() const {
  std::vector<std::string> c{"x_s1", "x_s2", "s_s"};
  for (int j = 0; j < law_.k; ++j) c.push_back("s_m" + one_based(j) + "_delayed");
  for (int j = 0; j < law_.k; ++j) c.push_back("F_m" + one_based(j) + "_delayed");
  c.insert(c.end(), {"F_e", "e_s", "u_s"});
  return c;
}

void MmssSlaveNodeLaw::step(LawStep& io) noexcept {
  const double x1 = io.device->position[0], x2 = io.device->velocity[0];
  std::array<double, kMmssMaxMasters> sm{}, F{};
  const int k = law_.k;
  for (int j = 0; j < k; ++j) {
    sm[static_cast<std::size_t>(j)] = io.in[static_cast<std::size_t>(2 * j)].value(0);
    F[static_cast<std::size_t>(j)] = io.in[static_cast<std::size_t>(2 * j + 1)].value(0);
  }
  const double s_s = law_.composite(x1, x2);
  const double u = law_.input(x1, x2, sm.data(), F.data());  // Eq (10.3) with (6.26)
  io.command[0] = u;
  put_output(io, 0, {s_s});
  double* r = io.record.data();
  r[0] = x1;
  r[1] = x2;
  r[2] = s_s;
  for (int j = 0; j < k; ++j) {
    r[3 + j] = sm[static_cast<std::size_t>(j)];
    r[3 + k + j] = F[static_cast<std::size_t>(j)];
  }
  r[3 + 2 * k] = io.device->force[0];  // measured contact force (the sim's sensor)
  r[4 + 2 * k] = law_.composite_error(s_s, sm.data());
  r[5 + 2 * k] = u;
}

}  // namespace csc::control
