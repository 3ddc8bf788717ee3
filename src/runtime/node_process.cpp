#include "runtime/node_process.hpp"

#include <spdlog/sinks/stdout_color_sinks.h>
#include <spdlog/spdlog.h>
#include <sys/random.h>

#include <CLI/CLI.hpp>
#include <atomic>
#include <csignal>
#include <filesystem>
#include <algorithm>
#include <thread>

#include "config/value.hpp"
#include "runtime/clock.hpp"
#include "runtime/network_transport.hpp"
#include "runtime/node_session.hpp"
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
/// waiting for its peers to its summary (NodeSession); returns an ExitCode.
int run_on_transport(Trial* trial, TrialNode* node, transport::Transport* transport, const std::string& out_dir,
                     const std::shared_ptr<spdlog::logger>& log) {
  return guarded(log, [&]() -> int {
    log->info("trial {} ({}), fingerprint {}, {}", trial->id, trial->arch->name(), fingerprint_hex(trial->fingerprint),
              transport->describe());
    node->device->connect();  // before Ready: an unreachable device stops the node here
    NodeSession session(*trial, *node, *transport, out_dir, log, g_signal);
    return session.run();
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
