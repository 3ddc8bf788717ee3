// csc-launch: starts the nodes of a trial — each in its own process, or grouped by
// runtime.processes / `process:` into processes that share a DDS participant; with --host only
// the nodes of that host (a multi-host trial runs one csc-launch per machine) — shows a live
// status line per node (remote nodes from their status), stops them at the end (or on Ctrl-C),
// gathers the recordings and prints a summary of every node and link.
#include <signal.h>
#include <sys/wait.h>
#include <unistd.h>

#include <atomic>
#include <csignal>
#include <chrono>
#include <cstdio>
#include <cstdlib>
#include <cstring>
#include <filesystem>
#include <fstream>
#include <map>
#include <mutex>
#include <nlohmann/json.hpp>
#include <thread>

#include "cli_common.hpp"
#include "runtime/clock.hpp"
#include "runtime/network_transport.hpp"
#include "runtime/trial_summary.hpp"

namespace {

std::atomic<int> g_signal{0};
extern "C" void on_signal(int sig) { g_signal.store(sig); }

/// One process started here: a node, or several sharing a participant.
struct Child {
  std::string name;                ///< process name (the node's name when it runs alone)
  std::vector<std::string> nodes;  ///< nodes it runs
  pid_t pid = -1;
  int exit_code = -1;  // -1 running
  std::string log;
};

const char* state_name(csc::transport::NodeState s) {
  switch (s) {
    case csc::transport::NodeState::Starting: return "starting";
    case csc::transport::NodeState::Waiting: return "waiting";
    case csc::transport::NodeState::Ready: return "ready";
    case csc::transport::NodeState::Running: return "running";
    case csc::transport::NodeState::SafeStop: return "SAFE-STOP";
    case csc::transport::NodeState::Done: return "done";
    case csc::transport::NodeState::Failed: return "FAILED";
  }
  return "?";
}

/// Ends the children already started (SIGTERM, then waits for each) when the launch cannot go on.
void stop_children(std::vector<Child>& children) {
  for (const auto& c : children) kill(c.pid, SIGTERM);
  for (auto& c : children) c.exit_code = csc::runtime::wait_child(c.pid);
}

std::string self_dir() {
  char buf[4096];
  const ssize_t n = readlink("/proc/self/exe", buf, sizeof buf - 1);
  if (n <= 0) return ".";
  buf[n] = 0;
  return std::filesystem::path(buf).parent_path().string();
}

std::string tail(const std::string& path, int lines) {
  std::ifstream in(path);
  std::vector<std::string> v;
  std::string l;
  while (std::getline(in, l)) v.push_back(l);
  std::string out;
  for (std::size_t i = v.size() > static_cast<std::size_t>(lines) ? v.size() - static_cast<std::size_t>(lines) : 0; i < v.size(); ++i)
    out += "    " + v[i] + "\n";
  return out;
}

}  // namespace

int main(int argc, char** argv) {
  CLI::App app{"csc-launch: run a trial as separate node processes over DDS"};
  csc::cli::TrialArgs args;
  csc::cli::add_trial_args(app, args);
  std::string output;
  bool plot = false, live = true;
  double extra_timeout = 30;
  std::string host;
  app.add_option("--output", output, "directory for recordings and logs (default: the trial's output.dir)");
  app.add_flag("--plot", plot, "write a PNG of the run with scripts/plot");
  app.add_flag("!--no-live", live, "no live status lines");
  app.add_option("--host", host,
                 "start only the nodes whose `host:` is this (a multi-host trial: one csc-launch per machine); "
                 "the others are shown from their status");
  app.add_option("--grace", extra_timeout, "seconds beyond duration + ready timeout before nodes are killed")
      ->check(CLI::Range(1.0, 3600.0));
  std::string json_path;
  app.add_option("--json", json_path,
                 "also write the end-of-trial summary as JSON to this file: exit code, every process (nodes, pid, "
                 "exit code, log), every node's summary and final values");
  try {
    app.parse(argc, argv);
  } catch (const CLI::ParseError& e) {
    return app.exit(e) == 0 ? 0 : csc::runtime::kExitConfig;
  }
  if (!csc::cli::json_output_writable(json_path)) return csc::runtime::kExitConfig;
  // Validate everything before anything starts or any file is written.
  auto trial = csc::cli::load_or_report(args);
  if (!trial) return csc::runtime::kExitConfig;
  if (trial->network.backend == "inprocess") {
    std::fprintf(stderr, "error: %s: network.backend is inprocess; csc-launch needs a DDS backend (use csc-sim)\n",
                 args.trial.c_str());
    return csc::runtime::kExitConfig;
  }
  // The processes this machine starts.
  std::vector<const csc::runtime::ProcessGroup*> local;
  for (const auto& g : trial->processes)
    if (host.empty() || g.host == host) local.push_back(&g);
  if (local.empty()) {
    std::string hosts;
    for (const auto& h : trial->hosts()) hosts += (hosts.empty() ? "" : ", ") + (h.empty() ? std::string("(none)") : h);
    std::fprintf(stderr, "error: %s: no node has host '%s' (nodes.<name>.host); the trial's hosts: %s\n", args.trial.c_str(),
                 host.c_str(), hosts.c_str());
    return csc::runtime::kExitConfig;
  }
  std::vector<std::string> remote;  // nodes another machine runs
  for (const auto& n : trial->nodes)
    if (!host.empty() && n.host != host) remote.push_back(n.name);
  if (output.empty()) output = trial->output_dir;
  std::filesystem::create_directories(output);
  for (const auto& w : trial->report.warnings) std::fprintf(stderr, "warning: %s\n", w.c_str());

  std::signal(SIGINT, on_signal);
  std::signal(SIGTERM, on_signal);

  std::mutex mu;
  std::map<std::string, csc::transport::NodeStatus> status;
  std::unique_ptr<csc::transport::Transport> transport;
  std::unique_ptr<csc::transport::ControlChannel> control;
  try {
    // On this machine's interfaces: those of its first node (a multi-host trial's nodes list
    // their own interfaces and peers).
    auto net = host.empty() ? trial->network : trial->node(local.front()->nodes.front())->network;
    // DDS-Security: the launcher has its own identity, the trial's network.security with
    // {node} = "launcher" (scripts/security always makes it).
    if (trial->network.security.enabled()) net.security = trial->network_for("launcher").security;
    transport = csc::runtime::make_network_transport(net, "csc-" + trial->id + "-launcher");
    control = transport->make_control_channel("launcher");
    control->on_status([&](const csc::transport::NodeStatus& s, std::int64_t) {
      std::lock_guard<std::mutex> l(mu);
      status[s.node] = s;
    });
  } catch (const csc::transport::SecurityRefused& e) {  // bad credentials: input, like a bad file
    std::fprintf(stderr, "error: cannot open the DDS transport: %s\n", e.what());
    return csc::runtime::kExitConfig;
  } catch (const std::exception& e) {
    std::fprintf(stderr, "error: cannot open the DDS transport: %s\n", e.what());
    return csc::runtime::kExitInternal;
  }

  char run_for[64];
  if (trial->duration_s > 0) std::snprintf(run_for, sizeof run_for, "%g s", trial->duration_s);
  else std::snprintf(run_for, sizeof run_for, "until Ctrl-C");
  std::size_t local_nodes = 0;
  for (const auto* g : local) local_nodes += g->nodes.size();
  std::printf("csc-launch: trial %s (%s), %zu nodes in %zu processes%s%s, %s, %s, fingerprint %s\n", trial->id.c_str(),
              trial->arch->name().c_str(), local_nodes, local.size(), host.empty() ? "" : " on host ", host.c_str(), run_for,
              transport->describe().c_str(), csc::runtime::fingerprint_hex(trial->fingerprint).c_str());
  if (!remote.empty()) {
    std::string r;
    for (const auto& n : remote) r += (r.empty() ? "" : ", ") + n + " (" + trial->node(n)->host + ")";
    std::printf("csc-launch: started on the other hosts: %s\n", r.c_str());
  }
  const std::string dir = self_dir();
  std::vector<Child> children;
  for (const auto* g : local) {
    // A node alone runs as csc-<role> (its name in ps); a group as csc-node with every --node.
    std::vector<std::string> a{dir + "/csc-" + (g->nodes.size() == 1 ? trial->node(g->nodes.front())->role : std::string("node")),
                               csc::runtime::path_argument(args.trial)};
    // "--key=value": a value starting with '-' stays a value.
    for (const auto& n : g->nodes) a.push_back("--node=" + n);
    a.push_back("--output=" + csc::runtime::path_argument(output));
    for (const auto& o : args.overrides) a.push_back("--set=" + o);
    Child c;
    c.name = g->name;
    c.nodes = g->nodes;
    c.log = output + "/" + g->name + ".log";
    // Each node dies with the launcher and logs to its file; its own process group, so Ctrl-C
    // in the terminal reaches the launcher only (it stops the nodes).
    try {
      csc::runtime::ChildOptions o;
      o.output_path = c.log;
      o.die_with_parent = true;
      o.own_process_group = true;
      c.pid = csc::runtime::start_child(a, o);
    } catch (const std::exception& e) {
      std::fprintf(stderr, "error: %s\n", e.what());
      stop_children(children);
      return csc::runtime::kExitInternal;
    }
    children.push_back(c);
  }

  const auto t_start = std::chrono::steady_clock::now();
  const double limit_s = (trial->duration_s > 0 ? trial->duration_s : 1e9) + trial->ready_timeout_s + extra_timeout;
  bool stopping = false, killed = false;
  std::chrono::steady_clock::time_point stop_at;
  auto last_print = t_start - std::chrono::seconds(10);
  const bool tty = isatty(STDOUT_FILENO);
  int printed_lines = 0;
  while (true) {
    bool all_done = true;
    for (auto& c : children) {
      if (c.exit_code >= 0) continue;
      int st = 0;
      const pid_t r = waitpid(c.pid, &st, WNOHANG);
      if (r == c.pid) c.exit_code = WIFEXITED(st) ? WEXITSTATUS(st) : 128 + WTERMSIG(st);
      else all_done = false;
    }
    if (all_done) break;
    const auto now = std::chrono::steady_clock::now();
    const double elapsed = std::chrono::duration<double>(now - t_start).count();
    if (!stopping && (g_signal.load() || elapsed > limit_s)) {
      if (elapsed > limit_s) std::fprintf(stderr, "csc-launch: nodes still running after %.0f s: stopping them\n", elapsed);
      else std::fprintf(stderr, "\ncsc-launch: stopping (signal %d)\n", g_signal.load());
      csc::transport::TrialCommand cmd;
      cmd.from = "launcher";
      cmd.kind = csc::transport::CommandKind::Stop;
      cmd.fingerprint = trial->fingerprint;
      cmd.stamp_ns = csc::runtime::monotonic_ns();
      cmd.reason = "launcher stop";
      control->send_command(cmd);
      for (auto& c : children)
        if (c.exit_code < 0) kill(c.pid, SIGTERM);
      stopping = true;
      stop_at = now;
    }
    if (stopping && !killed && now - stop_at > std::chrono::seconds(5)) {
      for (auto& c : children)
        if (c.exit_code < 0) {
          std::fprintf(stderr, "csc-launch: %s (pid %d) did not stop: SIGKILL\n", c.name.c_str(), c.pid);
          kill(c.pid, SIGKILL);
        }
      killed = true;
    }
    if (live && now - last_print > std::chrono::milliseconds(tty ? 500 : 2000)) {
      last_print = now;
      std::lock_guard<std::mutex> l(mu);
      if (tty && printed_lines) std::printf("\033[%dA", printed_lines);
      printed_lines = 0;
      auto show = [&](const std::string& node, const char* absent, const char* where) {
        auto it = status.find(node);
        if (it == status.end()) {
          std::printf("%s  %-9s %-10s%s\n", tty ? "\033[K" : "", node.c_str(), absent, where);
        } else {
          const auto& s = it->second;
          std::printf("%s  %-9s %-10s t=%7.2fs %8.2f Hz overruns %-5llu latency %6.3f ms  x=%-+10.5f %s%s\n",
                      tty ? "\033[K" : "", node.c_str(), state_name(s.state), s.trial_time_s, s.rate_hz,
                      static_cast<unsigned long long>(s.overruns), s.latency_ms, s.position.empty() ? 0.0 : s.position[0],
                      s.message.c_str(), where);
        }
        ++printed_lines;
      };
      for (const auto& c : children)
        for (const auto& n : c.nodes) show(n, c.exit_code >= 0 ? "exited" : "starting", "");
      for (const auto& n : remote) show(n, "not seen", "  (remote)");
      if (!tty) printed_lines = 0;
      std::fflush(stdout);
    }
    std::this_thread::sleep_for(std::chrono::milliseconds(50));
  }
  // Remote nodes: what their last status said (their recordings stay on their machine).
  std::map<std::string, std::string> elsewhere;
  {
    std::lock_guard<std::mutex> l(mu);
    for (const auto& n : remote) {
      auto it = status.find(n);
      char b[512];
      if (it == status.end())
        std::snprintf(b, sizeof b, "(on host %s: never seen)", trial->node(n)->host.c_str());
      else
        std::snprintf(b, sizeof b, "(on host %s, last status: %s, t=%.2f s, %llu ticks, %.2f Hz, overruns %llu, latency p50 %.3f ms%s%s)",
                      trial->node(n)->host.c_str(), state_name(it->second.state), it->second.trial_time_s,
                      static_cast<unsigned long long>(it->second.ticks), it->second.rate_hz,
                      static_cast<unsigned long long>(it->second.overruns), it->second.latency_ms,
                      it->second.message.empty() ? "" : "; ", it->second.message.c_str());
      elsewhere[n] = b;
    }
  }
  control.reset();
  transport.reset();

  int worst = 0;
  std::printf("\n");
  for (const auto& c : children) {
    std::string nodes;
    for (const auto& n : c.nodes) nodes += (nodes.empty() ? "" : "+") + n;
    std::printf("  %-9s exit %d  log %s\n", nodes.c_str(), c.exit_code, c.log.c_str());
    if (c.exit_code != 0) {
      std::printf("%s", tail(c.log, 8).c_str());
      worst = std::max(worst, c.exit_code);
    }
  }
  std::printf("%s", csc::runtime::format_trial_summary(*trial, output, 1.0, elsewhere).c_str());
  if (plot) csc::cli::run_plot_script({CSC_PLOT_SCRIPT, "--", csc::runtime::path_argument(output)});
  if (worst == 0 && g_signal.load()) worst = csc::runtime::kExitInterrupted;
  if (!json_path.empty()) {
    auto j = csc::runtime::trial_summary_json(*trial, output, 1.0);
    j["exit_code"] = worst;
    auto& procs = j["processes"] = nlohmann::ordered_json::array();
    for (const auto& c : children)
      procs.push_back({{"name", c.name}, {"nodes", c.nodes}, {"pid", c.pid}, {"exit_code", c.exit_code}, {"log", c.log}});
    j["remote_nodes"] = elsewhere;
    j["interrupted"] = g_signal.load() != 0;
    if (!csc::runtime::write_json_file(json_path, j)) std::fprintf(stderr, "warning: --json %s: writing failed\n", json_path.c_str());
  }
  return worst;
}
