// csc-teleop — the error-force-compensated three-channel baseline (Eq 6.49/6.50).
#include "control/architectures/efc.hpp"

#include "config/number_text.hpp"

#include <cmath>

#include "config/section.hpp"
#include "control/architecture_kit.hpp"
#include "control/loop_analysis.hpp"
#include "control/operator_law.hpp"

namespace csc::control {

namespace {

constexpr int kN = 6;

}  // namespace

double EfcCompensator::update(double t_s, double v) noexcept {
  if (!started) {
    started = true;
    I = 0.0;  // z stays 0: zero history before the first sample (a non-zero first sample is a step)
    t_prev = t_s;
    v_prev = v;
    return output(v, I, z);
  }
  const double h = t_s - t_prev;
  if (h > 0.0) {
    // v linear between the samples (first-order hold): both updates are exact for it.
    I += 0.5 * h * (v + v_prev);  // trapezoidal rule
    // z' = N (v − z):  z_k = a z_{k−1} + (1 − a) v_{k−1} + (v_k − v_{k−1}) (1 − (1 − a)/(N h)),
    // a = e^{−N h}
    const double one_minus_a = -std::expm1(-N * h);
    z = (1.0 - one_minus_a) * z + one_minus_a * v_prev + (v - v_prev) * (1.0 - one_minus_a / (N * h));
  }
  t_prev = t_s;
  v_prev = v;
  return output(v, I, z);
}

EfcLoop build_efc_loop(const EfcLaw& law, const EfcCompensator& Cm, const EfcCompensator& C4, const EfcCompensator& Cs,
                       const EfcCompensator& C1, const model::JointModel& mp, const model::JointModel& sp, double k_e,
                       double b_e, double T_ms, double T_sm) {
  if (!(std::isfinite(T_ms) && std::isfinite(T_sm) && T_ms >= 0.0 && T_sm >= 0.0))
    throw design::DesignError("efc loop: link delays must be finite and >= 0");
  // z = (x, x(t − T_ms) as the slave sees it, x(t − T_sm) as the master sees it, F_h).
  // The integrals of the velocities are the positions (zero initial conditions and history).
  auto rhs = [&](const Eigen::VectorXd& z) {
    const Eigen::VectorXd x = z.segment(0, kN), xms = z.segment(kN, kN), xsm = z.segment(2 * kN, kN);
    const double F = z(3 * kN);
    Eigen::VectorXd dx = Eigen::VectorXd::Zero(kN);
    // master
    const double V_s_d = xsm(3), F_e_d = k_e * xsm(2) + b_e * xsm(3);
    const double cm = Cm.output(x(1), x(0), 0.0);
    const double c4 = C4.output(V_s_d, xsm(2), x(4));
    const double u_m = law.master_input(F, cm, F_e_d, c4);
    dx(0) = x(1);
    dx(1) = mp.a1 * x(0) + mp.a2 * x(1) + mp.b * u_m;
    dx(4) = C4.filter_derivative(V_s_d, x(4));
    // slave
    const double F_e = k_e * x(2) + b_e * x(3);
    const double V_m_d = xms(1);
    const double cs = Cs.output(x(3), x(2), 0.0);
    const double c1 = C1.output(V_m_d, xms(0), x(5));
    const double u_s = law.slave_input(F_e, cs, c1);
    dx(2) = x(3);
    dx(3) = sp.a1 * x(2) + sp.a2 * x(3) + sp.b * (u_s - F_e);
    dx(5) = C1.filter_derivative(V_m_d, x(5));
    return dx;
  };
  Eigen::VectorXd offset;
  const Eigen::MatrixXd J = probe_affine(rhs, 3 * kN + 1, &offset);
  EfcLoop L;
  L.system.A0 = J.leftCols(kN);
  L.system.delayed = {{T_ms, J.middleCols(kN, kN)}, {T_sm, J.middleCols(2 * kN, kN)}};
  L.B = J.col(3 * kN);
  L.c = offset;
  return L;
}

void EfcArchitecture::read(const config::Section& d) {
  plants_ = read_analysis_plants(d, "input gain; J = 1/b by default");
  params_.xi_m = d.number("xi_m", {"", 0, 1e3, false, "master damping ratio ξ_m (Eq 6.50)"});
  params_.xi_s = d.number("xi_s", {"", 0, 1e3, false, "slave damping ratio ξ_s (Eq 6.50)"});
  params_.omega_m = d.number("omega_m_rad_s", {"rad/s", 0, 1e5, false, "master natural frequency ω_m (Eq 6.50)"});
  params_.omega_s = d.number("omega_s_rad_s", {"rad/s", 0, 1e5, false, "slave natural frequency ω_s (Eq 6.50)"});
  params_.J_m = d.number_or("J_m", 1.0 / plants_.master.b, {"input/(rad/s²)", 0, 1e9, true, "master inertia (default 1/b_m)"});
  params_.J_s = d.number_or("J_s", 1.0 / plants_.slave.b, {"input/(rad/s²)", 0, 1e9, true, "slave inertia (default 1/b_s)"});
  params_.C6 = d.number_or("C6", 0.0, {"", -1e6, 1e6, false, "operator-force feedthrough (1 + C6) F_h (Eq 6.49)"});
  params_.C2 = d.number_or("C2", 1.0 + params_.C6, {"", -1e6, 1e6, false, "environment-force feedback (Eq 6.50: 1 + C6)"});
  if (params_.C2 == 0.0) d.fail("C2", "must be non-zero (Eq 6.50: C2 = 1 + C6 ≠ 0)");
  N_ = d.number_or("derivative_filter_rad_s", 200.0,
                   {"rad/s", 0, 1e6, true, "the s of C1, C4 is realised as N s/(s + N)"});
  if (auto g = d.optional_section("gains", {"explicit compensator coefficients (e.g. from a tuner)"})) {
    gains_given_ = true;
    const design::EfcGains def = design::efc_gains(params_);
    const config::NumberSpec any{"", -1e9, 1e9, false, "coefficient"};
    gains_ = def;
    gains_.C_m.p = g->number_or("Cm_p", def.C_m.p, any);
    gains_.C_m.i = g->number_or("Cm_i", def.C_m.i, any);
    gains_.C_s.p = g->number_or("Cs_p", def.C_s.p, any);
    gains_.C_s.i = g->number_or("Cs_i", def.C_s.i, any);
    gains_.C1.p = g->number_or("C1_p", def.C1.p, any);
    gains_.C1.i = g->number_or("C1_i", def.C1.i, any);
    gains_.C1.d = g->number_or("C1_d", def.C1.d, any);
    gains_.C4.p = g->number_or("C4_p", def.C4.p, any);
    gains_.C4.i = g->number_or("C4_i", def.C4.i, any);
    gains_.C4.d = g->number_or("C4_d", def.C4.d, any);
    gains_.C2 = g->number_or("C2", def.C2, any);
    gains_.C6 = g->number_or("C6", def.C6, any);
  }
}

void EfcArchitecture::solve() {
  if (!gains_given_) gains_ = design::efc_gains(params_);
}

std::vector<RoleTemplate> EfcArchitecture::roles() const {
  using K = seam::StreamKind;
  return bilateral_roles(
      {{"master_velocity", "csc_efc_master_velocity", K::Composite, 1}},
      {{"slave_velocity", "csc_efc_slave_velocity", K::Composite, 1}, {"slave_force", "csc_efc_slave_force", K::Force, 1}});
}

LinkDelays EfcArchitecture::default_links() const {
  return bilateral_links(plants_.T);
}

namespace {
EfcLaw law_of(const design::EfcGains& g) { return {g.C2, g.C5, g.C6}; }
}  // namespace

DesignReport EfcArchitecture::analyse(const LinkDelays& delays, bool with_delay_margin) const {
  DesignReport r;
  r.architecture = name();
  r.theorem = "error-force-compensated three-channel scheme, Eq (6.49)/(6.50) (the baseline of Fig 6.11); nothing "
              "to solve: the compensators follow from ξ, ω, J";
  r.parameters = {{"a_m1", plants_.master.a1, "1/s²"}, {"a_m2", plants_.master.a2, "1/s"}, {"b_m", plants_.master.b, ""},
                  {"a_s1", plants_.slave.a1, "1/s²"},  {"a_s2", plants_.slave.a2, "1/s"},  {"b_s", plants_.slave.b, ""},
                  {"k_e", plants_.k_e, "N·m/rad"},     {"b_e", plants_.b_e, "N·m·s/rad"}, {"T", plants_.T, "s"},
                  {"xi_m", params_.xi_m, ""},   {"xi_s", params_.xi_s, ""},
                  {"omega_m", params_.omega_m, "rad/s"}, {"omega_s", params_.omega_s, "rad/s"},
                  {"J_m", params_.J_m, "input/(rad/s²)"}, {"J_s", params_.J_s, "input/(rad/s²)"},
                  {"derivative_filter", N_, "rad/s"}};
  const auto& g = gains_;
  r.gains = {{"Cm_p", g.C_m.p, ""}, {"Cm_i", g.C_m.i, ""}, {"Cs_p", g.C_s.p, ""}, {"Cs_i", g.C_s.i, ""},
             {"C1_p", g.C1.p, ""},  {"C1_i", g.C1.i, ""},  {"C1_d", g.C1.d, ""},  {"C4_p", g.C4.p, ""},
             {"C4_i", g.C4.i, ""},  {"C4_d", g.C4.d, ""},  {"C2", g.C2, ""},      {"C5", g.C5, ""},
             {"C6", g.C6, ""}};
  r.solutions = {r.gains};
  r.choice_rule = gains_given_ ? "given in the trial file (design.gains)"
                               : "Eq (6.50): C_m = (2ξ_mω_m + ω_m²/s) J_m, C_s = (2ξ_sω_s + ω_s²/s) J_s, "
                                 "C1 = C_s + s J_s, C4 = −(C_m/J_m + s) J_m; p, i, d = coefficients of 1, 1/s, s";
  if (!gains_given_)
    for (const auto& w : design::efc_warnings(params_)) r.warnings.push_back(w);
  const auto [T_ms, T_sm] = analysed_bilateral_delays(delays, r);
  const EfcLaw law = law_of(g);
  const EfcCompensator Cm(g.C_m, N_), C4(g.C4, N_), Cs(g.C_s, N_), C1(g.C1, N_);
  const EfcLoop loop = build_efc_loop(law, Cm, C4, Cs, C1, plants_.master, plants_.slave, plants_.k_e, plants_.b_e, T_ms, T_sm);
  analyse_loop(loop.system, with_delay_margin, r, 10);
  try {
    const Eigen::VectorXd x = loop_steady_state(loop.system, loop.B + loop.c);
    const double F_e = plants_.k_e * x(2) + plants_.b_e * x(3);
    r.steady_state = {{"x_m1_per_N", x(0), "rad/N"},
                      {"x_s1_per_N", x(2), "rad/N"},
                      {"e_m_per_N", x(0) - x(2), "rad/N"},
                      {"F_e_per_N", F_e, ""},
                      {"F_r_per_N", law.reflected_force(F_e), ""}};
  } catch (const design::DesignError& e) {
    r.warnings.push_back(std::string("steady state: ") + e.what());
  }
  warn_off_design_delay({T_ms, T_sm}, plants_.T, r);
  return r;
}

std::unique_ptr<NodeLaw> EfcArchitecture::make_law(const std::string& role, const config::Section& node) const {
  if (role == "operator")
    return make_operator_law(node, 1);
  const EfcLaw law = law_of(gains_);
  if (role == "master")
    return std::make_unique<EfcMasterNodeLaw>(law, EfcCompensator(gains_.C_m, N_), EfcCompensator(gains_.C4, N_));
  if (role == "slave")
    return std::make_unique<EfcSlaveNodeLaw>(law, EfcCompensator(gains_.C_s, N_), EfcCompensator(gains_.C1, N_));
  node.fail_here("efc has no role '" + role + "'");
}

std::string EfcArchitecture::canonical() const {
  const auto& g = gains_;
  return "efc" + canonical_numbers(plants_) +
         canonical_numbers({N_, g.C_m.p, g.C_m.i, g.C_s.p, g.C_s.i, g.C1.p, g.C1.i, g.C1.d, g.C4.p, g.C4.i, g.C4.d, g.C2,
                            g.C5, g.C6});
}

const model::JointModel* EfcArchitecture::nominal_model(const std::string& role) const {
  return bilateral_model(role, plants_.master, plants_.slave);
}

std::vector<std::string> EfcMasterNodeLaw::record_columns() const {
  return {"x_m1", "x_m2", "V_s_delayed", "F_e_delayed", "F_m", "F_r", "u_m"};
}

void EfcMasterNodeLaw::step(LawStep& io) noexcept {
  const double x1 = io.device->position[0], V_m = io.device->velocity[0];
  const double F_h = io.in[0].value(0);
  const double V_s_d = io.in[1].value(0);
  const double F_e_d = io.in[2].value(0);
  const double cm = Cm_.update(io.t_s, V_m);
  const double c4 = C4_.update(io.t_s, V_s_d);
  const double u = law_.master_input(F_h, cm, F_e_d, c4);  // Eq (6.49)
  const double F_r = law_.reflected_force(F_e_d);
  io.command[0] = u;
  put_output(io, 0, {V_m});
  put_output(io, 1, {F_r});
  put_record(io, {x1, V_m, V_s_d, F_e_d, F_h, F_r, u});
}

std::vector<std::string> EfcSlaveNodeLaw::record_columns() const {
  return {"x_s1", "x_s2", "V_m_delayed", "F_e", "u_s"};
}

void EfcSlaveNodeLaw::step(LawStep& io) noexcept {
  const double x1 = io.device->position[0], V_s = io.device->velocity[0];
  const double F_e = io.device->force[0];
  const double V_m_d = io.in[0].value(0);
  const double cs = Cs_.update(io.t_s, V_s);
  const double c1 = C1_.update(io.t_s, V_m_d);
  const double u = law_.slave_input(F_e, cs, c1);  // Eq (6.49)
  io.command[0] = u;
  put_output(io, 0, {V_s});
  put_output(io, 1, {F_e});
  put_record(io, {x1, V_s, V_m_d, F_e, u});
}

std::unique_ptr<Architecture> make_efc_architecture() { return std::make_unique<EfcArchitecture>(); }

}  // namespace csc::control
