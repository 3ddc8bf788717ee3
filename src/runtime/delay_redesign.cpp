#include "runtime/delay_redesign.hpp"

#include <algorithm>
#include <cmath>
#include <cstdio>

namespace csc::runtime {

std::optional<RedesignPlan> propose_redesign(const Trial& trial, const TrialNode& node, const NodeRuntime& rt,
                                             std::int64_t now_trial_ns, std::int64_t& last_trip_ns) {
  if (!trial.safety.redesign || rt.fault() != Fault::DelayOutOfBand || rt.redesign_pending()) return std::nullopt;
  if (rt.redesigns() >= static_cast<std::uint64_t>(trial.safety.max_redesigns)) return std::nullopt;
  const std::int64_t trip = rt.fault_since_ns();
  if (trip == last_trip_ns) return std::nullopt;
  last_trip_ns = trip;
  const std::int64_t delay_ns = static_cast<std::int64_t>(std::llround(rt.fault_value() * 1e9));
  const int i = rt.fault_input();
  const auto& in = rt.spec().inputs[static_cast<std::size_t>(std::max(i, 0))];
  char b[200];
  std::snprintf(b, sizeof b, "%s, '%s' from %s seen with %.1f ms", node.name.c_str(), in.name.c_str(), in.peer.c_str(),
                static_cast<double>(delay_ns) * 1e-6);
  // The switch counts from the trip (the same time wherever the plan is made: csc-sim and the
  // nodes switch alike), but never sooner than the delivery lead from now.
  RedesignPlan p = plan_for_delay(trial, delay_ns, b, trip - rt.t0_ns());
  const RedesignPlan soonest = plan_for_delay(trial, delay_ns, b, now_trial_ns - 200'000'000);
  p.at_trial_ns = std::max(p.at_trial_ns, soonest.at_trial_ns);
  return p;
}

RedesignPlan plan_for_delay(const Trial& trial, std::int64_t delay_ns, std::string by, std::int64_t now_trial_ns) {
  RedesignPlan p;
  p.delay_ns = delay_ns;
  // Every node must have ramped to zero (ramp_down) and have the plan (half a second for the
  // command to reach the peers, resent meanwhile); on the trial's period grid.
  const std::int64_t lead = trial.safety.ramp_down_ns + 500'000'000;
  p.at_trial_ns = (now_trial_ns + lead + trial.period_ns - 1) / trial.period_ns * trial.period_ns;
  p.by = std::move(by);
  return p;
}

std::string apply_redesign(const Trial& trial, const TrialNode& node, NodeRuntime& rt, const RedesignPlan& plan) {
  const double T_s = static_cast<double>(plan.delay_ns) * 1e-9;
  auto law = trial.arch->law_for_delay(node.name, T_s);  // throws design::DesignError
  const bool changes_law = law != nullptr;
  char b[320];
  if (!rt.schedule_redesign(std::move(law), plan.delay_ns, plan.at_trial_ns)) {
    std::snprintf(b, sizeof b, "delay guard: a re-design is still pending; the one for T = %.1f ms (%s) is ignored",
                  T_s * 1e3, plan.by.c_str());
    return b;
  }
  std::snprintf(b, sizeof b,
                "delay guard: %s for T = %.1f ms measured by %s; every node switches at t = %.3f s and ramps back in "
                "over %.0f ms",
                changes_law ? "gains re-designed" : "nothing to re-design (no gain of this node depends on it)", T_s * 1e3, plan.by.c_str(),
                static_cast<double>(plan.at_trial_ns) * 1e-9, static_cast<double>(trial.safety.reengage_ramp_ns) * 1e-6);
  return b;
}

}  // namespace csc::runtime
