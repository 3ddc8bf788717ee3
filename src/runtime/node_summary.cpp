// csc-teleop — a node's summary file (<node>.summary.yaml): what it ran, its loop, every input,
// its counters; read back by csc-launch's table and by scripts. Emitted by yaml-cpp
// (config/yaml_emit.hpp): the message may hold text from a peer (an emergency stop's sender).
#include "runtime/node_summary.hpp"

#include <yaml-cpp/yaml.h>

#include <fstream>
#include <utility>

#include "config/yaml_emit.hpp"
#include "runtime/trial.hpp"

namespace csc::runtime {

namespace {

double us(std::int64_t ns) { return static_cast<double>(ns) * 1e-3; }
double msec(std::int64_t ns) { return static_cast<double>(ns) * 1e-6; }

using config::Number;
using config::Text;
using U64 = unsigned long long;

// The check of the design's delay assumption (safety.delay_guard): its band and action, and how
// often an input's visible delay left the band for longer than the hold.
void emit_delay_check(YAML::Emitter& e, const Trial& trial, const TrialNode& node, const NodeRuntime& rt) {
  const auto& sf = trial.safety;
  const auto& w = rt.delay_warnings();
  const char* action = sf.delay_band_ns == 0 ? "off" : sf.delay_warn_only ? "warn" : sf.redesign ? "redesign" : "safe_state";
  e << YAML::Key << "delay_check" << YAML::Value << YAML::Flow << YAML::BeginMap << YAML::Key << "band_ms" << YAML::Value
    << Number{static_cast<double>(sf.delay_band_ns) * 1e-6} << YAML::Key << "action" << YAML::Value << Text{action}
    << YAML::Key << "trips" << YAML::Value << static_cast<U64>(w.trips);
  if (w.trips > 0)
    e << YAML::Key << "first_at_s" << YAML::Value << Number{w.first_at_s} << YAML::Key << "first_input" << YAML::Value
      << Text{node.spec.inputs[static_cast<std::size_t>(w.first_input)].name} << YAML::Key << "first_delay_ms"
      << YAML::Value << Number{w.first_delay_s * 1e3} << YAML::Key << "worst_excess_ms" << YAML::Value
      << Number{w.worst_excess_s * 1e3};
  e << YAML::EndMap << YAML::Comment("visible delay outside the design band (the trips of action warn)");
}

// The node's summary (<node>.summary.yaml), in parts. Emitted by yaml-cpp (config/yaml_emit.hpp):
// the message may hold text from a peer (an emergency stop's sender and reason).
void emit_header(YAML::Emitter& e, const Trial& trial, const TrialNode& node, const NodeRuntime& rt, Fault fault,
                 const RealtimeReport& rr, int exit_code, const std::string& message) {
  e << YAML::Key << "node" << YAML::Value << Text{node.name} << YAML::Key << "role" << YAML::Value << Text{node.role};
  e << YAML::Key << "trial" << YAML::Value << Text{trial.id};
  e << YAML::Key << "fingerprint" << YAML::Value << Text{fingerprint_hex(trial.fingerprint)};
  e << YAML::Key << "incarnation" << YAML::Value << static_cast<U64>(node.spec.incarnation);
  e << YAML::Key << "exit_code" << YAML::Value << exit_code;
  e << YAML::Key << "fault" << YAML::Value << Text{to_string(fault)} << YAML::Key << "message" << YAML::Value << Text{message};
  e << YAML::Key << "delay_redesigns" << YAML::Value << YAML::Flow << YAML::BeginMap << YAML::Key << "count" << YAML::Value
    << static_cast<U64>(rt.redesigns()) << YAML::Key << "delay_s" << YAML::Value
    << Number{static_cast<double>(rt.redesign_delay_ns()) * 1e-9} << YAML::Key << "at_s" << YAML::Value
    << Number{static_cast<double>(rt.redesign_at_ns()) * 1e-9} << YAML::EndMap
    << YAML::Comment("safety.delay_guard.action redesign");
  emit_delay_check(e, trial, node, rt);
  e << YAML::Key << "realtime" << YAML::Value << YAML::Flow << YAML::BeginMap << YAML::Key << "sched_fifo" << YAML::Value
    << rr.fifo << YAML::Key << "memory_locked" << YAML::Value << rr.memory_locked << YAML::Key << "warnings"
    << YAML::Value << rr.warnings.size() << YAML::EndMap;
}

// {p50, p99, max} of a histogram in `scale` units per ns, printed with `fmt`.
template <typename Hist>
void emit_quantiles(YAML::Emitter& e, const char* key, const Hist& h, double (*scale)(std::int64_t), const char* fmt) {
  e << YAML::Key << key << YAML::Value << YAML::Flow << YAML::BeginMap << YAML::Key << "p50" << YAML::Value
    << Number{scale(h.quantile_ns(0.5)), fmt} << YAML::Key << "p99" << YAML::Value << Number{scale(h.quantile_ns(0.99)), fmt}
    << YAML::Key << "max" << YAML::Value << Number{scale(h.max_ns()), fmt} << YAML::EndMap;
}

void emit_loop(YAML::Emitter& e, const Trial& trial, const TrialNode& node, const LoopStats& ls, double period_s) {
  const auto& pe = ls.period_error;
  e << YAML::Key << "loop" << YAML::Value << YAML::BeginMap;
  e << YAML::Key << "ticks" << YAML::Value << static_cast<U64>(ls.ticks);
  e << YAML::Key << "rate_hz" << YAML::Value << Number{ls.rate_hz(), "%.4f"};
  e << YAML::Key << "period_s" << YAML::Value << Number{period_s};
  e << YAML::Key << "overruns" << YAML::Value << static_cast<U64>(ls.overruns);
  e << YAML::Key << "overrun_fraction" << YAML::Value
    << Number{ls.ticks ? static_cast<double>(ls.overruns) / static_cast<double>(ls.ticks) : 0.0, "%.6f"};
  e << YAML::Key << "clock" << YAML::Value << Text{node.servo_clock ? "device" : "timer"}
    << YAML::Comment("loop_clock: timer (clock_nanosleep) or device (the device's servo loop)");
  e << YAML::Key << "missed_deadlines" << YAML::Value << static_cast<U64>(ls.missed_deadlines);
  e << YAML::Key << "max_consecutive_overruns" << YAML::Value << static_cast<U64>(ls.max_consecutive_overruns);
  e << YAML::Key << "overrun_policy" << YAML::Value << Text{to_string(trial.overrun)};
  e << YAML::Key << "watchdog_consecutive_overruns" << YAML::Value << static_cast<U64>(trial.max_consecutive_overruns)
    << YAML::Comment("runtime.max_consecutive_overruns (0: off)");
  e << YAML::Key << "period_error_us" << YAML::Value << YAML::Flow << YAML::BeginMap << YAML::Key << "p50" << YAML::Value
    << Number{us(pe.quantile_ns(0.5)), "%.1f"} << YAML::Key << "p99" << YAML::Value << Number{us(pe.quantile_ns(0.99)), "%.1f"}
    << YAML::Key << "max" << YAML::Value << Number{us(pe.max_ns()), "%.1f"} << YAML::Key << "mean" << YAML::Value
    << Number{pe.mean_ns() * 1e-3, "%.2f"} << YAML::EndMap;
  emit_quantiles(e, "compute_us", ls.compute, us, "%.1f");
  e << YAML::Key << "stalls_over_1ms" << YAML::Value << static_cast<U64>(pe.count_above(1'000'000));
  e << YAML::Key << "stalls_over_5ms" << YAML::Value << static_cast<U64>(pe.count_above(5'000'000));
  e << YAML::EndMap;
}

void emit_input(YAML::Emitter& e, const NodeRuntime& rt, const InputPortSpec& in, int i) {
  const auto c = rt.input_counters(i);
  e << YAML::Key << in.name << YAML::Value << YAML::BeginMap;
  e << YAML::Key << "peer" << YAML::Value << Text{in.peer} << YAML::Key << "injected" << YAML::Value << Text{in.delay.describe()};
  const std::pair<const char*, std::uint64_t> counts[] = {
      {"received", c.received},          {"rejected_nonfinite", c.rejected_nonfinite},
      {"rejected_fingerprint", c.rejected_fingerprint}, {"rejected_shape", c.rejected_shape},
      {"rejected_stale", c.rejected_stale},  {"backend_dropped", c.backend_dropped}, {"lost_injected", c.delay.lost},
      {"overtaken", c.delay.overtaken},  {"duplicates", c.delay.duplicates},
      {"overflow", c.delay.overflow},    {"restarts", c.delay.restarts},
      {"peer_losses", c.peer_losses}};
  for (const auto& [k, v] : counts) e << YAML::Key << k << YAML::Value << static_cast<U64>(v);
  emit_quantiles(e, "latency_ms", rt.latency(i), msec, "%.4f");
  emit_quantiles(e, "age_at_visibility_ms", rt.visible_age(i), msec, "%.4f");
  const auto& rtt = rt.rtt(i);
  e << YAML::Key << "rtt_ms" << YAML::Value << YAML::Flow << YAML::BeginMap << YAML::Key << "p50" << YAML::Value
    << Number{msec(rtt.quantile_ns(0.5)), "%.4f"} << YAML::Key << "p99" << YAML::Value
    << Number{msec(rtt.quantile_ns(0.99)), "%.4f"} << YAML::Key << "count" << YAML::Value << static_cast<U64>(rtt.count())
    << YAML::EndMap;
  const ClockOffset co = rt.clock_offset(i);
  e << YAML::Key << "clock_offset_ms" << YAML::Value;
  if (co.valid)
    e << YAML::Flow << YAML::BeginMap << YAML::Key << "estimate" << YAML::Value << Number{msec(co.offset_ns), "%.4f"}
      << YAML::Key << "uncertainty" << YAML::Value << Number{msec(co.uncertainty_ns), "%.4f"} << YAML::Key
      << "shared_clock" << YAML::Value << co.shared_clock() << YAML::EndMap;
  else
    e << YAML::Null << YAML::Comment("no round trip measured");
  e << YAML::EndMap;
}

void emit_counters(YAML::Emitter& e, const TrialNode& node, const NodeRuntime& rt, const Recorder* rec) {
  e << YAML::Key << "engagement" << YAML::Value << YAML::Flow << YAML::BeginMap << YAML::Key << "joined_running_trial"
    << YAML::Value << rt.joined() << YAML::Key << "peer_losses" << YAML::Value << static_cast<U64>(rt.peer_losses())
    << YAML::Key << "reengagements" << YAML::Value << static_cast<U64>(rt.reengagements()) << YAML::Key << "own_stalls"
    << YAML::Value << static_cast<U64>(rt.own_stalls()) << YAML::EndMap;
  if (const auto lc = node.law->counters(); !lc.empty()) {
    // What the law counted, e.g. the operator's deadman engagements and clutch presses.
    e << YAML::Key << "law_counters" << YAML::Value << YAML::Flow << YAML::BeginMap;
    for (const auto& k : lc) e << YAML::Key << k.name << YAML::Value << static_cast<U64>(k.value);
    e << YAML::EndMap;
  }
  e << YAML::Key << "device_zeroed" << YAML::Value << rt.device_zeroed();
  e << YAML::Key << "publish_dropped" << YAML::Value << static_cast<U64>(rt.publish_dropped());
  e << YAML::Key << "publish_write_errors" << YAML::Value << static_cast<U64>(rt.publish_write_errors());
  e << YAML::Key << "nonfinite_commands" << YAML::Value << static_cast<U64>(rt.nonfinite_commands());
  const SendFaultCounters& sf = rt.send_fault_counters();
  e << YAML::Key << "injected_send_faults" << YAML::Value << YAML::Flow << YAML::BeginMap << YAML::Key << "streams"
    << YAML::Value << node.spec.outputs.size() << YAML::Key << "nonfinite" << YAML::Value << static_cast<U64>(sf.nonfinite)
    << YAML::Key << "reordered" << YAML::Value << static_cast<U64>(sf.reordered) << YAML::Key << "duplicated"
    << YAML::Value << static_cast<U64>(sf.duplicated) << YAML::EndMap;
  if (rec)
    e << YAML::Key << "recording" << YAML::Value << YAML::Flow << YAML::BeginMap << YAML::Key << "path" << YAML::Value
      << Text{rec->path()} << YAML::Key << "rows" << YAML::Value << static_cast<U64>(rec->rows_written()) << YAML::Key
      << "dropped" << YAML::Value << static_cast<U64>(rec->rows_dropped()) << YAML::EndMap;
}

}  // namespace

void write_summary(const std::string& path, const Trial& trial, const TrialNode& node, const NodeRuntime& rt,
                   Fault fault, const LoopStats& ls, const RealtimeReport& rr, const Recorder* rec, int exit_code,
                   const std::string& message, double period_s) {
  YAML::Emitter e;
  config::start_ascii_yaml(e);
  e << YAML::BeginMap;
  emit_header(e, trial, node, rt, fault, rr, exit_code, message);
  emit_loop(e, trial, node, ls, period_s);
  e << YAML::Key << "inputs" << YAML::Value << YAML::BeginMap;
  for (std::size_t i = 0; i < node.spec.inputs.size(); ++i) emit_input(e, rt, node.spec.inputs[i], static_cast<int>(i));
  e << YAML::EndMap;
  emit_counters(e, node, rt, rec);
  e << YAML::EndMap;
  std::ofstream f(path);
  f << e.c_str() << "\n";
}


}  // namespace csc::runtime
