#include "control/architectures/csc_nonlinear.hpp"

#include "config/number_text.hpp"

#include <cmath>
#include <cstdio>

#include "config/section.hpp"
#include "control/architecture_kit.hpp"
#include "control/loop_analysis.hpp"
#include "control/operator_law.hpp"

namespace csc::control {

std::unique_ptr<Architecture> make_csc_nonlinear_architecture() { return std::make_unique<CscNonlinearArchitecture>(); }

namespace {

using config::g17;

design::PendulumModel read_pendulum(const config::Section& s) {
  design::PendulumModel m;
  m.J = s.number("J_kgm2", {"kg·m²", 0, 1e6, true, "inertia about the joint (Eq 7.29: 0.33 m l²)"});
  m.b = s.number("b_Nms", {"N·m·s/rad", 0, 1e6, false, "viscous friction (Eq 7.1; not an input gain)"});
  m.m = s.number("m_kg", {"kg", 0, 1e6, false, "mass"});
  m.l = s.number("l_m", {"m", 0, 1e3, false, "distance of the centre of mass from the joint"});
  m.g = s.number_or("g_m_s2", 9.81, {"m/s²", 0, 100, false, "gravity"});
  return m;
}

}  // namespace

CscNonlinearMasterLaw make_csc_nonlinear_master_law(const design::CscNonlinearParams& P,
                                                    const design::CscNonlinearGains& g) noexcept {
  CscNonlinearMasterLaw m;
  m.nominal = P.master;
  m.mgl = P.master.mgl();
  m.lambda = P.lambda_m;
  m.k_m = g.k_m;
  m.r_m = g.r_m;
  return m;
}

CscNonlinearSlaveLaw make_csc_nonlinear_slave_law(const design::CscNonlinearParams& P, const design::CscNonlinearGains& g,
                                                  EnvironmentCompensation c) noexcept {
  CscNonlinearSlaveLaw s;
  s.nominal = P.slave;
  s.mgl = P.slave.mgl();
  s.lambda = P.lambda_s;
  s.k_s = g.k_s;
  s.r_s = g.r_s;
  s.G2 = g.G2;
  s.k_e = P.k_e;
  s.b_e = P.b_e;
  s.compensation = c;
  return s;
}

CscNonlinearLoop build_csc_nonlinear_loop(const CscNonlinearMasterLaw& master, const CscNonlinearSlaveLaw& slave,
                                          double T_ms, double T_sm) {
  if (!(std::isfinite(T_ms) && std::isfinite(T_sm) && T_ms >= 0.0 && T_sm >= 0.0))
    throw design::DesignError("csc_nonlinear loop: link delays must be finite and >= 0");
  // Closed-loop accelerations: each law's command applied to the nominal pendulum it cancels
  // (J x2' = u − b x2 − m g l sin x1 − F_e). Arguments [x1, x2, delayed composite, force].
  const design::PendulumModel& pm = master.nominal;
  const design::PendulumModel& ps = slave.nominal;
  const double mgl_m = pm.mgl(), mgl_s = ps.mgl();
  const auto acc_m = [&](const Eigen::VectorXd& a) {
    const double u = master.input(a(0), a(1), a(2), a(3));
    Eigen::VectorXd r(1);
    r(0) = (u - pm.b * a(1) - mgl_m * std::sin(a(0))) / pm.J;
    return r;
  };
  const auto acc_s = [&](const Eigen::VectorXd& a) {
    const double F_e = slave.k_e * a(0) + slave.b_e * a(1);  // the nominal environment (what a sensor reads)
    const double u = slave.input(a(0), a(1), a(2), a(3), F_e);
    Eigen::VectorXd r(1);
    r(0) = (u - ps.b * a(1) - mgl_s * std::sin(a(0)) - F_e) / ps.J;
    return r;
  };
  const auto comp = [](const auto& law) {
    return [&law](const Eigen::VectorXd& a) {
      Eigen::VectorXd r(1);
      r(0) = law.composite(a(0), a(1));
      return r;
    };
  };
  Eigen::VectorXd am0, as0, sm0, ss0;
  const Eigen::MatrixXd Am = probe_affine(acc_m, 4, &am0);
  const Eigen::MatrixXd As = probe_affine(acc_s, 4, &as0);
  const Eigen::MatrixXd Sm = probe_affine(comp(master), 2, &sm0);
  const Eigen::MatrixXd Ss = probe_affine(comp(slave), 2, &ss0);

  CscNonlinearLoop L;
  Eigen::MatrixXd A0 = Eigen::MatrixXd::Zero(4, 4);
  A0(0, 1) = 1.0;
  A0(1, 0) = Am(0, 0);
  A0(1, 1) = Am(0, 1);
  A0(2, 3) = 1.0;
  A0(3, 2) = As(0, 0);
  A0(3, 3) = As(0, 1);
  Eigen::MatrixXd A_ms = Eigen::MatrixXd::Zero(4, 4);  // s_m(t − T_ms) into the slave
  A_ms(3, 0) = As(0, 2) * Sm(0, 0);
  A_ms(3, 1) = As(0, 2) * Sm(0, 1);
  Eigen::MatrixXd A_sm = Eigen::MatrixXd::Zero(4, 4);  // s_s(t − T_sm) into the master
  A_sm(1, 2) = Am(0, 2) * Ss(0, 0);
  A_sm(1, 3) = Am(0, 2) * Ss(0, 1);
  L.system.A0 = A0;
  L.system.delayed = {{T_ms, A_ms}, {T_sm, A_sm}};
  L.B(1) = Am(0, 3);
  L.B(3) = As(0, 3);  // F_m(t − T_ms): constant operator force
  L.c(1) = am0(0) + Am(0, 2) * ss0(0);
  L.c(3) = as0(0) + As(0, 2) * sm0(0);
  return L;
}

void CscNonlinearArchitecture::read(const config::Section& d) {
  params_.master = read_pendulum(d.section("master", {"nominal master pendulum (Eq 7.1)"}));
  params_.slave = read_pendulum(d.section("slave", {"nominal slave pendulum (Eq 7.1)"}));
  const config::Section env = d.section("environment", {"nominal environment F_e = k_e x + b_e ẋ and its compensation"});
  params_.k_e = env.number("k_e", {"N·m/rad", 0, 1e6, false, "environment stiffness (r_m = k_f k_e)"});
  params_.b_e = env.number_or("b_e", 0.0, {"N·m·s/rad", 0, 1e6, false, "environment damping (nominal compensation)"});
  const std::string c = env.choice_or(
      "compensation", "nominal", {"nominal", "measured"},
      {"what the slave adds to its command for F_e (Eq 7.1: u_s = u'_s − F_e): nominal k_e x + b_e ẋ, or the "
       "device's force channel (measured)"});
  compensation_ = c == "measured" ? EnvironmentCompensation::Measured : EnvironmentCompensation::Nominal;
  params_.k_f = d.number("k_f", {"", -1e6, 1e6, false, "force-feedback gain, r_m = k_f k_e"});
  params_.lambda_m = d.number_or("lambda_m", 1.0, {"1/s", 0, 1e4, true, "master composite s_m = ẋ_m + λ_m x_m (Eq 7.12)"});
  params_.lambda_s = d.number_or("lambda_s", 1.0, {"1/s", 0, 1e4, true, "slave composite s_s = ẋ_s + λ_s x_s; x_s = (λ_m/λ_s) x_m at rest"});
  params_.T = d.number("T_s", {"s", 0, 10, false, "design delay (0: Theorem 7.2, > 0: Theorem 7.3 corrected)"});
  p_full_reflection_ = read_pole_or_full_reflection(
      d, "slave-composite pole s = −p, or 'full_reflection'",
      [&] { return design::csc_nonlinear_full_reflection_pole(params_.k_f * params_.k_e, params_.T); }, params_.p);
  params_.q = d.number("q", {"1/s", 0, 1e5, true, "composite-error pole s = −q"});
  zoh_compensation_ = d.boolean_or(
      "zoh_compensation", true,
      {"sampled-data form of Eq (7.7): J v scaled by a h / (1 - exp(-a h)), a = b/J, and the cancelled terms "
       "predicted into the hold period h, so one held period gives the double integrator's x2 + h v (not in the "
       "thesis; false: Eq 7.7 literally with the sampled state)"});
  given_.read(d, composite_gains_reader<design::CscNonlinearGains>(params_.k_f * params_.k_e));
}

void CscNonlinearArchitecture::solve() {
  design_ = given_or_solved<design::CscNonlinearDesign>(given_, [&] { return design::design_csc_nonlinear(params_); });
}

std::vector<RoleTemplate> CscNonlinearArchitecture::roles() const {
  return three_channel_roles("csc_");
}

LinkDelays CscNonlinearArchitecture::default_links() const {
  return bilateral_links(params_.T);
}

DesignReport CscNonlinearArchitecture::analyse(const LinkDelays& delays, bool with_delay_margin) const {
  DesignReport r;
  r.architecture = name();
  r.theorem = params_.T > 0
                  ? "Theorem 7.3 (T > 0), conditions re-derived from Eq (7.22)-(7.25): Eq (7.18)/(7.19) as printed, "
                    "Eq (7.20)/(7.21) corrected (see design/csc_nonlinear.hpp)"
                  : "Theorem 7.2 (T = 0), Eq (7.8)-(7.11)";
  const auto& P = params_;
  r.parameters = {{"J_m", P.master.J, "kg·m²"},  {"b_m", P.master.b, "N·m·s/rad"}, {"m_m", P.master.m, "kg"},
                  {"l_m", P.master.l, "m"},      {"g_m", P.master.g, "m/s²"},      {"J_s", P.slave.J, "kg·m²"},
                  {"b_s", P.slave.b, "N·m·s/rad"}, {"m_s", P.slave.m, "kg"},       {"l_s", P.slave.l, "m"},
                  {"g_s", P.slave.g, "m/s²"},    {"k_e", P.k_e, "N·m/rad"},        {"b_e", P.b_e, "N·m·s/rad"},
                  {"k_f", P.k_f, ""},            {"lambda_m", P.lambda_m, "1/s"},  {"lambda_s", P.lambda_s, "1/s"},
                  {"T", P.T, "s"},               {"p", P.p, "1/s"},                {"q", P.q, "1/s"}};
  auto gains_of = [](const design::CscNonlinearGains& g) {
    return std::vector<Quantity>{{"G2", g.G2, ""}, {"k_m", g.k_m, "1/s"}, {"k_s", g.k_s, "1/s"},
                                 {"r_s", g.r_s, "1/s"}, {"r_m", g.r_m, "1/s"}};
  };
  r.gains = gains_of(design_.gains);
  report_roots(design_, gains_of, [](const auto& g) { return composite_root_label(g.G2, g.k_m, g.k_s, g.r_s); }, r);
  r.choice_rule = design_.rule + (design_.search.empty() ? "" : "; search: " + design_.search);
  if (given_.given())
    r.warnings.push_back(given_gains_residual("relative residual of the design conditions",
                                              design::csc_nonlinear_relative_residual(P, design_.gains)));
  if (p_full_reflection_) r.warnings.push_back("p chosen for full force reflection: p = r_m / (1 + T r_m)");
  r.warnings.push_back(
      "the loop analysed is the one the laws produce on the NOMINAL pendulums they feedback-linearize (exactly "
      "linear there); with other plant parameters the loop is nonlinear and this report does not cover it");

  if (zoh_compensation_) {
    char b[260];
    std::snprintf(b, sizeof b,
                  "the node laws use the sampled-data form of Eq (7.7) (design.zoh_compensation): at 1 kHz the master's "
                  "J v is scaled by %.4g and the slave's by %.4g; this report is of the continuous loop",
                  make_csc_nonlinear_master_law(P, design_.gains).zoh(1e-3).kappa,
                  make_csc_nonlinear_slave_law(P, design_.gains, compensation_).zoh(1e-3).kappa);
    r.warnings.push_back(b);
  }
  const auto [T_ms, T_sm] = analysed_bilateral_delays(delays, r);
  const CscNonlinearMasterLaw m = make_csc_nonlinear_master_law(P, design_.gains);
  const CscNonlinearSlaveLaw s = make_csc_nonlinear_slave_law(P, design_.gains, compensation_);
  const CscNonlinearLoop loop = build_csc_nonlinear_loop(m, s, T_ms, T_sm);
  analyse_loop(loop.system, with_delay_margin, r);
  const Eigen::VectorXd x = loop_steady_state(loop.system, loop.B + loop.c);
  r.steady_state = {{"x_m1_per_N", x(0), "rad/N"},
                    {"x_s1_per_N", x(2), "rad/N"},
                    {"F_e_per_N", P.k_e * x(2) + P.b_e * x(3), ""},
                    {"F_r_per_N", m.reflected_force(s.composite(x(2), x(3))), ""},
                    {"F_r_over_F_m_closed_form", design::csc_nonlinear_reflected_force_ratio(P), ""}};
  warn_off_design_delay({T_ms, T_sm}, P.T, r);
  return r;
}

std::unique_ptr<NodeLaw> CscNonlinearArchitecture::make_law(const std::string& role, const config::Section& node) const {
  if (role == "operator")
    return make_operator_law(node, 1);
  if (role == "master") return std::make_unique<CscNonlinearMasterNodeLaw>(make_csc_nonlinear_master_law(params_, design_.gains),
                                                       zoh_compensation_);
  if (role == "slave")
    return std::make_unique<CscNonlinearSlaveNodeLaw>(make_csc_nonlinear_slave_law(params_, design_.gains, compensation_),
                                                      zoh_compensation_);
  node.fail_here("csc_nonlinear has no role '" + role + "'");
}

std::string CscNonlinearArchitecture::canonical() const {
  const auto& P = params_;
  const auto& g = design_.gains;
  std::string c = "csc_nonlinear";
  for (double v : {P.master.J, P.master.b, P.master.m, P.master.l, P.master.g, P.slave.J, P.slave.b, P.slave.m, P.slave.l,
                   P.slave.g, P.k_e, P.b_e, P.k_f, P.lambda_m, P.lambda_s, P.T, P.p, P.q, g.G2, g.k_m, g.k_s, g.r_s, g.r_m})
    c += ":" + g17(v);
  c += compensation_ == EnvironmentCompensation::Measured ? ":measured" : ":nominal";
  c += zoh_compensation_ ? ":zoh" : ":continuous";
  return c;
}

// nullptr: the plants are pendulums (configure pendulum_sim with their parameters); a
// linear_joint_sim with `plant: nominal` would silently drop gravity.
const model::JointModel* CscNonlinearArchitecture::nominal_model(const std::string&) const { return nullptr; }

std::vector<std::string> CscNonlinearMasterNodeLaw::record_columns() const {
  return {"x_m1", "x_m2", "s_m", "s_s_delayed", "F_m", "F_r", "v_m", "u_m", "zoh_kappa"};
}

void CscNonlinearMasterNodeLaw::step(LawStep& io) noexcept {
  const double x1 = io.device->position[0], x2 = io.device->velocity[0];
  const double F_m = io.in[0].value(0);
  const double s_s_d = io.in[1].value(0);
  const double s_m = law_.composite(x1, x2);
  const double v = law_.virtual_input(x1, x2, s_s_d, F_m);  // Eq (7.22)
  const double h = hold_.update(io.t_s);
  const ZohCorrection z = zoh_ ? law_.zoh(h) : ZohCorrection{};
  const double u = law_.input(x1, x2, s_s_d, F_m, z);   // Eq (7.7), sampled-data corrected
  const double F_r = law_.reflected_force(s_s_d);
  io.command[0] = u;
  put_output(io, 0, {s_m});
  put_output(io, 1, {F_m});
  put_output(io, 2, {F_r});
  put_record(io, {x1, x2, s_m, s_s_d, F_m, F_r, v, u, z.kappa});
}

std::vector<std::string> CscNonlinearSlaveNodeLaw::record_columns() const {
  return {"x_s1", "x_s2", "s_s", "s_m_delayed", "F_m_delayed", "F_e", "F_e_compensated", "v_s", "u_s", "zoh_kappa"};
}

void CscNonlinearSlaveNodeLaw::step(LawStep& io) noexcept {
  const double x1 = io.device->position[0], x2 = io.device->velocity[0];
  const double s_m_d = io.in[0].value(0);
  const double F_m_d = io.in[1].value(0);
  const double F_e = io.device->force[0];
  const double s_s = law_.composite(x1, x2);
  const double v = law_.virtual_input(x1, x2, s_m_d, F_m_d);  // Eq (7.23)
  const double h = hold_.update(io.t_s);
  const ZohCorrection z = zoh_ ? law_.zoh(h) : ZohCorrection{};
  const double u = law_.input(x1, x2, s_m_d, F_m_d, F_e, z);  // Eq (7.7) + F_e (Eq 7.1)
  io.command[0] = u;
  put_output(io, 0, {s_s});
  put_record(io, {x1, x2, s_s, s_m_d, F_m_d, F_e, law_.compensated_force(x1 + z.tau * x2, x2, F_e), v, u, z.kappa});
}

}  // namespace csc::control
