// csc-teleop — what a node says about its safe state: the messages of its log, its status and
// its summary, from the node runtime's fault and counters.
#include "runtime/node_messages.hpp"

#include <cstdio>

#include "runtime/trial.hpp"

namespace csc::runtime {

namespace {

double msec(std::int64_t ns) { return static_cast<double>(ns) * 1e-6; }

// "(peer losses N, re-engagements M)", appended to the messages about peer loss.
std::string engagement_counts(const NodeRuntime& rt) {
  char b[96];
  std::snprintf(b, sizeof b, " (peer losses %llu, re-engagements %llu)", static_cast<unsigned long long>(rt.peer_losses()),
                static_cast<unsigned long long>(rt.reengagements()));
  return b;
}

}  // namespace

// The message after a re-engagement (the node runs again; see NodeRuntime's engagement note).
std::string reengaged_message(const NodeRuntime& rt, const Trial& trial) {
  const int i = rt.lost_input();
  const auto& in = rt.spec().inputs[static_cast<std::size_t>(i < 0 ? 0 : i)];
  char b[256];
  std::snprintf(b, sizeof b, "re-engaged: '%s' from %s is back (restarts seen: %llu); command ramped in over %.0f ms",
                in.name.c_str(), in.peer.c_str(),
                static_cast<unsigned long long>(rt.reengaged_restarts()),
                msec(trial.safety.reengage_ramp_ns));
  return b + engagement_counts(rt);
}

// The default delay check tripped (safety.delay_guard action warn): the first excursion, loudly.
std::string delay_check_message(const NodeRuntime& rt, const Trial& trial) {
  const auto w = rt.delay_warnings();
  const auto& in = rt.spec().inputs[static_cast<std::size_t>(w.first_input < 0 ? 0 : w.first_input)];
  char b[420];
  std::snprintf(b, sizeof b,
                "delay check: '%s' from %s seen with %.1f ms delay at t = %.3f s, outside the design's %.1f ± %.1f ms for "
                "more than %.0f ms (%llu time%s so far): the gains assume the design delay; the node keeps running "
                "(safety.delay_guard: set action safe_state to stop instead, or off)",
                in.name.c_str(), in.peer.c_str(), w.first_delay_s * 1e3, w.first_at_s, msec(in.design_delay_ns),
                msec(trial.safety.delay_band_ns), msec(trial.safety.delay_hold_ns), static_cast<unsigned long long>(w.trips),
                w.trips == 1 ? "" : "s");
  return b;
}

std::string fault_message(const NodeRuntime& rt, const Trial& trial) {
  switch (rt.fault()) {
    case Fault::None: return "";
    case Fault::PeerLost: {
      const int i = rt.fault_input();
      const auto& in = rt.spec().inputs[static_cast<std::size_t>(i < 0 ? 0 : i)];
      char b[320];
      std::snprintf(b, sizeof b,
                    "peer lost: no '%s' from %s for more than %.0f ms; device command ramped to zero in %.0f ms%s",
                    in.name.c_str(), in.peer.c_str(), msec(trial.safety.peer_timeout_ns), msec(trial.safety.ramp_down_ns),
                    trial.safety.reengage ? "; re-engages when it comes back" : "");
      return b + engagement_counts(rt);
    }
    case Fault::NonFiniteCommand: return "the law produced a non-finite command: device zeroed";
    case Fault::DeviceFault: return "the device reported a fault: command ramped to zero";
    case Fault::Stopped: return "stopped";
    case Fault::DelayOutOfBand: {
      const int i = rt.fault_input();
      const auto& in = rt.spec().inputs[static_cast<std::size_t>(i < 0 ? 0 : i)];
      char b[360];
      std::snprintf(b, sizeof b,
                    "delay guard: '%s' from %s seen with %.1f ms delay, outside the design's %.1f ± %.1f ms for %.0f ms "
                    "(safety.delay_guard); device command ramped to zero in %.0f ms",
                    in.name.c_str(), in.peer.c_str(), rt.fault_value() * 1e3, msec(in.design_delay_ns),
                    msec(trial.safety.delay_band_ns), msec(trial.safety.delay_hold_ns), msec(trial.safety.ramp_down_ns));
      return std::string(b) + (trial.safety.redesign && rt.redesigns() < static_cast<std::uint64_t>(trial.safety.max_redesigns)
                                   ? "; re-designing the gains for it (safety.delay_guard.action redesign)"
                                   : "");
    }
    case Fault::Redesigning:
      return "delay guard: command ramped to zero in " + std::to_string(static_cast<int>(msec(trial.safety.ramp_down_ns))) +
             " ms to switch to gains re-designed for the measured delay (safety.delay_guard.action redesign)";
    case Fault::MotionLimit: {
      const auto& ml = rt.spec().motion_limits;
      char b[320];
      if (rt.fault_was_velocity())
        std::snprintf(b, sizeof b, "motion limit: joint %d velocity %.4g beyond the limit %.4g (nodes.%s.limits.velocity); "
                      "device command ramped to zero in %.0f ms", rt.fault_joint() + 1, rt.fault_value(), ml.velocity,
                      rt.spec().name.c_str(), msec(trial.safety.ramp_down_ns));
      else
        std::snprintf(b, sizeof b, "motion limit: joint %d position %.4g outside [%.4g, %.4g] (nodes.%s.limits); "
                      "device command ramped to zero in %.0f ms", rt.fault_joint() + 1, rt.fault_value(), ml.position_min,
                      ml.position_max, rt.spec().name.c_str(), msec(trial.safety.ramp_down_ns));
      return b;
    }
  }
  return "";
}

}  // namespace csc::runtime
