#include "control/architectures/rbfnn.hpp"

#include <algorithm>
#include <complex>

#include "config/section.hpp"
#include "control/architecture_kit.hpp"
#include "control/architectures/sc_standard.hpp"
#include "control/loop_analysis.hpp"
#include "control/operator_law.hpp"

namespace csc::control {

namespace {

RbfnnGains read_side(const config::Section& s) {
  RbfnnGains g;
  g.l = s.number("l", {"input·s/rad", 0, 1e6, false, "l_z: gain on the sliding variable s_z (Eq 3.25)"});
  g.k = s.number("k_surface", {"1/s", 0, 1e6, true, "k_z: s_z = ė_z + k_z e_z (Eq 3.25; not the SC gain K_m)"});
  g.eta = s.number("eta", {"input", 0, 1e6, false, "η_z: switching gain of sat(s_z/φ) (Eq 3.25)"});
  g.delta = s.number("delta", {"", 0, 1e6, true, "δ_z: weight adaptation Ŵ' = s h / δ (Eq 3.25)"});
  return g;
}

model::JointModel read_joint(const config::Section& s) {
  model::JointModel m;
  m.a1 = s.number_or("a1", 0.0, {"1/s²", -1e6, 1e6, false, "x2' = a1 x1 + a2 x2 + b u (Eq 6.1)"});
  m.a2 = s.number("a2", {"1/s", -1e6, 1e6, false, "x2' = a1 x1 + a2 x2 + b u (Eq 6.1)"});
  m.b = s.number("b", {"(rad/s²)/input", -1e6, 1e6, false, "input gain, non-zero"});
  if (m.b == 0.0) s.fail("b", "the input gain must not be 0");
  return m;
}

}  // namespace

std::unique_ptr<Architecture> make_rbfnn_architecture() { return std::make_unique<RbfnnArchitecture>(); }

void RbfnnArchitecture::read(const config::Section& d) {
  p_.T = d.number("T_s", {"s", 0, 10, false, "default injected delay of both master–slave links (the laws do not use it)"});
  p_.k_f = d.number("k_f", {"", -1e6, 1e6, false, "reflected force F_r = k_f F̂_e(t − T)"});
  p_.master.g = read_side(d.section("master", {"master parameters of Eq (3.25)"}));
  p_.slave.g = read_side(d.section("slave", {"slave parameters of Eq (3.25)"}));
  const config::Section net = d.section("network", {"radial basis function network (Eq 3.26: n = 5, C_i = −1:0.5:1, b_j = 0.5)"});
  const std::vector<double> c = net.numbers("centres", {"rad, rad/s", -1e6, 1e6, false, "node centres c_j (used for x1 and x2)"},
                                            1, kRbfnnMaxNodes);
  RbfnnNetwork N;
  N.nodes = static_cast<int>(c.size());
  for (std::size_t j = 0; j < c.size(); ++j) N.centre[j] = c[j];
  N.width = net.number("width", {"rad", 0, 1e6, true, "b_j: Gaussian width"});
  p_.master.net = p_.slave.net = N;
  p_.master.phi = p_.slave.phi =
      d.number("boundary_layer", {"1/s·rad", 0, 1e6, false, "φ: sgn(s) → sat(s/φ) (Eq 3.26's sat = ±0.05); 0: sgn"});
  p_.tau_f = d.number_or("force_filter_tau_s", 0.0, {"s", 0, 10, false, "τ_f: low-pass time constant on the measured F_e"});
  const config::Section t = d.section("trajectory", {"trajectory creators M_r x'' + C_r x' + G_r x = input (Eq 3.26)"});
  p_.creator.M = t.number("M_r", {"input·s²/rad", 0, 1e6, true, "creator inertia"});
  p_.creator.C = t.number("C_r", {"input·s/rad", 0, 1e6, false, "creator damping"});
  p_.creator.G = t.number("G_r", {"input/rad", 0, 1e6, true, "creator stiffness (master: F_m/G_r at rest)"});
  p_.force_feedback = t.number_or("force_feedback", 0.0, {"", 0, 1e3, false,
                                                          "c_fb: the master creator's input is F_m − c_fb F_r"});
  p_.cancel_environment = d.boolean_or("cancel_environment", true, {"τ_s = −F_e from the slave's force channel (Eq 3.25's −τ_s)"});
  const config::Section a = d.section("analysis_plants", {"models for the stability report (the laws do not use them)"});
  p_.analysis_master = read_joint(a.section("master", {"master model, Eq 6.1 form"}));
  p_.analysis_slave = read_joint(a.section("slave", {"slave model, Eq 6.1 form"}));
  const config::Section e = a.section("environment", {"environment F_e = k_e x + b_e ẋ"});
  p_.k_e = e.number("k_e", {"input/rad", 0, 1e6, false, "stiffness"});
  p_.b_e = e.number_or("b_e", 0.0, {"input·s/rad", 0, 1e6, false, "damping"});
}

std::vector<RoleTemplate> RbfnnArchitecture::roles() const {
  using K = seam::StreamKind;
  return bilateral_roles({{"master_state", "csc_master_state", K::Composite, 2}},
                         {{"slave_force", "csc_slave_force", K::Force, 1}});
}

LinkDelays RbfnnArchitecture::default_links() const {
  return bilateral_links(p_.T);
}

DesignReport RbfnnArchitecture::analyse(const LinkDelays& delays, bool with_delay_margin) const {
  DesignReport r;
  r.architecture = name();
  r.theorem = "RBFNN tele-controller, Eq (3.25)/(3.26) (comparison baseline of Fig 3.6): nothing to solve";
  const auto& m = p_.master;
  const auto& s = p_.slave;
  r.parameters = {{"k_f", p_.k_f, ""},          {"M_r", p_.creator.M, ""},        {"C_r", p_.creator.C, ""},
                  {"G_r", p_.creator.G, ""},    {"force_feedback", p_.force_feedback, ""},
                  {"tau_f", p_.tau_f, "s"},     {"boundary_layer", m.phi, ""},    {"nodes", double(m.net.nodes), ""},
                  {"width", m.net.width, ""},   {"T", p_.T, "s"}};
  r.gains = {{"l_m", m.g.l, ""},   {"k_m_surface", m.g.k, "1/s"}, {"eta_m", m.g.eta, ""}, {"delta_m", m.g.delta, ""},
             {"l_s", s.g.l, ""},   {"k_s_surface", s.g.k, "1/s"}, {"eta_s", s.g.eta, ""}, {"delta_s", s.g.delta, ""}};
  r.solutions = {r.gains};
  r.choice_rule = "the printed parameters (Eq 3.26); no design conditions";
  const auto [T_ms, T_sm] = analysed_bilateral_delays(delays, r);

  // Linearization at rest with frozen weights Ŵ = 0 and |s| < φ (sat linear), built by a small
  // probe of the runtime law objects on the analysis plants:
  // z = [x_m1, x_m2, x_r, v_r, x_s1, x_s2, x_d, v_d, F̂_e (only with the filter, τ_f > 0)].
  const auto& pm = p_.analysis_master;
  const auto& ps = p_.analysis_slave;
  const bool filt = p_.tau_f > 0;
  const int dim = filt ? 9 : 8;
  const std::array<double, kRbfnnMaxNodes> W0{};
  auto Fe_of = [&](const Eigen::VectorXd& z) { return p_.k_e * z(4) + p_.b_e * z(5); };
  const ScLoopRhs rhs = [&](const Eigen::VectorXd& z, const Eigen::VectorXd& z_ms, const Eigen::VectorXd& z_sm, double F) {
    Eigen::VectorXd dz(dim);
    const double F_r = p_.k_f * (filt ? z_sm(8) : Fe_of(z_sm));  // k_f F̂_e(t − T_sm)
    const double um = m.input(z(0), z(1), z(2), z(3), W0.data(), 0.0);
    dz(0) = z(1);
    dz(1) = pm.a1 * z(0) + pm.a2 * z(1) + pm.b * um;
    p_.creator.derivative(z(2), z(3), F - p_.force_feedback * F_r, dz(2), dz(3));
    const double Fe = Fe_of(z);
    const double us = s.input(z(4), z(5), z(6), z(7), W0.data(), p_.cancel_environment ? -Fe : 0.0);
    dz(4) = z(5);
    dz(5) = ps.a1 * z(4) + ps.a2 * z(5) + ps.b * (us - Fe);
    p_.creator.derivative(z(6), z(7), p_.creator.G * z_ms(0), dz(6), dz(7));  // x_m1(t − T_ms)
    if (filt) dz(8) = (Fe - z(8)) / p_.tau_f;
    return dz;
  };
  // Probe inside the linear region of sat(s/φ): |s| ≤ (1 + k) · scale < φ.
  const double kmax = std::max(m.g.k, s.g.k);
  const double scale = m.phi > 0 ? 0.2 * m.phi / (1.0 + kmax) : 1.0;
  ScProbedLoop loop = sc_probe_loop(rhs, dim, T_ms, T_sm, scale);
  // Without force feedback into the master's creator the delayed terms only feed forward
  // (master → slave creator, slave → operator display): det Δ(s) does not depend on the
  // delays and the spectrum is that of the delay-free loop. Checked numerically, then the
  // delay-free loop is analysed (the collocation of a delay that cannot act is both slow and
  // pointless with the creators' repeated poles).
  {
    design::DelaySystem folded;
    folded.A0 = loop.system.A0;
    for (const auto& d : loop.system.delayed) folded.A0 += d.A;
    bool independent = true;
    for (const std::complex<double> z : {std::complex<double>(0.3, 1.7), {-1.1, 4.2}, {2.5, -0.4}, {-7.0, 13.0}}) {
      const auto a = design::characteristic_determinant(loop.system, z), b = design::characteristic_determinant(folded, z);
      if (std::abs(a - b) > 1e-9 * std::max(1.0, std::abs(b))) independent = false;
    }
    if (independent) {
      loop.system = folded;
      r.warnings.push_back("the delayed signals only feed forward (no force feedback into the master's trajectory "
                           "creator): the characteristic equation does not depend on the delays, so the delay-free "
                           "loop was analysed (delay margin unbounded)");
    }
  }
  analyse_loop(loop.system, with_delay_margin, r);
  const Eigen::VectorXd x = loop_steady_state(loop.system, loop.B + loop.c);
  r.steady_state = {{"x_m1_per_N", x(0), "rad/N"}, {"x_s1_per_N", x(4), "rad/N"},
                    {"F_e_per_N", Fe_of(x), ""}, {"F_r_per_N", p_.k_f * Fe_of(x), ""}};
  r.warnings.push_back("RBFNN: the report is the linearization at rest with frozen weights (Ŵ = 0) and the "
                       "saturation unsaturated (|s| < φ), on design.analysis_plants; the adaptation and the "
                       "switching term are not analysed");
  if (m.phi <= 0.0) r.warnings.push_back("boundary_layer = 0: sgn(s) has no linearization; its term is left out of the report");
  return r;
}

std::unique_ptr<NodeLaw> RbfnnArchitecture::make_law(const std::string& role, const config::Section& node) const {
  if (role == "operator")
    return make_operator_law(node, 1);
  if (role == "master") return std::make_unique<RbfnnMasterNodeLaw>(p_);
  if (role == "slave") return std::make_unique<RbfnnSlaveNodeLaw>(p_);
  node.fail_here("rbfnn has no role '" + role + "'");
}

std::string RbfnnArchitecture::canonical() const {
  std::vector<double> v{p_.T, p_.k_f, p_.creator.M, p_.creator.C, p_.creator.G, p_.force_feedback, p_.tau_f,
                        p_.cancel_environment ? 1.0 : 0.0, p_.master.phi, p_.master.net.width,
                        static_cast<double>(p_.master.net.nodes)};
  for (int j = 0; j < p_.master.net.nodes; ++j) v.push_back(p_.master.net.centre[static_cast<std::size_t>(j)]);
  for (const RbfnnLaw* l : {&p_.master, &p_.slave})
    for (double x : {l->g.l, l->g.k, l->g.eta, l->g.delta}) v.push_back(x);
  for (const model::JointModel* j : {&p_.analysis_master, &p_.analysis_slave})
    for (double x : {j->a1, j->a2, j->b}) v.push_back(x);
  v.push_back(p_.k_e);
  v.push_back(p_.b_e);
  return "rbfnn" + sc_canonical_numbers(v);
}

// Nothing to solve: the gains are the printed parameters (Eq 3.25/3.26).
void RbfnnArchitecture::solve() {}

const model::JointModel* RbfnnArchitecture::nominal_model(const std::string& role) const {
  return bilateral_model(role, p_.analysis_master, p_.analysis_slave);
}

// ---------------------------------------------------------------------------------------
// Node laws. Per period: advance the internal states (creator, weights, filter) over the
// elapsed time with last period's inputs held, then evaluate the law on this period's
// measurement.

std::vector<std::string> RbfnnMasterNodeLaw::record_columns() const {
  return {"x_m1", "x_m2", "x_m1_ref", "s_m", "W_m_hat", "F_m", "F_r", "u_m", "e_m"};
}

void RbfnnMasterNodeLaw::step(LawStep& io) noexcept {
  const double x1 = io.device->position[0], x2 = io.device->velocity[0];
  const auto& L = p_.master;
  if (!started_) {
    x_r_ = x1;
    v_r_ = 0.0;
    started_ = true;
  } else {
    const double dt = io.t_s - t_prev_;
    if (dt > 0) {
      p_.creator.advance(x_r_, v_r_, in_prev_, dt);
      std::array<double, kRbfnnMaxNodes> dW{};
      L.weight_rate(x1_prev_, x2_prev_, s_prev_, dW.data());
      for (int j = 0; j < L.net.nodes; ++j) W_[static_cast<std::size_t>(j)] += dt * dW[static_cast<std::size_t>(j)];
    }
  }
  const double F_m = io.in[0].value(0);
  const double F_r = p_.k_f * io.in[1].value(0);  // k_f F̂_e(t − T)
  const double s = L.surface(x1, x2, x_r_, v_r_);
  const double u = L.input(x1, x2, x_r_, v_r_, W_.data(), 0.0);  // Eq (3.25), τ_m = 0
  in_prev_ = F_m - p_.force_feedback * F_r;
  s_prev_ = s;
  x1_prev_ = x1;
  x2_prev_ = x2;
  t_prev_ = io.t_s;
  io.command[0] = u;
  put_output(io, 0, {x1, x2});
  put_output(io, 1, {F_r});
  double w2 = 0.0;
  for (int j = 0; j < L.net.nodes; ++j) w2 += W_[static_cast<std::size_t>(j)] * W_[static_cast<std::size_t>(j)];
  put_record(io, {x1, x2, x_r_, s, std::sqrt(w2), F_m, F_r, u, x_r_ - x1});
}

std::vector<std::string> RbfnnSlaveNodeLaw::record_columns() const {
  return {"x_s1", "x_s2", "x_m1_delayed", "x_s1_ref", "s_s", "W_s_hat", "F_e", "F_e_filtered", "u_s", "e_x1"};
}

void RbfnnSlaveNodeLaw::step(LawStep& io) noexcept {
  const double x1 = io.device->position[0], x2 = io.device->velocity[0];
  const double F_e = io.device->force[0];
  const auto& L = p_.slave;
  if (!started_) {
    x_d_ = x1;
    v_d_ = 0.0;
    F_f_ = F_e;
    started_ = true;
  } else {
    const double dt = io.t_s - t_prev_;
    if (dt > 0) {
      p_.creator.advance(x_d_, v_d_, in_prev_, dt);
      std::array<double, kRbfnnMaxNodes> dW{};
      L.weight_rate(x1_prev_, x2_prev_, s_prev_, dW.data());
      for (int j = 0; j < L.net.nodes; ++j) W_[static_cast<std::size_t>(j)] += dt * dW[static_cast<std::size_t>(j)];
      // First-order filter of F_e, exact for the held input.
      F_f_ = p_.tau_f > 0 ? F_prev_ + (F_f_ - F_prev_) * std::exp(-dt / p_.tau_f) : F_e;
    }
  }
  if (p_.tau_f <= 0) F_f_ = F_e;
  const double xm_d = io.in[0].value(0);
  const double s = L.surface(x1, x2, x_d_, v_d_);
  const double tau = p_.cancel_environment ? -F_e : 0.0;  // τ_s: the contact torque on the slave
  const double u = L.input(x1, x2, x_d_, v_d_, W_.data(), tau);  // Eq (3.25)
  in_prev_ = p_.creator.G * xm_d;
  s_prev_ = s;
  x1_prev_ = x1;
  x2_prev_ = x2;
  F_prev_ = F_e;
  t_prev_ = io.t_s;
  io.command[0] = u;
  put_output(io, 0, {F_f_});
  double w2 = 0.0;
  for (int j = 0; j < L.net.nodes; ++j) w2 += W_[static_cast<std::size_t>(j)] * W_[static_cast<std::size_t>(j)];
  put_record(io, {x1, x2, xm_d, x_d_, s, std::sqrt(w2), F_e, F_f_, u, xm_d - x1});
}

}  // namespace csc::control
