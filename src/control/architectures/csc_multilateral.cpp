#include "control/architectures/csc_multilateral.hpp"

#include "config/number_text.hpp"

#include <algorithm>
#include <cmath>
#include <optional>

#include "config/section.hpp"
#include "control/architecture_kit.hpp"
#include "control/loop_analysis.hpp"
#include "control/operator_law.hpp"

namespace csc::control {

namespace {

using Eigen::MatrixXd;
using Eigen::VectorXd;

using config::g17;

/// design.gains / solution.initial_guess: scalar keys named as the report names the gains.
design::CscMultilateralGains read_gains(const config::Section& g, int k, int l, const Eigen::MatrixXd& r_m_default) {
  design::CscMultilateralGains G;
  G.k_m.resize(k);
  G.k_s.resize(l);
  G.r_s.resize(l, k);
  G.G_s.resize(l, k);
  G.r_m.resize(k, l);
  for (int j = 0; j < k; ++j) G.k_m(j) = g.number("k_m" + one_based(j), {"1/s", -1e9, 1e9, false, "master composite feedback k_m^j"});
  for (int j = 0; j < l; ++j) G.k_s(j) = g.number("k_s" + one_based(j), {"1/s", -1e9, 1e9, false, "slave composite feedback k_s^j"});
  for (int j = 0; j < l; ++j)
    for (int i = 0; i < k; ++i) {
      G.r_s(j, i) = g.number("r_s" + one_based(j) + "_" + one_based(i), {"", -1e9, 1e9, false, "r_sj^i: master i's composite into slave j"});
      G.G_s(j, i) = g.number("G_s" + one_based(j) + "_" + one_based(i), {"", -1e9, 1e9, false, "G_sj^i: operator i's force into slave j"});
    }
  for (int j = 0; j < k; ++j)
    for (int i = 0; i < l; ++i)
      G.r_m(j, i) = g.number_or("r_m" + one_based(j) + "_" + one_based(i), r_m_default(j, i),
                                {"", -1e9, 1e9, false, "r_mj^i: slave i's composite into master j (default k_fj^i k_e^i)"});
  return G;
}

std::vector<Quantity> gains_of(const design::CscMultilateralGains& g) {
  std::vector<Quantity> q;
  const int k = static_cast<int>(g.k_m.size()), l = static_cast<int>(g.k_s.size());
  for (int j = 0; j < k; ++j) q.push_back({"k_m" + one_based(j), g.k_m(j), "1/s"});
  for (int j = 0; j < l; ++j) q.push_back({"k_s" + one_based(j), g.k_s(j), "1/s"});
  for (int j = 0; j < l; ++j)
    for (int i = 0; i < k; ++i) q.push_back({"r_s" + one_based(j) + "_" + one_based(i), g.r_s(j, i), ""});
  for (int j = 0; j < l; ++j)
    for (int i = 0; i < k; ++i) q.push_back({"G_s" + one_based(j) + "_" + one_based(i), g.G_s(j, i), ""});
  for (int j = 0; j < k; ++j)
    for (int i = 0; i < l; ++i) q.push_back({"r_m" + one_based(j) + "_" + one_based(i), g.r_m(j, i), ""});
  return q;
}

}  // namespace

std::unique_ptr<Architecture> make_csc_multilateral_architecture() {
  return std::make_unique<CscMultilateralArchitecture>();
}

// ---------------------------------------------------------------------------------------
// Design keys

void CscMultilateralArchitecture::read(const config::Section& d) {
  const MultilateralNodes nodes = read_multilateral_nodes(d, "the k master joints (nodes master1..k), Eq (11.2)",
                                                          "the l slave joints (nodes slave1..l), Eq (11.2)", kMlMaxMasters,
                                                          kMlMaxSlaves);
  const auto& ms = nodes.masters;
  const auto& ss = nodes.slaves;
  const int k = nodes.k(), l = nodes.l();
  auto& P = params_;
  P = {};
  P.lambda_m.resize(k);
  P.lambda_s.resize(l);
  P.k_f.resize(k, l);
  P.T_m.resize(k, l);
  P.alpha.resize(l, k);
  P.T_s.resize(l, k);
  P.k_e.resize(l);
  b_e_.resize(l);
  for (int j = 0; j < k; ++j) {
    const auto& s = ms[static_cast<std::size_t>(j)];
    P.masters.push_back(read_joint(s, "Eq 11.2"));
    P.lambda_m(j) = s.number_or("lambda", 1.0, {"1/s", 0, 1e4, true, "composite s_m = x_m2 + λ_m x_m1 (Eq 11.3)"});
    const auto kf = read_per_node(s, "k_f", static_cast<std::size_t>(l),
                           {"", -1e6, 1e6, false, "k_fj^i per slave i: force-feedback gain slave i → this master, r_mj^i = k_fj^i k_e^i"},
                           std::nullopt);
    const auto T = read_per_node(s, "T_from_slaves_s", static_cast<std::size_t>(l),
                          {"s", 0, 10, false, "T_mj^i per slave i: delay slave i → this master (design and default link delay)"},
                          0.0);
    for (int i = 0; i < l; ++i) {
      P.k_f(j, i) = kf[static_cast<std::size_t>(i)];
      P.T_m(j, i) = T[static_cast<std::size_t>(i)];
    }
  }
  for (int j = 0; j < l; ++j) {
    const auto& s = ss[static_cast<std::size_t>(j)];
    P.slaves.push_back(read_joint(s, "Eq 11.2"));
    P.lambda_s(j) = s.number_or("lambda", 1.0, {"1/s", 0, 1e4, true, "composite s_s = x_s2 + λ_s x_s1 (Eq 11.3)"});
    P.k_e(j) = s.number("k_e", {"N·m/rad", 0, 1e6, false, "environment stiffness of this slave (nominal, compensated)"});
    b_e_(j) = s.number_or("b_e", 0.0, {"N·m·s/rad", 0, 1e6, false, "nominal environment damping (compensated)"});
    const auto a = read_per_node(s, "alpha", static_cast<std::size_t>(k),
                          {"", -1e3, 1e3, false, "α_sj^i per master i: authority factors (Eq 11.1/11.15), Σ = 1"},
                          std::nullopt);
    const auto T = read_per_node(s, "T_from_masters_s", static_cast<std::size_t>(k),
                          {"s", 0, 10, false, "T_sj^i per master i: delay master i → this slave (design and default link delay)"},
                          0.0);
    for (int i = 0; i < k; ++i) {
      P.alpha(j, i) = a[static_cast<std::size_t>(i)];
      P.T_s(j, i) = T[static_cast<std::size_t>(i)];
    }
  }
  const auto p = d.numbers("p", {"1/s", 0, 1e5, true, "k composite-master poles s = −p (Eq 11.19)"}, 1, 64, true);
  const auto q = d.numbers("q", {"1/s", 0, 1e5, true, "l composite-error poles s = −q (Eq 11.19)"}, 1, 64, true);
  if (static_cast<int>(p.size()) != k) d.fail("p", "expected " + std::to_string(k) + " poles (one per master), got " + std::to_string(p.size()));
  if (static_cast<int>(q.size()) != l) d.fail("q", "expected " + std::to_string(l) + " poles (one per slave), got " + std::to_string(q.size()));
  P.p = Eigen::Map<const VectorXd>(p.data(), k);
  P.q = Eigen::Map<const VectorXd>(q.data(), l);

  options_ = {};
  const std::string cond = d.choice_or("condition", "per_block", {"per_block", "product"},
                                       {"per_block: eig(Ã11) = −p, eig(Ã22) = −q; product: Eq (11.19) as printed"});
  options_.condition = cond == "product" ? design::PoleCondition::Product : design::PoleCondition::PerBlock;
  const std::string dm = d.choice_or("delay_model", "discarded", {"discarded", "taylor"},
                                     {"discarded: design with T = 0 as the thesis does; taylor: Eq (11.8)-(11.17)"});
  options_.delays = dm == "taylor" ? design::DelayModel::Taylor : design::DelayModel::Discarded;
  const Eigen::MatrixXd r_m = P.k_f.array().rowwise() * P.k_e.transpose().array();
  const auto gains_of_file = [&](const config::Section& g) { return read_gains(g, k, l, r_m); };
  const bool solution_given = read_solution_choice(
      d, options_, gains_of_file, "which solution to use (default: the rule, stable first then smallest gain norm)");
  given_.read(d, gains_of_file);
  // A tuner writes design.gains into a file that chooses a solution: the gains win.
  solution_ignored_ = solution_given && given_.given();
}

void CscMultilateralArchitecture::solve() {
  if (given_.given()) {
    design_ = {};
    design::CscMultilateralSolution s;
    s.gains = given_.value();
    s.residual = design::csc_multilateral_residuals(params_, s.gains, options_.condition,
                                                    options_.delays == design::DelayModel::Taylor ? 1.0 : 0.0)
                     .cwiseAbs()
                     .maxCoeff();
    s.stability = design::csc_multilateral_stability(params_, s.gains, true, options_.lmi);
    s.gain_norm = 0;
    design_.solutions.push_back(s);
    design_.chosen = 0;
    design_.rule = kGivenGainsRule;
    design_.search = "none (design.gains)";
    if (solution_ignored_) design_.warnings.push_back("design.solution is ignored: design.gains are given");
    warn_authority_sums(params_.alpha, " (Eq 11.1)", design_.warnings);
    return;
  }
  options_.true_delay_roots = false;  // the report computes them from the runtime laws
  design_ = design::design_csc_multilateral(params_, options_);
}

// ---------------------------------------------------------------------------------------
// Nodes, ports, links

std::vector<RoleTemplate> CscMultilateralArchitecture::roles() const {
  return multilateral_roles({"csc_ml_", "composite", 1}, params_.k(), params_.l());
}

LinkDelays CscMultilateralArchitecture::default_links() const { return multilateral_links(params_.T_s, params_.T_m); }

CscMlMasterLaw CscMultilateralArchitecture::master_law(int j) const {
  return ml_master_law<CscMlMasterLaw>(params_, gains(), j);
}

CscMlSlaveLaw CscMultilateralArchitecture::slave_law(int j) const {
  CscMlSlaveLaw s = ml_slave_law<CscMlSlaveLaw>(params_, gains(), j);
  s.k_e = params_.k_e(j);
  s.b_e = b_e_(j);
  return s;
}

// ---------------------------------------------------------------------------------------
// Report

namespace {

void report_parameters(const design::CscMultilateralParams& P, const VectorXd& b_e, DesignReport& r) {
  const int k = P.k(), l = P.l();
  for (int j = 0; j < k; ++j) {
    const std::string n = one_based(j);
    const auto& m = P.masters[static_cast<std::size_t>(j)];
    r.parameters.push_back({"a_m1_" + n, m.a1, "1/s²"});
    r.parameters.push_back({"a_m2_" + n, m.a2, "1/s"});
    r.parameters.push_back({"b_m_" + n, m.b, ""});
    r.parameters.push_back({"lambda_m_" + n, P.lambda_m(j), "1/s"});
    r.parameters.push_back({"p_" + n, P.p(j), "1/s"});
    for (int i = 0; i < l; ++i) {
      r.parameters.push_back({"k_f" + n + "_" + one_based(i), P.k_f(j, i), ""});
      r.parameters.push_back({"T_m" + n + "_" + one_based(i), P.T_m(j, i), "s"});
    }
  }
  for (int j = 0; j < l; ++j) {
    const std::string n = one_based(j);
    const auto& sl = P.slaves[static_cast<std::size_t>(j)];
    r.parameters.push_back({"a_s1_" + n, sl.a1, "1/s²"});
    r.parameters.push_back({"a_s2_" + n, sl.a2, "1/s"});
    r.parameters.push_back({"b_s_" + n, sl.b, ""});
    r.parameters.push_back({"lambda_s_" + n, P.lambda_s(j), "1/s"});
    r.parameters.push_back({"k_e_" + n, P.k_e(j), "N·m/rad"});
    r.parameters.push_back({"b_e_" + n, b_e(j), "N·m·s/rad"});
    r.parameters.push_back({"q_" + n, P.q(j), "1/s"});
    for (int i = 0; i < k; ++i) {
      r.parameters.push_back({"alpha_s" + n + "_" + one_based(i), P.alpha(j, i), ""});
      r.parameters.push_back({"T_s" + n + "_" + one_based(i), P.T_s(j, i), "s"});
    }
  }
}

// Gains, every solution with its verdict, the choice and the theorem line (conditions,
// search, the chosen solution's verdict and its LMI certificate, Appendix B).
void report_solutions(const design::CscMultilateralDesign& D, const design::CscMultilateralOptions& o, int k, int l,
                      DesignReport& r) {
  const auto& ch = D.chosen_solution();
  r.gains = gains_of(ch.gains);
  for (const auto& s : D.solutions) {
    auto q = gains_of(s.gains);
    q.push_back({"residual", s.residual, ""});
    q.push_back({"taylor_abscissa", s.stability.spectral_abscissa, "1/s"});
    q.push_back({"hurwitz", s.stability.hurwitz ? 1.0 : 0.0, ""});
    if (s.stability.lmi) {
      q.push_back({"lmi_feasible", s.stability.lmi->feasible ? 1.0 : 0.0, ""});
      q.push_back({"lmi_margin", s.stability.lmi->margin, ""});
    }
    r.solutions.push_back(std::move(q));
  }
  r.choice_rule = D.rule + " — solution " + std::to_string(D.chosen) + " of " + std::to_string(D.solutions.size());
  std::string th = "Ch 11: laws Eq (11.4)/(11.5), k + l + 2kl = " + std::to_string(k + l + 2 * k * l) +
                   " conditions Eq (11.18)/(11.19) (" +
                   (o.condition == design::PoleCondition::PerBlock ? "per block" : "product") + "), delays " +
                   (o.delays == design::DelayModel::Taylor ? "by the per-link Taylor model Eq (11.8)-(11.17)"
                                                           : "discarded in the design") +
                   "; search: " + D.search + (D.complete ? " [complete]" : "") +
                   ". Chosen solution at the design delays: " + ch.stability.reason;
  if (ch.stability.lmi) th += ". " + design::lyapunov_certificate_text(*ch.stability.lmi, "Eq B.1");
  r.theorem = th;
  r.warnings = D.warnings;
}

/// The full-state loop x = [x_m^1 (x1, x2), …, x_s^l (x1, x2)] of the runtime laws, with the
/// constant operator forces as its input (B) and the laws' offsets (c).
struct MlLoop {
  design::DelaySystem sys;
  MatrixXd B;
  VectorXd c;
};

// Composites as the senders compute them: s = S·(x1, x2) + s0.
template <class Law>
void probe_composite(const Law& law, Eigen::Vector2d& S, double& s0) {
  VectorXd off;
  const MatrixXd J = probe_affine([&](const VectorXd& v) { return VectorXd::Constant(1, law.composite(v(0), v(1))); }, 2, &off);
  S = J.row(0).transpose();
  s0 = off(0);
}

// One node's rows: plant x1' = x2, x2' = a1 x1 + a2 x2 + b (u − F_e), the probed law
// u = U·(x1, x2, remote composites…) + u0 with each remote composite S·x(t − τ) + s0.
struct MlRows {
  const model::JointModel* plant;
  double k_e = 0, b_e = 0;  ///< nominal environment F_e = k_e x1 + b_e x2 (slaves)
  int row = 0;              ///< first state of the node
};
struct MlRemote {
  double tau;
  int col;  ///< first state of the sending node
  const Eigen::Vector2d* S;
  double s0;
};
void add_node_rows(const MlRows& n, const MatrixXd& U, double u0, const std::vector<MlRemote>& remote, DelayedLoop& loop,
                   VectorXd& c) {
  const auto& pl = *n.plant;
  const int r1 = n.row, r2 = n.row + 1;
  loop.A0()(r1, r2) += 1.0;
  loop.A0()(r2, r1) += pl.a1 + pl.b * (U(0, 0) - n.k_e);
  loop.A0()(r2, r2) += pl.a2 + pl.b * (U(0, 1) - n.b_e);
  double off = u0;
  for (std::size_t q = 0; q < remote.size(); ++q) {
    const auto& m = remote[q];
    const double u = U(0, 2 + static_cast<Eigen::Index>(q));
    loop.add(m.tau, r2, m.col, pl.b * u * (*m.S)(0));
    loop.add(m.tau, r2, m.col + 1, pl.b * u * (*m.S)(1));
    off += u * m.s0;
  }
  c(r2) = pl.b * off;
}

MlLoop build_ml_loop(const design::CscMultilateralParams& P, const VectorXd& b_e, const std::vector<CscMlMasterLaw>& ml,
                     const std::vector<CscMlSlaveLaw>& sl, const LinkDelays& delays) {
  const int k = P.k(), l = P.l(), n = 2 * (k + l);
  DelayedLoop loop(n);
  MlLoop L;
  L.B = MatrixXd::Zero(n, k);
  L.c = VectorXd::Zero(n);
  std::vector<Eigen::Vector2d> Sm(static_cast<std::size_t>(k)), Ss(static_cast<std::size_t>(l));
  std::vector<double> sm0(static_cast<std::size_t>(k)), ss0(static_cast<std::size_t>(l));
  for (std::size_t j = 0; j < Sm.size(); ++j) probe_composite(ml[j], Sm[j], sm0[j]);
  for (std::size_t j = 0; j < Ss.size(); ++j) probe_composite(sl[j], Ss[j], ss0[j]);
  for (int j = 0; j < k; ++j) {
    const auto& law = ml[static_cast<std::size_t>(j)];
    // u(x1, x2, s_s^1..l, F_m), Eq (11.4)
    VectorXd u0;
    const MatrixXd U = probe_affine(
        [&](const VectorXd& v) {
          double sd[kMlMaxSlaves] = {};
          for (int i = 0; i < l; ++i) sd[i] = v(2 + i);
          return VectorXd::Constant(1, law.input(v(0), v(1), sd, v(2 + l)));
        },
        3 + l, &u0);
    std::vector<MlRemote> remote;
    for (int i = 0; i < l; ++i)
      remote.push_back({link_delay(delays, "slave" + one_based(i) + "_to_master" + one_based(j)), 2 * (k + i),
                        &Ss[static_cast<std::size_t>(i)], ss0[static_cast<std::size_t>(i)]});
    add_node_rows({&P.masters[static_cast<std::size_t>(j)], 0.0, 0.0, 2 * j}, U, u0(0), remote, loop, L.c);
    L.B(2 * j + 1, j) = P.masters[static_cast<std::size_t>(j)].b * U(0, 2 + l);
  }
  for (int j = 0; j < l; ++j) {
    const auto& law = sl[static_cast<std::size_t>(j)];
    // u(x1, x2, s_m^1..k, F_m^1..k), Eq (11.5)
    VectorXd u0;
    const MatrixXd U = probe_affine(
        [&](const VectorXd& v) {
          double sd[kMlMaxMasters] = {}, fd[kMlMaxMasters] = {};
          for (int i = 0; i < k; ++i) {
            sd[i] = v(2 + i);
            fd[i] = v(2 + k + i);
          }
          return VectorXd::Constant(1, law.input(v(0), v(1), sd, fd));
        },
        2 + 2 * k, &u0);
    std::vector<MlRemote> remote;
    for (int i = 0; i < k; ++i)
      remote.push_back({link_delay(delays, "master" + one_based(i) + "_to_slave" + one_based(j)), 2 * i,
                        &Sm[static_cast<std::size_t>(i)], sm0[static_cast<std::size_t>(i)]});
    const auto& pl = P.slaves[static_cast<std::size_t>(j)];
    add_node_rows({&pl, P.k_e(j), b_e(j), 2 * (k + j)}, U, u0(0), remote, loop, L.c);
    // constant F_m^i(t − T): its delay does not matter at rest
    for (int i = 0; i < k; ++i) L.B(2 * (k + j) + 1, i) += pl.b * U(0, 2 + k + i);
  }
  L.sys = loop.delay_system();
  return L;
}

// Steady state for F_m^j = 1 at every master, from the loop of the laws, with the invariants
// of Sec 11.2 and the design code's composite-model prediction beside it.
void report_steady_state(const design::CscMultilateralParams& P, const VectorXd& b_e, const design::CscMultilateralGains& g,
                         const std::vector<CscMlMasterLaw>& ml, const std::vector<CscMlSlaveLaw>& sl, const MlLoop& L,
                         DesignReport& r) {
  const int k = P.k(), l = P.l();
  const VectorXd x = loop_steady_state(L.sys, L.B * VectorXd::Ones(k) + L.c);
  const Eigen::Map<const VectorXd, 0, Eigen::InnerStride<2>> x_m1(x.data(), k), x_s1(x.data() + 2 * k, l);
  VectorXd s_m(k), s_s(l);
  for (int j = 0; j < k; ++j) s_m(j) = ml[static_cast<std::size_t>(j)].composite(x(2 * j), x(2 * j + 1));
  for (int j = 0; j < l; ++j) s_s(j) = sl[static_cast<std::size_t>(j)].composite(x(2 * (k + j)), x(2 * (k + j) + 1));
  for (int j = 0; j < k; ++j) {
    r.steady_state.push_back({"x_m1_master" + one_based(j), x(2 * j), "rad/N"});
    r.steady_state.push_back({"s_m_master" + one_based(j), s_m(j), "rad/s/N"});
    r.steady_state.push_back({"F_r_master" + one_based(j), ml[static_cast<std::size_t>(j)].reflected_force(s_s.data()), ""});
  }
  const VectorXd s_ref = P.alpha * s_m;
  const VectorXd x_ref = P.lambda_s.cwiseInverse().asDiagonal() * P.alpha * P.lambda_m.asDiagonal() * x_m1;
  double sum_Fe = 0;
  for (int j = 0; j < l; ++j) {
    const double xs = x(2 * (k + j)), Fe = P.k_e(j) * xs + b_e(j) * x(2 * (k + j) + 1);
    sum_Fe += Fe;
    r.steady_state.push_back({"x_s1_slave" + one_based(j), xs, "rad/N"});
    r.steady_state.push_back({"x_ref_slave" + one_based(j), x_ref(j), "rad/N (λ_s⁻¹ A λ_m x_m)"});
    r.steady_state.push_back({"s_s_slave" + one_based(j), s_s(j), "rad/s/N"});
    r.steady_state.push_back({"alpha_s_m_slave" + one_based(j), s_ref(j), "rad/s/N"});
    r.steady_state.push_back({"F_e_slave" + one_based(j), Fe, ""});
  }
  r.steady_state.push_back({"sum_F_e", sum_Fe, ""});
  try {
    const auto dss = design::csc_multilateral_steady_state(P, g, VectorXd::Ones(k));
    const double dev = std::max((dss.x_m1 - x_m1).cwiseAbs().maxCoeff(), (dss.x_s1 - x_s1).cwiseAbs().maxCoeff());
    r.steady_state.push_back({"deviation_from_design_steady_state", dev, "rad/N"});
    if (dev > 1e-9 * std::max(1.0, x.cwiseAbs().maxCoeff()))
      r.warnings.push_back("the loop of the laws rests elsewhere than the design's composite model predicts (by " + g6(dev) + ")");
  } catch (const design::DesignError& e) {
    r.warnings.push_back(std::string("design steady state: ") + e.what());
  }
}

}  // namespace

DesignReport CscMultilateralArchitecture::analyse(const LinkDelays& delays, bool with_delay_margin) const {
  const auto& P = params_;
  DesignReport r;
  r.architecture = name();
  report_parameters(P, b_e_, r);
  report_solutions(design_, options_, P.k(), P.l(), r);
  if (given_.given())
    r.warnings.push_back(given_gains_residual("scaled residual of the design conditions", design_.chosen_solution().residual, 6));

  // The independent check: the full-state closed loop of the RUNTIME law objects on the
  // nominal plants and environments with the injected link delays, probed (probe_affine)
  // rather than taken from Eq (11.12).
  std::vector<CscMlMasterLaw> ml;
  std::vector<CscMlSlaveLaw> sl;
  for (int j = 0; j < P.k(); ++j) ml.push_back(master_law(j));
  for (int j = 0; j < P.l(); ++j) sl.push_back(slave_law(j));
  const MlLoop loop = build_ml_loop(P, b_e_, ml, sl, delays);
  record_analysed_delays(delays, r);
  analyse_loop(loop.sys, with_delay_margin, r);
  report_steady_state(P, b_e_, design_.chosen_solution().gains, ml, sl, loop, r);
  const double worst = largest_delay_deviation(delays, P.T_s, P.T_m);
  if (worst > 1e-12)
    r.warnings.push_back("the injected link delays differ from the design delays (T_from_*) by up to " + g6(worst) +
                         " s; the LMI certificate above is for the design delays, the delayed-loop verdict for the injected ones");
  return r;
}

std::unique_ptr<NodeLaw> CscMultilateralArchitecture::make_law(const std::string& role, const config::Section& node) const {
  const int k = params_.k(), l = params_.l();
  if (node_index(role, "operator", k) >= 0)
    return make_operator_law(node, 1);
  if (const int j = node_index(role, "master", k); j >= 0) return std::make_unique<CscMlMasterNodeLaw>(master_law(j));
  if (const int j = node_index(role, "slave", l); j >= 0) return std::make_unique<CscMlSlaveNodeLaw>(slave_law(j));
  fail_unknown_node(node, "csc_multilateral", role, k, l);
}

std::string CscMultilateralArchitecture::canonical() const {
  const auto& P = params_;
  std::string c = "csc_multilateral:k=" + std::to_string(P.k()) + ":l=" + std::to_string(P.l());
  auto add = [&](const auto& M) {
    for (Eigen::Index i = 0; i < M.size(); ++i) c += ":" + g17(M.data()[i]);
    c += "|";
  };
  for (const auto& m : P.masters) c += ":" + g17(m.a1) + ":" + g17(m.a2) + ":" + g17(m.b);
  for (const auto& s : P.slaves) c += ":" + g17(s.a1) + ":" + g17(s.a2) + ":" + g17(s.b);
  add(P.lambda_m);
  add(P.lambda_s);
  add(P.alpha);
  add(P.k_e);
  add(b_e_);
  add(P.k_f);
  add(P.T_m);
  add(P.T_s);
  add(P.p);
  add(P.q);
  c += options_.condition == design::PoleCondition::Product ? "product" : "per_block";
  c += options_.delays == design::DelayModel::Taylor ? ":taylor" : ":discarded";
  const auto& g = gains();
  add(g.k_m);
  add(g.k_s);
  add(g.r_s);
  add(g.G_s);
  add(g.r_m);
  return c;
}

const model::JointModel* CscMultilateralArchitecture::nominal_model(const std::string& role) const {
  if (const int j = node_index(role, "master", params_.k()); j >= 0) return &params_.masters[static_cast<std::size_t>(j)];
  if (const int j = node_index(role, "slave", params_.l()); j >= 0) return &params_.slaves[static_cast<std::size_t>(j)];
  return nullptr;
}

// ---------------------------------------------------------------------------------------
// Node laws

std::vector<std::string> CscMlMasterNodeLaw::record_columns() const {
  std::vector<std::string> c = {"x_m1", "x_m2", "s_m"};
  for (int i = 0; i < law_.l; ++i) c.push_back("s_s" + one_based(i) + "_delayed");
  for (const char* n : {"F_m", "F_r", "u_m"}) c.emplace_back(n);
  return c;
}

void CscMlMasterNodeLaw::step(LawStep& io) noexcept {
  const double x1 = io.device->position[0], x2 = io.device->velocity[0];
  const double F_m = io.in[0].value(0);
  double s_s_d[kMlMaxSlaves] = {};
  for (int i = 0; i < law_.l; ++i) s_s_d[i] = io.in[static_cast<std::size_t>(1 + i)].value(0);
  const double s_m = law_.composite(x1, x2);
  const double u = law_.input(x1, x2, s_s_d, F_m);  // Eq (11.4)
  const double F_r = law_.reflected_force(s_s_d);
  io.command[0] = u;
  put_output(io, 0, {s_m});
  put_output(io, 1, {F_m});
  put_output(io, 2, {F_r});
  double* r = io.record.data();
  int c = 0;
  r[c++] = x1;
  r[c++] = x2;
  r[c++] = s_m;
  for (int i = 0; i < law_.l; ++i) r[c++] = s_s_d[i];
  r[c++] = F_m;
  r[c++] = F_r;
  r[c++] = u;
}

std::vector<std::string> CscMlSlaveNodeLaw::record_columns() const {
  std::vector<std::string> c = {"x_s1", "x_s2", "s_s", "s_s_ref", "x_s1_ref", "e_s", "e_x_s1"};
  for (int i = 0; i < law_.k; ++i) {
    c.push_back("s_m" + one_based(i) + "_delayed");
    c.push_back("F_m" + one_based(i) + "_delayed");
  }
  c.emplace_back("F_e");
  c.emplace_back("u_s");
  return c;
}

void CscMlSlaveNodeLaw::step(LawStep& io) noexcept {
  const double x1 = io.device->position[0], x2 = io.device->velocity[0];
  double s_m_d[kMlMaxMasters] = {}, F_m_d[kMlMaxMasters] = {};
  for (int i = 0; i < law_.k; ++i) {
    s_m_d[i] = io.in[static_cast<std::size_t>(2 * i)].value(0);
    F_m_d[i] = io.in[static_cast<std::size_t>(2 * i + 1)].value(0);
  }
  const double s_s = law_.composite(x1, x2);
  const double u = law_.input(x1, x2, s_m_d, F_m_d);  // Eq (11.5) with (6.26)
  const double s_ref = law_.reference(s_m_d);
  // x_ref' = −λ_s x_ref + s_ref, s_ref held over the period (exact).
  if (started_) {
    const double h = io.t_s - t_prev_;
    const double e = std::exp(-law_.lambda * h);
    x_ref_ = e * x_ref_ + (1.0 - e) / law_.lambda * s_ref_prev_;
  }
  started_ = true;
  t_prev_ = io.t_s;
  s_ref_prev_ = s_ref;
  io.command[0] = u;
  put_output(io, 0, {s_s});
  double* r = io.record.data();
  int c = 0;
  r[c++] = x1;
  r[c++] = x2;
  r[c++] = s_s;
  r[c++] = s_ref;
  r[c++] = x_ref_;
  r[c++] = s_s - s_ref;
  r[c++] = x1 - x_ref_;
  for (int i = 0; i < law_.k; ++i) {
    r[c++] = s_m_d[i];
    r[c++] = F_m_d[i];
  }
  r[c++] = io.device->force[0];  // measured contact force where the device has a sensor
  r[c++] = u;
}

}  // namespace csc::control
