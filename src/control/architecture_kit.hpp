// csc-teleop — the parts every architecture is assembled from, so that a new architecture is
// its design file (design/<name>), its law file (control/architectures/<name>), its test,
// its scenario and one line of the table in architecture.cpp:
//
//   - given or solved gains: `design.gains` read once, and the design it stands for;
//   - shared keys: joints, the composite gains, p or full_reflection, the analysis plants;
//   - the design report: solutions, discarded roots, given-gain residuals, analysed delays,
//     the canonical numbers;
//   - the composite master node of the three-channel architectures (Ch 6, 10);
//   - k × l nodes (Ch 5, 11, 12): node names, roles with their ports, links and design delays,
//     the node counts and per-node keys;
//   - the delayed closed loop x' = A0 x + Σ A_τ x(t − τ) assembled entry by entry.
// The roles of the bilateral architectures are bilateral_roles (architecture.hpp), the node-law
// scaffolding LawNode / CSC_NODE_LAW (node_law.hpp) and ObservedLawNode (eso.hpp).
//
// Nothing here knows an architecture's equations; those stay in its own files.
#pragma once

#include <initializer_list>
#include <map>
#include <optional>
#include <string>
#include <vector>

#include <Eigen/Dense>

#include "config/number_text.hpp"
#include "config/section.hpp"
#include "control/architecture.hpp"
#include "design/delay_system.hpp"
#include "model/joint_model.hpp"

namespace csc::control {

// ---------------------------------------------------------------------------------------
// Names and numbers in reports

/// 1-based text of a node or gain index: "master" + one_based(0) == "master1".
std::string one_based(int i);

/// `v` with 6 significant digits (%.6g), as reports quote residuals and delays.
std::string g6(double v);

/// j for node `name` == prefix + (j + 1) with 0 <= j < count (no leading zero), else -1.
int node_index(const std::string& name, const std::string& prefix, int count);

// ---------------------------------------------------------------------------------------
// Given or solved gains

/// What `design.gains` means in every architecture that can solve its conditions.
inline constexpr const char* kGivenGainsDoc = "explicit gains (e.g. from a tuner): the conditions are then not solved";
/// The choice rule a report gives for gains taken from the trial file.
inline constexpr const char* kGivenGainsRule =
    "given in the trial file (design.gains); the design conditions were not solved";

/// The gains of `design.gains` when the trial file gives them (then the design conditions are
/// not solved: the gains are used as they are and the report gives their residuals).
template <class Gains>
class GivenGains {
 public:
  /// Reads `design.gains` with `read_gains(section) -> Gains` when present; forgets any
  /// earlier gains otherwise.
  template <class Read>
  void read(const config::Section& design, Read&& read_gains, const char* doc = kGivenGainsDoc) {
    given_ = false;
    value_ = Gains{};
    if (auto g = design.optional_section("gains", {doc})) {
      value_ = read_gains(*g);
      given_ = true;
    }
  }
  bool given() const noexcept { return given_; }
  const Gains& value() const noexcept { return value_; }

 private:
  bool given_ = false;
  Gains value_{};
};

/// The design that given gains stand for, in a design type whose conditions have several
/// regular roots (gains, regular, discarded, rule): the gains as the only regular solution,
/// chosen by `rule`.
template <class Design, class Gains>
Design given_design(const Gains& gains, const char* rule = kGivenGainsRule) {
  Design d{};
  d.gains = gains;
  d.regular = {gains};
  d.rule = rule;
  return d;
}

/// `solve()` unless the gains are given, else given_design of them.
template <class Design, class Gains, class Solve>
Design given_or_solved(const GivenGains<Gains>& given, Solve&& solve) {
  return given.given() ? given_design<Design>(given.value()) : solve();
}

/// "given gains: largest <conditions> <largest>" with `digits` significant digits: the
/// report's warning that the gains were not solved for, and how far they are from the
/// conditions' solution.
std::string given_gains_residual(const std::string& conditions, double largest, int digits = 3);

/// design.p of the composite designs (Ch 6, 7, 9): a pole (documented by `doc`), or the word
/// full_reflection, which gives `p = full()` (F_r/F_m = 1, e.g. Eq 9.24; refused unless > 0,
/// i.e. k_f k_e > 0). Returns whether it was the word.
template <class Full>
bool read_pole_or_full_reflection(const config::Section& d, const char* doc, Full&& full, double& p) {
  const config::Value* pv = d.raw("p");
  if (pv && pv->is_scalar() && pv->scalar == "full_reflection") {
    p = full();
    if (!(p > 0)) d.fail("p", "full_reflection gives p = " + config::g17(p) + " ≤ 0 (k_f k_e must be > 0)");
    return true;
  }
  p = d.number("p", {"1/s", 0, 1e5, true, doc});
  return false;
}

/// The plants and environment a bilateral report analyses when the laws hold no plant model
/// (the compensators of Ch 6 Eq 6.49/6.50 and the PD of Ch 9 Eq 9.29): design.master and
/// design.slave {a1 (0), a2, b > 0}, design.environment {k_e, b_e (0)} and the design delay T_s.
struct AnalysisPlants {
  model::JointModel master{}, slave{};
  double k_e = 0, b_e = 0;  ///< N·m/rad, N·m·s/rad
  double T = 0;             ///< design delay, s
};

/// Reads AnalysisPlants; `gain_doc` documents b.
AnalysisPlants read_analysis_plants(const config::Section& d, const char* gain_doc);

/// ":v1:v2…" with every value at 17 significant digits: the canonical text (trial
/// fingerprint) of an architecture's numbers.
std::string canonical_numbers(std::initializer_list<double> v);

/// canonical_numbers of AnalysisPlants: the models, environment and design delay.
std::string canonical_numbers(const AnalysisPlants& a);

// ---------------------------------------------------------------------------------------
// The design report

/// Every regular solution (as `gains_of(gains)` lists it) and every discarded root with its
/// reason (after `label(gains)`), for designs that keep them (regular, discarded[].gains/.reason).
template <class Design, class GainsOf, class Label>
void report_roots(const Design& d, const GainsOf& gains_of, const Label& label, DesignReport& r) {
  for (const auto& g : d.regular) r.solutions.push_back(gains_of(g));
  for (const auto& x : d.discarded) r.discarded.push_back(label(x.gains) + x.reason);
}

/// "G2=… k_m=… k_s=… r_s=…: ", the label of a discarded root of the composite designs
/// (Ch 6, 7, 9: the roots of Eq 6.28-6.31 and their counterparts).
std::string composite_root_label(double G2, double k_m, double k_s, double r_s);

/// "name=value … : " over gain quantities (values cut to 10 characters of %.17g), the label
/// of a discarded root of the state-convergence designs (Ch 2, 3).
std::string quantities_label(const std::vector<Quantity>& q);

/// The nominal model of node `role` of a bilateral architecture: `master`, `slave`, or
/// nullptr for any other node (the operator).
const model::JointModel* bilateral_model(const std::string& role, const model::JointModel& master,
                                         const model::JointModel& slave);

/// `rule`, then " [search]" when the design says how it searched.
std::string rule_with_search(const std::string& rule, const std::string& search);

/// The two delayed links of a bilateral trial (the operator sits at the master).
struct BilateralDelays {
  double T_ms = 0;  ///< master_to_slave, s
  double T_sm = 0;  ///< slave_to_master, s
};

/// master_to_slave and slave_to_master of `delays` (which must have them), entered in the
/// report as the delays analysed.
BilateralDelays analysed_bilateral_delays(const LinkDelays& delays, DesignReport& r);

/// Warns when the injected delays are not the design delay `T` (s).
void warn_off_design_delay(const BilateralDelays& d, double T, DesignReport& r);

/// Every link delay of `delays`, entered in the report as analysed ("T_<link>").
void record_analysed_delays(const LinkDelays& delays, DesignReport& r);

/// Delay of `link` in `delays`, 0 when the trial has no such link.
double link_delay(const LinkDelays& delays, const std::string& link);

// ---------------------------------------------------------------------------------------
// The composite master node (Ch 6 Eq 6.32, Ch 10 Eq 10.3)

/// Recorded signals of composite_master_step.
std::vector<std::string> composite_master_columns();

/// One period of a composite master with one slave composite: in[0] operator force F_m,
/// in[1] slave composite s_s (delayed); out[0] its composite s_m, out[1] F_m forwarded,
/// out[2] the reflected force; the command is the law's input u(x1, x2, s_s, F_m).
template <class Law>
void composite_master_step(const Law& law, LawStep& io) noexcept {
  const double x1 = io.device->position[0], x2 = io.device->velocity[0];
  const double F_m = io.in[0].value(0);
  const double s_s_d = io.in[1].value(0);
  const double s_m = law.composite(x1, x2);
  const double u = law.input(x1, x2, s_s_d, F_m);
  const double F_r = law.reflected_force(s_s_d);
  io.command[0] = u;
  put_output(io, 0, {s_m});
  put_output(io, 1, {F_m});
  put_output(io, 2, {F_r});
  put_record(io, {x1, x2, s_m, s_s_d, F_m, F_r, u});
}

// ---------------------------------------------------------------------------------------
// k × l nodes: operator1..k at master1..k, slave1..l

/// The masters and slaves sections of a k × l design.
struct MultilateralNodes {
  std::vector<config::Section> masters, slaves;
  int k() const noexcept { return static_cast<int>(masters.size()); }
  int l() const noexcept { return static_cast<int>(slaves.size()); }
};

/// Reads `design.masters` and `design.slaves` and refuses counts above `max_k` / `max_l` (the
/// port limits: a slave node has 2k inputs, a master node 1 + l).
MultilateralNodes read_multilateral_nodes(const config::Section& d, const char* masters_doc, const char* slaves_doc,
                                          int max_k, int max_l);

/// `n` numbers under `key`, or one meaning n equal ones; absent, `fallback` for all (when
/// there is one; else the key is required).
std::vector<double> read_per_node(const config::Section& s, const std::string& key, std::size_t n,
                                  const config::NumberSpec& spec, std::optional<double> fallback);

/// A joint x2' = a1 x1 + a2 x2 + b u with b ≠ 0, its keys documented against `equation`
/// (e.g. "Eq 11.2"); `gain_doc` documents b (default: "input gain, non-zero (<equation>)").
model::JointModel read_joint(const config::Section& s, const std::string& equation, const std::string& gain_doc = "");

/// G2, k_m, k_s, r_s and r_m (default `r_m_default`, k_f k_e) of `design.gains` in the
/// composite designs (Ch 6 Eq 6.28-6.31, Ch 7, Ch 9), into `G`'s fields of those names.
template <class Gains>
void read_composite_gains(const config::Section& g, double r_m_default, Gains& G) {
  const config::NumberSpec any{"", -1e9, 1e9, false, "gain"};
  G.G2 = g.number("G2", any);
  G.k_m = g.number("k_m", any);
  G.k_s = g.number("k_s", any);
  G.r_s = g.number("r_s", any);
  G.r_m = g.number_or("r_m", r_m_default, {"", -1e9, 1e9, false, "default k_f k_e"});
}

/// Reads design.gains of the composite designs into a `Gains` (read_composite_gains), for
/// GivenGains::read.
template <class Gains>
auto composite_gains_reader(double r_m_default) {
  return [r_m_default](const config::Section& g) {
    Gains G;
    read_composite_gains(g, r_m_default, G);
    return G;
  };
}

/// design.solution of a design that lists its solutions (options with choose_index and
/// initial_guess): an index into the list or gains (`read_gains(section)`) refined to the
/// nearest solution. Returns whether the section was given.
template <class Options, class ReadGains>
bool read_solution_choice(const config::Section& d, Options& options, ReadGains&& read_gains, const char* doc) {
  auto sol = d.optional_section("solution", {doc});
  if (!sol) return false;
  const bool has_i = sol->has("index"), has_g = sol->has("initial_guess");
  if (has_i && has_g) sol->fail_here("give either index or initial_guess, not both");
  if (has_i) options.choose_index = static_cast<int>(sol->integer("index", {"", 0, 1e6, false, "index into the listed solutions"}));
  if (auto ig = sol->optional_section("initial_guess", {"gains (names as design.gains) refined to the nearest solution"}))
    options.initial_guess = read_gains(*ig);
  if (!has_i && !has_g) sol->fail_here("expected index or initial_guess");
  return true;
}

/// Warns for every slave j whose authority factors α_j (row j of `alpha`, Eq 5.15/11.1) do
/// not sum to 1; `tail` follows "not 1".
void warn_authority_sums(const Eigen::MatrixXd& alpha, const std::string& tail, std::vector<std::string>& warnings);

/// What the masters and slaves of a k × l architecture publish: topics `prefix` + …, the
/// nodes' own stream (`state`: "composite" or "state") `width` values wide.
struct MultilateralStreams {
  std::string prefix;                ///< e.g. "csc_ml_"
  std::string state = "composite";   ///< master_<state> / slave_<state>
  int width = 1;                     ///< values of one master or slave state sample
};

/// The roles: operator j ↔ master j; master j → every slave (its state and its operator's
/// force), every slave → every master (its state).
std::vector<RoleTemplate> multilateral_roles(const MultilateralStreams& s, int k, int l);

/// The links with their design delays: master i → slave j T_s(j, i), slave j → master i
/// T_m(i, j) (T_s is l × k, T_m k × l); operator j ↔ master j none.
LinkDelays multilateral_links(const Eigen::MatrixXd& T_s, const Eigen::MatrixXd& T_m);

/// Largest |injected − design| delay over the master–slave links (0 for links `delays` lacks
/// counted as injected 0).
double largest_delay_deviation(const LinkDelays& delays, const Eigen::MatrixXd& T_s, const Eigen::MatrixXd& T_m);

/// Refuses a node name that is none of operator1..k, master1..k, slave1..l.
[[noreturn]] void fail_unknown_node(const config::Section& node, const std::string& architecture, const std::string& role,
                                    int k, int l);

// ---------------------------------------------------------------------------------------
// The delayed closed loop

/// x' = A0 x + Σ A_τ x(t − τ), assembled entry by entry: entries of equal delay share one
/// matrix, τ ≤ 0 goes into A0.
class DelayedLoop {
 public:
  explicit DelayedLoop(int n);
  Eigen::MatrixXd& A0() noexcept { return sys_.A0; }
  /// Adds `v` to entry (row, col) of the matrix of delay `tau`.
  void add(double tau, int row, int col, double v);
  /// The system, delay terms in ascending delay.
  design::DelaySystem delay_system() const;

 private:
  int n_;
  design::DelaySystem sys_;
  std::map<double, Eigen::MatrixXd> by_delay_;
};

}  // namespace csc::control
