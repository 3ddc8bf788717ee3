// csc-teleop — EFC-PD on delayed positions (Eq 9.28/9.29).
#include "control/architectures/efc_pd.hpp"

#include "config/number_text.hpp"

#include <cmath>

#include "config/section.hpp"
#include "control/architecture_kit.hpp"
#include "control/loop_analysis.hpp"
#include "control/operator_law.hpp"

namespace csc::control {

namespace {

constexpr int kN = 4;

}  // namespace

EfcPdLoop build_efc_pd_loop(const EfcPdLaw& law, const model::JointModel& mp, const model::JointModel& sp, double k_e,
                            double b_e, double T_ms, double T_sm) {
  if (!(std::isfinite(T_ms) && std::isfinite(T_sm) && T_ms >= 0.0 && T_sm >= 0.0))
    throw design::DesignError("efc_pd loop: link delays must be finite and >= 0");
  auto rhs = [&](const Eigen::VectorXd& z) {
    const Eigen::VectorXd x = z.segment(0, kN), xms = z.segment(kN, kN), xsm = z.segment(2 * kN, kN);
    const double F = z(3 * kN);
    Eigen::VectorXd dx = Eigen::VectorXd::Zero(kN);
    const double u_m = law.master_input(F, xsm(2) - x(0), xsm(3) - x(1));
    dx(0) = x(1);
    dx(1) = mp.a1 * x(0) + mp.a2 * x(1) + mp.b * u_m;
    const double F_e = k_e * x(2) + b_e * x(3);
    const double u_s = law.slave_input(xms(0) - x(2), xms(1) - x(3), F_e);
    dx(2) = x(3);
    dx(3) = sp.a1 * x(2) + sp.a2 * x(3) + sp.b * (u_s - F_e);
    return dx;
  };
  Eigen::VectorXd offset;
  const Eigen::MatrixXd J = probe_affine(rhs, 3 * kN + 1, &offset);
  EfcPdLoop L;
  L.system.A0 = J.leftCols(kN);
  L.system.delayed = {{T_ms, J.middleCols(kN, kN)}, {T_sm, J.middleCols(2 * kN, kN)}};
  L.B = J.col(3 * kN);
  L.c = offset;
  return L;
}

void EfcPdArchitecture::read(const config::Section& d) {
  plants_ = read_analysis_plants(d, "input gain");
  law_.tau_e_gain = d.boolean_or("environment_compensation", true, {"τ_e = F_e in the slave law (Eq 9.29)"}) ? 1.0 : 0.0;
  const config::Section g = d.section("gains", {"PD gains of Eq (9.29) (the thesis' GA values: Eq 9.31)"});
  law_.g.k_pm = g.number("k_pm", {"input/rad", -1e9, 1e9, false, "master P gain on e_m = y_s(t − T) − y_m"});
  law_.g.k_dm = g.number("k_dm", {"input·s/rad", -1e9, 1e9, false, "master D gain"});
  law_.g.k_ps = g.number("k_ps", {"input/rad", -1e9, 1e9, false, "slave P gain on e_s = y_m(t − T) − y_s"});
  law_.g.k_ds = g.number("k_ds", {"input·s/rad", -1e9, 1e9, false, "slave D gain"});
}

void EfcPdArchitecture::solve() { design::validate_efc_pd(law_.g); }

std::vector<RoleTemplate> EfcPdArchitecture::roles() const {
  using K = seam::StreamKind;
  // States travel as a Composite stream: the position as the primary value, the velocity as
  // one extra (full-state) value.
  return bilateral_roles({{"master_state", "csc_efcpd_master_state", K::Composite, 1}},
                         {{"slave_state", "csc_efcpd_slave_state", K::Composite, 1}});
}

LinkDelays EfcPdArchitecture::default_links() const {
  return bilateral_links(plants_.T);
}

DesignReport EfcPdArchitecture::analyse(const LinkDelays& delays, bool with_delay_margin) const {
  DesignReport r;
  r.architecture = name();
  r.theorem = "EFC-PD on delayed positions, Eq (9.28)/(9.29) (the baseline of Figs 9.8/9.9); nothing to solve";
  r.parameters = {{"a_m1", plants_.master.a1, "1/s²"}, {"a_m2", plants_.master.a2, "1/s"}, {"b_m", plants_.master.b, ""},
                  {"a_s1", plants_.slave.a1, "1/s²"},  {"a_s2", plants_.slave.a2, "1/s"},  {"b_s", plants_.slave.b, ""},
                  {"k_e", plants_.k_e, "N·m/rad"},     {"b_e", plants_.b_e, "N·m·s/rad"}, {"T", plants_.T, "s"},
                  {"environment_compensation", law_.tau_e_gain, ""}};
  r.gains = {{"k_pm", law_.g.k_pm, "input/rad"}, {"k_dm", law_.g.k_dm, "input·s/rad"},
             {"k_ps", law_.g.k_ps, "input/rad"}, {"k_ds", law_.g.k_ds, "input·s/rad"}};
  r.solutions = {r.gains};
  r.choice_rule = "given in the trial file (design.gains)";
  const auto [T_ms, T_sm] = analysed_bilateral_delays(delays, r);
  const EfcPdLoop loop = build_efc_pd_loop(law_, plants_.master, plants_.slave, plants_.k_e, plants_.b_e, T_ms, T_sm);
  analyse_loop(loop.system, with_delay_margin, r, 8);
  try {
    const Eigen::VectorXd x = loop_steady_state(loop.system, loop.B + loop.c);
    const double F_e = plants_.k_e * x(2) + plants_.b_e * x(3);
    r.steady_state = {{"x_m1_per_N", x(0), "rad/N"},
                      {"x_s1_per_N", x(2), "rad/N"},
                      {"e_m_per_N", x(0) - x(2), "rad/N"},
                      {"F_e_per_N", F_e, ""},
                      {"F_r_per_N", law_.reflected_force(x(2) - x(0), 0.0), ""}};
  } catch (const design::DesignError& e) {
    r.warnings.push_back(std::string("no steady state for a constant force: ") + e.what() +
                         (law_.tau_e_gain != 0.0 ? " (τ_e = F_e cancels the environment: a common displacement of "
                                                   "master and slave is free)"
                                                 : ""));
  }
  warn_off_design_delay({T_ms, T_sm}, plants_.T, r);
  return r;
}

std::unique_ptr<NodeLaw> EfcPdArchitecture::make_law(const std::string& role, const config::Section& node) const {
  if (role == "operator")
    return make_operator_law(node, 1);
  if (role == "master") return std::make_unique<EfcPdMasterNodeLaw>(law_);
  if (role == "slave") return std::make_unique<EfcPdSlaveNodeLaw>(law_);
  node.fail_here("efc_pd has no role '" + role + "'");
}

std::string EfcPdArchitecture::canonical() const {
  return "efc_pd" + canonical_numbers(plants_) +
         canonical_numbers({law_.tau_e_gain, law_.g.k_pm, law_.g.k_dm, law_.g.k_ps, law_.g.k_ds});
}

const model::JointModel* EfcPdArchitecture::nominal_model(const std::string& role) const {
  return bilateral_model(role, plants_.master, plants_.slave);
}

std::vector<std::string> EfcPdMasterNodeLaw::record_columns() const {
  return {"x_m1", "x_m2", "x_s1_delayed", "e_m_law", "F_m", "F_r", "u_m"};
}

void EfcPdMasterNodeLaw::step(LawStep& io) noexcept {
  const double y = io.device->position[0], v = io.device->velocity[0];
  const double F_m = io.in[0].value(0);
  const double ys_d = io.in[1].value(0), vs_d = io.in[1].value(1);
  const double e = ys_d - y, e_dot = vs_d - v;  // Eq (9.28)
  const double u = law_.master_input(F_m, e, e_dot);
  const double F_r = law_.reflected_force(e, e_dot);
  io.command[0] = u;
  put_output(io, 0, {y, v}, 1);  // the position, then the velocity as an extra value
  put_output(io, 1, {F_r});
  put_record(io, {y, v, ys_d, e, F_m, F_r, u});
}

std::vector<std::string> EfcPdSlaveNodeLaw::record_columns() const {
  return {"x_s1", "x_s2", "x_m1_delayed", "e_s_law", "F_e", "u_s"};
}

void EfcPdSlaveNodeLaw::step(LawStep& io) noexcept {
  const double y = io.device->position[0], v = io.device->velocity[0];
  const double F_e = io.device->force[0];
  const double ym_d = io.in[0].value(0), vm_d = io.in[0].value(1);
  const double e = ym_d - y, e_dot = vm_d - v;
  const double u = law_.slave_input(e, e_dot, F_e);  // Eq (9.29), τ_e = F_e
  io.command[0] = u;
  put_output(io, 0, {y, v}, 1);  // the position, then the velocity as an extra value
  put_record(io, {y, v, ym_d, e, F_e, u});
}

std::unique_ptr<Architecture> make_efc_pd_architecture() { return std::make_unique<EfcPdArchitecture>(); }

}  // namespace csc::control
