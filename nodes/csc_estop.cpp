// csc-estop: emergency stop of a running trial. Sends the EStop command on the trial's control
// topic (its domain, partition and fingerprint, from the same trial file and overrides the
// nodes were started with) until every node has acknowledged it — its status message says
// "emergency stop from ..." — or the timeout passes. Nodes relay it to their peers. Each node zeroes its device within one period of the
// command's arrival, records that period, flushes its recording and exits with code 5.
//
// Exit: 0 every node acknowledged; 1 some did not within --timeout (they are listed; stop them
// by other means); 2 bad trial file or arguments.
#include <unistd.h>

#include <chrono>
#include <cstdio>
#include <map>
#include <mutex>
#include <string>
#include <thread>

#include <CLI/CLI.hpp>

#include "cli_common.hpp"
#include "runtime/clock.hpp"
#include "runtime/network_transport.hpp"
#include "runtime/node_process.hpp"
#include "runtime/trial.hpp"
#include "transport/dds/wan_profile.hpp"

namespace {

using csc::transport::NodeState;

/// What a node reports once it has taken the emergency stop (its status message says so).
struct Seen {
  NodeState state = NodeState::Waiting;
  bool took_it = false;
};

bool acknowledged(const Seen& s) { return s.took_it; }

}  // namespace

int main(int argc, char** argv) {
  CLI::App app{"csc-estop: emergency-stop a running trial (every node zeroes its device and exits)"};
  csc::cli::TrialArgs args;
  csc::cli::add_trial_args(app, args);
  double timeout_s = 5.0;
  std::string host, reason = "csc-estop";
  app.add_option("--timeout", timeout_s, "seconds to wait for every node to acknowledge")->check(CLI::Range(0.1, 60.0));
  app.add_option("--host", host, "send from the network settings of this host's nodes (multi-host trials)");
  app.add_option("--reason", reason, "why: shown in every node's log and summary");
  try {
    app.parse(argc, argv);
  } catch (const CLI::ParseError& e) {
    return app.exit(e) == 0 ? 0 : csc::runtime::kExitConfig;
  }
  auto trial = csc::cli::load_or_report(args);
  if (!trial) return csc::runtime::kExitConfig;
  if (trial->network.backend == "inprocess") {
    std::fprintf(stderr, "error: %s: network.backend is inprocess: there is no running trial to stop\n", args.trial.c_str());
    return csc::runtime::kExitConfig;
  }
  const csc::transport::NetworkSettings* net = &trial->network;
  if (!host.empty()) {
    net = nullptr;
    for (const auto& n : trial->nodes)
      if (n.host == host) net = &n.network;
    if (!net) {
      std::fprintf(stderr, "error: %s: no node has host '%s'\n", args.trial.c_str(), host.c_str());
      return csc::runtime::kExitConfig;
    }
  }

  std::mutex mu;
  std::map<std::string, Seen> state;  // per node, from statuses that arrived after the first send
  std::int64_t first_send_ns = 0;
  try {
    // DDS-Security: csc-estop acts for the operator station with the launcher's identity.
    csc::transport::NetworkSettings settings = csc::transport::dds::wan_client_settings(*net);  // wan: connects out
    if (trial->network.security.enabled()) settings.security = trial->network_for("launcher").security;
    auto transport = csc::runtime::make_network_transport(settings, "csc-" + trial->id + "-estop");
    auto control = transport->make_control_channel("estop");
    control->on_status([&](const csc::transport::NodeStatus& s, std::int64_t arrival_ns) {
      std::lock_guard<std::mutex> l(mu);
      if (first_send_ns == 0 || arrival_ns < first_send_ns || s.fingerprint != trial->fingerprint) return;
      Seen& n = state[s.node];
      n.state = s.state;
      n.took_it = n.took_it || s.message.rfind("emergency stop from ", 0) == 0;
    });
    csc::transport::TrialCommand cmd;
    cmd.from = "csc-estop";
    cmd.kind = csc::transport::CommandKind::EmergencyStop;
    cmd.fingerprint = trial->fingerprint;
    cmd.reason = reason;
    const auto t_end = std::chrono::steady_clock::now() + std::chrono::duration<double>(timeout_s);
    bool all = false;
    // Resent every 20 ms (bounded by the timeout): a node whose command reader matches late
    // still gets it.
    while (std::chrono::steady_clock::now() < t_end) {
      cmd.stamp_ns = csc::runtime::monotonic_ns();
      {
        std::lock_guard<std::mutex> l(mu);
        if (first_send_ns == 0) first_send_ns = cmd.stamp_ns;
      }
      control->send_command(cmd);
      std::this_thread::sleep_for(std::chrono::milliseconds(20));
      std::lock_guard<std::mutex> l(mu);
      all = true;
      for (const auto& n : trial->nodes) {
        auto it = state.find(n.name);
        all = all && it != state.end() && acknowledged(it->second);
      }
      if (all) break;
    }
    std::lock_guard<std::mutex> l(mu);
    int missing = 0;
    for (const auto& n : trial->nodes) {
      auto it = state.find(n.name);
      const bool ok = it != state.end() && acknowledged(it->second);
      missing += ok ? 0 : 1;
      std::printf("  %-10s %s\n", n.name.c_str(),
                  ok ? "stopped" : it == state.end() ? "NOT SEEN: stop it by other means" : "NOT STOPPED: stop it by other means");
    }
    std::printf("csc-estop: trial %s, %zu of %zu nodes acknowledged the emergency stop\n", trial->id.c_str(),
                trial->nodes.size() - static_cast<std::size_t>(missing), trial->nodes.size());
    return missing == 0 ? 0 : 1;
  } catch (const std::exception& e) {
    std::fprintf(stderr, "error: cannot open the DDS transport: %s\n", e.what());
    return csc::runtime::kExitInternal;
  }
}
