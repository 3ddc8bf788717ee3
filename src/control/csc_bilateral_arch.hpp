// csc-teleop — the bilateral composite state convergence architecture of thesis Ch 6 as a
// selectable architecture ("csc_bilateral"): design keys, gains, report and the three roles.
//
//   operator ──F_m──▶ master ──s_m, F_m──▶ slave
//            ◀──F_r──        ◀────s_s─────
#pragma once

#include "control/architecture.hpp"
#include "control/csc_bilateral_law.hpp"
#include "design/csc_bilateral.hpp"

namespace csc::control {

class CscBilateralArchitecture final : public Architecture {
 public:
  std::string name() const override { return "csc_bilateral"; }
  void read(const config::Section& design) override;
  void solve() override;
  std::vector<RoleTemplate> roles() const override;
  LinkDelays default_links() const override;
  DesignReport analyse(const LinkDelays& delays, bool with_delay_margin) const override;
  std::unique_ptr<NodeLaw> make_law(const std::string& role, const config::Section& node) const override;
  std::string canonical() const override;
  const model::JointModel* nominal_model(const std::string& role) const override;
  /// Re-designs from the design keys (not when design.gains were given explicitly).
  bool supports_redesign() const override { return !gains_given_; }
  /// master_to_slave and slave_to_master (T of Theorem 6.2); the operator's links have none.
  std::vector<std::string> redesign_links() const override { return {"master_to_slave", "slave_to_master"}; }
  /// Theorem 6.2 solved again with T = T_s (and p again when p is full_reflection); refused
  /// when the true delayed loop at T_s both ways is not stable.
  std::unique_ptr<NodeLaw> law_for_delay(const std::string& role, double T_s) const override;

  const design::CscBilateralParams& params() const noexcept { return params_; }
  const design::CscBilateralDesign& design() const noexcept { return design_; }

 private:
  design::CscBilateralParams params_;
  bool p_full_reflection_ = false;
  bool gains_given_ = false;  ///< design.gains in the file: used as they are, conditions not solved
  design::CscBilateralGains given_{};
  design::CscBilateralDesign design_;
};

/// Master law as a node law. Ports: in[0] operator force, in[1] slave composite;
/// out[0] master composite, out[1] operator force forwarded, out[2] reflected force.
class CscMasterNodeLaw final : public NodeLaw {
 public:
  explicit CscMasterNodeLaw(const CscMasterLaw& law) : law_(law) {}
  std::vector<std::string> record_columns() const override;
  void step(LawStep& io) noexcept override;
  /// The law's gains and model.
  const CscMasterLaw& law() const noexcept { return law_; }

 private:
  CscMasterLaw law_;
};

/// Slave law as a node law. Ports: in[0] master composite, in[1] operator force (both
/// delayed); out[0] slave composite.
class CscSlaveNodeLaw final : public NodeLaw {
 public:
  explicit CscSlaveNodeLaw(const CscSlaveLaw& law) : law_(law) {}
  std::vector<std::string> record_columns() const override;
  void step(LawStep& io) noexcept override;
  /// The law's gains and model.
  const CscSlaveLaw& law() const noexcept { return law_; }

 private:
  CscSlaveLaw law_;
};

}  // namespace csc::control
