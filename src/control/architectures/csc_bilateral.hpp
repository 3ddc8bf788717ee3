// csc-teleop — the bilateral composite state convergence architecture of thesis Ch 6 as a
// selectable architecture ("csc_bilateral"): design keys, gains, report and the three roles.
//
//   operator ──F_m──▶ master ──s_m, F_m──▶ slave
//            ◀──F_r──        ◀────s_s─────
#pragma once

#include "control/architecture.hpp"
#include "control/architecture_kit.hpp"
#include "control/csc_bilateral_law.hpp"
#include "design/csc_bilateral.hpp"

namespace csc::control {

std::unique_ptr<Architecture> make_csc_bilateral_architecture();

class CscBilateralArchitecture final : public Architecture {
 public:
  CSC_ARCHITECTURE_INTERFACE("csc_bilateral");
  /// Re-designs from the design keys (not when design.gains were given explicitly).
  bool supports_redesign() const override { return !given_.given(); }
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
  GivenGains<design::CscBilateralGains> given_;  ///< design.gains: used as they are, conditions not solved
  design::CscBilateralDesign design_;
};

/// Master law as a node law. Ports: in[0] operator force, in[1] slave composite;
/// out[0] master composite, out[1] operator force forwarded, out[2] reflected force.
CSC_NODE_LAW(CscMasterNodeLaw, CscMasterLaw);

/// Slave law as a node law. Ports: in[0] master composite, in[1] operator force (both
/// delayed); out[0] slave composite.
CSC_NODE_LAW(CscSlaveNodeLaw, CscSlaveLaw);

}  // namespace csc::control
