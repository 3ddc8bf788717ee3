// csc-teleop — the Ch 9 disturbance-observer CSC architecture: keys, report, node laws.
#include "control/architectures/csc_dob.hpp"

#include "config/number_text.hpp"

#include <cmath>
#include <cstdio>

#include "config/section.hpp"
#include "control/architecture_kit.hpp"
#include "control/loop_analysis.hpp"
#include "control/operator_law.hpp"
#include "design/csc_bilateral.hpp"

namespace csc::control {

namespace {

model::JointModel read_joint(const config::Section& s) {
  model::JointModel m;
  m.a1 = s.number_or("a1", 0.0, {"1/s²", -1e6, 1e6, false, "x2' = a1 x1 + a2 x2 + b u: analysis only (Eq 9.25 linearised)"});
  m.a2 = s.number("a2", {"1/s", -1e6, 1e6, false, "x2' = a1 x1 + a2 x2 + b u: analysis only (= −a_z2 of Eq 9.25)"});
  m.b = s.number("b", {"(rad/s²)/input", -1e6, 1e6, false, "nominal input gain b_z of the observer and law (Eq 9.3)"});
  if (m.b == 0.0) s.fail("b", "the input gain must not be 0");
  return m;
}

design::ObserverPolynomial read_poly(const config::Section& o, const char* key, const char* doc) {
  const std::vector<double> v = o.numbers(key, {"", 0, 1e12, true, doc}, 3, 3);
  design::ObserverPolynomial p{v[0], v[1], v[2]};
  if (!(p[0] * p[1] > p[2]))
    o.fail(key, "s^3 + c0 s^2 + c1 s + c2 is not Hurwitz (needs c0 c1 > c2 and all > 0)");
  return p;
}

using config::g17;

constexpr int kN = 10;  // loop state size

}  // namespace

CscDobMasterLaw make_csc_dob_master_law(const design::CscDobParams& P, const design::CscDobGains& g) noexcept {
  CscDobMasterLaw l;
  l.lambda = P.lambda_m;
  l.k_m = g.k_m;
  l.r_m = g.r_m;
  l.inv_b = 1.0 / P.master.b;
  return l;
}

CscDobSlaveLaw make_csc_dob_slave_law(const design::CscDobParams& P, const design::CscDobGains& g) noexcept {
  CscDobSlaveLaw l;
  l.lambda = P.lambda_s;
  l.k_s = g.k_s;
  l.r_s = g.r_s;
  l.G2 = g.G2;
  l.inv_b = 1.0 / P.slave.b;
  return l;
}

CscDobObserver make_csc_dob_master_observer(const design::CscDobParams& P, const design::CscDobGains& g) noexcept {
  return CscDobObserver(P.master.b, g.L_m);
}

CscDobObserver make_csc_dob_slave_observer(const design::CscDobParams& P, const design::CscDobGains& g) noexcept {
  return CscDobObserver(P.slave.b, g.L_s);
}

CscDobLoop build_csc_dob_loop(const CscDobMasterLaw& ml, const CscDobObserver& mo, const CscDobSlaveLaw& sl,
                              const CscDobObserver& so, const model::JointModel& mp, const model::JointModel& sp,
                              double k_e, double b_e, double T_ms, double T_sm) {
  if (!(std::isfinite(T_ms) && std::isfinite(T_sm) && T_ms >= 0.0 && T_sm >= 0.0))
    throw design::DesignError("csc_dob loop: link delays must be finite and >= 0");
  // z = (x, x(t − T_ms) as the slave sees it, x(t − T_sm) as the master sees it, F_m).
  auto rhs = [&](const Eigen::VectorXd& z) {
    const Eigen::VectorXd x = z.segment(0, kN), xms = z.segment(kN, kN), xsm = z.segment(2 * kN, kN);
    const double F = z(3 * kN);
    Eigen::VectorXd dx = Eigen::VectorXd::Zero(kN);
    // master: plant (0, 1), observer (2, 3, 4)
    const std::array<double, 3> xhm{x(2), x(3), x(4)};
    const std::array<double, 3> xhs_late{xsm(7), xsm(8), xsm(9)};
    const double u_m = ml.input(xhm, sl.composite(xhs_late), F);
    dx(0) = x(1);
    dx(1) = mp.a1 * x(0) + mp.a2 * x(1) + mp.b * u_m;
    const auto dm = mo.derivative(xhm, x(0), u_m);
    dx(2) = dm[0];
    dx(3) = dm[1];
    dx(4) = dm[2];
    // slave: plant (5, 6), observer (7, 8, 9); F_m(t − T_ms) = F_m (constant force)
    const std::array<double, 3> xhs{x(7), x(8), x(9)};
    const std::array<double, 3> xhm_late{xms(2), xms(3), xms(4)};
    const double u_s = sl.input(xhs, ml.composite(xhm_late), F);
    dx(5) = x(6);
    dx(6) = sp.a1 * x(5) + sp.a2 * x(6) + sp.b * (u_s - (k_e * x(5) + b_e * x(6)));
    const auto ds = so.derivative(xhs, x(5), u_s);
    dx(7) = ds[0];
    dx(8) = ds[1];
    dx(9) = ds[2];
    return dx;
  };
  Eigen::VectorXd offset;
  const Eigen::MatrixXd J = probe_affine(rhs, 3 * kN + 1, &offset);
  CscDobLoop L;
  L.system.A0 = J.leftCols(kN);
  L.system.delayed = {{T_ms, J.middleCols(kN, kN)}, {T_sm, J.middleCols(2 * kN, kN)}};
  L.B = J.col(3 * kN);
  L.c = offset;
  return L;
}

void CscDobArchitecture::read(const config::Section& d) {
  params_.master = read_joint(d.section("master", {"master plant model (Eq 9.3/9.25); b = nominal input gain"}));
  params_.slave = read_joint(d.section("slave", {"slave plant model (Eq 9.3/9.25); b = nominal input gain"}));
  const config::Section env = d.section("environment", {"nominal environment F_e = k_e x + b_e ẋ"});
  params_.k_e = env.number("k_e", {"N·m/rad", 0, 1e6, false, "environment stiffness (r_m = k_f k_e)"});
  params_.b_e = env.number_or("b_e", 0.0, {"N·m·s/rad", 0, 1e6, false, "environment damping (analysis only)"});
  params_.k_f = d.number("k_f", {"", -1e6, 1e6, false, "force-feedback gain, r_m = k_f k_e"});
  params_.lambda_m = d.number_or("lambda_m", 1.0, {"1/s", 0, 1e4, true, "s_m = x̂_m2 + λ_m x̂_m1"});
  params_.lambda_s = d.number_or("lambda_s", 1.0, {"1/s", 0, 1e4, true, "s_s = x̂_s2 + λ_s x̂_s1"});
  params_.T = d.number("T_s", {"s", 0, 10, false, "design delay T (Eq 9.9-9.15)"});
  // Eq (9.24): F_r/F_m = b_m r_m / (p (1 + T b_m r_m)) = 1
  p_full_reflection_ = read_pole_or_full_reflection(
      d, "composite-slave pole s = −p (Eq 9.20), or 'full_reflection'",
      [&] { return design::full_reflection_pole(params_.master.b, params_.k_f * params_.k_e, params_.T); }, params_.p);
  params_.q = d.number("q", {"1/s", 0, 1e5, true, "composite-error pole s = −q (Eq 9.20)"});
  if (auto o = d.optional_section("observer", {"extended state observers, Eq (9.21)"})) {
    params_.master_observer = read_poly(*o, "master_poly", "[w2, w1, w0]: s^3 + w2 s^2 + w1 s + w0 (Eq 9.21)");
    params_.slave_observer = read_poly(*o, "slave_poly", "[r2, r1, r0]: s^3 + r2 s^2 + r1 s + r0 (Eq 9.21)");
  }
  given_.read(d, [&](const config::Section& g) {
    design::CscDobGains G;
    read_composite_gains(g, params_.k_f * params_.k_e, G);
    std::array<double, 3> Lm{}, Ls{};
    try {
      Lm = design::csc_dob_observer_gains(params_.master_observer);
      Ls = design::csc_dob_observer_gains(params_.slave_observer);
    } catch (const design::DesignError& e) {
      d.fail("observer", e.what());
    }
    const char* nm[] = {"l_m1", "l_m2", "l_m3"};
    const char* ns[] = {"l_s1", "l_s2", "l_s3"};
    for (int i = 0; i < 3; ++i) {
      G.L_m[static_cast<std::size_t>(i)] =
          g.number_or(nm[i], Lm[static_cast<std::size_t>(i)], {"", -1e12, 1e12, false, "master observer gain (default: from master_poly)"});
      G.L_s[static_cast<std::size_t>(i)] =
          g.number_or(ns[i], Ls[static_cast<std::size_t>(i)], {"", -1e12, 1e12, false, "slave observer gain (default: from slave_poly)"});
    }
    return G;
  });
}

void CscDobArchitecture::solve() {
  design_ = given_or_solved<design::CscDobDesign>(given_, [&] { return design::design_csc_dob(params_); });
}

std::vector<RoleTemplate> CscDobArchitecture::roles() const {
  return three_channel_roles("csc_dob_");
}

LinkDelays CscDobArchitecture::default_links() const {
  return bilateral_links(params_.T);
}

DesignReport CscDobArchitecture::analyse(const LinkDelays& delays, bool with_delay_margin) const {
  DesignReport r;
  r.architecture = name();
  r.theorem = "Ch 9, Eq (9.19)-(9.21): disturbance-observer three-channel CSC (laws Eq 9.9/9.10); loop analysed "
               "on the linear plant models of design.master/slave (Eq 9.25 linearised at rest) and the nominal environment";
  const auto& P = params_;
  r.parameters = {{"a_m1", P.master.a1, "1/s²"}, {"a_m2", P.master.a2, "1/s"}, {"b_m", P.master.b, ""},
                  {"a_s1", P.slave.a1, "1/s²"},  {"a_s2", P.slave.a2, "1/s"},  {"b_s", P.slave.b, ""},
                  {"k_e", P.k_e, "N·m/rad"},     {"b_e", P.b_e, "N·m·s/rad"}, {"k_f", P.k_f, ""},
                  {"lambda_m", P.lambda_m, "1/s"}, {"lambda_s", P.lambda_s, "1/s"}, {"T", P.T, "s"},
                  {"p", P.p, "1/s"},             {"q", P.q, "1/s"},
                  {"w2", P.master_observer[0], "1/s"}, {"w1", P.master_observer[1], "1/s²"}, {"w0", P.master_observer[2], "1/s³"},
                  {"r2", P.slave_observer[0], "1/s"},  {"r1", P.slave_observer[1], "1/s²"},  {"r0", P.slave_observer[2], "1/s³"}};
  auto gains_of = [](const design::CscDobGains& g) {
    return std::vector<Quantity>{{"G2", g.G2, ""},     {"k_m", g.k_m, "1/s"},  {"k_s", g.k_s, "1/s"},
                                 {"r_s", g.r_s, ""},    {"r_m", g.r_m, ""},     {"l_m1", g.L_m[0], "1/s"},
                                 {"l_m2", g.L_m[1], "1/s²"}, {"l_m3", g.L_m[2], "1/s³"}, {"l_s1", g.L_s[0], "1/s"},
                                 {"l_s2", g.L_s[1], "1/s²"}, {"l_s3", g.L_s[2], "1/s³"}};
  };
  r.gains = gains_of(design_.gains);
  report_roots(design_, gains_of, [](const auto& g) { return composite_root_label(g.G2, g.k_m, g.k_s, g.r_s); }, r);
  r.choice_rule = rule_with_search(design_.rule, design_.search);
  if (given_.given()) {
    try {
      const Eigen::Vector4d res = design::csc_dob_residuals(P, design_.gains);
      char b[200];
      std::snprintf(b, sizeof b, "given gains: residuals of Eq (9.19)/(9.20) (Ã21, B̃2, Ã11 + p, Ã22 + q) = %.3g %.3g %.3g %.3g",
                    res(0), res(1), res(2), res(3));
      r.warnings.push_back(b);
    } catch (const design::DesignError& e) {
      r.warnings.push_back(std::string("given gains: ") + e.what());
    }
  }
  if (p_full_reflection_) r.warnings.push_back("p chosen for full force reflection: p = b_m r_m / (1 + T b_m r_m) (Eq 9.24)");

  const auto [T_ms, T_sm] = analysed_bilateral_delays(delays, r);
  const CscDobMasterLaw ml = make_csc_dob_master_law(P, design_.gains);
  const CscDobSlaveLaw sl = make_csc_dob_slave_law(P, design_.gains);
  const CscDobObserver mo = make_csc_dob_master_observer(P, design_.gains);
  const CscDobObserver so = make_csc_dob_slave_observer(P, design_.gains);
  // The loop of the runtime objects on the plant models (linear; Eq 9.25's x sin x term has
  // zero slope at rest, so this is its linearisation there) and the nominal environment.
  const CscDobLoop loop = build_csc_dob_loop(ml, mo, sl, so, P.master, P.slave, P.k_e, P.b_e, T_ms, T_sm);
  analyse_loop(loop.system, with_delay_margin, r, 10);
  const Eigen::VectorXd x = loop_steady_state(loop.system, loop.B + loop.c);
  const std::array<double, 3> xhs{x(7), x(8), x(9)};
  r.steady_state = {{"x_m1_per_N", x(0), "rad/N"},
                    {"x_s1_per_N", x(5), "rad/N"},
                    {"F_e_per_N", P.k_e * x(5) + P.b_e * x(6), ""},
                    {"F_r_per_N", ml.reflected_force(sl.composite(xhs)), ""},
                    {"d_m_hat_per_N", x(4), "rad/s²/N"},
                    {"d_s_hat_per_N", x(9), "rad/s²/N"},
                    {"F_r_over_F_m_closed_form", design::csc_dob_reflected_force_ratio(P), ""}};
  warn_off_design_delay({T_ms, T_sm}, P.T, r);
  return r;
}

std::unique_ptr<NodeLaw> CscDobArchitecture::make_law(const std::string& role, const config::Section& node) const {
  if (role == "operator")
    return make_operator_law(node, 1);
  if (role == "master")
    return std::make_unique<CscDobMasterNodeLaw>(make_csc_dob_master_law(params_, design_.gains),
                                                 make_csc_dob_master_observer(params_, design_.gains));
  if (role == "slave")
    return std::make_unique<CscDobSlaveNodeLaw>(make_csc_dob_slave_law(params_, design_.gains),
                                                make_csc_dob_slave_observer(params_, design_.gains));
  node.fail_here("csc_dob has no role '" + role + "'");
}

std::string CscDobArchitecture::canonical() const {
  const auto& P = params_;
  const auto& g = design_.gains;
  std::string c = "csc_dob";
  for (double v : {P.master.a1, P.master.a2, P.master.b, P.slave.a1, P.slave.a2, P.slave.b, P.k_e, P.b_e, P.k_f,
                   P.lambda_m, P.lambda_s, P.T, P.p, P.q, g.G2, g.k_m, g.k_s, g.r_s, g.r_m, g.L_m[0], g.L_m[1],
                   g.L_m[2], g.L_s[0], g.L_s[1], g.L_s[2]})
    c += ":" + g17(v);
  return c;
}

const model::JointModel* CscDobArchitecture::nominal_model(const std::string& role) const {
  return bilateral_model(role, params_.master, params_.slave);
}

std::vector<std::string> CscDobMasterNodeLaw::record_columns() const {
  return {"x_m1", "x_m2", "x_m1_hat", "x_m2_hat", "d_m_hat", "s_m", "s_s_delayed", "F_m", "F_r", "u_m"};
}

void CscDobMasterNodeLaw::step(LawStep& io) noexcept {
  const double x1 = io.device->position[0], x2 = io.device->velocity[0];
  obs_.update(io.t_s, x1);  // Eq (9.6): position only
  const double F_m = io.in[0].value(0);
  const double s_s_d = io.in[1].value(0);
  const double s_m = law_.composite(obs_.x);
  const double u = law_.input(obs_.x, s_s_d, F_m);  // Eq (9.9)
  obs_.hold_input(u);
  const double F_r = law_.reflected_force(s_s_d);
  io.command[0] = u;
  put_output(io, 0, {s_m});
  put_output(io, 1, {F_m});
  put_output(io, 2, {F_r});
  put_record(io, {x1, x2, obs_.position(), obs_.velocity(), obs_.disturbance(), s_m, s_s_d, F_m, F_r, u});
}

std::vector<std::string> CscDobSlaveNodeLaw::record_columns() const {
  return {"x_s1", "x_s2", "x_s1_hat", "x_s2_hat", "d_s_hat", "s_s", "s_m_delayed", "F_m_delayed", "F_e", "u_s"};
}

void CscDobSlaveNodeLaw::step(LawStep& io) noexcept {
  const double x1 = io.device->position[0], x2 = io.device->velocity[0];
  obs_.update(io.t_s, x1);
  const double s_m_d = io.in[0].value(0);
  const double F_m_d = io.in[1].value(0);
  const double s_s = law_.composite(obs_.x);
  const double u = law_.input(obs_.x, s_m_d, F_m_d);  // Eq (9.10)
  obs_.hold_input(u);
  io.command[0] = u;
  put_output(io, 0, {s_s});
  // the environment force the device measures (io.device->force[0])
  put_record(io, {x1, x2, obs_.position(), obs_.velocity(), obs_.disturbance(), s_s, s_m_d, F_m_d, io.device->force[0], u});
}

std::unique_ptr<Architecture> make_csc_dob_architecture() { return std::make_unique<CscDobArchitecture>(); }

}  // namespace csc::control
