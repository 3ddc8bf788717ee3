#include "control/architectures/sc_standard.hpp"

#include "config/number_text.hpp"

#include <cmath>

#include "config/section.hpp"
#include "control/architecture_kit.hpp"
#include "control/loop_analysis.hpp"
#include "control/operator_law.hpp"

namespace csc::control {

namespace {

using config::g17;

std::string idx_name(const std::string& base, Eigen::Index i) { return base + std::to_string(i + 1); }

Eigen::VectorXd as_vector(const std::vector<double>& v) {
  return Eigen::Map<const Eigen::VectorXd>(v.data(), static_cast<Eigen::Index>(v.size()));
}

ScRow to_row(const Eigen::VectorXd& v) {
  ScRow r{};
  for (Eigen::Index i = 0; i < v.size() && i < kScMaxOrder; ++i) r[static_cast<std::size_t>(i)] = v(i);
  return r;
}

}  // namespace

std::unique_ptr<Architecture> make_sc_standard_architecture() { return std::make_unique<ScStandardArchitecture>(); }

ScMasterLaw make_sc_master_law(const design::ScGains& g) {
  ScMasterLaw m;
  m.n = static_cast<int>(g.K_m.size());
  m.K_m = to_row(g.K_m);
  m.R_m = to_row(g.R_m);
  return m;
}

ScSlaveLaw make_sc_slave_law(const design::ScGains& g) {
  ScSlaveLaw s;
  s.n = static_cast<int>(g.K_s.size());
  s.K_s = to_row(g.K_s);
  s.R_s = to_row(g.R_s);
  s.G2 = g.G2;
  return s;
}

// ---------------------------------------------------------------------------------------
// Keys

design::PhasePlant read_sc_plant(const config::Section& s) {
  design::PhasePlant p;
  if (s.has("a")) {
    p.a = as_vector(s.numbers("a", {"1/s^(n−i+1)", -1e6, 1e6, false,
                                    "last row of A: x_n' = a_1 x_1 + … + a_n x_n + b u (Eq 6.1 signs; Eq 3.2's −a_z(i−1))"},
                                1, kScMaxOrder));
  } else {
    p.a.resize(2);
    p.a(0) = s.number_or("a1", 0.0, {"1/s²", -1e6, 1e6, false, "x2' = a1 x1 + a2 x2 + b u (Eq 6.1); or give a: [..]"});
    p.a(1) = s.number("a2", {"1/s", -1e6, 1e6, false, "x2' = a1 x1 + a2 x2 + b u (Eq 6.1); or give a: [..]"});
  }
  p.b = s.number("b", {"(state unit/s^n)/input", -1e6, 1e6, false, "input gain b_z0, non-zero"});
  if (p.b == 0.0) s.fail("b", "the input gain must not be 0");
  return p;
}

Eigen::VectorXd read_sc_poly(const config::Section& s, const std::string& base, int degree, const char* doc) {
  const std::string kp = base + "_poly", kr = base + "_poles";
  // A key set to null (e.g. `--set design.error_poly=null`, to switch an override to the
  // other form) counts as absent; raw() marks it as understood, so it is not an unknown key.
  auto present = [&](const std::string& k) {
    const config::Value* v = s.raw(k);
    return v != nullptr && !v->is_null();
  };
  const bool hp = present(kp), hr = present(kr);
  if (hp == hr) s.fail(hp ? kr : kp, "give exactly one of '" + kp + "' (monic coefficients, descending) and '" + kr + "' (real roots)");
  const auto d = static_cast<std::size_t>(degree);
  Eigen::VectorXd c(degree);
  if (hp) {
    const std::vector<double> v = s.numbers(kp, {"", -1e12, 1e12, false, doc}, d + 1, d + 1);
    if (v[0] != 1.0) s.fail(kp, "expected a monic polynomial: the first (leading) coefficient must be 1");
    for (int i = 0; i < degree; ++i) c(i) = v[d - static_cast<std::size_t>(i)];  // ascending
  } else {
    const std::vector<double> r = s.numbers(kr, {"1/s", -1e6, 1e6, false, doc}, d, d);
    Eigen::VectorXd poly = Eigen::VectorXd::Zero(degree + 1);  // ascending, poly(degree) = 1
    poly(0) = 1.0;
    int deg = 0;
    for (double root : r) {  // multiply by (s − root)
      Eigen::VectorXd next = Eigen::VectorXd::Zero(degree + 1);
      for (int i = 0; i <= deg; ++i) {
        next(i + 1) += poly(i);
        next(i) -= root * poly(i);
      }
      poly = next;
      ++deg;
    }
    c = poly.head(degree);
  }
  return c;
}

design::ScStandardParams read_sc_standard_params(const config::Section& d) {
  design::ScStandardParams P;
  P.master = read_sc_plant(d.section("master", {"nominal master model, phase-variable form (Eq 3.1/3.2)"}));
  P.slave = read_sc_plant(d.section("slave", {"nominal slave model, phase-variable form (Eq 3.1/3.2)"}));
  const int n = P.master.order();
  if (P.slave.order() != n)
    d.fail("slave", "has order " + std::to_string(P.slave.order()) + ", the master " + std::to_string(n) + ": they must agree");
  const config::Section env = d.section("environment", {"nominal environment F_e = k_e x_s1 + b_e x_s2 (Sec 3.1)"});
  P.k_e = env.number("k_e", {"input/rad (N·m/rad)", 0, 1e6, false, "environment stiffness: K_s and R_m hold it"});
  P.b_e = env.number_or("b_e", 0.0, {"input·s/rad (N·m·s/rad)", 0, 1e6, false, "environment damping: K_s and R_m hold it"});
  if (n == 1 && P.b_e != 0.0) env.fail("b_e", "a first-order slave has no velocity state: b_e must be 0");
  P.k_f = d.number("k_f", {"", -1e6, 1e6, false, "force-feedback gain: R_m = k_f [k_e, b_e, 0, …]"});
  P.T = d.number("T_s", {"s", 0, 10, false, "design delay (0: Eq 2.4, > 0: Eq 2.5)"});
  P.p = read_sc_poly(d, "slave", n, "desired slave polynomial s^n + p_{n−1} s^{n−1} + … + p_0 (Eq 2.3/3.19)");
  P.q = read_sc_poly(d, "error", n, "desired slave−master error polynomial s^n + q_{n−1} s^{n−1} + … + q_0");
  return P;
}

design::ScGains read_sc_gains(const config::Section& g, const design::ScStandardParams& P) {
  const auto n = static_cast<std::size_t>(P.master.order());
  const config::NumberSpec any{"", -1e9, 1e9, false, "gain"};
  design::ScGains G;
  G.G2 = g.number("G2", any);
  G.K_m = as_vector(g.numbers("K_m", {"", -1e9, 1e9, false, "master feedback row (n entries)"}, n, n, n == 1));
  G.K_s = as_vector(g.numbers("K_s", {"", -1e9, 1e9, false, "slave feedback row incl. [k_e, b_e] (n entries)"}, n, n, n == 1));
  G.R_s = as_vector(g.numbers("R_s", {"", -1e9, 1e9, false, "master state into the slave (n entries)"}, n, n, n == 1));
  if (g.has("R_m"))
    G.R_m = as_vector(g.numbers("R_m", {"", -1e9, 1e9, false, "slave state into the master; default k_f [k_e, b_e, 0…]"}, n, n, n == 1));
  else
    G.R_m = design::sc_force_feedback_row(P);
  return G;
}

std::vector<Quantity> sc_gain_quantities(const design::ScGains& g) {
  std::vector<Quantity> q{{"G2", g.G2, ""}};
  for (Eigen::Index i = 0; i < g.K_m.size(); ++i) q.push_back({idx_name("K_m", i), g.K_m(i), ""});
  for (Eigen::Index i = 0; i < g.K_s.size(); ++i) q.push_back({idx_name("K_s", i), g.K_s(i), ""});
  for (Eigen::Index i = 0; i < g.R_s.size(); ++i) q.push_back({idx_name("R_s", i), g.R_s(i), ""});
  for (Eigen::Index i = 0; i < g.R_m.size(); ++i) q.push_back({idx_name("R_m", i), g.R_m(i), ""});
  return q;
}

std::vector<Quantity> sc_parameter_quantities(const design::ScStandardParams& P) {
  std::vector<Quantity> q;
  const int n = P.master.order();
  q.push_back({"n", static_cast<double>(n), ""});
  for (int i = 0; i < n; ++i) q.push_back({idx_name("a_m", i), P.master.a(i), ""});
  q.push_back({"b_m", P.master.b, ""});
  for (int i = 0; i < n; ++i) q.push_back({idx_name("a_s", i), P.slave.a(i), ""});
  q.push_back({"b_s", P.slave.b, ""});
  q.push_back({"k_e", P.k_e, "input/rad"});
  q.push_back({"b_e", P.b_e, "input·s/rad"});
  q.push_back({"k_f", P.k_f, ""});
  q.push_back({"T", P.T, "s"});
  for (int i = 0; i < n; ++i) q.push_back({"p" + std::to_string(i), P.p(i), ""});
  for (int i = 0; i < n; ++i) q.push_back({"q" + std::to_string(i), P.q(i), ""});
  return q;
}

std::string sc_canonical_numbers(const std::vector<double>& v) {
  std::string c;
  for (double x : v) c += ":" + g17(x);
  return c;
}

ScProbedLoop sc_probe_loop(const ScLoopRhs& f, int dim, double T_ms, double T_sm, double scale) {
  if (!(std::isfinite(T_ms) && std::isfinite(T_sm) && T_ms >= 0.0 && T_sm >= 0.0))
    throw design::DesignError("loop: link delays must be finite and >= 0");
  if (!(scale > 0.0)) throw design::DesignError("loop: the probe scale must be > 0");
  const Eigen::VectorXd Z = Eigen::VectorXd::Zero(dim);
  auto jac = [&](int which) {
    Eigen::MatrixXd J(dim, dim);
    const Eigen::VectorXd f0 = f(Z, Z, Z, 0.0);
    for (int i = 0; i < dim; ++i) {
      const Eigen::VectorXd e = scale * Eigen::VectorXd::Unit(dim, i);
      const Eigen::VectorXd fi = which == 0 ? f(e, Z, Z, 0.0) : which == 1 ? f(Z, e, Z, 0.0) : f(Z, Z, e, 0.0);
      J.col(i) = (fi - f0) / scale;
    }
    return J;
  };
  ScProbedLoop L;
  L.c = f(Z, Z, Z, 0.0);
  L.B = (f(Z, Z, Z, scale) - L.c) / scale;
  L.system.A0 = jac(0);
  L.system.delayed = {{T_ms, jac(1)}, {T_sm, jac(2)}};
  return L;
}

// ---------------------------------------------------------------------------------------
// Architecture

void ScStandardArchitecture::read(const config::Section& d) {
  params_ = read_sc_standard_params(d);
  given_.read(d, [&](const config::Section& g) { return read_sc_gains(g, params_); });
  try {
    design::validate_sc_params(params_);
  } catch (const design::DesignError& e) {
    d.fail_here(e.what());
  }
  if (params_.master.order() == 2) {
    master_joint_ = {params_.master.a(0), params_.master.a(1), params_.master.b};
    slave_joint_ = {params_.slave.a(0), params_.slave.a(1), params_.slave.b};
  }
}

void ScStandardArchitecture::solve() {
  design_ = given_or_solved<design::ScStandardDesign>(given_, [&] { return design::design_sc_standard(params_); });
}

std::vector<RoleTemplate> ScStandardArchitecture::roles() const {
  using K = seam::StreamKind;
  const int n = params_.master.order();
  return bilateral_roles({{"master_state", "csc_master_state", K::Composite, n}, {"master_force", "csc_master_force", K::Force, 1}},
                         {{"slave_state", "csc_slave_state", K::Composite, n}});
}

LinkDelays ScStandardArchitecture::default_links() const {
  return bilateral_links(params_.T);
}

DesignReport ScStandardArchitecture::analyse(const LinkDelays& delays, bool with_delay_margin) const {
  DesignReport r;
  r.architecture = name();
  const auto& P = params_;
  const int n = P.master.order();
  r.theorem = P.T > 0 ? "standard SC with delay: Eq (2.3) with Eq (2.5)/(2.6) (S and M as derived, Sec 3.1)"
                      : "standard SC: Eq (2.3)/(2.4), Sec 3.1";
  r.parameters = sc_parameter_quantities(P);
  r.gains = sc_gain_quantities(design_.gains);
  report_roots(design_, sc_gain_quantities, [](const auto& g) { return quantities_label(sc_gain_quantities(g)); }, r);
  r.choice_rule = rule_with_search(design_.rule, design_.search);
  if (given_.given())
    r.warnings.push_back(given_gains_residual("scaled residual of the 3n+1 design conditions",
                                              design::sc_conditions(P, design_.gains).cwiseAbs().maxCoeff()));

  const auto [T_ms, T_sm] = analysed_bilateral_delays(delays, r);
  // The loop built by probing the runtime law objects with the nominal plants and the nominal
  // environment (F_e = k_e x_s1 + b_e x_s2 acting as b_s (u_s − F_e)); z = [x_m; x_s].
  const ScMasterLaw m = make_sc_master_law(design_.gains);
  const ScSlaveLaw s = make_sc_slave_law(design_.gains);
  const Eigen::MatrixXd Am = P.master.A(), As = P.slave.A();
  const Eigen::VectorXd Bm = P.master.B(), Bs = P.slave.B(), Ke = design::sc_environment_row(P);
  const ScLoopRhs rhs = [&](const Eigen::VectorXd& z, const Eigen::VectorXd& z_ms, const Eigen::VectorXd& z_sm, double F) {
    const Eigen::VectorXd xm = z.head(n), xs = z.tail(n);
    const Eigen::VectorXd xm_d = z_ms.head(n);  // what the master sent T_ms ago (its state)
    const Eigen::VectorXd xs_d = z_sm.tail(n);  // what the slave sent T_sm ago
    Eigen::VectorXd dz(2 * n);
    dz.head(n) = Am * xm + Bm * m.input(xm.data(), xs_d.data(), F);
    dz.tail(n) = As * xs + Bs * (s.input(xs.data(), xm_d.data(), F) - Ke.dot(xs));
    return dz;
  };
  const ScProbedLoop loop = sc_probe_loop(rhs, 2 * n, T_ms, T_sm);
  analyse_loop(loop.system, with_delay_margin, r);
  const Eigen::VectorXd x = loop_steady_state(loop.system, loop.B + loop.c);
  const Eigen::VectorXd xs = x.tail(n);
  const double F_r = m.reflected_force(xs.data());
  r.steady_state = {{"x_m1_per_N", x(0), "rad/N"},
                    {"x_s1_per_N", x(n), "rad/N"},
                    {"F_e_per_N", Ke.dot(xs), ""},
                    {"F_r_per_N", F_r, ""}};
  warn_off_design_delay({T_ms, T_sm}, P.T, r);
  return r;
}

std::unique_ptr<NodeLaw> ScStandardArchitecture::make_law(const std::string& role, const config::Section& node) const {
  if (role == "operator")
    return make_operator_law(node, 1);
  if (role != "master" && role != "slave") node.fail_here("sc_standard has no role '" + role + "'");
  if (params_.master.order() > 2)
    node.fail_here("sc_standard: the devices measure position and velocity only, so the runtime runs plants of order "
                   "n <= 2 (this design has n = " + std::to_string(params_.master.order()) + "; csc-design handles it)");
  if (role == "master") return std::make_unique<ScMasterNodeLaw>(make_sc_master_law(design_.gains));
  return std::make_unique<ScSlaveNodeLaw>(make_sc_slave_law(design_.gains));
}

std::string ScStandardArchitecture::canonical() const {
  const auto& P = params_;
  const auto& g = design_.gains;
  std::vector<double> v{static_cast<double>(P.master.order())};
  for (const auto* a : {&P.master.a, &P.slave.a, &P.p, &P.q, &g.K_m, &g.K_s, &g.R_s, &g.R_m})
    for (Eigen::Index i = 0; i < a->size(); ++i) v.push_back((*a)(i));
  for (double x : {P.master.b, P.slave.b, P.k_e, P.b_e, P.k_f, P.T, g.G2}) v.push_back(x);
  return "sc_standard" + sc_canonical_numbers(v);
}

const model::JointModel* ScStandardArchitecture::nominal_model(const std::string& role) const {
  if (params_.master.order() != 2) return nullptr;
  return bilateral_model(role, master_joint_, slave_joint_);
}

// ---------------------------------------------------------------------------------------
// Node laws

std::vector<std::string> ScMasterNodeLaw::record_columns() const {
  std::vector<std::string> c;
  for (int i = 0; i < law_.n; ++i) c.push_back("x_m" + std::to_string(i + 1));
  for (int i = 0; i < law_.n; ++i) c.push_back("x_s" + std::to_string(i + 1) + "_delayed");
  for (const char* k : {"F_m", "F_r", "u_m"}) c.emplace_back(k);
  return c;
}

void ScMasterNodeLaw::step(LawStep& io) noexcept {
  const int n = law_.n;
  std::array<double, kScMaxOrder> x{}, xs_d{};
  sc_read_state(*io.device, n, x.data());
  const double F_m = io.in[0].value(0);
  for (int i = 0; i < n; ++i) xs_d[static_cast<std::size_t>(i)] = io.in[1].value(i);
  const double u = law_.input(x.data(), xs_d.data(), F_m);
  const double F_r = law_.reflected_force(xs_d.data());
  io.command[0] = u;
  put_output(io, 0, x.data(), n);
  put_output(io, 1, {F_m});
  put_output(io, 2, {F_r});
  std::size_t c = 0;
  for (int i = 0; i < n; ++i) io.record[c++] = x[static_cast<std::size_t>(i)];
  for (int i = 0; i < n; ++i) io.record[c++] = xs_d[static_cast<std::size_t>(i)];
  io.record[c++] = F_m;
  io.record[c++] = F_r;
  io.record[c++] = u;
}

std::vector<std::string> ScSlaveNodeLaw::record_columns() const {
  std::vector<std::string> c;
  for (int i = 0; i < law_.n; ++i) c.push_back("x_s" + std::to_string(i + 1));
  for (int i = 0; i < law_.n; ++i) c.push_back("x_m" + std::to_string(i + 1) + "_delayed");
  for (const char* k : {"F_m_delayed", "F_e", "u_s", "e_x1"}) c.emplace_back(k);
  return c;
}

void ScSlaveNodeLaw::step(LawStep& io) noexcept {
  const int n = law_.n;
  std::array<double, kScMaxOrder> x{}, xm_d{};
  sc_read_state(*io.device, n, x.data());
  for (int i = 0; i < n; ++i) xm_d[static_cast<std::size_t>(i)] = io.in[0].value(i);
  const double F_d = io.in[1].value(0);
  const double u = law_.input(x.data(), xm_d.data(), F_d);
  io.command[0] = u;
  put_output(io, 0, x.data(), n);
  std::size_t c = 0;
  for (int i = 0; i < n; ++i) io.record[c++] = x[static_cast<std::size_t>(i)];
  for (int i = 0; i < n; ++i) io.record[c++] = xm_d[static_cast<std::size_t>(i)];
  io.record[c++] = F_d;
  io.record[c++] = io.device->force[0];  // measured contact force (0 without a sensor)
  io.record[c++] = u;
  io.record[c++] = xm_d[0] - x[0];       // tracking error against the delayed master position
}

}  // namespace csc::control
