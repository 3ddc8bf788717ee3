#include "control/csc_bilateral_arch.hpp"

#include "config/number_text.hpp"

#include <cmath>
#include <cstdio>

#include "config/section.hpp"
#include "control/closed_loop.hpp"
#include "control/loop_analysis.hpp"
#include "control/operator_law.hpp"

namespace csc::control {

namespace {

model::JointModel read_joint(const config::Section& s) {
  model::JointModel m;
  m.a1 = s.number("a1", {"1/s²", -1e6, 1e6, false, "x2' = a1 x1 + a2 x2 + b u (Eq 6.1)"});
  m.a2 = s.number("a2", {"1/s", -1e6, 1e6, false, "x2' = a1 x1 + a2 x2 + b u (Eq 6.1)"});
  m.b = s.number("b", {"(rad/s²)/input", -1e6, 1e6, false, "input gain, non-zero"});
  if (m.b == 0.0) s.fail("b", "the input gain must not be 0");
  return m;
}

using config::g17;

}  // namespace

void CscBilateralArchitecture::read(const config::Section& d) {
  params_.master = read_joint(d.section("master", {"nominal master joint model (Eq 6.1)"}));
  params_.slave = read_joint(d.section("slave", {"nominal slave joint model (Eq 6.2)"}));
  const config::Section env = d.section("environment", {"nominal environment F_e = k_e x + b_e ẋ"});
  params_.k_e = env.number("k_e", {"N·m/rad", 0, 1e6, false, "environment stiffness"});
  params_.b_e = env.number_or("b_e", 0.0, {"N·m·s/rad", 0, 1e6, false, "environment damping (compensated in the slave law)"});
  params_.k_f = d.number("k_f", {"", -1e6, 1e6, false, "force-feedback gain, r_m = k_f k_e"});
  params_.lambda_m = d.number_or("lambda_m", 1.0, {"1/s", 0, 1e4, true, "master composite s_m = ẋ_m + λ_m x_m"});
  params_.lambda_s = d.number_or("lambda_s", 1.0, {"1/s", 0, 1e4, true, "slave composite s_s = ẋ_s + λ_s x_s"});
  params_.T = d.number("T_s", {"s", 0, 10, false, "design delay (0: Theorem 6.1, > 0: Theorem 6.2)"});
  const config::Value* pv = d.raw("p");
  if (pv && pv->is_scalar() && pv->scalar == "full_reflection") {
    p_full_reflection_ = true;
    params_.p = design::full_reflection_pole(params_.master.b, params_.k_f * params_.k_e, params_.T);
    if (!(params_.p > 0)) d.fail("p", "full_reflection gives p = " + g17(params_.p) + " ≤ 0 (k_f k_e must be > 0)");
  } else {
    params_.p = d.number("p", {"1/s", 0, 1e5, true, "composite-master pole s = −p, or 'full_reflection'"});
  }
  params_.q = d.number("q", {"1/s", 0, 1e5, true, "composite-error pole s = −q"});
  if (auto g = d.optional_section("gains", {"explicit gains (e.g. from a tuner): the conditions are then not solved"})) {
    gains_given_ = true;
    const config::NumberSpec any{"", -1e9, 1e9, false, "gain"};
    given_.G2 = g->number("G2", any);
    given_.k_m = g->number("k_m", any);
    given_.k_s = g->number("k_s", any);
    given_.r_s = g->number("r_s", any);
    given_.r_m = g->number_or("r_m", params_.k_f * params_.k_e, {"", -1e9, 1e9, false, "default k_f k_e"});
  }
}

void CscBilateralArchitecture::solve() {
  if (gains_given_) {
    design_ = {};
    design_.gains = given_;
    design_.regular = {given_};
    design_.rule = "given in the trial file (design.gains); the design conditions were not solved";
    return;
  }
  design_ = design::design_csc_bilateral(params_);
}

std::vector<RoleTemplate> CscBilateralArchitecture::roles() const {
  return three_channel_roles("csc_");
}

LinkDelays CscBilateralArchitecture::default_links() const {
  return bilateral_links(params_.T);
}

DesignReport CscBilateralArchitecture::analyse(const LinkDelays& delays, bool with_delay_margin) const {
  DesignReport r;
  r.architecture = name();
  r.theorem = params_.T > 0 ? "Theorem 6.2 / Appendix A (T > 0), Eq (6.28)-(6.31)" : "Theorem 6.1 (T = 0), Eq (6.3)-(6.6)";
  const auto& P = params_;
  r.parameters = {{"a_m1", P.master.a1, "1/s²"}, {"a_m2", P.master.a2, "1/s"}, {"b_m", P.master.b, ""},
                  {"a_s1", P.slave.a1, "1/s²"},  {"a_s2", P.slave.a2, "1/s"},  {"b_s", P.slave.b, ""},
                  {"k_e", P.k_e, "N·m/rad"},     {"b_e", P.b_e, "N·m·s/rad"}, {"k_f", P.k_f, ""},
                  {"lambda_m", P.lambda_m, "1/s"}, {"lambda_s", P.lambda_s, "1/s"}, {"T", P.T, "s"},
                  {"p", P.p, "1/s"},             {"q", P.q, "1/s"}};
  auto gains_of = [](const design::CscBilateralGains& g) {
    return std::vector<Quantity>{{"G2", g.G2, ""}, {"k_m", g.k_m, "1/s"}, {"k_s", g.k_s, "1/s"},
                                 {"r_s", g.r_s, ""}, {"r_m", g.r_m, ""}};
  };
  r.gains = gains_of(design_.gains);
  for (const auto& g : design_.regular) r.solutions.push_back(gains_of(g));
  for (const auto& d : design_.discarded) {
    char b[200];
    std::snprintf(b, sizeof b, "G2=%.6g k_m=%.6g k_s=%.6g r_s=%.6g: ", d.gains.G2, d.gains.k_m, d.gains.k_s, d.gains.r_s);
    r.discarded.push_back(b + d.reason);
  }
  r.choice_rule = design_.rule;
  if (gains_given_) {
    const auto res = design::csc_bilateral_residuals(P, design_.gains);
    char b[160];
    std::snprintf(b, sizeof b, "given gains: largest relative residual of the design conditions %.3g", res.max());
    r.warnings.push_back(b);
  }
  if (p_full_reflection_) r.warnings.push_back("p chosen for full force reflection: p = b_m r_m / (1 + T b_m r_m)");

  const double T_ms = delays.at("master_to_slave"), T_sm = delays.at("slave_to_master");
  r.analysed_delays = {{"T_master_to_slave", T_ms, "s"}, {"T_slave_to_master", T_sm, "s"}};
  const CscMasterLaw m = make_master_law(P, design_.gains);
  const CscSlaveLaw s = make_slave_law(P, design_.gains);
  // The loop built by probing the runtime law objects with the plants (control/closed_loop).
  const BilateralLoop loop = build_bilateral_loop(m, s, P.master, P.slave, P.k_e, P.b_e, T_ms, T_sm);
  analyse_loop(loop.system, with_delay_margin, r);
  const Eigen::VectorXd x = loop_steady_state(loop.system, loop.B + loop.c);
  r.steady_state = {{"x_m1_per_N", x(0), "rad/N"},
                    {"x_s1_per_N", x(2), "rad/N"},
                    {"F_e_per_N", P.k_e * x(2) + P.b_e * x(3), ""},
                    {"F_r_per_N", m.reflected_force(s.composite(x(2), x(3))), ""},
                    {"F_r_over_F_m_closed_form", design::reflected_force_ratio(P), ""}};
  if (std::abs(T_ms - P.T) > 1e-12 || std::abs(T_sm - P.T) > 1e-12)
    r.warnings.push_back("the injected delays differ from the design delay T = " + g17(P.T) + " s");
  return r;
}

std::unique_ptr<NodeLaw> CscBilateralArchitecture::make_law(const std::string& role, const config::Section& node) const {
  if (role == "operator")
    return make_operator_law(node, 1);
  if (role == "master") return std::make_unique<CscMasterNodeLaw>(make_master_law(params_, design_.gains));
  if (role == "slave") return std::make_unique<CscSlaveNodeLaw>(make_slave_law(params_, design_.gains));
  node.fail_here("csc_bilateral has no role '" + role + "'");
}

std::unique_ptr<NodeLaw> CscBilateralArchitecture::law_for_delay(const std::string& role, double T_s) const {
  if (!supports_redesign()) return Architecture::law_for_delay(role, T_s);
  if (role == "operator") return nullptr;  // the operator's law has no delay-dependent gain
  design::CscBilateralParams P = params_;
  P.T = T_s;
  if (p_full_reflection_) P.p = design::full_reflection_pole(P.master.b, P.k_f * P.k_e, T_s);
  const design::CscBilateralDesign d = design::design_csc_bilateral(P);  // Theorem 6.2 at T_s
  const CscMasterLaw m = make_master_law(P, d.gains);
  const CscSlaveLaw s = make_slave_law(P, d.gains);
  // The true delayed loop at T_s both ways must be stable (the runtime laws probed, as analyse()).
  const BilateralLoop loop = build_bilateral_loop(m, s, P.master, P.slave, P.k_e, P.b_e, T_s, T_s);
  DesignReport r;
  analyse_loop(loop.system, false, r);
  if (r.truly_unstable || r.delayed_verdict != "stable")
    throw design::DesignError("the gains re-designed for T = " + g17(T_s) + " s give a loop that is not stable there (" +
                              r.delayed_verdict + ", spectral abscissa " + g17(r.spectral_abscissa) + " 1/s)");
  if (role == "master") return std::make_unique<CscMasterNodeLaw>(m);
  if (role == "slave") return std::make_unique<CscSlaveNodeLaw>(s);
  throw std::logic_error("csc_bilateral has no role '" + role + "'");
}

std::string CscBilateralArchitecture::canonical() const {
  const auto& P = params_;
  const auto& g = design_.gains;
  std::string c = "csc_bilateral";
  for (double v : {P.master.a1, P.master.a2, P.master.b, P.slave.a1, P.slave.a2, P.slave.b, P.k_e, P.b_e, P.k_f, P.lambda_m,
                   P.lambda_s, P.T, P.p, P.q, g.G2, g.k_m, g.k_s, g.r_s, g.r_m})
    c += ":" + g17(v);
  return c;
}

const model::JointModel* CscBilateralArchitecture::nominal_model(const std::string& role) const {
  if (role == "master") return &params_.master;
  if (role == "slave") return &params_.slave;
  return nullptr;
}

std::vector<std::string> CscMasterNodeLaw::record_columns() const {
  return {"x_m1", "x_m2", "s_m", "s_s_delayed", "F_m", "F_r", "u_m"};
}

void CscMasterNodeLaw::step(LawStep& io) noexcept {
  const double x1 = io.device->position[0], x2 = io.device->velocity[0];
  const double F_m = io.in[0].value(0);
  const double s_s_d = io.in[1].value(0);
  const double s_m = law_.composite(x1, x2);
  const double u = law_.input(x1, x2, s_s_d, F_m);  // Eq (6.32)
  const double F_r = law_.reflected_force(s_s_d);
  io.command[0] = u;
  for (int o = 0; o < 3; ++o) {
    io.out[static_cast<std::size_t>(o)].n = 1;
    io.out[static_cast<std::size_t>(o)].n_extra = 0;
  }
  io.out[0].v[0] = s_m;
  io.out[1].v[0] = F_m;
  io.out[2].v[0] = F_r;
  double* r = io.record.data();
  r[0] = x1;
  r[1] = x2;
  r[2] = s_m;
  r[3] = s_s_d;
  r[4] = F_m;
  r[5] = F_r;
  r[6] = u;
}

std::vector<std::string> CscSlaveNodeLaw::record_columns() const {
  return {"x_s1", "x_s2", "s_s", "s_m_delayed", "F_m_delayed", "F_e", "u_s"};
}

void CscSlaveNodeLaw::step(LawStep& io) noexcept {
  const double x1 = io.device->position[0], x2 = io.device->velocity[0];
  const double s_m_d = io.in[0].value(0);
  const double F_m_d = io.in[1].value(0);
  const double s_s = law_.composite(x1, x2);
  const double u = law_.input(x1, x2, s_m_d, F_m_d);  // Eq (6.33) with (6.26)
  io.command[0] = u;
  io.out[0].n = 1;
  io.out[0].n_extra = 0;
  io.out[0].v[0] = s_s;
  double* r = io.record.data();
  r[0] = x1;
  r[1] = x2;
  r[2] = s_s;
  r[3] = s_m_d;
  r[4] = F_m_d;
  // Measured contact force where the device has a sensor, else what the law assumes.
  r[5] = io.device->force[0];
  r[6] = u;
}

}  // namespace csc::control
