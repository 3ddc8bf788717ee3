// csc-teleop — the delay guard's action `redesign` (safety.delay_guard.action): when a link's
// measured delay leaves the band the gains were designed for, the trial re-designs the gains
// for the measured delay instead of staying in its safe state.
//
// The node whose guard tripped proposes a plan: the one-way delay it measured and a trial time
// for the switch, late enough for every node to ramp to its safe state and for the plan to
// reach them (node processes broadcast it as a TrialCommand of kind Redesign; csc-sim hands it
// to every node). Each node designs its own law for the plan's delay (Architecture::
// law_for_delay, a few ms, off the loop) and schedules it (NodeRuntime::schedule_redesign):
// ramp to zero, switch at the common time, ramp back in. Every node switches to gains of one
// design, at one time. No stable design for the delay: the node stays safe and says why.
#pragma once

#include <cstdint>
#include <optional>
#include <string>

#include "runtime/node_runtime.hpp"
#include "runtime/trial.hpp"

namespace csc::runtime {

/// A re-design every node of a trial applies.
struct RedesignPlan {
  std::int64_t delay_ns = 0;     ///< one-way delay the gains are designed for (every delayed link)
  std::int64_t at_trial_ns = 0;  ///< trial time of the switch
  std::string by;                ///< the node that measured it, and what
  bool operator==(const RedesignPlan& o) const noexcept { return delay_ns == o.delay_ns && at_trial_ns == o.at_trial_ns; }
};

/// The plan node `rt` proposes at its trial time `now_trial_ns` (switching ramp_down + 0.5 s
/// after its trip, at least 0.3 s from now), or nullopt: the trial's
/// action is not redesign, the node's guard has not tripped (Fault::DelayOutOfBand), a
/// re-design is pending already, the re-designs are used up, or this trip was proposed already
/// (`last_trip_ns`: the fault_since_ns() of the last proposal; updated). In node processes only
/// the trial's coordinator turns a proposal into a plan (others send it as a request), so one
/// plan at a time exists.
std::optional<RedesignPlan> propose_redesign(const Trial& trial, const TrialNode& node, const NodeRuntime& rt,
                                             std::int64_t now_trial_ns, std::int64_t& last_trip_ns);

/// Designs `node`'s law for `plan` and schedules it on `rt`; returns a line for the log.
/// Throws design::DesignError when no stable design exists for the plan's delay (the node
/// then stays as it is: in its safe state when its guard tripped).
std::string apply_redesign(const Trial& trial, const TrialNode& node, NodeRuntime& rt, const RedesignPlan& plan);

/// The plan for a measured one-way delay `delay_ns` at trial time `now_trial_ns`: the switch
/// ramp_down + 0.5 s later (every node at zero, the plan delivered), on the period grid.
RedesignPlan plan_for_delay(const Trial& trial, std::int64_t delay_ns, std::string by, std::int64_t now_trial_ns);

}  // namespace csc::runtime
