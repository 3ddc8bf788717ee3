// csc-teleop — a trial file, loaded, validated and designed: everything a node, csc-sim,
// csc-design and csc-launch need, from one YAML file plus `--set` overrides.
#pragma once

#include <cstdint>
#include <map>
#include <memory>
#include <string>
#include <vector>

#include "config/section.hpp"
#include "config/value.hpp"
#include "control/architecture.hpp"
#include "device/device.hpp"
#include "runtime/node_runtime.hpp"
#include "runtime/periodic_loop.hpp"
#include "runtime/realtime.hpp"
#include "transport/delay_profile.hpp"
#include "transport/transport.hpp"

namespace csc::runtime {

/// One node of the trial, ready to run.
struct TrialNode {
  std::string name;   ///< node name (the role for bilateral trials)
  std::string role;
  std::unique_ptr<device::Device> device;
  std::unique_ptr<control::NodeLaw> law;
  NodeSpec spec;      ///< ports (with delays), safety, fingerprint; incarnation set at start
  transport::NetworkSettings network;  ///< `network:`; security paths still hold "{node}" (see network_for)  ///< the trial's network: with this node's overrides
  std::string host;     ///< machine the node runs on (`nodes.<n>.host`; "" = any): csc-launch --host
  std::string process;  ///< name of the process the node runs in (see ProcessGroup)
  /// Fault injection (`nodes.<n>.inject_busy`): after every tick in [from, from + for) the loop
  /// busy-waits this long, as a loop whose computation no longer fits the period would. 0: off.
  struct BusyInjection {
    double from_s = 0, for_s = 0;  ///< trial time window, s
    std::int64_t extra_ns = 0;     ///< busy time added to each tick, ns
  } inject_busy;
  /// `loop_clock: device`: the loop is paced by the device's own servo loop (a vendor scheduler
  /// callback, a HIL task) instead of the node's timer; false: the timer (default).
  bool servo_clock = false;
  /// With the servo clock: no tick for this long stops the node safely (`servo_timeout_s`).
  std::int64_t servo_timeout_ns = 0;
};

/// Nodes that run in one process, sharing one DDS participant (one sender thread, local
/// delivery between them). The control code is the same; only fewer processes and
/// participants compete for the cores (what a 2-core machine needs for a 4 × 4 trial at 1 kHz).
struct ProcessGroup {
  std::string name;                ///< process name: the node's name when it runs alone
  std::string host;                ///< host of every node of the group
  std::vector<std::string> nodes;  ///< node names, in trial order
};

/// csc-launch's live dashboard (`dashboard:`; --dashboard [PORT] turns it on).
struct DashboardSettings {
  bool enabled = false;             ///< serve it without --dashboard
  int port = 8080;                  ///< TCP port (0: any free one)
  std::string address = "127.0.0.1";
  bool address_configured = false;  ///< dashboard.address was given (a non-local one warns)
  /// With DDS-Security on, a non-local address is refused unless this is also set ("told twice").
  bool remote_despite_security = false;
  double window_s = 10;             ///< the page's scrolling window
};

struct Trial {
  std::string path;
  std::string id;                    ///< trial.id
  double duration_s = 0;             ///< 0: until stopped
  std::int64_t period_ns = 1'000'000;
  std::unique_ptr<control::Architecture> arch;
  control::DesignReport report;
  std::map<std::string, transport::DelayProfile> links;  ///< link name → injected delay
  control::LinkDelays analysed_delays;                   ///< what the stability report used
  control::LinkDelays design_delays;                     ///< the delays the gains were designed for
  std::vector<TrialNode> nodes;
  SafetySettings safety;
  bool allow_unstable = false;
  transport::NetworkSettings network;
  RealtimeSettings realtime;
  OverrunPolicy overrun = OverrunPolicy::Skip;
  /// Loop watchdog: a node stops safely after this many consecutive overruns (0: never).
  std::uint64_t max_consecutive_overruns = 50;
  bool stagger_loops = true;         ///< spread co-located node loops over the period (see loop_phase_ns)
  double start_delay_s = 0.5;        ///< nodes start this long after the start command arrives
  double ready_timeout_s = 20;       ///< how long a node waits for its peers
  /// How nodes map to processes (runtime.processes): one per node, or one per host (nodes with
  /// equal network settings); a node's `process:` key names its group explicitly.
  std::vector<ProcessGroup> processes;
  std::string output_dir;            ///< recordings and summaries (deployment, not fingerprinted)
  std::uint32_t record_every = 1;    ///< output.record_every: a recorded row every this many periods
  /// Live views (deployment, not fingerprinted): nodes publish every `monitor_every`-th
  /// recording row on the monitoring stream (0: none); see DashboardSettings.
  int monitor_every = 0;
  DashboardSettings dashboard;
  std::uint64_t fingerprint = 0;     ///< hash of control parameters, gains, rate, links, safety
  std::string canonical;             ///< the text hashed into the fingerprint
  config::Schema schema;             ///< every key read, for the config reference

  /// Node by name, or nullptr.
  TrialNode* node(const std::string& name);
  const TrialNode* node(const std::string& name) const;
  /// Process group by name, or nullptr.
  const ProcessGroup* process(const std::string& name) const;
  /// The trial-level network settings for a participant that is no node (csc-launch's
  /// "launcher", csc-estop, test tools): "{node}" in the security paths replaced by
  /// `participant`, relative paths resolved against the trial file's directory; throws
  /// std::invalid_argument naming the key when a file is missing.
  transport::NetworkSettings network_for(const std::string& participant) const;
  /// Names of the hosts the nodes name ("" for nodes without a host), in trial order.
  std::vector<std::string> hosts() const;
  /// The node that starts the trial and decides its re-designs: "master" when the trial has a
  /// node of that name, else its first node.
  const std::string& coordinator() const;
  /// Offset of node `index`'s deadlines from the common start: index · period / nodes when
  /// `stagger_loops`. Loops of nodes sharing a machine would otherwise wake at the same
  /// instant and queue behind each other on the cores (measured here: p99 period error 1.6×
  /// a bare loop in phase, 0.9× staggered; bench/loop_timing).
  std::int64_t loop_phase_ns(std::uint32_t index) const;
};

/// Loads `path`, applies `overrides` ("path.to.key=value"), reads and validates every key
/// (unknown keys are errors), solves the design, builds every node's device and law. Throws
/// config::ConfigError for every problem (design failures are reported at the `design`
/// section); nothing is started and no file is written.
struct LoadOptions {
  bool with_delay_margin = false;  ///< compute the delay margin in the report (csc-design)
};
std::unique_ptr<Trial> load_trial(const std::string& path, const std::vector<std::string>& overrides,
                                  const LoadOptions& options = {});

/// True when two nodes may share one DDS participant (every network setting equal).
bool same_network_settings(const transport::NetworkSettings& a, const transport::NetworkSettings& b);

/// 64-bit FNV-1a of `text`, as 16 hex digits when printed with fingerprint_hex.
std::uint64_t fnv1a64(const std::string& text) noexcept;
std::string fingerprint_hex(std::uint64_t fp);

}  // namespace csc::runtime
