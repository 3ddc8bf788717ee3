#include "control/architectures/sc_eso.hpp"

#include "config/number_text.hpp"

#include <cmath>

#include "config/section.hpp"
#include "control/architecture_kit.hpp"
#include "control/loop_analysis.hpp"
#include "control/operator_law.hpp"

namespace csc::control {

namespace {

Eigen::VectorXd as_vector(const std::vector<double>& v) {
  return Eigen::Map<const Eigen::VectorXd>(v.data(), static_cast<Eigen::Index>(v.size()));
}

void add_vector(std::vector<Quantity>& q, const std::string& base, const Eigen::VectorXd& v) {
  for (Eigen::Index i = 0; i < v.size(); ++i) q.push_back({base + std::to_string(i + 1), v(i), ""});
}

std::vector<Quantity> eso_gain_quantities(const design::ScEsoGains& g) {
  std::vector<Quantity> q = sc_gain_quantities(g.sc);
  add_vector(q, "L_me", g.L_me);
  add_vector(q, "L_se", g.L_se);
  return q;
}

}  // namespace

std::unique_ptr<Architecture> make_sc_eso_architecture() { return std::make_unique<ScEsoArchitecture>(); }

void ScEsoArchitecture::read(const config::Section& d) {
  params_.sc = read_sc_standard_params(d);
  const int n = params_.sc.master.order();
  if (n > kEsoMaxOrder) d.fail("master", "sc_eso supports plant orders up to " + std::to_string(kEsoMaxOrder));
  const config::Section o = d.section("observer", {"extended state observers (Eq 3.9), one per side"});
  params_.master_observer = read_sc_poly(o, "master", n + 1, "master observer-error polynomial s^{n+1} + w_n s^n + … + w_0 (Eq 3.19)");
  params_.slave_observer = read_sc_poly(o, "slave", n + 1, "slave observer-error polynomial s^{n+1} + r_n s^n + … + r_0 (Eq 3.19)");
  slave_from_sensor_ = o.choice_or("slave_input", "sensor", {"sensor", "model"},
                                   {"F_e the slave observer subtracts from u_s: the device's force channel, or the "
                                    "nominal k_e x̂_s1 + b_e x̂_s2"}) == "sensor";
  start_from_measurement_ = o.boolean_or("start_from_measurement", true,
                                         {"x̂_1(0) = y(0) (the other estimates 0); false: every estimate starts at 0"});
  if (auto a = d.optional_section("analysis_plants", {"(linearized) actual plants for the stability report; default the design models"})) {
    analysis_given_ = true;
    analysis_master_ = read_sc_plant(a->section("master", {"actual master plant, linearized"}));
    analysis_slave_ = read_sc_plant(a->section("slave", {"actual slave plant, linearized"}));
    if (analysis_master_.order() != n || analysis_slave_.order() != n)
      a->fail_here("the analysis plants must have the design order n = " + std::to_string(n));
  } else {
    analysis_master_ = params_.sc.master;
    analysis_slave_ = params_.sc.slave;
  }
  given_.read(d, [&](const config::Section& g) {
    design::ScEsoGains G;
    G.sc = read_sc_gains(g, params_.sc);
    const auto N = static_cast<std::size_t>(n + 1);
    if (g.has("L_me")) G.L_me = as_vector(g.numbers("L_me", {"", -1e12, 1e12, false, "master observer gains (n+1)"}, N, N));
    if (g.has("L_se")) G.L_se = as_vector(g.numbers("L_se", {"", -1e12, 1e12, false, "slave observer gains (n+1)"}, N, N));
    return G;
  });
  try {
    design::validate_sc_params(params_.sc);
  } catch (const design::DesignError& e) {
    d.fail_here(e.what());
  }
  if (n == 2) {
    master_joint_ = {params_.sc.master.a(0), params_.sc.master.a(1), params_.sc.master.b};
    slave_joint_ = {params_.sc.slave.a(0), params_.sc.slave.a(1), params_.sc.slave.b};
  }
}

void ScEsoArchitecture::solve() {
  const design::EsoNominal nm = design::sc_eso_nominal(params_.sc.master), ns = design::sc_eso_nominal(params_.sc.slave);
  if (given_.given()) {
    const design::ScEsoGains& G = given_.value();
    sc_design_ = given_design<design::ScStandardDesign>(
        G.sc, "given in the trial file (design.gains); the controller conditions were not solved");
    gains_.sc = G.sc;
    gains_.L_me = G.L_me.size() ? G.L_me : design::eso_gains(nm, params_.master_observer);
    gains_.L_se = G.L_se.size() ? G.L_se : design::eso_gains(ns, params_.slave_observer);
    return;
  }
  const design::ScEsoDesign D = design::design_sc_eso(params_);
  sc_design_ = D.sc;
  gains_ = D.gains();
}

ScEsoMasterLaw ScEsoArchitecture::master_law() const {
  ScEsoMasterLaw m;
  m.sc = make_sc_master_law(gains_.sc);
  m.inv_b = 1.0 / params_.sc.master.b;
  return m;
}

ScEsoSlaveLaw ScEsoArchitecture::slave_law() const {
  ScEsoSlaveLaw s;
  s.sc = make_sc_slave_law(gains_.sc);
  s.inv_b = 1.0 / params_.sc.slave.b;
  const Eigen::VectorXd Ke = design::sc_environment_row(params_.sc);
  for (Eigen::Index i = 0; i < Ke.size(); ++i) s.K_e[static_cast<std::size_t>(i)] = Ke(i);
  s.force_from_sensor = slave_from_sensor_;
  return s;
}

ExtendedStateObserver ScEsoArchitecture::master_observer(double h) const {
  return ExtendedStateObserver(design::sc_eso_nominal(params_.sc.master), gains_.L_me, h);
}

ExtendedStateObserver ScEsoArchitecture::slave_observer(double h) const {
  return ExtendedStateObserver(design::sc_eso_nominal(params_.sc.slave), gains_.L_se, h);
}

std::vector<RoleTemplate> ScEsoArchitecture::roles() const {
  using K = seam::StreamKind;
  const int n = params_.sc.master.order();
  return bilateral_roles(
      {{"master_state", "csc_master_estimated_state", K::Composite, n}, {"master_force", "csc_master_force", K::Force, 1}},
      {{"slave_state", "csc_slave_estimated_state", K::Composite, n}});
}

LinkDelays ScEsoArchitecture::default_links() const {
  return bilateral_links(params_.sc.T);
}

DesignReport ScEsoArchitecture::analyse(const LinkDelays& delays, bool with_delay_margin) const {
  DesignReport r;
  r.architecture = name();
  const auto& P = params_.sc;
  const int n = P.master.order();
  r.theorem = "SC with extended state observers, Ch 3: Eq (3.18)/(3.19) (5n+3 conditions; the controller part is "
              "Eq 2.3 with Eq 2.5/2.6, S and M as derived)";
  r.parameters = sc_parameter_quantities(P);
  for (int i = 0; i <= n; ++i) r.parameters.push_back({"w" + std::to_string(i), params_.master_observer(i), ""});
  for (int i = 0; i <= n; ++i) r.parameters.push_back({"r" + std::to_string(i), params_.slave_observer(i), ""});
  r.gains = eso_gain_quantities(gains_);
  report_roots(sc_design_, [&](const design::ScGains& g) { return eso_gain_quantities({g, gains_.L_me, gains_.L_se}); },
               [](const design::ScGains& g) { return quantities_label(sc_gain_quantities(g)); }, r);
  r.choice_rule = rule_with_search(sc_design_.rule, sc_design_.search) + "; observer gains: unique (linear in L)";
  if (given_.given())
    r.warnings.push_back(given_gains_residual("scaled residual of the 5n+3 design conditions",
                                              design::sc_eso_conditions(params_, gains_).cwiseAbs().maxCoeff()));

  const auto [T_ms, T_sm] = analysed_bilateral_delays(delays, r);
  // Loop from the runtime law and observer objects: z = [x_m (n), x̂_m (n+1), x_s (n), x̂_s (n+1)]
  // on the analysis plants (default the design models) with the nominal environment.
  const ScEsoMasterLaw m = master_law();
  const ScEsoSlaveLaw s = slave_law();
  const ExtendedStateObserver om = master_observer(), os = slave_observer();
  const Eigen::MatrixXd Am = analysis_master_.A(), As = analysis_slave_.A();
  const Eigen::VectorXd Bm = analysis_master_.B(), Bs = analysis_slave_.B(), Ke = design::sc_environment_row(P);
  const int N = n + 1, dim = 2 * (n + N);
  const int im = 0, ihm = n, is = n + N, ihs = 2 * n + N;
  const ScLoopRhs rhs = [&](const Eigen::VectorXd& z, const Eigen::VectorXd& z_ms, const Eigen::VectorXd& z_sm, double F) {
    const Eigen::VectorXd xm = z.segment(im, n), xhm = z.segment(ihm, N), xs = z.segment(is, n), xhs = z.segment(ihs, N);
    const Eigen::VectorXd xhm_d = z_ms.segment(ihm, n);  // the master sends x̂_m
    const Eigen::VectorXd xhs_d = z_sm.segment(ihs, n);  // the slave sends x̂_s
    const double um = m.input(xhm.data(), xhs_d.data(), F);
    const double us = s.input(xhs.data(), xhm_d.data(), F);
    const double Fe = Ke.dot(xs);
    Eigen::VectorXd dz(dim), dh(N);
    dz.segment(im, n) = Am * xm + Bm * um;
    om.derivative(xhm.data(), m.observer_input(um), xm(0), dh.data());
    dz.segment(ihm, N) = dh;
    dz.segment(is, n) = As * xs + Bs * (us - Fe);
    os.derivative(xhs.data(), s.observer_input(us, xhs.data(), Fe), xs(0), dh.data());
    dz.segment(ihs, N) = dh;
    return dz;
  };
  const ScProbedLoop loop = sc_probe_loop(rhs, dim, T_ms, T_sm);
  analyse_loop(loop.system, with_delay_margin, r);
  const Eigen::VectorXd x = loop_steady_state(loop.system, loop.B + loop.c);
  const Eigen::VectorXd xhs = x.segment(ihs, n);
  const double F_r = m.sc.reflected_force(xhs.data());
  r.steady_state = {{"x_m1_per_N", x(im), "rad/N"},
                    {"x_s1_per_N", x(is), "rad/N"},
                    {"F_e_per_N", Ke.dot(x.segment(is, n)), ""},
                    {"F_r_per_N", F_r, ""},
                    {"d_m_hat_per_N", x(ihm + n), "1/s^n per N"},
                    {"d_s_hat_per_N", x(ihs + n), "1/s^n per N"}};
  r.warnings.push_back(analysis_given_
                           ? "the stability report analyses the observer loop on design.analysis_plants (the linearized "
                             "actual plants) with the nominal environment; nonlinear terms are left to the observers"
                           : "the stability report analyses the loop on the design models (no model mismatch); give "
                             "design.analysis_plants to analyse it on the (linearized) actual plants");
  warn_off_design_delay({T_ms, T_sm}, P.T, r);
  return r;
}

std::unique_ptr<NodeLaw> ScEsoArchitecture::make_law(const std::string& role, const config::Section& node) const {
  if (role == "operator")
    return make_operator_law(node, 1);
  if (role == "master") return std::make_unique<ScEsoMasterNodeLaw>(master_law(), master_observer(), start_from_measurement_);
  if (role == "slave") return std::make_unique<ScEsoSlaveNodeLaw>(slave_law(), slave_observer(), start_from_measurement_);
  node.fail_here("sc_eso has no role '" + role + "'");
}

std::string ScEsoArchitecture::canonical() const {
  const auto& P = params_.sc;
  const auto& g = gains_.sc;
  std::vector<double> v{static_cast<double>(P.master.order())};
  for (const auto* a : {&P.master.a, &P.slave.a, &P.p, &P.q, &params_.master_observer, &params_.slave_observer, &g.K_m,
                        &g.K_s, &g.R_s, &g.R_m, &gains_.L_me, &gains_.L_se})
    for (Eigen::Index i = 0; i < a->size(); ++i) v.push_back((*a)(i));
  for (double x : {P.master.b, P.slave.b, P.k_e, P.b_e, P.k_f, P.T, g.G2, slave_from_sensor_ ? 1.0 : 0.0,
                   start_from_measurement_ ? 1.0 : 0.0})
    v.push_back(x);
  return "sc_eso" + sc_canonical_numbers(v);
}

const model::JointModel* ScEsoArchitecture::nominal_model(const std::string& role) const {
  if (params_.sc.master.order() != 2) return nullptr;
  return bilateral_model(role, master_joint_, slave_joint_);
}

// ---------------------------------------------------------------------------------------
// Node laws

namespace {

std::vector<std::string> eso_columns(char z, int n, char other) {
  std::vector<std::string> c;
  const std::string Z(1, z);
  c.push_back("x_" + Z + "1");
  c.push_back("x_" + Z + "2");
  for (int i = 0; i < n; ++i) c.push_back("x_" + Z + std::to_string(i + 1) + "_hat");
  c.push_back("d_" + Z + "_hat");
  for (int i = 0; i < n; ++i) c.push_back("x_" + std::string(1, other) + std::to_string(i + 1) + "_hat_delayed");
  return c;
}

}  // namespace

std::vector<std::string> ScEsoMasterNodeLaw::record_columns() const {
  std::vector<std::string> c = eso_columns('m', law_.sc.n, 's');
  for (const char* k : {"F_m", "F_r", "u_m"}) c.emplace_back(k);
  return c;
}

void ScEsoMasterNodeLaw::step(LawStep& io) noexcept {
  const int n = law_.sc.n;
  const double y = io.device->position[0];
  update_observer(io.t_s, y);
  const auto& xh = obs_.estimates();
  std::array<double, kScMaxOrder> xs_d{};
  for (int i = 0; i < n; ++i) xs_d[static_cast<std::size_t>(i)] = io.in[1].value(i);
  const double F_m = io.in[0].value(0);
  const double u = law_.input(xh.data(), xs_d.data(), F_m);  // Eq (3.12)
  const double F_r = law_.sc.reflected_force(xs_d.data());
  hold(io.t_s, law_.observer_input(u), y);
  io.command[0] = u;
  put_output(io, 0, xh.data(), n);
  put_output(io, 1, {F_m});
  put_output(io, 2, {F_r});
  std::size_t c = 0;
  io.record[c++] = y;
  io.record[c++] = io.device->velocity[0];
  for (int i = 0; i < n; ++i) io.record[c++] = xh[static_cast<std::size_t>(i)];
  io.record[c++] = obs_.disturbance();
  for (int i = 0; i < n; ++i) io.record[c++] = xs_d[static_cast<std::size_t>(i)];
  io.record[c++] = F_m;
  io.record[c++] = F_r;
  io.record[c++] = u;
}

std::vector<std::string> ScEsoSlaveNodeLaw::record_columns() const {
  std::vector<std::string> c = eso_columns('s', law_.sc.n, 'm');
  for (const char* k : {"F_m_delayed", "F_e", "u_s", "u_s_observer", "e_x1"}) c.emplace_back(k);
  return c;
}

void ScEsoSlaveNodeLaw::step(LawStep& io) noexcept {
  const int n = law_.sc.n;
  const double y = io.device->position[0];
  update_observer(io.t_s, y);
  const auto& xh = obs_.estimates();
  std::array<double, kScMaxOrder> xm_d{};
  for (int i = 0; i < n; ++i) xm_d[static_cast<std::size_t>(i)] = io.in[0].value(i);
  const double F_d = io.in[1].value(0);
  const double F_e = io.device->force[0];
  const double u = law_.input(xh.data(), xm_d.data(), F_d);  // Eq (3.13)
  hold(io.t_s, law_.observer_input(u, xh.data(), F_e), y);
  io.command[0] = u;
  put_output(io, 0, xh.data(), n);
  std::size_t c = 0;
  io.record[c++] = y;
  io.record[c++] = io.device->velocity[0];
  for (int i = 0; i < n; ++i) io.record[c++] = xh[static_cast<std::size_t>(i)];
  io.record[c++] = obs_.disturbance();
  for (int i = 0; i < n; ++i) io.record[c++] = xm_d[static_cast<std::size_t>(i)];
  io.record[c++] = F_d;
  io.record[c++] = F_e;
  io.record[c++] = u;
  io.record[c++] = held_input();
  io.record[c++] = xm_d[0] - y;  // tracking error against the delayed (estimated) master position
}

}  // namespace csc::control
