// csc-teleop — the operator's side: turns the haptic device into the operator force F_m and
// renders the reflected force back on the hand. The same for every architecture.
#pragma once

#include <array>
#include <cstdint>
#include <memory>
#include <string>
#include <vector>

#include "control/node_law.hpp"

namespace csc::config {
class Section;
}

namespace csc::control {

/// How the operator force is obtained (the node's `force:` map).
struct OperatorForceMapping {
  enum class From {
    Position,  ///< F_m = k_op (x_op − x0): the thesis' haptic set-up (Sec 3.4, 6.3)
    Sensor,    ///< F_m = the device's force channel (constant-force operator, force sensor)
  };
  From from = From::Position;
  double k_op = 5.0;        ///< N/m (Sec 6.3: k_op = 5)
  double x0_m = 0.0;        ///< m
  double render_gain = 1.0; ///< the device renders −render_gain · F_r
};

/// Reads `force: {from: position|sensor, k_op_N_per_m, x0_m, render_gain}`.
OperatorForceMapping read_operator_mapping(const config::Section& force);

/// The engagement lifecycle of the operator's side (`nodes.<operator>.engagement`). The
/// coupling of the hand to the trial — the operator force sent to the master and the reflected
/// force rendered on the hand — has a gain g ∈ [0, 1]:
/// - deadman: g ramps to 1 while the device's button is held and to 0 when it is let go
///   (over ramp_s, so neither force steps: bumpless engagement and release). Released, the
///   operator sends F_m = 0 and the hand feels nothing; the master and slave stay under their
///   laws (the design's regime with no operator force). Before the first press: disengaged.
/// - align: at every engagement the position mapping's zero x0 moves to the hand's position,
///   so the operator force starts from 0 wherever the hand is (initial offsets aligned).
/// - clutch: while the clutch button is held, the hand moves freely — the rendered force ramps
///   to 0 and the sent operator force is held at its value at the press, so the remote side
///   does not follow the hand. On release the mapping is re-indexed (x0 ← x − F_held/k_op): the
///   force continues from the held value; a force-sensor mapping blends from the held value to
///   the sensor over ramp_s. The render ramps back in.
/// Absent section: always engaged (g = 1), as the thesis' experiments run.
struct EngagementSettings {
  bool enabled = false;  ///< the section is present
  bool deadman = true;   ///< engage only while DeviceState::button is held
  bool clutch = false;   ///< DeviceState::clutch repositions the hand
  bool align = false;    ///< x0 ← hand position at every engagement (position mapping)
  double ramp_s = 0.5;   ///< g (and the clutch's render gain) change by at most period/ramp_s per period
};

/// Reads `engagement: {deadman, clutch, align, ramp_s}` (absent: disabled).
EngagementSettings read_engagement(const config::Section& node);

/// The operator law of every architecture: reads `force:` and `engagement:` of the node.
std::unique_ptr<NodeLaw> make_operator_law(const config::Section& node, int dof);

/// Ports: in[0] reflected force F_r; out[0] operator force F_m.
class OperatorLaw final : public NodeLaw {
 public:
  OperatorLaw(OperatorForceMapping m, int dof, EngagementSettings e = {});
  std::vector<std::string> record_columns() const override;
  void step(LawStep& io) noexcept override;
  void check_device(const seam::DeviceInfo& info, const config::Section& node) const override;
  std::vector<LawCounter> counters() const override;

  /// Coupling gain g now (1 without an engagement section).
  double coupling_gain() const noexcept { return g_; }
  /// Times the deadman engaged the coupling / let it go; clutch presses.
  std::uint64_t engagements() const noexcept { return engagements_; }
  std::uint64_t releases() const noexcept { return releases_; }
  std::uint64_t clutches() const noexcept { return clutches_; }

 private:
  OperatorForceMapping m_;
  int dof_;
  EngagementSettings e_;
  double g_ = 1.0;          ///< coupling gain (deadman)
  double g_render_ = 1.0;   ///< render gain (clutch)
  double blend_ = 1.0;      ///< 0 → 1 after a clutch release: held force → live force
  double last_t_s_ = -1.0;  ///< previous step's time (ramps need the period)
  bool pressed_ = false, clutched_ = false;
  std::array<double, seam::kMaxJoints> x0_{};      ///< position mapping zero per joint, m
  std::array<double, seam::kMaxJoints> F_held_{};  ///< operator force held by the clutch, N
  std::array<double, seam::kMaxJoints> F_live_{};  ///< last unscaled operator force, N
  std::uint64_t engagements_ = 0, releases_ = 0, clutches_ = 0;
};

}  // namespace csc::control
