#include "runtime/node_process.hpp"

#include <spdlog/sinks/stdout_color_sinks.h>
#include <spdlog/spdlog.h>
#include <sys/random.h>
#include <sys/stat.h>
#include <yaml-cpp/yaml.h>

#include <CLI/CLI.hpp>
#include <atomic>
#include <chrono>
#include <csignal>
#include <cstdio>
#include <filesystem>
#include <fstream>
#include <algorithm>
#include <map>
#include <mutex>
#include <optional>
#include <thread>

#include "config/value.hpp"
#include "config/yaml_emit.hpp"
#include "runtime/clock.hpp"
#include "runtime/delay_redesign.hpp"
#include "runtime/network_transport.hpp"
#include "runtime/node_runtime.hpp"
#include "runtime/periodic_loop.hpp"
#include "runtime/realtime.hpp"
#include "runtime/recorder.hpp"
#include "runtime/trial.hpp"
#include "version.hpp"

namespace csc::runtime {

namespace {

std::atomic<int> g_signal{0};
extern "C" void on_signal(int sig) { g_signal.store(sig); }

std::uint64_t random_u64() {
  std::uint64_t v = 0;
  if (getrandom(&v, sizeof v, 0) != static_cast<ssize_t>(sizeof v)) v = static_cast<std::uint64_t>(monotonic_ns());
  return v ? v : 1;
}

struct PeerView {
  std::uint64_t fingerprint = 0;
  std::uint64_t incarnation = 0;
  transport::NodeState state = transport::NodeState::Starting;
  std::int64_t last_seen_ns = 0;
  double trial_time_s = 0;  ///< the peer's trial time when its last status was sent
};

// A trial already running (this node restarted, or started late): the trial origin t0 on our
// clock, from the newest fresh status of a Running (or SafeStop) peer with our fingerprint —
// arrival − its trial time, so no clock synchronization is needed (the error is the status'
// one-way latency). 0 when no needed peer runs the trial, or when it is about to end.
std::int64_t running_trial_t0(const std::map<std::string, PeerView>& peers, const std::vector<std::string>& needed,
                              std::uint64_t fingerprint, double duration_s, std::int64_t now_ns) {
  std::int64_t newest = 0, t0 = 0;
  for (const auto& n : needed) {
    const auto it = peers.find(n);
    if (it == peers.end() || it->second.fingerprint != fingerprint) continue;
    const PeerView& p = it->second;
    const bool running = p.state == transport::NodeState::Running || p.state == transport::NodeState::SafeStop;
    if (!running || p.trial_time_s <= 0 || now_ns - p.last_seen_ns > 1'000'000'000) continue;
    if (duration_s > 0 && p.trial_time_s > duration_s - 0.5) continue;  // nothing left to join
    if (p.last_seen_ns > newest) {
      newest = p.last_seen_ns;
      t0 = p.last_seen_ns - static_cast<std::int64_t>(p.trial_time_s * 1e9);
    }
  }
  return t0;
}

// First deadline of a joining node: on the trial's grid (t0 + phase + k·period), at least
// `not_before_ns`, so its loop keeps the phase the trial's loops have.
std::int64_t first_deadline_after(std::int64_t grid0_ns, std::int64_t period_ns, std::int64_t not_before_ns) {
  if (not_before_ns <= grid0_ns) return grid0_ns;
  const std::int64_t k = (not_before_ns - grid0_ns + period_ns - 1) / period_ns;
  return grid0_ns + k * period_ns;
}

double us(std::int64_t ns) { return static_cast<double>(ns) * 1e-3; }
double msec(std::int64_t ns) { return static_cast<double>(ns) * 1e-6; }

using config::Number;
using config::Text;
using U64 = unsigned long long;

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
      {"backend_dropped", c.backend_dropped}, {"lost_injected", c.delay.lost},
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

// "(peer losses N, re-engagements M)", appended to the messages about peer loss.
std::string engagement_counts(const NodeRuntime& rt) {
  char b[96];
  std::snprintf(b, sizeof b, " (peer losses %llu, re-engagements %llu)", static_cast<unsigned long long>(rt.peer_losses()),
                static_cast<unsigned long long>(rt.reengagements()));
  return b;
}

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

/// Runs `body` (which returns an ExitCode); an exception it throws is logged and becomes
/// kExitConfig (config::ConfigError, transport::SecurityRefused), kExitDevice (device::DeviceOpenError) or
/// kExitInternal (anything else).
template <typename Body>
int guarded(const std::shared_ptr<spdlog::logger>& log, Body&& body) {
  try {
    return body();
  } catch (const config::ConfigError& e) {
    log->error("{}", e.what());
    return kExitConfig;
  } catch (const transport::SecurityRefused& e) {  // credentials are input too
    log->error("{}", e.what());
    return kExitConfig;
  } catch (const device::DeviceOpenError& e) {
    log->error("device: {}", e.what());
    return kExitDevice;
  } catch (const std::exception& e) {
    log->error("{}", e.what());
    return kExitInternal;
  }
}

/// One node of `trial` on `transport` (possibly shared with other nodes of this process), from
/// waiting for its peers to its summary; returns an ExitCode.
int run_on_transport(Trial* trial, TrialNode* node, transport::Transport* transport, const std::string& out_dir,
                     const std::shared_ptr<spdlog::logger>& log) {
  return guarded(log, [&]() -> int {
    log->info("trial {} ({}), fingerprint {}, {}", trial->id, trial->arch->name(), fingerprint_hex(trial->fingerprint),
              transport->describe());
    node->device->connect();  // before Ready: an unreachable device stops the node here
    NodeRuntime rt(node->spec, *node->device, *node->law, *transport);
    Recorder rec(out_dir + "/" + node->name + ".csv", rt.record_columns());
    rt.attach_recorder(&rec);
    RealtimeReport rr;
    lock_process_memory(trial->realtime, rr);  // now, not in the first periods

    // Peers and commands, on DDS threads.
    std::mutex mu;
    std::map<std::string, PeerView> peers;
    std::atomic<std::int64_t> start_at{0};
    std::atomic<bool> stop_cmd{false}, estop{false};
    std::mutex estop_mu;
    std::string estop_by;  // who sent the emergency stop, and why (under estop_mu)
    std::string final_message;  // what the status reports and the summary keeps (under msg_mu)
    std::mutex msg_mu;
    std::vector<RedesignPlan> redesign_inbox;  // plans and requests received (under redesign_mu)
    std::mutex redesign_mu;
    // The node that starts the trial also decides its re-designs: one plan at a time.
    const std::string coordinator_name = trial->node("master") ? std::string("master") : trial->nodes.front().name;
    auto control = transport->make_control_channel(node->name);
    control->on_status([&](const transport::NodeStatus& s, std::int64_t arrival) {
      if (s.node == node->name) return;
      std::lock_guard<std::mutex> l(mu);
      PeerView& p = peers[s.node];
      p.fingerprint = s.fingerprint;
      p.incarnation = s.incarnation;
      p.state = s.state;
      p.last_seen_ns = arrival;
      p.trial_time_s = s.trial_time_s;
    });
    control->on_command([&](const transport::TrialCommand& c, std::int64_t arrival) {
      if (c.fingerprint != trial->fingerprint) return;
      if (c.kind == transport::CommandKind::Start) {
        std::int64_t expected = 0;
        start_at.compare_exchange_strong(expected, arrival + c.start_delay_ns);
      } else if (c.kind == transport::CommandKind::Stop) {
        stop_cmd.store(true);
      } else if (c.kind == transport::CommandKind::Redesign) {
        // A plan (switch time > 0) counts from the coordinator only; a request (0) goes to it.
        if (c.stamp_ns > 0 ? c.from != coordinator_name : node->name != coordinator_name) return;
        RedesignPlan p;
        p.delay_ns = c.start_delay_ns;
        p.at_trial_ns = c.stamp_ns;
        p.by = c.reason;
        std::lock_guard<std::mutex> l(redesign_mu);
        redesign_inbox.push_back(p);  // handled by the status thread (a design takes ms)
      } else {
        std::string by;
        {
          std::lock_guard<std::mutex> l(estop_mu);
          if (!estop_by.empty()) return;  // taken (and relayed) already
          estop_by = by = c.from + (c.reason.empty() ? "" : " (" + c.reason + ")");
        }
        estop.store(true);
        {
          std::lock_guard<std::mutex> l(msg_mu);
          final_message = "emergency stop from " + by;  // the acknowledgement csc-estop waits for
        }
        // Relay it on this node's own writer, matched with every peer since the trial began: a
        // peer the sender has not discovered yet stops now, not when discovery completes.
        transport::TrialCommand relay = c;
        relay.reason = c.reason.empty() ? "relayed by " + node->name : c.reason + ", relayed by " + node->name;
        control->send_command(relay);
      }
    });

    std::vector<std::string> needed;
    for (const auto& n : trial->nodes)
      if (n.name != node->name) needed.push_back(n.name);
    const bool coordinator = node->name == "master" || (!trial->node("master") && node->spec.index == 0);

    std::atomic<transport::NodeState> state{transport::NodeState::Waiting};
    std::atomic<bool> status_run{true};
    std::atomic<std::int64_t> t0_for_status{0};
    std::atomic<std::uint64_t> overruns_live{0};  // written by the loop, read by the status thread
    std::thread status_thread([&] {
      transport::NodeStatus st;
      st.node = node->name;
      st.role = node->role;
      st.fingerprint = trial->fingerprint;
      st.incarnation = node->spec.incarnation;
      Fault reported = Fault::None;
      std::uint64_t losses_seen = 0, reengaged_seen = 0, redesigns_seen = 0;
      std::int64_t last_trip = -1;
      std::optional<RedesignPlan> outgoing;  // the coordinator's plan, broadcast until its switch time
      std::optional<RedesignPlan> request;   // a tripped non-coordinator's proposal, sent until answered
      int plans_made = 0;                    // by the coordinator
      std::vector<RedesignPlan> applied;
      while (status_run.load()) {
        // Delay guard, action redesign. A node whose guard tripped proposes: the coordinator makes
        // it the plan, the others send it to the coordinator as a request (resent while they stay
        // tripped). The coordinator broadcasts its plan until the switch; every node applies each
        // plan once (one plan at a time: requests are ignored while one is pending).
        {
          const std::int64_t t0r = t0_for_status.load();
          const std::int64_t now_trial = t0r ? monotonic_ns() - t0r : 0;
          const bool decides = node->name == coordinator_name;
          auto send = [&](const RedesignPlan& p) {
            transport::TrialCommand c;
            c.from = node->name;
            c.kind = transport::CommandKind::Redesign;
            c.fingerprint = trial->fingerprint;
            c.stamp_ns = p.at_trial_ns;  // 0: a request
            c.start_delay_ns = p.delay_ns;
            c.reason = p.by;
            control->send_command(c);
          };
          std::vector<RedesignPlan> inbox;
          if (t0r)
            if (auto p = propose_redesign(*trial, *node, rt, now_trial, last_trip)) {
              if (decides) {
                inbox.push_back(*p);
              } else {
                p->at_trial_ns = 0;
                request = p;
              }
            }
          if (request && (rt.fault() != Fault::DelayOutOfBand || rt.redesign_pending())) request.reset();
          if (request) send(*request);
          {
            std::lock_guard<std::mutex> l(redesign_mu);
            inbox.insert(inbox.end(), redesign_inbox.begin(), redesign_inbox.end());
            redesign_inbox.clear();
          }
          for (auto p : inbox) {
            if (p.at_trial_ns == 0) {  // a request (we are the coordinator)
              if (rt.redesign_pending() || (outgoing && now_trial < outgoing->at_trial_ns) ||
                  rt.redesigns() >= static_cast<std::uint64_t>(trial->safety.max_redesigns))
                continue;
              p = plan_for_delay(*trial, p.delay_ns, p.by, now_trial);
            }
            if (decides) {
              if (rt.redesign_pending() || (outgoing && now_trial < outgoing->at_trial_ns)) continue;
              // Bounded even when no design succeeds (each failed plan is answered by a new request).
              if (++plans_made > trial->safety.max_redesigns) continue;
              outgoing = p;
            }
            if (std::find(applied.begin(), applied.end(), p) != applied.end()) continue;
            applied.push_back(p);
            try {
              log->warn("{}", apply_redesign(*trial, *node, rt, p));
            } catch (const std::exception& e) {  // design::DesignError: no stable design
              const std::string m = "delay guard: no re-design for T = " + std::to_string(static_cast<double>(p.delay_ns) * 1e-6) +
                                    " ms (" + p.by + "): " + e.what() + "; the node stays in its safe state";
              log->error("{}", m);
              std::lock_guard<std::mutex> l(msg_mu);
              final_message = m;
            }
          }
          if (outgoing && now_trial < outgoing->at_trial_ns) send(*outgoing);
          if (rt.redesigns() != redesigns_seen) {
            redesigns_seen = rt.redesigns();
            char m[200];
            std::snprintf(m, sizeof m, "delay guard: running the gains re-designed for T = %.1f ms since t = %.3f s",
                          static_cast<double>(rt.redesign_delay_ns()) * 1e-6,
                          static_cast<double>(rt.redesign_at_ns()) * 1e-9);
            log->info("{}", m);
            reported = Fault::None;
            std::lock_guard<std::mutex> l(msg_mu);
            final_message = m;
          }
        }
        st.state = state.load();
        st.stamp_ns = monotonic_ns();
        const std::int64_t t0 = t0_for_status.load();
        st.trial_time_s = t0 ? msec(st.stamp_ns - t0) * 1e-3 : 0.0;
        st.ticks = rt.ticks();
        st.overruns = overruns_live.load(std::memory_order_relaxed);
        st.rate_hz = st.trial_time_s > 0.5 ? static_cast<double>(st.ticks) / st.trial_time_s : 0.0;
        st.position.assign(1, rt.status_position());
        std::int64_t lat = 0;
        for (std::size_t i = 0; i < node->spec.inputs.size(); ++i)
          lat = std::max(lat, rt.latency(static_cast<int>(i)).quantile_ns(0.5));
        st.latency_ms = msec(lat);
        const Fault f = rt.fault();
        const std::uint64_t losses = rt.peer_losses(), reengaged = rt.reengagements();
        if (estop.load()) {
          // The emergency stop's message stands: it is what csc-estop waits for.
        } else if (f != Fault::None && f != Fault::Stopped && (f != reported || losses != losses_seen)) {
          reported = f;
          const std::string m = fault_message(rt, *trial);
          log->warn("{}", m);
          std::lock_guard<std::mutex> l(msg_mu);
          final_message = m;
        } else if (f == Fault::None && reengaged != reengaged_seen) {
          reported = f;
          const std::string m = reengaged_message(rt, *trial);
          log->info("{}", m);
          std::lock_guard<std::mutex> l(msg_mu);
          final_message = m;
        }
        losses_seen = losses;
        reengaged_seen = reengaged;
        {
          std::lock_guard<std::mutex> l(msg_mu);
          st.message = final_message;
        }
        control->publish_status(st);
        std::this_thread::sleep_for(std::chrono::milliseconds(100));
      }
      st.state = state.load();
      st.stamp_ns = monotonic_ns();
      control->publish_status(st);
    });
    auto finish_status = [&] {
      status_run.store(false);
      if (status_thread.joinable()) status_thread.join();
    };

    // Wait for every peer with the same fingerprint.
    const std::int64_t wait_until = monotonic_ns() + static_cast<std::int64_t>(trial->ready_timeout_s * 1e9);
    int code = kExitOk;
    std::int64_t last_start_sent = 0;
    std::int64_t join_t0 = 0;  // != 0: the trial already runs; this node joins it (no Ready/Start)
    bool estop_in_wait = false;
    while (true) {
      if (estop.load()) {
        code = kExitSafeStop;  // before the start: the device was never driven
        estop_in_wait = true;
        break;
      }
      if (g_signal.load() || stop_cmd.load()) {
        code = kExitInterrupted;
        break;
      }
      std::vector<std::string> missing;
      bool all_ready = true;
      {
        std::lock_guard<std::mutex> l(mu);
        for (const auto& n : needed) {
          auto it = peers.find(n);
          if (it == peers.end()) {
            missing.push_back(n);
            all_ready = false;
            continue;
          }
          if (it->second.fingerprint != trial->fingerprint) {
            log->error("peer '{}' runs a different trial configuration (fingerprint {}, ours {}): refusing to pair; compare "
                       "`csc-design --format yaml` of both sides",
                       n, fingerprint_hex(it->second.fingerprint), fingerprint_hex(trial->fingerprint));
            code = kExitPeerMismatch;
            break;
          }
          if (it->second.state < transport::NodeState::Ready) all_ready = false;
        }
      }
      if (code != kExitOk) break;
      if (missing.empty() && start_at.load() == 0) {
        // Peers already running with our fingerprint: no Start will come; join at once.
        std::lock_guard<std::mutex> l(mu);
        join_t0 = running_trial_t0(peers, needed, trial->fingerprint, trial->duration_s, monotonic_ns());
      }
      if (join_t0 != 0) {
        log->info("peers are running the trial (t = {:.3f} s): joining it", msec(monotonic_ns() - join_t0) * 1e-3);
        break;
      }
      if (missing.empty() && state.load() == transport::NodeState::Waiting) state.store(transport::NodeState::Ready);
      const std::int64_t now = monotonic_ns();
      if (coordinator && missing.empty() && all_ready && start_at.load() == 0) {
        const auto delay = static_cast<std::int64_t>(trial->start_delay_s * 1e9);
        std::int64_t expected = 0;
        start_at.compare_exchange_strong(expected, now + delay);
      }
      if (coordinator && start_at.load() != 0 && now < start_at.load() && now - last_start_sent > 50'000'000) {
        // Resent until the start: a peer whose command reader matched late still gets it.
        transport::TrialCommand c;
        c.from = node->name;
        c.kind = transport::CommandKind::Start;
        c.fingerprint = trial->fingerprint;
        c.stamp_ns = now;
        c.start_delay_ns = start_at.load() - now;
        control->send_command(c);
        last_start_sent = now;
      }
      // Leave the loop thread time to set itself up before the first deadline.
      if (start_at.load() != 0 && now >= start_at.load() - 100'000'000) break;
      if (now > wait_until) {
        std::string m;
        for (const auto& x : missing) m += (m.empty() ? "" : ", ") + x;
        log->error("no start after {:.0f} s: {}", trial->ready_timeout_s,
                   missing.empty() ? std::string("peers seen but the start command never came") : "missing peers: " + m);
        code = kExitPeerTimeout;
        break;
      }
      std::this_thread::sleep_for(std::chrono::milliseconds(5));
    }

    LoopStats loop_stats;
    double estop_t_s = -1;          // trial time of the emergency stop, s (< 0: none in the loop)
    double overrun_stop_t_s = -1;   // trial time the overrun policy or the watchdog stopped the loop
    bool watchdog_tripped = false;
    double servo_lost_t_s = -1;     // trial time the device's servo clock stopped ticking (< 0: it did not)
    bool servo_fault = false;       // ... because the driver reported a fault (else: a timeout)
    Fault end_fault = Fault::None;  // the fault that ended (or marked) the run, before the final stop
    if (code == kExitOk) {
      // The control loop, on its own thread with real-time settings.
      const std::int64_t t0 = join_t0 != 0 ? join_t0 : start_at.load();
      std::thread loop([&] {
        const RealtimeReport thread_rr = apply_realtime(trial->realtime);
        rr.fifo = thread_rr.fifo;
        rr.pinned = thread_rr.pinned;
        rr.warnings.insert(rr.warnings.end(), thread_rr.warnings.begin(), thread_rr.warnings.end());
        rt.flush_inputs();
        // A joining node's first deadline is the next one of the trial's grid (10 ms lead).
        const std::int64_t first = join_t0 != 0 ? first_deadline_after(t0 + trial->loop_phase_ns(node->spec.index),
                                                                       trial->period_ns, monotonic_ns() + 10'000'000)
                                                : t0 + trial->loop_phase_ns(node->spec.index);
        PeriodicSchedule sched(first, trial->period_ns, trial->overrun, trial->max_consecutive_overruns);
        if (node->servo_clock) sched.use_servo_clock(*node->device, node->servo_timeout_ns);
        // Fault injection window on the monotonic clock (inject_busy), or none.
        const auto& inj = node->inject_busy;
        const std::int64_t busy_from = t0 + static_cast<std::int64_t>(inj.from_s * 1e9);
        const std::int64_t busy_to = busy_from + static_cast<std::int64_t>(std::min(inj.for_s, 1e6) * 1e9);
        const std::int64_t end = trial->duration_s > 0 ? t0 + static_cast<std::int64_t>(trial->duration_s * 1e9)
                                                       : INT64_MAX;
        // Device and delay lines start just before the first deadline.
        if (join_t0 != 0) {
          sleep_until_ns(first - 1'000'000);
          rt.join(t0, first - 1'000'000);
        } else {
          sleep_until_ns(t0 - 1'000'000);
          rt.start(t0);
        }
        t0_for_status.store(t0);
        state.store(transport::NodeState::Running);
        std::int64_t last_compute = 0;
        while (true) {
          const std::int64_t now = sched.wait();
          if (sched.servo_lost()) {
            // The device's servo loop stopped ticking (or failed): zero it and end safely.
            rt.stop();
            servo_lost_t_s = static_cast<double>(now - t0) * 1e-9;
            servo_fault = sched.servo_result() == device::TickWait::Fault;
            break;
          }
          if (now >= end || g_signal.load(std::memory_order_relaxed) || stop_cmd.load(std::memory_order_relaxed)) break;
          if (estop.load(std::memory_order_relaxed)) {
            // Emergency stop: zero the device now, record that period (command 0), and end.
            rt.stop();
            rt.tick(now, now - sched.deadline_ns(), last_compute);
            estop_t_s = static_cast<double>(now - t0) * 1e-9;
            break;
          }
          rt.tick(now, now - sched.deadline_ns(), last_compute);
          if (inj.extra_ns > 0 && now >= busy_from && now < busy_to) {
            const std::int64_t until = monotonic_ns() + inj.extra_ns;
            while (monotonic_ns() < until) {
            }
          }
          const std::int64_t done = monotonic_ns();
          last_compute = done - now;
          if (!sched.finish(done)) {
            // Overrun policy "stop", or the loop watchdog: zero the device now and record it.
            rt.stop();
            const std::int64_t z = monotonic_ns();
            rt.tick(z, z - sched.deadline_ns(), last_compute);
            overrun_stop_t_s = static_cast<double>(z - t0) * 1e-9;
            watchdog_tripped = sched.watchdog_tripped();
            break;
          }
          overruns_live.store(sched.stats().overruns, std::memory_order_relaxed);
          if (rt.fault() != Fault::None && rt.fault() != Fault::Stopped &&
              state.load(std::memory_order_relaxed) == transport::NodeState::Running)
            state.store(transport::NodeState::SafeStop);
          else if (rt.fault() == Fault::None && state.load(std::memory_order_relaxed) == transport::NodeState::SafeStop)
            state.store(transport::NodeState::Running);  // re-engaged
        }
        end_fault = rt.fault();
        rt.stop();
        loop_stats = sched.stats();
      });
      loop.join();
      for (const auto& w : rr.warnings) log->warn("realtime: {}", w);
      if (g_signal.load() || stop_cmd.load()) code = kExitInterrupted;
      if (end_fault != Fault::None && end_fault != Fault::Stopped) code = kExitSafeStop;
      if (servo_lost_t_s >= 0) {
        code = kExitSafeStop;
        char m[256];
        if (servo_fault)
          std::snprintf(m, sizeof m, "device servo clock: the driver reported a fault of its servo loop at t = %.3f s: device zeroed",
                        servo_lost_t_s);
        else
          std::snprintf(m, sizeof m, "device servo clock: no tick for %.3f s (servo_timeout_s) at t = %.3f s: device zeroed",
                        static_cast<double>(node->servo_timeout_ns) * 1e-9, servo_lost_t_s);
        log->warn("{}", m);
        std::lock_guard<std::mutex> l(msg_mu);
        final_message = m;
      }
      if (overrun_stop_t_s >= 0) {
        code = kExitSafeStop;
        char m[256];
        if (watchdog_tripped)
          std::snprintf(m, sizeof m,
                        "loop watchdog: %llu overruns in a row (runtime.max_consecutive_overruns %llu): device zeroed at t = "
                        "%.3f s",
                        static_cast<unsigned long long>(loop_stats.max_consecutive_overruns),
                        static_cast<unsigned long long>(trial->max_consecutive_overruns), overrun_stop_t_s);
        else
          std::snprintf(m, sizeof m, "overrun policy stop: the loop overran at t = %.3f s: device zeroed", overrun_stop_t_s);
        log->warn("{}", m);
        std::lock_guard<std::mutex> l(msg_mu);
        final_message = m;
      }
    }
    if (estop_in_wait || estop_t_s >= 0) {
      code = kExitSafeStop;
      std::string by;
      {
        std::lock_guard<std::mutex> l(estop_mu);
        by = estop_by;
      }
      char m[256];
      if (estop_t_s >= 0)
        std::snprintf(m, sizeof m, "emergency stop from %s at t = %.3f s: device zeroed", by.c_str(), estop_t_s);
      else
        std::snprintf(m, sizeof m, "emergency stop from %s before the start: device never driven", by.c_str());
      log->warn("{}", m);
      std::lock_guard<std::mutex> l(msg_mu);
      final_message = m;
    }
    rt.stop();
    rec.close();
    state.store(code == kExitOk || code == kExitInterrupted ? transport::NodeState::Done : transport::NodeState::Failed);
    std::string msg;
    {
      std::lock_guard<std::mutex> l(msg_mu);
      msg = final_message;
      if (msg.empty() && end_fault != Fault::None && end_fault != Fault::Stopped) msg = fault_message(rt, *trial);
      // Peer-loss history with the final counts (the status thread may have missed the last change).
      if (estop_in_wait || estop_t_s >= 0 || overrun_stop_t_s >= 0 || servo_lost_t_s >= 0) {
        // the emergency stop's or the loop watchdog's message stands
      } else if (end_fault == Fault::PeerLost) msg = fault_message(rt, *trial);
      else if (end_fault == Fault::None && rt.reengagements() > 0) msg = reengaged_message(rt, *trial);
    }
    write_summary(out_dir + "/" + node->name + ".summary.yaml", *trial, *node, rt, end_fault, loop_stats, rr, &rec, code, msg,
                  static_cast<double>(trial->period_ns) * 1e-9);
    if (loop_stats.ticks) {
      const auto& pe = loop_stats.period_error;
      log->info("loop: {} ticks at {:.2f} Hz, period error p50 {:.1f} us p99 {:.1f} us max {:.1f} us, overruns {} ({:.3f}%), "
                "stalls > 1 ms: {}",
                loop_stats.ticks, loop_stats.rate_hz(), us(pe.quantile_ns(0.5)), us(pe.quantile_ns(0.99)), us(pe.max_ns()),
                loop_stats.overruns, 100.0 * static_cast<double>(loop_stats.overruns) / static_cast<double>(loop_stats.ticks),
                pe.count_above(1'000'000));
    }
    if (rt.publish_dropped() > 0 || rt.publish_write_errors() > 0)
      log->warn("outputs: {} samples dropped (hand-off queue full), {} refused by the middleware; peers saw them missing",
                rt.publish_dropped(), rt.publish_write_errors());
    // Let the launcher and the peers see the final state; after an emergency stop (device already
    // zero, recording closed) long enough for a csc-estop that discovers this node late to see
    // the acknowledgement.
    std::this_thread::sleep_for(std::chrono::milliseconds(estop.load() ? 1500 : 300));
    finish_status();
    log->info("done: exit code {}{}", code, msg.empty() ? "" : " (" + msg + ")");
    return code;
  });
}

std::shared_ptr<spdlog::logger> node_logger(const std::string& name, const std::string& level) {
  auto log = spdlog::stderr_color_mt("csc-" + name);
  log->set_pattern("[%H:%M:%S.%e] [%n] %^%l%$: %v");
  log->set_level(spdlog::level::from_str(level));
  return log;
}

}  // namespace

int run_node(const NodeOptions& opt) {
  const std::vector<std::string> names = opt.nodes.empty() ? std::vector<std::string>{opt.node} : opt.nodes;
  std::string joined;
  for (const auto& n : names) joined += (joined.empty() ? "" : "+") + n;
  auto log = node_logger(names.size() == 1 ? names.front() : "process", opt.log_level);

  std::unique_ptr<Trial> trial;
  try {
    trial = load_trial(opt.trial_path, opt.overrides);
  } catch (const config::ConfigError& e) {
    log->error("{}", e.what());
    return kExitConfig;
  }
  std::vector<TrialNode*> nodes;
  for (const auto& name : names) {
    TrialNode* node = trial->node(name);
    if (!node) {
      log->error("{}: the trial has no node '{}'", opt.trial_path, name);
      return kExitConfig;
    }
    if (std::find(nodes.begin(), nodes.end(), node) != nodes.end()) {
      log->error("node '{}' named twice", name);
      return kExitConfig;
    }
    // One participant for the process: its nodes must agree on every network setting.
    if (!nodes.empty() && !same_network_settings(node->network, nodes.front()->network)) {
      log->error("{}: nodes '{}' and '{}' have different network settings: they cannot share a process (one DDS "
                 "participant)", opt.trial_path, nodes.front()->name, name);
      return kExitConfig;
    }
    nodes.push_back(node);
  }
  for (const auto& w : trial->report.warnings) log->warn("design: {}", w);
  const std::string out_dir = opt.output_dir.empty() ? trial->output_dir : opt.output_dir;
  for (auto* n : nodes) n->spec.incarnation = random_u64();

  std::signal(SIGINT, on_signal);
  std::signal(SIGTERM, on_signal);

  std::unique_ptr<transport::Transport> transport;
  const int opened = guarded(log, [&]() -> int {
    std::filesystem::create_directories(out_dir);
    // Co-located nodes hand samples to each other inside the process (no serialization or
    // socket per sample): what lets a 2-core machine carry a 4 × 4 trial at 1 kHz.
    transport = make_network_transport(nodes.front()->network, "csc-" + trial->id + "-" + joined,
                                       /*local_delivery=*/nodes.size() > 1);
    if (trial->realtime.sender_priority > 0 && !set_transport_sender_priority(*transport, trial->realtime.sender_priority))
      log->warn("realtime: the DDS sender thread stays SCHED_OTHER (SCHED_FIFO {} refused)", trial->realtime.sender_priority);
    // The loop's core: the loop's publish wakes the sender there (see DdsTransport::set_sender_cpu).
    if (trial->realtime.cpu >= 0 && !set_transport_sender_cpu(*transport, trial->realtime.cpu))
      log->warn("realtime: the DDS sender thread could not be pinned to CPU {}", trial->realtime.cpu);
    return kExitOk;
  });
  if (opened != kExitOk) return opened;
  if (nodes.size() == 1) return run_on_transport(trial.get(), nodes.front(), transport.get(), out_dir, log);

  log->info("{} nodes in this process ({}), one participant", nodes.size(), joined);
  std::vector<int> codes(nodes.size(), kExitInternal);
  std::vector<std::thread> threads;
  for (std::size_t i = 0; i < nodes.size(); ++i) {
    threads.emplace_back([&, i] {
      codes[i] = run_on_transport(trial.get(), nodes[i], transport.get(), out_dir, node_logger(nodes[i]->name, opt.log_level));
    });
  }
  for (auto& t : threads) t.join();
  int worst = kExitOk;
  for (std::size_t i = 0; i < nodes.size(); ++i) {
    if (codes[i] != kExitOk) log->warn("node {}: exit code {}", nodes[i]->name, codes[i]);
    worst = std::max(worst, codes[i]);
  }
  return worst;
}

int node_main(int argc, char** argv, const std::string& role) {
  CLI::App app{role.empty() ? std::string("csc-node: one or several nodes of a csc-teleop trial in one process")
                            : "csc-" + role + ": the " + role + " node of a csc-teleop trial"};
  NodeOptions opt;
  opt.node = role;
  app.add_option("trial", opt.trial_path, "trial file (YAML)")->required();
  app.add_option("--node", opt.nodes,
                 "node name in the trial (default: the role); repeat it to run several nodes in this process, "
                 "sharing one DDS participant")
      ->required(role.empty());
  app.add_option("--set", opt.overrides, "override a key: path.to.key=value (repeatable)");
  app.add_option("--output", opt.output_dir, "directory for recordings (default: the trial's output.dir)");
  app.add_option("--log-level", opt.log_level, "trace, debug, info, warn, error")
      ->check(CLI::IsMember({"trace", "debug", "info", "warn", "error"}));
  app.set_version_flag("--version", std::string("csc-teleop ") + kVersion);
  try {
    app.parse(argc, argv);
  } catch (const CLI::ParseError& e) {
    return app.exit(e) == 0 ? 0 : kExitConfig;
  }
  return run_node(opt);
}

}  // namespace csc::runtime
