#include "control/architectures/csc_mdof.hpp"

#include "config/number_text.hpp"

#include <algorithm>
#include <array>
#include <complex>
#include <cmath>
#include <functional>
#include <limits>
#include <random>

#include "config/section.hpp"
#include "control/architecture_kit.hpp"
#include "control/loop_analysis.hpp"
#include "control/operator_law.hpp"
#include "model/two_link_arm_keys.hpp"

namespace csc::control {

namespace {

constexpr int kJoints = 2;  // two-link arms (Eq 8.1-8.4)

using config::g17;

// One number for every joint, or a list of one per joint.
Eigen::VectorXd per_joint(const config::Section& s, const char* key, const config::NumberSpec& spec) {
  const std::vector<double> v = s.numbers(key, spec, 1, kJoints, true);
  if (v.size() == 1) return Eigen::VectorXd::Constant(kJoints, v[0]);
  if (v.size() != static_cast<std::size_t>(kJoints))
    s.fail(key, "expected one number for every joint or a list of " + std::to_string(kJoints));
  return Eigen::Map<const Eigen::VectorXd>(v.data(), kJoints);
}

Eigen::VectorXd per_joint_or(const config::Section& s, const char* key, double fallback, const config::NumberSpec& spec) {
  if (!s.has(key)) {
    s.number_or(key, fallback, spec);  // records the key and its default in the schema
    return Eigen::VectorXd::Constant(kJoints, fallback);
  }
  return per_joint(s, key, spec);
}

std::string jname(const char* base, int j) { return std::string(base) + "_" + std::to_string(j + 1); }

Vec2 v2(const Eigen::VectorXd& v) { return Vec2(v(0), v(1)); }

Vec2 in2(const LawInput& in) { return Vec2(in.value(0), in.value(1)); }

void put2(seam::Sample& s, const Vec2& v) {
  s.n = 2;
  s.n_extra = 0;
  s.v[0] = v(0);
  s.v[1] = v(1);
}

// The loop of diagonal gains on cancelled arms is block diagonal per joint (checked): each
// joint's 4-state loop [q_m, q_m', q_s, q_s'] is analysed with analyse_loop and the results
// merged (the spectrum of the whole loop is the union; the margin the smallest). A coupled
// loop is analysed whole.
void analyse_joint_loops(const design::DelaySystem& sys, bool with_margin, DesignReport& r) {
  auto index = [](int j) { return std::array<int, 4>{j, 2 + j, 4 + j, 6 + j}; };
  double coupling = 0.0, size = 0.0;
  auto scan = [&](const Eigen::MatrixXd& A) {
    size = std::max(size, A.cwiseAbs().maxCoeff());
    for (int j = 0; j < kJoints; ++j)
      for (int i = 0; i < kJoints; ++i)
        if (i != j)
          for (int a : index(j))
            for (int b : index(i)) coupling = std::max(coupling, std::abs(A(a, b)));
  };
  scan(sys.A0);
  for (const auto& d : sys.delayed) scan(d.A);
  if (sys.A0.rows() != 4 * kJoints || coupling > 1e-12 * (1.0 + size)) {
    analyse_loop(sys, with_margin, r);
    return;
  }
  std::vector<DesignReport> parts(kJoints);
  for (int j = 0; j < kJoints; ++j) {
    const auto ix = index(j);
    auto block = [&](const Eigen::MatrixXd& A) {
      Eigen::MatrixXd B(4, 4);
      for (int a = 0; a < 4; ++a)
        for (int b = 0; b < 4; ++b) B(a, b) = A(ix[static_cast<std::size_t>(a)], ix[static_cast<std::size_t>(b)]);
      return B;
    };
    design::DelaySystem sj;
    sj.A0 = block(sys.A0);
    for (const auto& d : sys.delayed) sj.delayed.push_back({d.tau, block(d.A)});
    analyse_loop(sj, with_margin, parts[static_cast<std::size_t>(j)]);
  }
  // Merge: union of the spectra (rightmost first), the worst verdicts, the smallest margin.
  auto by_real = [](std::complex<double> a, std::complex<double> b) {
    return a.real() != b.real() ? a.real() > b.real() : a.imag() > b.imag();
  };
  r.taylor_poles.clear();
  r.delayed_roots.clear();
  double taylor_abscissa = -INFINITY;
  r.spectral_abscissa = -INFINITY;
  r.delay_margin_computed = with_margin;
  r.delay_margin_unbounded = true;
  r.delay_margin_factor = INFINITY;
  r.delay_margin_complete = true;
  for (const auto& p : parts) {
    r.taylor_poles.insert(r.taylor_poles.end(), p.taylor_poles.begin(), p.taylor_poles.end());
    r.delayed_roots.insert(r.delayed_roots.end(), p.delayed_roots.begin(), p.delayed_roots.end());
    for (const auto& z : p.taylor_poles) taylor_abscissa = std::max(taylor_abscissa, z.real());
    r.spectral_abscissa = std::max(r.spectral_abscissa, p.spectral_abscissa);
    if (with_margin) {
      r.delay_margin_unbounded = r.delay_margin_unbounded && p.delay_margin_unbounded;
      r.delay_margin_factor = std::min(r.delay_margin_factor, p.delay_margin_factor);
      r.delay_margin_complete = r.delay_margin_complete && p.delay_margin_complete;
    }
  }
  if (!with_margin) {
    r.delay_margin_unbounded = false;
    r.delay_margin_factor = 0.0;
  }
  std::sort(r.taylor_poles.begin(), r.taylor_poles.end(), by_real);
  std::sort(r.delayed_roots.begin(), r.delayed_roots.end(), by_real);
  if (r.delayed_roots.size() > 8) r.delayed_roots.resize(8);
  const design::Verdict tv = design::verdict(taylor_abscissa, kLoopVerdictTol);
  const design::Verdict dv = design::verdict(r.spectral_abscissa, kLoopVerdictTol);
  r.taylor_verdict = design::to_string(tv);
  r.delayed_verdict = design::to_string(dv);
  r.truly_unstable = tv == design::Verdict::Stable && dv != design::Verdict::Stable;
  if (r.truly_unstable) r.warnings.push_back("Taylor model stable, true delayed loop NOT stable at the analysed delays");
  if (!r.delay_margin_complete)
    r.warnings.push_back("delay margin search stopped at its work limit for a joint: only factors up to x" +
                         std::to_string(r.delay_margin_factor) + " were verified");
}

}  // namespace

std::unique_ptr<Architecture> make_csc_mdof_architecture() { return std::make_unique<CscMdofArchitecture>(); }

// ---------------------------------------------------------------------------------------
// The loop the laws make, by probing them (independent of the design equations).

CscMdofLoop build_csc_mdof_loop(const CscMdofMasterLaw& master, const CscMdofSlaveLaw& slave,
                                const model::TwoLinkArmModel& ma, const model::TwoLinkArmModel& sa, const Vec2& env_k,
                                const Vec2& env_b, double T_ms, double T_sm) {
  if (!(std::isfinite(T_ms) && std::isfinite(T_sm) && T_ms >= 0.0 && T_sm >= 0.0))
    throw design::DesignError("csc_mdof loop: link delays must be finite and >= 0");
  // z = [x (8), x(t − T_ms) (8), x(t − T_sm) (8), F_m (2)], x = [q_m, q_m', q_s, q_s'].
  constexpr int nz = 26;
  const std::function<Eigen::VectorXd(const Eigen::VectorXd&)> f = [&](const Eigen::VectorXd& z) {
    const Vec2 qm = z.segment<2>(0), qdm = z.segment<2>(2), qs = z.segment<2>(4), qds = z.segment<2>(6);
    const Vec2 qm_d = z.segment<2>(8), qdm_d = z.segment<2>(10);    // master state, T_ms ago
    const Vec2 qs_d = z.segment<2>(20), qds_d = z.segment<2>(22);   // slave state, T_sm ago
    const Vec2 F = z.segment<2>(24);
    // Master: the node commands u_m + F_m (the operator's torque of Eq 8.1).
    const Vec2 u_m = master.input(qm, qdm, slave.composite(qs_d, qds_d), F);
    const Vec2 qddm = ma.acceleration(qm, qdm, u_m + F);
    // Slave: the environment torque is measured (force channel) and cancelled.
    const Vec2 F_e = env_k.cwiseProduct(qs) + env_b.cwiseProduct(qds);
    const Vec2 u_s = slave.input(qs, qds, F_e, master.composite(qm_d, qdm_d), F);
    const Vec2 qdds = sa.acceleration(qs, qds, u_s - F_e);
    Eigen::VectorXd dx(8);
    dx << qdm, qddm, qds, qdds;
    return dx;
  };
  CscMdofLoop L;
  Eigen::VectorXd c;
  const Eigen::MatrixXd J = probe_affine(f, nz, &c);
  L.system.A0 = J.leftCols(8);
  L.system.delayed = {{T_ms, J.middleCols(8, 8)}, {T_sm, J.middleCols(16, 8)}};
  L.B = J.rightCols(2);
  L.c = c;
  // Exactly linear when the cancellation is exact: check at random states (up to ±1.5 rad,
  // ±2 rad/s, ±2 N·m), relative to the size of the derivative.
  std::mt19937_64 rng(8);
  std::uniform_real_distribution<double> u(-1.0, 1.0);
  for (int k = 0; k < 16; ++k) {
    Eigen::VectorXd z(nz);
    for (int i = 0; i < nz; ++i) z(i) = (i % 8 < 2 && i < 24 ? 1.5 : 2.0) * u(rng);
    const Eigen::VectorXd d = f(z) - (J * z + c);
    L.nonlinearity = std::max(L.nonlinearity, d.cwiseAbs().maxCoeff() / (1.0 + f(z).cwiseAbs().maxCoeff()));
  }
  // Reduction to Z = Tz (S_m, S_s), S = q' + Λ q: Â = C_Z A C_Z⁺ and the residual C_Z A − Â C_Z.
  Eigen::MatrixXd CS = Eigen::MatrixXd::Zero(4, 8);
  for (int j = 0; j < 2; ++j) {
    CS(j, j) = master.lambda(j);
    CS(j, 2 + j) = 1.0;
    CS(2 + j, 4 + j) = slave.lambda(j);
    CS(2 + j, 6 + j) = 1.0;
  }
  Eigen::MatrixXd Tz = Eigen::MatrixXd::Zero(4, 4);
  Tz.topLeftCorner(2, 2).setIdentity();
  Tz.bottomLeftCorner(2, 2).setIdentity();
  Tz.bottomRightCorner(2, 2) = -Eigen::Matrix2d::Identity();
  const Eigen::MatrixXd CZ = Tz * CS;
  const Eigen::MatrixXd CZp = CZ.transpose() * (CZ * CZ.transpose()).inverse();
  auto reduce = [&](const Eigen::MatrixXd& A) {
    const Eigen::MatrixXd Ah = CZ * A * CZp;
    L.reduction_residual = std::max(L.reduction_residual, (CZ * A - Ah * CZ).cwiseAbs().maxCoeff());
    return Ah;
  };
  L.composite.A = reduce(L.system.A0);
  L.composite.A_ms = reduce(L.system.delayed[0].A);
  L.composite.A_sm = reduce(L.system.delayed[1].A);
  return L;
}

// ---------------------------------------------------------------------------------------
// Architecture

void CscMdofArchitecture::read(const config::Section& d) {
  master_arm_ = model::read_two_link_arm(
      d.section("master_arm", {"NOMINAL master arm of Eq 8.1-8.4 (the cancellation terms of Eq 8.9/8.21)"}));
  slave_arm_ = model::read_two_link_arm(
      d.section("slave_arm", {"NOMINAL slave arm of Eq 8.1-8.4 (the cancellation terms of Eq 8.10/8.22)"}));
  auto& P = params_;
  P.B_m = per_joint(d, "B_m", {"rad/(s²·N·m)", -1e6, 1e6, false,
                               "per joint: composite master input gain of Eq 8.11 (a design choice; Sec 8.2: 0.2)"});
  P.B_s = per_joint(d, "B_s", {"rad/(s²·N·m)", -1e6, 1e6, false,
                               "per joint: composite slave input gain of Eq 8.12, non-zero (Sec 8.2: 1)"});
  for (int j = 0; j < kJoints; ++j)
    if (P.B_s(j) == 0.0) d.fail("B_s", "must not be 0 (Eq 8.19 uses B_s⁻¹)");
  const config::Section env = d.section("environment", {"nominal environment per joint: R_m = K_f K_e"});
  P.k_e = per_joint(env, "k_e", {"N·m/rad", 0, 1e6, false, "per joint nominal environment stiffness"});
  P.k_f = per_joint(d, "k_f", {"", -1e6, 1e6, false, "per joint force-feedback gain, R_m = K_f K_e"});
  P.lambda_m = per_joint_or(d, "lambda_m", 1.0, {"1/s", 0, 1e4, true, "per joint: S_m = q_m' + Λ_m q_m (Eq 8.5)"});
  P.lambda_s = per_joint_or(d, "lambda_s", 1.0, {"1/s", 0, 1e4, true, "per joint: S_s = q_s' + Λ_s q_s (Eq 8.6)"});
  P.p = per_joint(d, "p", {"1/s", 0, 1e5, true, "per joint: P = diag(p), composite-master poles −p (Eq 8.19)"});
  P.q = per_joint(d, "q", {"1/s", 0, 1e5, true, "per joint: Q = diag(q), composite-error poles −q (Eq 8.19)"});
  P.T = d.number("T_s", {"s", 0, 10, false, "design one-way delay (Theorem 8.3's LMI is delay independent)"});
  const std::string lmi = d.choice_or("lmi", P.T > 0 ? "required" : "report", {"required", "report"},
                                      {"required: an infeasible Eq 8.24 is a design error (default when T_s > 0, Remark "
                                       "8.2); report: a warning"});
  lmi_required_ = lmi == "required";
  given_.read(d, [&](const config::Section& g) {
    const config::NumberSpec any{"", -1e9, 1e9, false, "gain"};
    design::CscMdofGains G;
    G.K_m.resize(kJoints);
    G.K_s.resize(kJoints);
    G.R_s.resize(kJoints);
    G.G2.resize(kJoints);
    G.R_m.resize(kJoints);
    for (int j = 0; j < kJoints; ++j) {
      G.K_m(j) = g.number(jname("K_m", j), any);
      G.K_s(j) = g.number(jname("K_s", j), any);
      G.R_s(j) = g.number(jname("R_s", j), any);
      G.G2(j) = g.number(jname("G2", j), any);
      G.R_m(j) = g.number_or(jname("R_m", j), P.k_f(j) * P.k_e(j), {"", -1e9, 1e9, false, "default k_f k_e"});
    }
    return G;
  }, "explicit gains per joint (the report's names): Theorem 8.1 is not solved");
}

void CscMdofArchitecture::solve() {
  if (given_.given()) {
    design_ = design::analyse_csc_mdof_gains(params_, given_.value());
    design_.rule = "given in the trial file (design.gains); Theorem 8.1 was not solved";
  } else {
    design_ = design::design_csc_mdof(params_);
  }
  if (lmi_required_ && !design_.lmi.feasible)
    throw design::DesignError("Theorem 8.3: the delay-independent LMI (Eq 8.24) is not satisfied by these gains: " +
                              design_.lmi.reason + " [" + design_.lmi.solver_status +
                              "]; set design.lmi: report to run them anyway");
}

std::vector<RoleTemplate> CscMdofArchitecture::roles() const {
  return three_channel_roles("csc_", 2);
}

LinkDelays CscMdofArchitecture::default_links() const {
  return bilateral_links(params_.T);
}

CscMdofMasterLaw CscMdofArchitecture::master_law() const noexcept {
  CscMdofMasterLaw m;
  m.arm = model::TwoLinkArmModel(master_arm_);
  m.lambda = v2(params_.lambda_m);
  m.K_m = v2(design_.gains.K_m);
  m.B_m = v2(params_.B_m);
  m.R_m = v2(design_.gains.R_m);
  return m;
}

CscMdofSlaveLaw CscMdofArchitecture::slave_law() const noexcept {
  CscMdofSlaveLaw s;
  s.arm = model::TwoLinkArmModel(slave_arm_);
  s.lambda = v2(params_.lambda_s);
  s.K_s = v2(design_.gains.K_s);
  s.B_s = v2(params_.B_s);
  s.R_s = v2(design_.gains.R_s);
  s.G2 = v2(design_.gains.G2);
  return s;
}

namespace {

void report_parameters(const design::CscMdofParams& P, const model::TwoLinkArmParams& master_arm,
                       const model::TwoLinkArmParams& slave_arm, DesignReport& r) {
  for (int j = 0; j < kJoints; ++j) {
    r.parameters.push_back({jname("B_m", j), P.B_m(j), "rad/(s²·N·m)"});
    r.parameters.push_back({jname("B_s", j), P.B_s(j), "rad/(s²·N·m)"});
    r.parameters.push_back({jname("k_e", j), P.k_e(j), "N·m/rad"});
    r.parameters.push_back({jname("k_f", j), P.k_f(j), ""});
    r.parameters.push_back({jname("lambda_m", j), P.lambda_m(j), "1/s"});
    r.parameters.push_back({jname("lambda_s", j), P.lambda_s(j), "1/s"});
    r.parameters.push_back({jname("p", j), P.p(j), "1/s"});
    r.parameters.push_back({jname("q", j), P.q(j), "1/s"});
  }
  r.parameters.push_back({"T", P.T, "s"});
  for (const auto* a : {&master_arm, &slave_arm}) {
    const std::string w = a == &master_arm ? "master_" : "slave_";
    r.parameters.push_back({w + "m1", a->m1_kg, "kg"});
    r.parameters.push_back({w + "m2", a->m2_kg, "kg"});
    r.parameters.push_back({w + "l1", a->l1_m, "m"});
    r.parameters.push_back({w + "l2", a->l2_m, "m"});
    r.parameters.push_back({w + "g", a->g_m_s2, "m/s²"});
  }
}

}  // namespace

DesignReport CscMdofArchitecture::analyse(const LinkDelays& delays, bool with_delay_margin) const {
  DesignReport r;
  r.architecture = name();
  const auto& P = params_;
  report_parameters(P, master_arm_, slave_arm_, r);
  const auto& g = design_.gains;
  for (int j = 0; j < kJoints; ++j) {
    r.gains.push_back({jname("K_m", j), g.K_m(j), "1/s"});
    r.gains.push_back({jname("K_s", j), g.K_s(j), "1/s"});
    r.gains.push_back({jname("R_s", j), g.R_s(j), ""});
    r.gains.push_back({jname("G2", j), g.G2(j), ""});
    r.gains.push_back({jname("R_m", j), g.R_m(j), ""});
  }
  r.solutions.push_back(r.gains);
  r.choice_rule = design_.rule;
  if (given_.given())
    r.warnings.push_back(given_gains_residual("residual of Theorem 8.1's conditions",
                                              design::csc_mdof_residuals(P, g).cwiseAbs().maxCoeff(), 6) + " 1/s");

  const auto [T_ms, T_sm] = analysed_bilateral_delays(delays, r);
  // The loop the runtime laws make on the arms they cancel (nominal = simulated arm), with the
  // nominal environment (measured and cancelled, so it does not enter the loop).
  const CscMdofMasterLaw m = master_law();
  const CscMdofSlaveLaw s = slave_law();
  const Vec2 k_e = v2(P.k_e);
  const CscMdofLoop loop = build_csc_mdof_loop(m, s, m.arm, s.arm, k_e, Vec2::Zero(), T_ms, T_sm);
  analyse_joint_loops(loop.system, with_delay_margin, r);
  if (loop.nonlinearity > 1e-9)
    r.warnings.push_back("the laws do not cancel the arm dynamics exactly (nonlinear residue " + g6(loop.nonlinearity) +
                         "): the linear analysis is approximate");
  if (loop.reduction_residual > 1e-9)
    r.warnings.push_back("the loop does not reduce exactly to the composite system of Eq 8.23 (residual " +
                         g6(loop.reduction_residual) + ")");
  const double sys_diff = std::max({(loop.composite.A - design_.system.A).cwiseAbs().maxCoeff(),
                                    (loop.composite.A_sm - design_.system.A_sm).cwiseAbs().maxCoeff(),
                                    (loop.composite.A_ms - design_.system.A_ms).cwiseAbs().maxCoeff()});
  if (sys_diff > 1e-9)
    r.warnings.push_back("the composite system reduced from the laws differs from the design's Eq 8.23 by " + g6(sys_diff));

  // Theorem 8.3 on the composite system reduced from the laws: the printed one-delay form
  // when both links delay alike, else its two-delay extension (one L2 per link).
  const bool split = std::abs(T_ms - T_sm) > 1e-12;
  const design::LmiResult lmi = design::csc_mdof_lmi(loop.composite, split);
  r.theorem = "Theorem 8.1 (Eq 8.19) per joint; Theorem 8.3 (Eq 8.24" + std::string(split ? ", one L2 per link" : "") +
              ", delay independent): LMI " + (lmi.feasible ? "FEASIBLE" : "NOT feasible") + ", margin t* = " +
              g6(lmi.margin) + ", min eig L = " +
              g6(*std::min_element(lmi.min_eig_X.begin(), lmi.min_eig_X.end())) + ", max eig of Eq 8.24 = " +
              g6(lmi.max_eig_F.front()) + " (" + lmi.solver_status +
              "). Loop analysed: the laws on the NOMINAL arms they cancel (exactly linear); a simulated arm with other "
              "parameters leaves nonlinear terms this analysis does not see";
  if (!lmi.feasible)
    r.warnings.push_back("Theorem 8.3: " + lmi.reason + " — delay-independent stability is not certified");

  // Steady state for F_m = 1 N·m on every joint.
  const Eigen::VectorXd x = loop_steady_state(loop.system, loop.B * Eigen::Vector2d::Ones() + loop.c);
  const Eigen::MatrixXd sc = design::csc_mdof_steady_composites(P, g);
  for (int j = 0; j < kJoints; ++j) {
    const Vec2 qs(x(4), x(5)), qds(x(6), x(7));
    const Vec2 F_r = m.reflected_force(s.composite(qs, qds));
    r.steady_state.push_back({"x_m1_j" + std::to_string(j + 1) + "_per_Nm", x(j), "rad/(N·m)"});
    r.steady_state.push_back({"x_s1_j" + std::to_string(j + 1) + "_per_Nm", x(4 + j), "rad/(N·m)"});
    r.steady_state.push_back({"F_e_j" + std::to_string(j + 1) + "_per_Nm", k_e(j) * x(4 + j), ""});
    r.steady_state.push_back({"F_r_j" + std::to_string(j + 1) + "_per_Nm", F_r(j), ""});
    r.steady_state.push_back({"s_m_j" + std::to_string(j + 1) + "_eq8_15", sc(j, 0), "rad/s/(N·m)"});
  }
  warn_off_design_delay({T_ms, T_sm}, P.T, r);
  return r;
}

std::unique_ptr<NodeLaw> CscMdofArchitecture::make_law(const std::string& role, const config::Section& node) const {
  if (role == "operator")
    return make_operator_law(node, kJoints);
  if (role == "master") return std::make_unique<CscMdofMasterNodeLaw>(master_law());
  if (role == "slave") return std::make_unique<CscMdofSlaveNodeLaw>(slave_law());
  node.fail_here("csc_mdof has no role '" + role + "'");
}

std::string CscMdofArchitecture::canonical() const {
  const auto& P = params_;
  const auto& g = design_.gains;
  std::string c = "csc_mdof";
  for (const auto* a : {&master_arm_, &slave_arm_})
    for (double v : {a->m1_kg, a->m2_kg, a->l1_m, a->l2_m, a->g_m_s2}) c += ":" + g17(v);
  for (const Eigen::VectorXd* v : {&P.B_m, &P.B_s, &P.k_e, &P.k_f, &P.lambda_m, &P.lambda_s, &P.p, &P.q, &g.K_m, &g.K_s,
                                   &g.R_s, &g.G2, &g.R_m})
    for (int j = 0; j < v->size(); ++j) c += ":" + g17((*v)(j));
  c += ":" + g17(P.T) + (lmi_required_ ? ":lmi" : ":nolmi");
  return c;
}

const model::JointModel* CscMdofArchitecture::nominal_model(const std::string&) const { return nullptr; }

// ---------------------------------------------------------------------------------------
// Node laws

std::vector<std::string> CscMdofMasterNodeLaw::record_columns() const {
  std::vector<std::string> c;
  for (const char* base : {"x_m1", "x_m2", "s_m", "s_s_delayed", "F_m", "F_r", "u_m"})
    for (int j = 0; j < kJoints; ++j) c.push_back(std::string(base) + "_j" + std::to_string(j + 1));
  return c;
}

void CscMdofMasterNodeLaw::step(LawStep& io) noexcept {
  const Vec2 q(io.device->position[0], io.device->position[1]);
  const Vec2 qd(io.device->velocity[0], io.device->velocity[1]);
  const Vec2 F_m = in2(io.in[0]);
  const Vec2 S_s_d = in2(io.in[1]);
  const Vec2 S_m = law_.composite(q, qd);
  const Vec2 u = law_.input(q, qd, S_s_d, F_m);  // Eq (8.21)
  const Vec2 F_r = law_.reflected_force(S_s_d);
  // The operator's torque on the arm (Eq 8.1) goes through the command in simulation.
  io.command[0] = u(0) + F_m(0);
  io.command[1] = u(1) + F_m(1);
  put2(io.out[0], S_m);
  put2(io.out[1], F_m);
  put2(io.out[2], F_r);
  double* r = io.record.data();
  for (const Vec2* v : {&q, &qd, &S_m, &S_s_d, &F_m, &F_r, &u}) {
    *r++ = (*v)(0);
    *r++ = (*v)(1);
  }
}

std::vector<std::string> CscMdofSlaveNodeLaw::record_columns() const {
  std::vector<std::string> c;
  for (const char* base : {"x_s1", "x_s2", "s_s", "s_m_delayed", "F_m_delayed", "F_e", "u_s", "e_s"})
    for (int j = 0; j < kJoints; ++j) c.push_back(std::string(base) + "_j" + std::to_string(j + 1));
  return c;
}

void CscMdofSlaveNodeLaw::step(LawStep& io) noexcept {
  const Vec2 q(io.device->position[0], io.device->position[1]);
  const Vec2 qd(io.device->velocity[0], io.device->velocity[1]);
  const Vec2 F_e(io.device->force[0], io.device->force[1]);  // measured contact torque
  const Vec2 S_m_d = in2(io.in[0]);
  const Vec2 F_m_d = in2(io.in[1]);
  const Vec2 S_s = law_.composite(q, qd);
  const Vec2 u = law_.input(q, qd, F_e, S_m_d, F_m_d);  // Eq (8.22)
  io.command[0] = u(0);
  io.command[1] = u(1);
  put2(io.out[0], S_s);
  const Vec2 e_s = S_m_d - S_s;  // composite error as the slave sees it, S_m(t − T) − S_s
  double* r = io.record.data();
  for (const Vec2* v : {&q, &qd, &S_s, &S_m_d, &F_m_d, &F_e, &u, &e_s}) {
    *r++ = (*v)(0);
    *r++ = (*v)(1);
  }
}

}  // namespace csc::control
