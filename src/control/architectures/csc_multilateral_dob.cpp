#include "control/architectures/csc_multilateral_dob.hpp"

#include <algorithm>
#include <cmath>
#include <optional>

#include "config/number_text.hpp"
#include "config/section.hpp"
#include "control/architecture_kit.hpp"
#include "control/loop_analysis.hpp"

namespace csc::control {

namespace {

using Eigen::MatrixXd;
using Eigen::VectorXd;
using config::g17;

std::optional<design::ObserverPoly> read_poly(const config::Section& s, bool required) {
  const char* key = "observer_poly";
  if (!required && !s.has(key)) return std::nullopt;
  const auto w = s.numbers(key,
                           {"1/s^j", 0, 1e12, true,
                            "observer-error polynomial s³ + w2 s² + w1 s + w0 as [w2, w1, w0] (Eq 12.11/12.18), "
                            "e.g. (s + 30)³ = [90, 2700, 27000]"},
                           3, 3);
  return design::ObserverPoly(w[0], w[1], w[2]);
}

std::optional<model::JointModel> read_analysis_plant(const config::Section& s) {
  auto a = s.optional_section("analysis_plant",
                              {"ACTUAL plant {a1, a2, b} the stability report analyses (default: the nominal model)"});
  if (!a) return std::nullopt;
  model::JointModel m;
  m.a1 = a->number_or("a1", 0.0, {"1/s²", -1e6, 1e6, false, "actual x2' = a1 x1 + a2 x2 + b (u − F_e)"});
  m.a2 = a->number("a2", {"1/s", -1e6, 1e6, false, "actual x2' = a1 x1 + a2 x2 + b (u − F_e)"});
  m.b = a->number("b", {"(rad/s²)/input", 0, 1e6, true, "actual input gain"});
  return m;
}

/// Osborne balancing: a diagonal similarity D (powers of 2) applied to A0 and every A_k alike
/// (so the delayed spectrum is unchanged) that equalises row and column norms of
/// |A0| + Σ|A_k|. The observer states (f̂ ~ 10⁴ x̂1) otherwise inflate ‖A0‖, and with it the
/// collocation size rightmost_roots starts from.
design::DelaySystem balanced(const design::DelaySystem& in) {
  design::DelaySystem s = in;
  const Eigen::Index n = s.A0.rows();
  VectorXd d = VectorXd::Ones(n);
  for (int sweep = 0; sweep < 50; ++sweep) {
    bool changed = false;
    for (Eigen::Index i = 0; i < n; ++i) {
      MatrixXd M = s.A0.cwiseAbs();
      for (const auto& t : s.delayed) M += t.A.cwiseAbs();
      const double c = M.col(i).sum() - M(i, i), r = M.row(i).sum() - M(i, i);
      if (c == 0.0 || r == 0.0) continue;
      double f = 1.0;
      while (c * f < r / f / 2.0) f *= 2.0;
      while (c * f > 2.0 * r / f) f /= 2.0;
      if (f != 1.0 && (c * f + r / f) < 0.95 * (c + r)) {
        changed = true;
        d(i) *= f;
        // D A D⁻¹ with D = diag(.., 1/f at i, ..): row i / f, column i × f
        auto apply = [&](MatrixXd& A) {
          A.row(i) /= f;
          A.col(i) *= f;
        };
        apply(s.A0);
        for (auto& t : s.delayed) apply(t.A);
      }
    }
    if (!changed) break;
  }
  return s;
}

}  // namespace

std::unique_ptr<Architecture> make_csc_multilateral_dob_architecture() {
  return std::make_unique<CscMultilateralDobArchitecture>();
}

// ---------------------------------------------------------------------------------------
// Design keys

void CscMultilateralDobArchitecture::read(const config::Section& d) {
  control_.read(d);  // the Ch 11 keys (nominal models, α, k_e, k_f, delays, p, q, solution, gains)
  const auto& P = control_.params();
  const int k = P.k(), l = P.l();
  const auto ms = d.sections("masters"), ss = d.sections("slaves");
  const std::optional<design::ObserverPoly> all = read_poly(d, false);
  poly_m_.clear();
  poly_s_.clear();
  analysis_m_.clear();
  analysis_s_.clear();
  analysis_given_m_.clear();
  analysis_given_s_.clear();
  b_e_.resize(l);
  auto node_poly = [&](const config::Section& s, const std::string& who) {
    if (auto p = read_poly(s, false)) return *p;
    if (!all) s.fail("observer_poly", "missing for " + who + " and no design.observer_poly for every node");
    return *all;
  };
  for (int j = 0; j < k; ++j) {
    const auto& s = ms[static_cast<std::size_t>(j)];
    poly_m_.push_back(node_poly(s, "master" + one_based(j)));
    const auto a = read_analysis_plant(s);
    analysis_given_m_.push_back(a.has_value());
    analysis_m_.push_back(a ? *a : P.masters[static_cast<std::size_t>(j)]);
  }
  for (int j = 0; j < l; ++j) {
    const auto& s = ss[static_cast<std::size_t>(j)];
    poly_s_.push_back(node_poly(s, "slave" + one_based(j)));
    const auto a = read_analysis_plant(s);
    analysis_given_s_.push_back(a.has_value());
    analysis_s_.push_back(a ? *a : P.slaves[static_cast<std::size_t>(j)]);
    b_e_(j) = s.number_or("b_e", 0.0, {"N·m·s/rad", 0, 1e6, false, "environment damping (analysis only; not compensated)"});
  }
  given_L_m_.assign(static_cast<std::size_t>(k), {});
  given_L_s_.assign(static_cast<std::size_t>(l), {});
  if (auto g = d.optional_section("gains")) {
    auto take = [&](std::vector<std::array<std::optional<double>, 3>>& dst, const std::string& base, int n) {
      for (int j = 0; j < n; ++j)
        for (int i = 0; i < 3; ++i) {
          const std::string key = base + one_based(j) + "_" + one_based(i);
          if (g->has(key))
            dst[static_cast<std::size_t>(j)][static_cast<std::size_t>(i)] =
                g->number(key, {"1/s^i", -1e12, 1e12, false, "observer gain l_i of this node (Eq 12.3/12.4)"});
        }
    };
    take(given_L_m_, "L_m", k);
    take(given_L_s_, "L_s", l);
  }
}

void CscMultilateralDobArchitecture::solve() {
  control_.solve();  // Eq (12.23)/(12.24)/(12.26)/(12.27) = Eq (11.18)/(11.19), see design/csc_multilateral_dob
  const auto& P = control_.params();
  L_m_.clear();
  L_s_.clear();
  auto gains = [](const model::JointModel& m, const design::ObserverPoly& w, const std::array<std::optional<double>, 3>& given) {
    Eigen::Vector3d L = design::csc_multilateral_dob_observer_gains(m, w);
    for (int i = 0; i < 3; ++i)
      if (given[static_cast<std::size_t>(i)]) L(i) = *given[static_cast<std::size_t>(i)];
    return L;
  };
  for (int j = 0; j < P.k(); ++j)
    L_m_.push_back(gains(P.masters[static_cast<std::size_t>(j)], poly_m_[static_cast<std::size_t>(j)], given_L_m_[static_cast<std::size_t>(j)]));
  for (int j = 0; j < P.l(); ++j)
    L_s_.push_back(gains(P.slaves[static_cast<std::size_t>(j)], poly_s_[static_cast<std::size_t>(j)], given_L_s_[static_cast<std::size_t>(j)]));
}

// ---------------------------------------------------------------------------------------
// Nodes, ports, links: those of Ch 11 under their own topic names.

std::vector<RoleTemplate> CscMultilateralDobArchitecture::roles() const {
  std::vector<RoleTemplate> r = control_.roles();
  const std::string from = "csc_ml_", to = "csc_mldob_";
  for (auto& t : r)
    for (auto* ports : {&t.inputs, &t.outputs})
      for (auto& p : *ports)
        if (p.topic.rfind(from, 0) == 0) p.topic = to + p.topic.substr(from.size());
  return r;
}

LinkDelays CscMultilateralDobArchitecture::default_links() const { return control_.default_links(); }

CscMlDobMasterLaw CscMultilateralDobArchitecture::master_law(int j) const {
  return ml_master_law<CscMlDobMasterLaw>(control_.params(), gains(), j);
}

CscMlDobSlaveLaw CscMultilateralDobArchitecture::slave_law(int j) const {
  return ml_slave_law<CscMlDobSlaveLaw>(control_.params(), gains(), j);
}

namespace {
ExtendedStateObserver observer_of(const model::JointModel& m, const Eigen::Vector3d& L) {
  design::EsoNominal n;
  n.a = Eigen::Vector2d(m.a1, m.a2);
  n.b = m.b;
  return ExtendedStateObserver(n, VectorXd(L), 0.0);  // advance() with the measured period
}
}  // namespace

ExtendedStateObserver CscMultilateralDobArchitecture::master_observer(int j) const {
  return observer_of(control_.params().masters.at(static_cast<std::size_t>(j)), L_m(j));
}
ExtendedStateObserver CscMultilateralDobArchitecture::slave_observer(int j) const {
  return observer_of(control_.params().slaves.at(static_cast<std::size_t>(j)), L_s(j));
}

// ---------------------------------------------------------------------------------------
// Report

namespace {

// The Ch 11 report without what its loop (of the Ch 11 laws) gave: verdicts, roots, steady
// state, margins and the warnings about them. Parameters, gains, every solution, the choice
// rule, the LMI certificate and the design warnings stay.
void drop_control_loop(DesignReport& r) {
  r.taylor_poles.clear();
  r.delayed_roots.clear();
  r.taylor_verdict.clear();
  r.delayed_verdict.clear();
  r.steady_state.clear();
  r.analysed_delays.clear();
  r.truly_unstable = false;
  r.delay_margin_computed = r.delay_margin_unbounded = false;
  r.delay_margin_factor = 0;
  std::vector<std::string> kept;
  for (auto& w : r.warnings)
    if (w.rfind("the loop of the laws rests elsewhere", 0) != 0 && w.rfind("design steady state", 0) != 0 &&
        w.rfind("Taylor model stable, true delayed loop", 0) != 0 && w.rfind("the injected link delays differ", 0) != 0)
      kept.push_back(w);
  r.warnings = kept;
}

constexpr int kPer = 5;  ///< states per node: x1, x2, x̂1, x̂2, f̂

/// The loop of the RUNTIME law and observer objects: z = (x1, x2, x̂1, x̂2, f̂) per node
/// (masters then slaves), plants analysis_plant with x2' = a1 x1 + a2 x2 + b (u − F_e),
/// F_e = k_e x1 + b_e x2 on the slaves; every composite a receiver uses is the sender's ŝ at
/// t − τ of the link. Probed (probe_affine) over v = [z, z(t − τ_1), …, F_m].
struct MlDobLoop {
  const design::CscMultilateralParams& P;
  const std::vector<model::JointModel>& plant_m;
  const std::vector<model::JointModel>& plant_s;
  const VectorXd& b_e;
  const LinkDelays& delays;
  std::vector<CscMlDobMasterLaw> ml;
  std::vector<CscMlDobSlaveLaw> sl;
  std::vector<ExtendedStateObserver> om, os;
  std::vector<double> taus;  ///< distinct positive link delays, ascending
  int k = 0, l = 0, n = 0, m = 0;

  void init() {
    k = P.k();
    l = P.l();
    for (int j = 0; j < l; ++j)
      for (int i = 0; i < k; ++i)
        for (double t : {link_delay(delays, "master" + one_based(i) + "_to_slave" + one_based(j)),
                         link_delay(delays, "slave" + one_based(j) + "_to_master" + one_based(i))})
          if (t > 0.0 && std::find(taus.begin(), taus.end(), t) == taus.end()) taus.push_back(t);
    std::sort(taus.begin(), taus.end());
    n = kPer * (k + l);
    m = static_cast<int>(taus.size());
  }
  int width() const { return n * (1 + m) + k; }
  // block of z(t − τ) in the probe vector
  const double* at(const VectorXd& v, double tau) const {
    if (tau <= 0.0) return v.data();
    const auto idx = std::find(taus.begin(), taus.end(), tau) - taus.begin();
    return v.data() + n * (1 + idx);
  }
  double master_u(const VectorXd& v, int j, const double* z) const {
    double sd[kMlMaxSlaves] = {};
    for (int i = 0; i < l; ++i) {
      const double* zd = at(v, link_delay(delays, "slave" + one_based(i) + "_to_master" + one_based(j)));
      sd[i] = sl[i].composite(zd + kPer * (k + i) + 2);
    }
    return ml[j].input(z + 2, sd, v(n * (1 + m) + j));  // Eq (12.3)
  }
  double slave_u(const VectorXd& v, int j, const double* z) const {
    double sd[kMlMaxMasters] = {}, fd[kMlMaxMasters] = {};
    for (int i = 0; i < k; ++i) {
      const double* zd = at(v, link_delay(delays, "master" + one_based(i) + "_to_slave" + one_based(j)));
      sd[i] = ml[i].composite(zd + kPer * i + 2);
      fd[i] = v(n * (1 + m) + i);  // constant F_m^i(t − T): its delay does not matter at rest
    }
    return sl[j].input(z + 2, sd, fd);  // Eq (12.4)
  }
  static void node_rhs(const double* z, double u, double F_e, const model::JointModel& plant,
                       const ExtendedStateObserver& obs, double* dz) {
    dz[0] = z[1];
    dz[1] = plant.a1 * z[0] + plant.a2 * z[1] + plant.b * (u - F_e);
    obs.derivative(z + 2, u, z[0], dz + 2);
  }
  VectorXd rhs(const VectorXd& v) const {
    VectorXd dz = VectorXd::Zero(n);
    for (int j = 0; j < k; ++j) {
      const double* z = v.data() + kPer * j;
      node_rhs(z, master_u(v, j, z), 0.0, plant_m[j], om[j], dz.data() + kPer * j);
    }
    for (int j = 0; j < l; ++j) {
      const double* z = v.data() + kPer * (k + j);
      node_rhs(z, slave_u(v, j, z), P.k_e(j) * z[0] + b_e(j) * z[1], plant_s[j], os[j], dz.data() + kPer * (k + j));
    }
    return dz;
  }
};

// Steady state for F_m^j = 1 at every master, with the invariants of Sec 12.1 and the
// lumped uncertainty f = x2' − (a1 x1 + a2 x2 + b u) of the nominal model beside f̂.
void report_steady_state(const MlDobLoop& L, const VectorXd& x, DesignReport& r) {
  const auto& P = L.P;
  const int k = L.k, l = L.l;
  VectorXd probe = VectorXd::Zero(L.width());
  for (int i = 0; i <= L.m; ++i) probe.segment(L.n * i, L.n) = x;
  probe.tail(k).setOnes();
  const VectorXd dx = L.rhs(probe);
  VectorXd s_m(k), x_m(k);
  double worst_f = 0.0;
  for (int j = 0; j < k; ++j) {
    const double* z = x.data() + kPer * j;
    s_m(j) = L.ml[j].composite(z + 2);
    x_m(j) = z[0];
    const auto& nm = P.masters[static_cast<std::size_t>(j)];
    const double u = L.master_u(probe, j, probe.data() + kPer * j);
    const double f = dx(kPer * j + 1) - (nm.a1 * z[0] + nm.a2 * z[1] + nm.b * u);
    worst_f = std::max(worst_f, std::abs(f - z[4]));
    double sd[kMlMaxSlaves] = {};
    for (int i = 0; i < l; ++i) sd[i] = L.sl[i].composite(x.data() + kPer * (k + i) + 2);
    r.steady_state.push_back({"x_m1_master" + one_based(j), z[0], "rad/N"});
    r.steady_state.push_back({"s_m_master" + one_based(j), s_m(j), "rad/s/N"});
    r.steady_state.push_back({"F_r_master" + one_based(j), L.ml[j].reflected_force(sd), ""});
    r.steady_state.push_back({"d_m_hat_master" + one_based(j), z[4], "rad/s²/N"});
    r.steady_state.push_back({"d_m_lumped_master" + one_based(j), f, "rad/s²/N"});
  }
  const VectorXd s_ref = P.alpha * s_m;
  const VectorXd x_ref = P.lambda_s.cwiseInverse().asDiagonal() * P.alpha * P.lambda_m.asDiagonal() * x_m;
  double sum_Fe = 0.0;
  for (int j = 0; j < l; ++j) {
    const double* z = x.data() + kPer * (k + j);
    const auto& ns = P.slaves[static_cast<std::size_t>(j)];
    const double u = L.slave_u(probe, j, probe.data() + kPer * (k + j));
    const double f = dx(kPer * (k + j) + 1) - (ns.a1 * z[0] + ns.a2 * z[1] + ns.b * u);
    worst_f = std::max(worst_f, std::abs(f - z[4]));
    const double Fe = P.k_e(j) * z[0] + L.b_e(j) * z[1];
    sum_Fe += Fe;
    r.steady_state.push_back({"x_s1_slave" + one_based(j), z[0], "rad/N"});
    r.steady_state.push_back({"x_ref_slave" + one_based(j), x_ref(j), "rad/N (λ_s⁻¹ A λ_m x_m)"});
    r.steady_state.push_back({"s_s_slave" + one_based(j), L.sl[j].composite(z + 2), "rad/s/N"});
    r.steady_state.push_back({"alpha_s_m_slave" + one_based(j), s_ref(j), "rad/s/N"});
    r.steady_state.push_back({"F_e_slave" + one_based(j), Fe, ""});
    r.steady_state.push_back({"d_s_hat_slave" + one_based(j), z[4], "rad/s²/N"});
    r.steady_state.push_back({"d_s_lumped_slave" + one_based(j), f, "rad/s²/N"});
  }
  r.steady_state.push_back({"sum_F_e", sum_Fe, ""});
  r.steady_state.push_back({"max_abs_d_hat_minus_lumped", worst_f, "rad/s²/N"});
  if (worst_f > 1e-8 * std::max(1.0, x.cwiseAbs().maxCoeff()))
    r.warnings.push_back("at rest the disturbance estimates differ from the lumped uncertainty by " + g6(worst_f));
}

}  // namespace

void CscMultilateralDobArchitecture::report_observers(DesignReport& r) const {
  const int k = params().k(), l = params().l();
  for (int j = 0; j < k; ++j) {
    for (int i = 0; i < 3; ++i) r.parameters.push_back({"w_m" + one_based(j) + "_" + std::to_string(2 - i), poly_m_[j](i), ""});
    if (analysis_given_m_[j]) {
      r.parameters.push_back({"actual_a_m2_" + one_based(j), analysis_m_[j].a2, "1/s"});
      r.parameters.push_back({"actual_b_m_" + one_based(j), analysis_m_[j].b, ""});
    }
  }
  for (int j = 0; j < l; ++j) {
    for (int i = 0; i < 3; ++i) r.parameters.push_back({"w_s" + one_based(j) + "_" + std::to_string(2 - i), poly_s_[j](i), ""});
    if (analysis_given_s_[j]) {
      r.parameters.push_back({"actual_a_s2_" + one_based(j), analysis_s_[j].a2, "1/s"});
      r.parameters.push_back({"actual_b_s_" + one_based(j), analysis_s_[j].b, ""});
    }
  }
  for (int j = 0; j < k; ++j)
    for (int i = 0; i < 3; ++i) r.gains.push_back({"L_m" + one_based(j) + "_" + one_based(i), L_m_[j](i), "1/s^" + one_based(i)});
  for (int j = 0; j < l; ++j)
    for (int i = 0; i < 3; ++i) r.gains.push_back({"L_s" + one_based(j) + "_" + one_based(i), L_s_[j](i), "1/s^" + one_based(i)});
}

DesignReport CscMultilateralDobArchitecture::analyse(const LinkDelays& delays, bool with_delay_margin) const {
  const auto& P = control_.params();
  const int k = P.k(), l = P.l();
  // The Ch 11 report (its loop analysed without delays, which is cheap), its loop replaced
  // below by the loop of THESE laws and observers.
  DesignReport r = control_.analyse(LinkDelays{}, false);
  r.architecture = name();
  drop_control_loop(r);
  report_observers(r);
  r.theorem = "Ch 12: laws Eq (12.3)/(12.4) with extended state observers on the nominal models (error polynomial "
              "Eq 12.11/12.18); with the observer errors at zero the composite loop is Eq (11.6)/(11.7), so the "
              "control conditions Eq (12.23)/(12.24)/(12.26)/(12.27) (read as characteristic-polynomial conditions) "
              "are those of Ch 11 — " +
              r.theorem;
  bool any_actual = false;
  for (bool b : analysis_given_m_) any_actual = any_actual || b;
  for (bool b : analysis_given_s_) any_actual = any_actual || b;
  r.warnings.push_back(any_actual ? "the stability report analyses the loop of the laws and observers on the "
                                    "analysis_plant models (the actual plants) with the nominal environment"
                                  : "the stability report analyses the loop on the nominal models (no model "
                                    "mismatch); give masters/slaves[j].analysis_plant to analyse the actual plants");

  MlDobLoop L{P, analysis_m_, analysis_s_, b_e_, delays, {}, {}, {}, {}, {}};
  L.init();
  for (int j = 0; j < k; ++j) {
    L.ml.push_back(master_law(j));
    L.om.push_back(master_observer(j));
  }
  for (int j = 0; j < l; ++j) {
    L.sl.push_back(slave_law(j));
    L.os.push_back(slave_observer(j));
  }
  VectorXd off;
  const MatrixXd J = probe_affine([&](const VectorXd& v) { return L.rhs(v); }, L.width(), &off);
  design::DelaySystem sys;
  sys.A0 = J.leftCols(L.n);
  for (int i = 0; i < L.m; ++i) sys.delayed.push_back({L.taus[static_cast<std::size_t>(i)], J.middleCols(L.n * (1 + i), L.n)});
  const MatrixXd B = J.rightCols(k);
  record_analysed_delays(delays, r);
  analyse_loop(balanced(sys), with_delay_margin, r);  // same spectrum, smaller norms

  const VectorXd x = loop_steady_state(sys, B * VectorXd::Ones(k) + off);
  double worst_T = 0.0;
  for (const auto& [link, T] : default_links()) worst_T = std::max(worst_T, std::abs(link_delay(delays, link) - T));
  if (worst_T > 1e-12)
    r.warnings.push_back("the injected link delays differ from the design delays (T_from_*) by up to " + g6(worst_T) +
                         " s; the LMI certificate is for the design delays, the delayed-loop verdict for the injected ones");
  report_steady_state(L, x, r);
  return r;
}

std::unique_ptr<NodeLaw> CscMultilateralDobArchitecture::make_law(const std::string& role, const config::Section& node) const {
  const int k = params().k(), l = params().l();
  if (node_index(role, "operator", k) >= 0) return control_.make_law(role, node);
  if (const int j = node_index(role, "master", k); j >= 0)
    return std::make_unique<CscMlDobMasterNodeLaw>(master_law(j), master_observer(j));
  if (const int j = node_index(role, "slave", l); j >= 0)
    return std::make_unique<CscMlDobSlaveNodeLaw>(slave_law(j), slave_observer(j));
  fail_unknown_node(node, "csc_multilateral_dob", role, k, l);
}

std::string CscMultilateralDobArchitecture::canonical() const {
  std::string c = "csc_multilateral_dob|" + control_.canonical();
  for (const auto* v : {&L_m_, &L_s_})
    for (const auto& L : *v) c += ":" + g17(L(0)) + ":" + g17(L(1)) + ":" + g17(L(2));
  for (const auto* v : {&analysis_m_, &analysis_s_})
    for (const auto& a : *v) c += ":" + g17(a.a1) + ":" + g17(a.a2) + ":" + g17(a.b);
  for (Eigen::Index j = 0; j < b_e_.size(); ++j) c += ":" + g17(b_e_(j));
  return c;
}

const model::JointModel* CscMultilateralDobArchitecture::nominal_model(const std::string& role) const {
  return control_.nominal_model(role);
}

// ---------------------------------------------------------------------------------------
// Node laws

std::vector<std::string> CscMlDobMasterNodeLaw::record_columns() const {
  std::vector<std::string> c = {"x_m1", "x_m2", "x_m1_hat", "x_m2_hat", "d_m_hat", "s_m"};
  for (int i = 0; i < law_.l; ++i) c.push_back("s_s" + one_based(i) + "_delayed");
  for (const char* n : {"F_m", "F_r", "u_m"}) c.emplace_back(n);
  return c;
}

void CscMlDobMasterNodeLaw::step(LawStep& io) noexcept {
  const double y = io.device->position[0];
  update_observer(io.t_s, y);
  const double xh[3] = {obs_.estimate(0), obs_.estimate(1), obs_.estimate(2)};
  const double F_m = io.in[0].value(0);
  double s_s_d[kMlMaxSlaves] = {};
  for (int i = 0; i < law_.l; ++i) s_s_d[i] = io.in[static_cast<std::size_t>(1 + i)].value(0);
  const double s_m = law_.composite(xh);
  const double u = law_.input(xh, s_s_d, F_m);  // Eq (12.3)
  const double F_r = law_.reflected_force(s_s_d);
  hold(io.t_s, u, y);
  io.command[0] = u;
  put_output(io, 0, {s_m});
  put_output(io, 1, {F_m});
  put_output(io, 2, {F_r});
  double* r = io.record.data();
  int c = 0;
  r[c++] = y;
  r[c++] = io.device->velocity[0];
  r[c++] = xh[0];
  r[c++] = xh[1];
  r[c++] = xh[2];
  r[c++] = s_m;
  for (int i = 0; i < law_.l; ++i) r[c++] = s_s_d[i];
  r[c++] = F_m;
  r[c++] = F_r;
  r[c++] = u;
}

std::vector<std::string> CscMlDobSlaveNodeLaw::record_columns() const {
  std::vector<std::string> c = {"x_s1", "x_s2", "x_s1_hat", "x_s2_hat", "d_s_hat", "s_s", "s_s_ref", "x_s1_ref", "e_s", "e_x_s1"};
  for (int i = 0; i < law_.k; ++i) {
    c.push_back("s_m" + one_based(i) + "_delayed");
    c.push_back("F_m" + one_based(i) + "_delayed");
  }
  c.emplace_back("F_e");
  c.emplace_back("u_s");
  return c;
}

void CscMlDobSlaveNodeLaw::step(LawStep& io) noexcept {
  const double y = io.device->position[0];
  if (!started_) {
    obs_.reset();
    const double x0[3] = {y, 0.0, 0.0};
    obs_.reset(x0);
  } else {
    obs_.advance(u_prev_, y_prev_, io.t_s - t_prev_);
  }
  const double xh[3] = {obs_.estimate(0), obs_.estimate(1), obs_.estimate(2)};
  double s_m_d[kMlMaxMasters] = {}, F_m_d[kMlMaxMasters] = {};
  for (int i = 0; i < law_.k; ++i) {
    s_m_d[i] = io.in[static_cast<std::size_t>(2 * i)].value(0);
    F_m_d[i] = io.in[static_cast<std::size_t>(2 * i + 1)].value(0);
  }
  const double s_s = law_.composite(xh);
  const double u = law_.input(xh, s_m_d, F_m_d);  // Eq (12.4)
  const double s_ref = law_.reference(s_m_d);
  // x_ref' = −λ_s x_ref + s_ref, s_ref held over the period (exact): at rest λ_s⁻¹ Σ α λ_m x_m.
  if (started_) {
    const double h = io.t_s - t_prev_;
    const double e = std::exp(-law_.lambda * h);
    x_ref_ = e * x_ref_ + (1.0 - e) / law_.lambda * s_ref_prev_;
  }
  started_ = true;
  s_ref_prev_ = s_ref;
  u_prev_ = u;
  y_prev_ = y;
  t_prev_ = io.t_s;
  io.command[0] = u;
  put_output(io, 0, {s_s});
  double* r = io.record.data();
  int c = 0;
  r[c++] = y;
  r[c++] = io.device->velocity[0];
  r[c++] = xh[0];
  r[c++] = xh[1];
  r[c++] = xh[2];
  r[c++] = s_s;
  r[c++] = s_ref;
  r[c++] = x_ref_;
  r[c++] = s_s - s_ref;
  r[c++] = y - x_ref_;
  for (int i = 0; i < law_.k; ++i) {
    r[c++] = s_m_d[i];
    r[c++] = F_m_d[i];
  }
  r[c++] = io.device->force[0];
  r[c++] = u;
}

}  // namespace csc::control
