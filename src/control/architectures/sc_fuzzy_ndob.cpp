#include "control/architectures/sc_fuzzy_ndob.hpp"

#include "config/number_text.hpp"

#include <cmath>
#include <cstdio>

#include "config/section.hpp"
#include "control/architecture_kit.hpp"
#include "control/loop_analysis.hpp"
#include "control/operator_law.hpp"

namespace csc::control {

std::unique_ptr<Architecture> make_sc_fuzzy_ndob_architecture() { return std::make_unique<ScFuzzyNdobArchitecture>(); }

namespace {

using config::g17;

model::FuzzyLinkParams read_link(const config::Section& s, double g) {
  model::FuzzyLinkParams p;
  p.g = g;
  p.m = s.number("m_kg", {"kg", 0, 1e6, false, "link mass m (Table 4.1, nominal)"});
  p.l = s.number("l_m", {"m", 0, 1e3, false, "link length l in m g l sin θ (Table 4.1, nominal)"});
  p.B = s.number("B_Nms", {"N·m·s/rad", 0, 1e6, false, "viscous friction B (Table 4.1, nominal)"});
  const double rod = p.m * p.l * p.l / 3.0;
  p.J = s.number_or("J_kgm2", rod,
                    {"kg·m²", 0, 1e6, true,
                     "inertia J about the joint; default m l²/3 (a uniform rod about its end: Table 4.1's values, "
                     "unrounded — Eq 4.29/4.30 need J_mn = 1/6, J_sn = 8/3)"});
  if (!(p.J > 0)) s.fail("J_kgm2", "the inertia must be > 0 (give J_kgm2, or m_kg and l_m > 0)");
  return p;
}

/// `<name>_poly: [c1, c0]` (s² + c1 s + c0) or `<name>_poles: [s1, s2]` (two real poles < 0).
void read_polynomial(const config::Section& d, const std::string& name, double& c1, double& c0) {
  const std::string pk = name + "_poly", rk = name + "_poles";
  // raw() marks a key as read; a null value (e.g. `--set design.slave_poly=null`) counts as absent.
  const config::Value* pv = d.raw(pk);
  const config::Value* rv = d.raw(rk);
  const bool has_poly = pv && !pv->is_null(), has_poles = rv && !rv->is_null();
  if (has_poly == has_poles)
    d.fail(has_poly ? rk : pk, "give exactly one of '" + pk + "' ([c1, c0] of s² + c1 s + c0) and '" + rk +
                                   "' ([s1, s2], two real poles < 0)");
  if (has_poly) {
    const auto v = d.numbers(pk, {"1/s, 1/s²", 0, 1e9, true,
                                  "[c1, c0] of the desired polynomial s² + c1 s + c0 (Eq 4.25–4.28's p2, p1 / q2, q1)"},
                             2, 2);
    c1 = v[0];
    c0 = v[1];
  } else {
    const auto v = d.numbers(rk, {"1/s", -1e5, 0, false, "two real desired poles, < 0 (the thesis prints −10, −10)"}, 2, 2);
    if (!(v[0] < 0 && v[1] < 0)) d.fail(rk, "both poles must be < 0");
    c1 = -(v[0] + v[1]);
    c0 = v[0] * v[1];
  }
}

// v' of the loop for the probing input w = [v (nv), x_m(t−T_ms) (2), x_s(t−T_sm) (2), F_m (1)].
struct LoopMap {
  FuzzyNdobMasterLaw m;
  FuzzyNdobSlaveLaw s;
  model::FuzzyLinkParams pm, ps;
  bool ndob;
  Ndob om, os;

  int nv() const { return ndob ? 6 : 4; }

  Eigen::VectorXd operator()(const Eigen::VectorXd& w) const {
    const int n = nv();
    const double xm1 = w(0), xm2 = w(1), xs1 = w(2), xs2 = w(3);
    const double xi_m = ndob ? w(4) : 0.0, xi_s = ndob ? w(5) : 0.0;
    const double xm1_d = w(n), xm2_d = w(n + 1), xs1_d = w(n + 2), xs2_d = w(n + 3), F = w(n + 4);
    Ndob om_ = om, os_ = os;
    om_.xi = xi_m;
    os_.xi = xi_s;
    const double dm = ndob ? om_.estimate(xm2) : 0.0;
    const double ds = ndob ? os_.estimate(xs2) : 0.0;
    const double um = m.input(xm1, xm2, xs1_d, xs2_d, F, dm);
    const double us = s.input(xs1, xs2, xm1_d, xm2_d, F, ds);
    // Nominal plants: J θ'' + B θ' + m g l sin θ = u (− the nominal environment on the slave).
    const double Fe = s.nominal_environment_force(xs1, xs2);
    Eigen::VectorXd r = Eigen::VectorXd::Zero(n);
    r(0) = xm2;
    r(1) = (um - pm.B * xm2 - pm.m * pm.g * pm.l * std::sin(xm1)) / pm.J;
    r(2) = xs2;
    r(3) = (us - Fe - ps.B * xs2 - ps.m * ps.g * ps.l * std::sin(xs1)) / ps.J;
    if (ndob) {
      r(4) = om_.xi_rate(xi_m, xm2, m.drift(xm1, xm2), m.input_rate(xm1, xm2, um));
      r(5) = os_.xi_rate(xi_s, xs2, s.drift(xs1, xs2), s.input_rate(xs1, xs2, us));
    }
    return r;
  }
};

Eigen::MatrixXd probe_at(const LoopMap& f, int nw, double a, Eigen::VectorXd* offset) {
  const auto scaled = [&](const Eigen::VectorXd& w) { return f(a * w); };
  return probe_affine(scaled, nw, offset) / a;
}

}  // namespace

FuzzyNdobMasterLaw make_fuzzy_master_law(const design::ScFuzzyNdobParams& p, const design::ScFuzzyNdobGains& g,
                                         const design::FuzzyImplementalGains& d) noexcept {
  FuzzyNdobMasterLaw L;
  L.pdc.ts = model::FuzzyTsLink(p.master, p.z_min, p.z_max);
  L.pdc.J_n = p.master.J;
  for (int i = 0; i < 2; ++i)
    for (int j = 0; j < 2; ++j) L.pdc.d[i][j] = d.d_m[i][j];
  L.r_m1 = g.r_m1;
  L.r_m2 = g.r_m2;
  return L;
}

FuzzyNdobSlaveLaw make_fuzzy_slave_law(const design::ScFuzzyNdobParams& p, const design::ScFuzzyNdobGains& g,
                                       const design::FuzzyImplementalGains& d) noexcept {
  FuzzyNdobSlaveLaw L;
  L.pdc.ts = model::FuzzyTsLink(p.slave, p.z_min, p.z_max);
  L.pdc.J_n = p.slave.J;
  for (int i = 0; i < 2; ++i)
    for (int j = 0; j < 2; ++j) L.pdc.d[i][j] = d.d_s[i][j];
  L.r_s1 = g.r_s1;
  L.r_s2 = g.r_s2;
  L.g2 = g.g2;
  L.k_e = p.k_e;
  L.b_e = p.b_e;
  return L;
}

FuzzyNdobLoop build_fuzzy_ndob_loop(const FuzzyNdobMasterLaw& m, const FuzzyNdobSlaveLaw& s,
                                    const model::FuzzyLinkParams& pm, const model::FuzzyLinkParams& ps, bool ndob,
                                    double lambda_m, double lambda_s, double T_ms, double T_sm) {
  if (!(std::isfinite(T_ms) && std::isfinite(T_sm) && T_ms >= 0 && T_sm >= 0))
    throw design::DesignError("sc_fuzzy_ndob loop: link delays must be finite and >= 0");
  const LoopMap f{m, s, pm, ps, ndob, Ndob(lambda_m), Ndob(lambda_s)};
  const int n = f.nv(), nw = n + 5;
  // Inside the scheduling sector (|x1| ≤ π/3) the PDC cancels m g l sin x1 exactly: the loop
  // is affine there. Probe at two amplitudes and keep the difference as a check.
  Eigen::VectorXd c, c2;
  const Eigen::MatrixXd J = probe_at(f, nw, 0.5, &c);
  const Eigen::MatrixXd J2 = probe_at(f, nw, 0.25, &c2);
  FuzzyNdobLoop L;
  L.affinity_defect = (J - J2).cwiseAbs().maxCoeff() / (1.0 + J.cwiseAbs().maxCoeff());
  Eigen::MatrixXd A_ms = Eigen::MatrixXd::Zero(n, n), A_sm = Eigen::MatrixXd::Zero(n, n);
  A_ms.block(0, 0, n, 2) = J.block(0, n, n, 2);      // x_m(t − T_ms) seen by the slave
  A_sm.block(0, 2, n, 2) = J.block(0, n + 2, n, 2);  // x_s(t − T_sm) seen by the master
  L.system.A0 = J.block(0, 0, n, n);
  L.system.delayed = {{T_ms, A_ms}, {T_sm, A_sm}};
  L.B = J.col(n + 4);
  L.c = c;
  return L;
}

// ---------------------------------------------------------------------------------------
// Architecture

void ScFuzzyNdobArchitecture::read(const config::Section& d) {
  auto& P = params_;
  const double g = d.number_or("g_m_s2", 9.81,
                               {"m/s²", 0, 100, false, "gravity in the nominal models (9.81 reproduces Eq 4.30; Table 4.1 says 9.8)"});
  P.master = read_link(d.section("master", {"nominal master link J θ'' + B θ' + m g l sin θ = u (Eq 4.13)"}), g);
  P.slave = read_link(d.section("slave", {"nominal slave link (Eq 4.13)"}), g);
  if (auto z = d.optional_section("scheduling", {"sector of z = sin(x1)/x1 (Eq 4.16)"})) {
    P.z_min = z->number_or("z_min", 0.827, {"", -1, 1, false, "z at the sector edge (0.827: |x1| = π/3)"});
    P.z_max = z->number_or("z_max", 1.0, {"", -1, 1, false, "z at x1 = 0 (1)"});
    if (!(P.z_min < P.z_max)) z->fail("z_min", "must be < z_max");
  }
  const config::Section env = d.section("environment", {"nominal environment F_e = k_e x_s1 + b_e x_s2 (Table 4.3)"});
  P.k_e = env.number("k_e", {"N·m/rad", 0, 1e6, false, "environment stiffness"});
  P.b_e = env.number_or("b_e", 0.0, {"N·m·s/rad", 0, 1e6, false,
                                     "environment damping (r_m2 = k_f b_e; Eq 4.29 is computed with r_m2 = 0)"});
  P.k_f = d.number("k_f", {"", -1e6, 1e6, false, "force-feedback gain: R_m = [k_f k_e, k_f b_e] (Table 4.2)"});
  P.T = d.number("T_s", {"s", 0, 10, false, "design delay T of Eq (4.22)-(4.28) (Eq 4.29: 0.1)"});
  read_polynomial(d, "slave", P.p2, P.p1);
  read_polynomial(d, "error", P.q2, P.q1);
  if (auto o = d.optional_section("ndob", {"the nonlinear disturbance observers (Eq 4.18/4.20)"})) {
    P.ndob = o->boolean_or("enabled", true, {"false: δ̂ ≡ 0, the PDC alone (Fig 4.2)"});
    P.lambda_m = o->number_or("lambda_m", -50.0, {"1/s", -1e6, 0, false, "master observer constant λ_m < 0"});
    P.lambda_s = o->number_or("lambda_s", -50.0, {"1/s", -1e6, 0, false, "slave observer constant λ_s < 0"});
    if (!(P.lambda_m < 0)) o->fail("lambda_m", "must be < 0 (Eq 4.5: a negative constant)");
    if (!(P.lambda_s < 0)) o->fail("lambda_s", "must be < 0 (Eq 4.5: a negative constant)");
  }
  given_.read(d, [&](const config::Section& gs) {
    const config::NumberSpec any{"", -1e9, 1e9, false, "gain"};
    design::ScFuzzyNdobGains G;
    G.c_m1 = gs.number("c_m1", any);
    G.c_m2 = gs.number("c_m2", any);
    G.c_s1 = gs.number("c_s1", any);
    G.c_s2 = gs.number("c_s2", any);
    G.r_s1 = gs.number("r_s1", any);
    G.r_s2 = gs.number("r_s2", any);
    G.g2 = gs.number("g2", any);
    G.r_m1 = gs.number_or("r_m1", P.k_f * P.k_e, {"", -1e9, 1e9, false, "default k_f k_e"});
    G.r_m2 = gs.number_or("r_m2", P.k_f * P.b_e, {"", -1e9, 1e9, false, "default k_f b_e"});
    return G;
  });
}

void ScFuzzyNdobArchitecture::solve() {
  design_ = given_or_solved<design::ScFuzzyNdobDesign>(given_, [&] { return design::design_sc_fuzzy_ndob(params_); });
  // d_ij = c_j + a_ij (Eq 4.21) of the given gains
  if (given_.given()) design_.implemental = design::fuzzy_implemental_gains(params_, given_.value());
}

std::vector<RoleTemplate> ScFuzzyNdobArchitecture::roles() const {
  using K = seam::StreamKind;
  return bilateral_roles(
      {{"master_state", "sc_fuzzy_master_state", K::Composite, 2}, {"master_force", "sc_fuzzy_master_force", K::Force, 1}},
      {{"slave_state", "sc_fuzzy_slave_state", K::Composite, 2}});
}

LinkDelays ScFuzzyNdobArchitecture::default_links() const {
  return bilateral_links(params_.T);
}

namespace {

void report_parameters(const design::ScFuzzyNdobParams& P, DesignReport& r) {
  r.parameters = {{"J_mn", P.master.J, "kg·m²"},  {"B_mn", P.master.B, "N·m·s/rad"}, {"m_mn", P.master.m, "kg"},
                  {"l_mn", P.master.l, "m"},       {"J_sn", P.slave.J, "kg·m²"},      {"B_sn", P.slave.B, "N·m·s/rad"},
                  {"m_sn", P.slave.m, "kg"},       {"l_sn", P.slave.l, "m"},          {"g", P.master.g, "m/s²"},
                  {"z_min", P.z_min, ""},          {"z_max", P.z_max, ""},            {"k_e", P.k_e, "N·m/rad"},
                  {"b_e", P.b_e, "N·m·s/rad"},     {"k_f", P.k_f, ""},                {"T", P.T, "s"},
                  {"p1", P.p1, "1/s²"},            {"p2", P.p2, "1/s"},               {"q1", P.q1, "1/s²"},
                  {"q2", P.q2, "1/s"},             {"ndob", P.ndob ? 1.0 : 0.0, ""},  {"lambda_m", P.lambda_m, "1/s"},
                  {"lambda_s", P.lambda_s, "1/s"}};
}

std::vector<Quantity> gains_of(const design::ScFuzzyNdobGains& g) {
  return std::vector<Quantity>{{"c_m1", g.c_m1, "1/s²"}, {"c_m2", g.c_m2, "1/s"}, {"c_s1", g.c_s1, "1/s²"},
                               {"c_s2", g.c_s2, "1/s"},  {"r_s1", g.r_s1, "N·m/rad"}, {"r_s2", g.r_s2, "N·m·s/rad"},
                               {"g2", g.g2, ""},         {"r_m1", g.r_m1, "N·m/rad"}, {"r_m2", g.r_m2, "N·m·s/rad"}};
}

}  // namespace

DesignReport ScFuzzyNdobArchitecture::analyse(const LinkDelays& delays, bool with_delay_margin) const {
  const auto& P = params_;
  const auto& G = design_.gains;
  DesignReport r;
  r.architecture = name();
  r.theorem = "Ch 4: TS-fuzzy PDC (Eq 4.14-4.16, 4.21) + NDOB (Eq 4.18/4.20), state convergence conditions "
              "Eq (4.22)-(4.28) derived from the laws with x(t-T) ~ x - T x' (Eq 4.25 corrected)";
  report_parameters(P, r);
  r.gains = gains_of(G);
  const auto& D = design_.implemental;
  for (int side = 0; side < 2; ++side)
    for (int i = 0; i < 2; ++i)
      for (int j = 0; j < 2; ++j)
        r.gains.push_back({std::string(side ? "d_s" : "d_m") + std::to_string(i + 1) + std::to_string(j + 1),
                           side ? D.d_s[i][j] : D.d_m[i][j], j == 0 ? "1/s²" : "1/s"});
  report_roots(design_, gains_of, [](const design::ScFuzzyNdobGains& g) {
    char b[240];
    std::snprintf(b, sizeof b, "c_m1=%.6g c_m2=%.6g c_s1=%.6g c_s2=%.6g r_s1=%.6g r_s2=%.6g g2=%.6g: ", g.c_m1, g.c_m2,
                  g.c_s1, g.c_s2, g.r_s1, g.r_s2, g.g2);
    return std::string(b);
  }, r);
  r.choice_rule = design_.rule + "; d_ij = c_j + a_ij (Eq 4.21)" + (design_.search.empty() ? "" : "; search: " + design_.search);
  if (given_.given()) {
    double worst = 0;
    try {
      worst = design::sc_fuzzy_conditions(P, G).cwiseAbs().maxCoeff();
    } catch (const design::DesignError&) {
      worst = INFINITY;
    }
    r.warnings.push_back(given_gains_residual("scaled residual of the derived design conditions", worst));
  }

  const auto [T_ms, T_sm] = analysed_bilateral_delays(delays, r);
  const FuzzyNdobMasterLaw m = make_fuzzy_master_law(P, G, D);
  const FuzzyNdobSlaveLaw s = make_fuzzy_slave_law(P, G, D);
  const FuzzyNdobLoop loop = build_fuzzy_ndob_loop(m, s, P.master, P.slave, P.ndob, P.lambda_m, P.lambda_s, T_ms, T_sm);
  analyse_loop(loop.system, with_delay_margin, r);
  r.warnings.push_back(
      "note: the loop analysed is the one the runtime laws close on the NOMINAL plants (pendulum links of the design "
      "parameters, nominal environment), where the PDC cancels the TS model exactly for |x1| <= pi/3; the actual "
      "plants differ and the NDOB compensates the difference, which this linear analysis does not cover");
  if (loop.affinity_defect > 1e-8) {
    char b[160];
    std::snprintf(b, sizeof b, "the probed closed loop is not affine inside the sector (defect %.3g)", loop.affinity_defect);
    r.warnings.push_back(b);
  }
  const Eigen::VectorXd x = loop_steady_state(loop.system, loop.B + loop.c);
  const double F_e = P.k_e * x(2) + P.b_e * x(3);
  const double F_r = m.reflected_force(x(2), x(3));
  r.steady_state = {{"x_m1_per_N", x(0), "rad/N"},      {"x_s1_per_N", x(2), "rad/N"},
                    {"F_e_per_N", F_e, ""},              {"F_r_per_N", F_r, ""},
                    {"F_r_over_k_f_F_e", P.k_f * F_e != 0 ? F_r / (P.k_f * F_e) : 0.0, ""}};
  if (P.ndob) {
    Ndob om(P.lambda_m), os(P.lambda_s);
    om.xi = x(4);
    os.xi = x(5);
    r.steady_state.push_back({"d_m_hat_per_N", om.estimate(x(1)), "rad/s²/N"});
    r.steady_state.push_back({"d_s_hat_per_N", os.estimate(x(3)), "rad/s²/N"});
  }
  if (std::abs(T_ms - P.T) > 1e-12 || std::abs(T_sm - P.T) > 1e-12) {
    // Expected for config/ch4_*.yaml: Eq (4.29) solves the conditions at T = 0.1 s (c_m2 =
    // 3T − 20 = −19.7), Table 4.3 runs both the simulation and the experiment at 0.2 s.
    char b[240];
    std::snprintf(b, sizeof b,
                  "the injected delays (master_to_slave %.6g s, slave_to_master %.6g s) differ from the design delay "
                  "T = %.6g s: the Taylor poles and true roots above are those at the injected delays",
                  T_ms, T_sm, P.T);
    r.warnings.push_back(b);
  }
  return r;
}

// No linear nominal model: the plants are pendulum links (use `pendulum_sim`).
const model::JointModel* ScFuzzyNdobArchitecture::nominal_model(const std::string&) const { return nullptr; }

std::unique_ptr<NodeLaw> ScFuzzyNdobArchitecture::make_law(const std::string& role, const config::Section& node) const {
  if (role == "operator")
    return make_operator_law(node, 1);
  const auto& D = design_.implemental;
  if (role == "master")
    return std::make_unique<FuzzyNdobMasterNodeLaw>(make_fuzzy_master_law(params_, design_.gains, D), params_.ndob,
                                                    params_.lambda_m);
  if (role == "slave")
    return std::make_unique<FuzzyNdobSlaveNodeLaw>(make_fuzzy_slave_law(params_, design_.gains, D), params_.ndob,
                                                   params_.lambda_s);
  node.fail_here("sc_fuzzy_ndob has no role '" + role + "'");
}

std::string ScFuzzyNdobArchitecture::canonical() const {
  const auto& P = params_;
  const auto& g = design_.gains;
  std::string c = "sc_fuzzy_ndob";
  for (double v : {P.master.J, P.master.B, P.master.m, P.master.l, P.master.g, P.slave.J, P.slave.B, P.slave.m, P.slave.l,
                   P.slave.g, P.z_min, P.z_max, P.k_e, P.b_e, P.k_f, P.T, P.p1, P.p2, P.q1, P.q2, P.ndob ? 1.0 : 0.0,
                   P.lambda_m, P.lambda_s, g.c_m1, g.c_m2, g.c_s1, g.c_s2, g.r_s1, g.r_s2, g.g2, g.r_m1, g.r_m2})
    c += ":" + g17(v);
  return c;
}

// ---------------------------------------------------------------------------------------
// Node laws

std::vector<std::string> FuzzyNdobMasterNodeLaw::record_columns() const {
  // d_m_raw_hat: NdobRunner::raw, the unfiltered lumped disturbance the NDOB smooths (Fig 4.5).
  return {"x_m1", "x_m2", "x_s1_delayed", "x_s2_delayed", "F_m", "F_r", "u_m", "d_m_hat", "d_m_raw_hat", "h_m1"};
}

void FuzzyNdobMasterNodeLaw::step(LawStep& io) noexcept {
  const double x1 = io.device->position[0], x2 = io.device->velocity[0];
  const double F_m = io.in[0].value(0);
  const double xs1 = io.in[1].value(0), xs2 = io.in[1].value(1);
  const double d_hat = obs_.update(io.t_s, x2);            // Eq (4.18)
  const double u = law_.input(x1, x2, xs1, xs2, F_m, d_hat);  // Eq (4.17)
  obs_.applied(io.t_s, x2, law_.drift(x1, x2), law_.input_rate(x1, x2, u));
  const double F_r = law_.reflected_force(xs1, xs2);
  io.command[0] = u;
  put_output(io, 0, {x1, x2});
  put_output(io, 1, {F_m});
  put_output(io, 2, {F_r});
  put_record(io, {x1, x2, xs1, xs2, F_m, F_r, u, d_hat, obs_.raw, law_.pdc.ts.h1(x1)});
}

std::vector<std::string> FuzzyNdobSlaveNodeLaw::record_columns() const {
  // d_s_raw_hat: NdobRunner::raw (Fig 4.6).
  return {"x_s1", "x_s2", "x_m1_delayed", "x_m2_delayed", "F_m_delayed", "F_e", "u_s", "d_s_hat", "d_s_raw_hat", "e_x1", "h_s1"};
}

void FuzzyNdobSlaveNodeLaw::step(LawStep& io) noexcept {
  const double x1 = io.device->position[0], x2 = io.device->velocity[0];
  const double xm1 = io.in[0].value(0), xm2 = io.in[0].value(1);
  const double F_m_d = io.in[1].value(0);
  const double d_hat = obs_.update(io.t_s, x2);               // Eq (4.20)
  const double u = law_.input(x1, x2, xm1, xm2, F_m_d, d_hat);  // Eq (4.19)
  obs_.applied(io.t_s, x2, law_.drift(x1, x2), law_.input_rate(x1, x2, u));
  io.command[0] = u;
  put_output(io, 0, {x1, x2});
  // measured contact force (the device's force channel) (io.device->force[0])
  put_record(io, {x1, x2, xm1, xm2, F_m_d, io.device->force[0], u, d_hat, obs_.raw, xm1 - x1, law_.pdc.ts.h1(x1)});
}

}  // namespace csc::control
