#include "control/architectures/csc_bilateral.hpp"

#include "config/number_text.hpp"

#include <cmath>

#include "config/section.hpp"
#include "control/architecture_kit.hpp"
#include "control/closed_loop.hpp"
#include "control/loop_analysis.hpp"
#include "control/operator_law.hpp"

namespace csc::control {

namespace {

using config::g17;

}  // namespace

std::unique_ptr<Architecture> make_csc_bilateral_architecture() { return std::make_unique<CscBilateralArchitecture>(); }

void CscBilateralArchitecture::read(const config::Section& d) {
  params_.master = read_joint(d.section("master", {"nominal master joint model (Eq 6.1)"}), "Eq 6.1", "input gain, non-zero");
  params_.slave = read_joint(d.section("slave", {"nominal slave joint model (Eq 6.2)"}), "Eq 6.1", "input gain, non-zero");
  const config::Section env = d.section("environment", {"nominal environment F_e = k_e x + b_e ẋ"});
  params_.k_e = env.number("k_e", {"N·m/rad", 0, 1e6, false, "environment stiffness"});
  params_.b_e = env.number_or("b_e", 0.0, {"N·m·s/rad", 0, 1e6, false, "environment damping (compensated in the slave law)"});
  params_.k_f = d.number("k_f", {"", -1e6, 1e6, false, "force-feedback gain, r_m = k_f k_e"});
  params_.lambda_m = d.number_or("lambda_m", 1.0, {"1/s", 0, 1e4, true, "master composite s_m = ẋ_m + λ_m x_m"});
  params_.lambda_s = d.number_or("lambda_s", 1.0, {"1/s", 0, 1e4, true, "slave composite s_s = ẋ_s + λ_s x_s"});
  params_.T = d.number("T_s", {"s", 0, 10, false, "design delay (0: Theorem 6.1, > 0: Theorem 6.2)"});
  p_full_reflection_ = read_pole_or_full_reflection(
      d, "composite-master pole s = −p, or 'full_reflection'",
      [&] { return design::full_reflection_pole(params_.master.b, params_.k_f * params_.k_e, params_.T); }, params_.p);
  params_.q = d.number("q", {"1/s", 0, 1e5, true, "composite-error pole s = −q"});
  given_.read(d, composite_gains_reader<design::CscBilateralGains>(params_.k_f * params_.k_e));
}

void CscBilateralArchitecture::solve() {
  design_ = given_or_solved<design::CscBilateralDesign>(given_, [&] { return design::design_csc_bilateral(params_); });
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
  report_roots(design_, gains_of, [](const auto& g) { return composite_root_label(g.G2, g.k_m, g.k_s, g.r_s); }, r);
  r.choice_rule = design_.rule;
  if (given_.given())
    r.warnings.push_back(given_gains_residual("relative residual of the design conditions",
                                              design::csc_bilateral_residuals(P, design_.gains).max()));
  if (p_full_reflection_) r.warnings.push_back("p chosen for full force reflection: p = b_m r_m / (1 + T b_m r_m)");

  const auto [T_ms, T_sm] = analysed_bilateral_delays(delays, r);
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
  warn_off_design_delay({T_ms, T_sm}, P.T, r);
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
  return bilateral_model(role, params_.master, params_.slave);
}

std::vector<std::string> CscMasterNodeLaw::record_columns() const { return composite_master_columns(); }

void CscMasterNodeLaw::step(LawStep& io) noexcept { composite_master_step(law_, io); }  // Eq (6.32)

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
  put_output(io, 0, {s_s});
  // Measured contact force where the device has a sensor, else what the law assumes.
  put_record(io, {x1, x2, s_s, s_m_d, F_m_d, io.device->force[0], u});
}

}  // namespace csc::control
