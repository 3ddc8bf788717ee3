// csc-teleop — an architecture: its design parameters, its solved gains, its stability
// report, and the laws of every role, selectable by name in the trial file.
#pragma once

#include <complex>
#include <map>
#include <memory>
#include <string>
#include <vector>

#include "control/node_law.hpp"
#include "model/joint_model.hpp"
#include "seam/sample.hpp"

namespace csc::config {
class Section;
}

namespace csc::control {

/// One stream endpoint of a role, before the trial's links give it a delay.
struct PortTemplate {
  std::string name;   ///< e.g. "slave_composite"
  std::string topic;  ///< DDS topic
  seam::StreamKind kind = seam::StreamKind::Composite;
  std::string peer;   ///< role at the other end
  int width = 1;      ///< values per sample
  bool watchdog = true;
};

/// The ports of one node of an architecture.
struct RoleTemplate {
  std::string role;  ///< "operator", "master", "slave": selects the node executable csc-<role>
  std::vector<PortTemplate> inputs;
  std::vector<PortTemplate> outputs;
  std::string name{};  ///< node name, e.g. "master2" in a multilateral trial; empty: the role.
                     ///< Port peers and link names ("<from>_to_<to>") use node names.
  /// The node's name.
  const std::string& node() const noexcept { return name.empty() ? role : name; }
};

/// A named value with its unit, for reports.
struct Quantity {
  std::string name;
  double value = 0;
  std::string unit;
};

/// One stream of a bilateral architecture between master and slave (topic, values per sample).
struct BilateralStream {
  std::string name;   ///< port name at both ends, e.g. "master_state"
  std::string topic;  ///< DDS topic
  seam::StreamKind kind = seam::StreamKind::Composite;
  int width = 1;
};

/// The nodes of a bilateral architecture: the operator at the master (operator_force to it,
/// reflected_force back, `operator_width` values each), the master publishing `to_slave` and
/// the slave `to_master`. Port order (the laws' in[] / out[]): master in: operator_force, then
/// to_master; master out: to_slave, then reflected_force; slave in: to_slave; slave out:
/// to_master.
std::vector<RoleTemplate> bilateral_roles(const std::vector<BilateralStream>& to_slave,
                                          const std::vector<BilateralStream>& to_master, int operator_width = 1);

/// The nodes of every three-channel bilateral composite architecture (Ch 6, 7, 8, 9): the
/// master sends its composite and the operator's force to the slave, the slave its composite
/// back, and the master reflects a force to the operator. `topic_prefix` names the
/// master–slave topics (e.g. "csc_" → csc_master_composite); the operator's topics are shared by
/// every architecture. `width`: values per sample (joints).
std::vector<RoleTemplate> three_channel_roles(const std::string& topic_prefix, int width = 1);

/// What `csc-design` prints for an architecture.
struct DesignReport {
  std::string architecture;
  std::string theorem;                          ///< e.g. "Theorem 6.2 / Appendix A (T > 0)"
  std::vector<Quantity> parameters;             ///< effective design inputs
  std::vector<Quantity> gains;                  ///< the chosen solution
  std::vector<std::vector<Quantity>> solutions; ///< every regular real solution found
  std::vector<std::string> discarded;           ///< roots rejected and why
  std::string choice_rule;
  std::vector<std::complex<double>> taylor_poles;   ///< closed loop with x(t−T) ≈ x − T ẋ
  std::string taylor_verdict;
  std::vector<std::complex<double>> delayed_roots;  ///< rightmost roots of the true delayed loop
  std::string delayed_verdict;
  double spectral_abscissa = 0;
  bool delay_margin_computed = false;
  bool delay_margin_unbounded = false;
  double delay_margin_factor = 0;               ///< delays can be scaled by this before instability
  /// false: the margin search stopped at its work limit (design::kDelayMarginWork) and
  /// `delay_margin_factor` is only the largest factor verified.
  bool delay_margin_complete = true;
  std::vector<Quantity> analysed_delays;        ///< the link delays the analysis used
  std::vector<Quantity> steady_state;           ///< predicted steady state per unit operator force
  std::vector<std::string> warnings;
  /// Taylor model stable but the true delayed loop is not: nodes refuse to run it unless
  /// `design.allow_unstable: true`.
  bool truly_unstable = false;
};

/// Constant delays of the links, by link name ("master_to_slave", …), s.
using LinkDelays = std::map<std::string, double>;

/// The thesis' bilateral links: master↔slave delayed by T_s both ways; the operator sits at the
/// master, so its links default to no injected delay.
LinkDelays bilateral_links(double T_s);

class Architecture {
 public:
  virtual ~Architecture() = default;
  /// Registry name, e.g. "csc_bilateral".
  virtual std::string name() const = 0;
  /// Reads and validates the `design:` section (throws config::ConfigError).
  virtual void read(const config::Section& design) = 0;
  /// Solves the design conditions (throws design::DesignError).
  virtual void solve() = 0;
  /// The roles with their ports.
  virtual std::vector<RoleTemplate> roles() const = 0;
  /// Link names this architecture uses, each with its default delay (from the design), s.
  virtual LinkDelays default_links() const = 0;
  /// Stability and steady-state report for the given link delays (after solve()). The delay
  /// margin (a scan of the spectrum over delay factors, about a second) only when asked.
  virtual DesignReport analyse(const LinkDelays& delays, bool with_delay_margin) const = 0;
  /// The law of node `role` (a node name: the role itself in bilateral trials, e.g. "slave2"
  /// in multilateral ones), reading node-specific keys from the node's section (e.g. the
  /// operator's force mapping).
  virtual std::unique_ptr<NodeLaw> make_law(const std::string& role, const config::Section& node) const = 0;
  /// Canonical text of the effective control parameters and gains (trial fingerprint).
  virtual std::string canonical() const = 0;
  /// Nominal plant model of a node (what a device configured with `plant: nominal` uses),
  /// or nullptr when it has none. `role` is a node name as in make_law.
  virtual const model::JointModel* nominal_model(const std::string& role) const = 0;
  /// True when law_for_delay can re-design this architecture's gains for another delay (the
  /// delay guard's action `redesign`).
  virtual bool supports_redesign() const { return false; }
  /// The links whose delay law_for_delay's T_s is (the others keep their design delay).
  virtual std::vector<std::string> redesign_links() const { return {}; }
  /// The law of node `role` with gains designed for the one-way delay `T_s` on every delayed
  /// link, the rest of the design unchanged; nullptr when the role's law does not depend on
  /// the delay (the operator's). Not real-time. Throws design::DesignError when the design
  /// conditions have no solution for T_s or its true delayed loop is not stable there, and
  /// std::logic_error when the architecture cannot re-design.
  virtual std::unique_ptr<NodeLaw> law_for_delay(const std::string& role, double T_s) const;
};

/// Declares, in an architecture class, its registry name `NAME` and the overrides every
/// architecture defines in its control/architectures/<name>.cpp: the interface above is
/// written once here rather than in every header.
#define CSC_ARCHITECTURE_INTERFACE(NAME)                                                             \
  std::string name() const override { return NAME; }                                                \
  void read(const config::Section& design) override;                                                 \
  void solve() override;                                                                             \
  std::vector<RoleTemplate> roles() const override;                                                  \
  LinkDelays default_links() const override;                                                         \
  DesignReport analyse(const LinkDelays& delays, bool with_delay_margin) const override;             \
  std::unique_ptr<NodeLaw> make_law(const std::string& role, const config::Section& node) const override; \
  std::string canonical() const override;                                                            \
  const model::JointModel* nominal_model(const std::string& role) const override

/// Creates an architecture by name; nullptr if unknown.
std::unique_ptr<Architecture> make_architecture(const std::string& name);
/// Names of the known architectures.
std::vector<std::string> architecture_names();

}  // namespace csc::control
