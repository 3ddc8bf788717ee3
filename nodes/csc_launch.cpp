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
#include "dashboard/dashboard_server.hpp"
#include "dashboard/report_html.hpp"
#include "runtime/clock.hpp"
#include "runtime/node_runtime.hpp"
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


/// What the command line asks beyond the trial.
struct LaunchArgs {
  csc::cli::TrialArgs trial;
  std::string output, host, json_path;
  bool plot = false, live = true, report = true;
  double extra_timeout = 30;
  bool dashboard = false;
  int dashboard_port = -1;  ///< -1: the trial's dashboard.port
};

/// The launcher's view of the trial over DDS: its control channel, the nodes' statuses, and
/// (with a dashboard) every node's monitoring stream.
struct Supervision {
  std::mutex mu;
  std::map<std::string, csc::transport::NodeStatus> status;
  std::unique_ptr<csc::transport::Transport> transport;
  std::unique_ptr<csc::transport::ControlChannel> control;
  std::unique_ptr<csc::dashboard::LiveView> view;
  std::unique_ptr<csc::transport::MonitorSubscription> monitor;
  std::unique_ptr<csc::dashboard::DashboardServer> server;
  std::atomic<bool> estop_requested{false};
  std::string estop_reason;  // under mu
};

/// The processes this machine starts (all, or those of `host`), or an error message.
std::vector<const csc::runtime::ProcessGroup*> local_groups(const csc::runtime::Trial& trial, const std::string& host,
                                                            const std::string& file) {
  std::vector<const csc::runtime::ProcessGroup*> local;
  for (const auto& g : trial.processes)
    if (host.empty() || g.host == host) local.push_back(&g);
  if (local.empty()) {
    std::string hosts;
    for (const auto& h : trial.hosts()) hosts += (hosts.empty() ? "" : ", ") + (h.empty() ? std::string("(none)") : h);
    std::fprintf(stderr, "error: %s: no node has host '%s' (nodes.<name>.host); the trial's hosts: %s\n", file.c_str(),
                 host.c_str(), hosts.c_str());
  }
  return local;
}

/// The dashboard's address checks: a non-local address only when configured (a warning), and
/// with DDS-Security on only when told twice. False (message printed): refuse to start.
bool dashboard_address_allowed(const csc::runtime::Trial& trial, const std::string& file) {
  const auto& d = trial.dashboard;
  if (d.address.rfind("127.", 0) == 0) return true;
  if (trial.network.security.enabled() && !d.remote_despite_security) {
    std::fprintf(stderr,
                 "error: %s: dashboard.address %s is not local while DDS-Security protects the trial: the page would "
                 "show its signals and offer its e-stop to that network without authentication; set "
                 "dashboard.remote_despite_security: true as well to do it anyway\n",
                 file.c_str(), d.address.c_str());
    return false;
  }
  std::fprintf(stderr,
               "warning: the dashboard listens on %s: anyone who reaches that address sees the trial and can "
               "emergency-stop it\n",
               d.address.c_str());
  return true;
}

/// Opens the launcher's participant: statuses always, the monitoring stream and the page when
/// asked. Returns an exit code (kExitOk when everything is open).
int open_supervision(const csc::runtime::Trial& trial, const LaunchArgs& a, const csc::runtime::ProcessGroup& first,
                     Supervision& sv) {
  using csc::runtime::kExitConfig;
  try {
    // On this machine's interfaces: those of its first node (a multi-host trial's nodes list
    // their own interfaces and peers).
    auto net = a.host.empty() ? trial.network : trial.node(first.nodes.front())->network;
    // DDS-Security: the launcher has its own identity, the trial's network.security with
    // {node} = "launcher" (scripts/security always makes it).
    if (trial.network.security.enabled()) net.security = trial.network_for("launcher").security;
    sv.transport = csc::runtime::make_network_transport(net, "csc-" + trial.id + "-launcher");
    sv.control = sv.transport->make_control_channel("launcher");
    sv.control->on_status([&sv](const csc::transport::NodeStatus& s, std::int64_t at) {
      if (sv.view) sv.view->on_status(s, at);
      std::lock_guard<std::mutex> l(sv.mu);
      sv.status[s.node] = s;
    });
  } catch (const csc::transport::SecurityRefused& e) {  // bad credentials: input, like a bad file
    std::fprintf(stderr, "error: cannot open the DDS transport: %s\n", e.what());
    return kExitConfig;
  } catch (const std::exception& e) {
    std::fprintf(stderr, "error: cannot open the DDS transport: %s\n", e.what());
    return csc::runtime::kExitInternal;
  }
  if (!a.dashboard) return csc::runtime::kExitOk;
  std::vector<csc::dashboard::NodeColumns> nodes;
  for (const auto& n : trial.nodes)
    nodes.push_back({n.name, n.role, n.host, csc::runtime::NodeRuntime::record_columns(n.spec, n.device->info().dof, *n.law)});
  sv.view = std::make_unique<csc::dashboard::LiveView>(std::move(nodes), trial.fingerprint, trial.dashboard.window_s);
  sv.monitor = sv.transport->subscribe_monitor(
      [&sv](const csc::transport::MonitorUpdate& u, std::int64_t at) { sv.view->on_monitor(u, at); });
  csc::dashboard::DashboardOptions o;
  o.address = trial.dashboard.address;
  o.port = a.dashboard_port >= 0 ? a.dashboard_port : trial.dashboard.port;
  o.trial = {{"id", trial.id},
             {"architecture", trial.arch->name()},
             {"fingerprint", csc::runtime::fingerprint_hex(trial.fingerprint)},
             {"path", trial.path}};
  try {
    sv.server = std::make_unique<csc::dashboard::DashboardServer>(*sv.view, o, [&sv](const std::string& by) {
      {
        std::lock_guard<std::mutex> l(sv.mu);
        sv.estop_reason = "e-stop button (" + by + ")";
      }
      sv.estop_requested.store(true);
      return std::string("emergency stop sent to every node");
    });
  } catch (const std::exception& e) {
    std::fprintf(stderr, "error: %s\n", e.what());
    return kExitConfig;
  }
  std::printf("csc-launch: dashboard at %s\n", sv.server->url().c_str());
  return csc::runtime::kExitOk;
}

/// Starts the processes of `local`; false (those started are stopped) when one cannot start.
bool start_children(const csc::runtime::Trial& trial, const LaunchArgs& a,
                    const std::vector<const csc::runtime::ProcessGroup*>& local, std::vector<Child>& children) {
  const std::string dir = self_dir();
  for (const auto* g : local) {
    // A node alone runs as csc-<role> (its name in ps); a group as csc-node with every --node.
    std::vector<std::string> argv{
        dir + "/csc-" + (g->nodes.size() == 1 ? trial.node(g->nodes.front())->role : std::string("node")),
        csc::runtime::path_argument(a.trial.trial)};
    // "--key=value": a value starting with '-' stays a value.
    for (const auto& n : g->nodes) argv.push_back("--node=" + n);
    argv.push_back("--output=" + csc::runtime::path_argument(a.output));
    for (const auto& o : a.trial.overrides) argv.push_back("--set=" + o);
    Child c;
    c.name = g->name;
    c.nodes = g->nodes;
    c.log = a.output + "/" + g->name + ".log";
    // Each node dies with the launcher and logs to its file; its own process group, so Ctrl-C
    // in the terminal reaches the launcher only (it stops the nodes).
    try {
      csc::runtime::ChildOptions o;
      o.output_path = c.log;
      o.die_with_parent = true;
      o.own_process_group = true;
      c.pid = csc::runtime::start_child(argv, o);
    } catch (const std::exception& e) {
      std::fprintf(stderr, "error: %s\n", e.what());
      stop_children(children);
      return false;
    }
    children.push_back(c);
  }
  return true;
}

/// Sends a command to every node of the trial.
void send_command(Supervision& sv, const csc::runtime::Trial& trial, csc::transport::CommandKind kind,
                  const std::string& reason) {
  csc::transport::TrialCommand cmd;
  cmd.from = "launcher";
  cmd.kind = kind;
  cmd.fingerprint = trial.fingerprint;
  cmd.stamp_ns = csc::runtime::monotonic_ns();
  cmd.reason = reason;
  sv.control->send_command(cmd);
}

/// The live status lines (rewritten in place on a terminal).
class StatusLines {
 public:
  explicit StatusLines(bool live) : live_(live), tty_(isatty(STDOUT_FILENO)) {}
  void maybe_print(Supervision& sv, const std::vector<Child>& children, const std::vector<std::string>& remote) {
    const auto now = std::chrono::steady_clock::now();
    if (!live_ || now - last_ < std::chrono::milliseconds(tty_ ? 500 : 2000)) return;
    last_ = now;
    std::lock_guard<std::mutex> l(sv.mu);
    if (tty_ && printed_) std::printf("\033[%dA", printed_);
    printed_ = 0;
    for (const auto& c : children)
      for (const auto& n : c.nodes) show(sv, n, c.exit_code >= 0 ? "exited" : "starting", "");
    for (const auto& n : remote) show(sv, n, "not seen", "  (remote)");
    if (!tty_) printed_ = 0;
    std::fflush(stdout);
  }

 private:
  void show(const Supervision& sv, const std::string& node, const char* absent, const char* where) {
    auto it = sv.status.find(node);
    if (it == sv.status.end()) {
      std::printf("%s  %-9s %-10s%s\n", tty_ ? "\033[K" : "", node.c_str(), absent, where);
    } else {
      const auto& s = it->second;
      std::printf("%s  %-9s %-10s t=%7.2fs %8.2f Hz overruns %-5llu latency %6.3f ms  x=%-+10.5f %s%s\n",
                  tty_ ? "\033[K" : "", node.c_str(), state_name(s.state), s.trial_time_s, s.rate_hz,
                  static_cast<unsigned long long>(s.overruns), s.latency_ms, s.position.empty() ? 0.0 : s.position[0],
                  s.message.c_str(), where);
    }
    ++printed_;
  }
  bool live_, tty_;
  int printed_ = 0;
  std::chrono::steady_clock::time_point last_ = std::chrono::steady_clock::now() - std::chrono::seconds(10);
};

/// Waits for every child, stopping them on a signal, the time limit or an e-stop (from the
/// page: resent every pass, like csc-estop, until the nodes have exited).
void supervise(const csc::runtime::Trial& trial, const LaunchArgs& a, Supervision& sv, std::vector<Child>& children,
               const std::vector<std::string>& remote) {
  const auto t_start = std::chrono::steady_clock::now();
  const double limit_s = (trial.duration_s > 0 ? trial.duration_s : 1e9) + trial.ready_timeout_s + a.extra_timeout;
  bool stopping = false, killed = false;
  std::chrono::steady_clock::time_point stop_at;
  StatusLines lines(a.live);
  for (;;) {
    bool all_done = true;
    for (auto& c : children) {
      if (c.exit_code >= 0) continue;
      int st = 0;
      if (waitpid(c.pid, &st, WNOHANG) == c.pid) c.exit_code = WIFEXITED(st) ? WEXITSTATUS(st) : 128 + WTERMSIG(st);
      else all_done = false;
    }
    if (all_done) break;
    const auto now = std::chrono::steady_clock::now();
    const double elapsed = std::chrono::duration<double>(now - t_start).count();
    if (sv.estop_requested.load()) {
      std::string reason;
      {
        std::lock_guard<std::mutex> l(sv.mu);
        reason = sv.estop_reason;
      }
      if (!stopping) std::fprintf(stderr, "\ncsc-launch: emergency stop from the dashboard\n");
      send_command(sv, trial, csc::transport::CommandKind::EmergencyStop, reason);
      if (!stopping) stop_at = now;
      stopping = true;
    }
    if (!stopping && (g_signal.load() || elapsed > limit_s)) {
      if (elapsed > limit_s) std::fprintf(stderr, "csc-launch: nodes still running after %.0f s: stopping them\n", elapsed);
      else std::fprintf(stderr, "\ncsc-launch: stopping (signal %d)\n", g_signal.load());
      send_command(sv, trial, csc::transport::CommandKind::Stop, "launcher stop");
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
    lines.maybe_print(sv, children, remote);
    std::this_thread::sleep_for(std::chrono::milliseconds(sv.estop_requested.load() ? 20 : 50));
  }
}

/// Remote nodes: what their last status said (their recordings stay on their machine).
std::map<std::string, std::string> remote_rows(const csc::runtime::Trial& trial, Supervision& sv,
                                               const std::vector<std::string>& remote) {
  std::map<std::string, std::string> elsewhere;
  std::lock_guard<std::mutex> l(sv.mu);
  for (const auto& n : remote) {
    auto it = sv.status.find(n);
    char b[512];
    if (it == sv.status.end()) {
      std::snprintf(b, sizeof b, "(on host %s: never seen)", trial.node(n)->host.c_str());
    } else {
      const auto& s = it->second;
      std::snprintf(b, sizeof b,
                    "(on host %s, last status: %s, t=%.2f s, %llu ticks, %.2f Hz, overruns %llu, latency p50 %.3f ms%s%s)",
                    trial.node(n)->host.c_str(), state_name(s.state), s.trial_time_s,
                    static_cast<unsigned long long>(s.ticks), s.rate_hz, static_cast<unsigned long long>(s.overruns),
                    s.latency_ms, s.message.empty() ? "" : "; ", s.message.c_str());
    }
    elsewhere[n] = b;
  }
  return elsewhere;
}

/// The end: exit codes, the summary, the plot, report.html and the JSON. Returns the exit code.
int finish(const csc::runtime::Trial& trial, const LaunchArgs& a, const std::vector<Child>& children,
           const std::map<std::string, std::string>& elsewhere) {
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
  std::printf("%s", csc::runtime::format_trial_summary(trial, a.output, 1.0, elsewhere).c_str());
  if (a.plot) csc::cli::run_plot_script({CSC_PLOT_SCRIPT, "--", csc::runtime::path_argument(a.output)});
  if (a.report) csc::cli::write_report(trial, a.output, "csc-launch");
  if (worst == 0 && g_signal.load()) worst = csc::runtime::kExitInterrupted;
  if (!a.json_path.empty()) {
    auto j = csc::runtime::trial_summary_json(trial, a.output, 1.0);
    j["exit_code"] = worst;
    auto& procs = j["processes"] = nlohmann::ordered_json::array();
    for (const auto& c : children)
      procs.push_back({{"name", c.name}, {"nodes", c.nodes}, {"pid", c.pid}, {"exit_code", c.exit_code}, {"log", c.log}});
    j["remote_nodes"] = elsewhere;
    j["interrupted"] = g_signal.load() != 0;
    if (!csc::runtime::write_json_file(a.json_path, j))
      std::fprintf(stderr, "warning: --json %s: writing failed\n", a.json_path.c_str());
  }
  return worst;
}

/// The command line; false with `code` set when the launch ends here (help, a bad option).
bool parse_args(int argc, char** argv, LaunchArgs& a, int& code) {
  CLI::App app{"csc-launch: run a trial as separate node processes over DDS"};
  csc::cli::add_trial_args(app, a.trial);
  app.add_option("--output", a.output, "directory for recordings and logs (default: the trial's output.dir)");
  app.add_flag("--plot", a.plot, "write a PNG of the run with scripts/plot");
  app.add_flag("!--no-report", a.report, "do not write report.html beside the recordings");
  app.add_flag("!--no-live", a.live, "no live status lines");
  app.add_option("--host", a.host,
                 "start only the nodes whose `host:` is this (a multi-host trial: one csc-launch per machine); "
                 "the others are shown from their status");
  app.add_option("--grace", a.extra_timeout, "seconds beyond duration + ready timeout before nodes are killed")
      ->check(CLI::Range(1.0, 3600.0));
  app.add_option("--json", a.json_path,
                 "also write the end-of-trial summary as JSON to this file: exit code, every process (nodes, pid, "
                 "exit code, log), every node's summary and final values");
  auto* dash = app.add_option("--dashboard", a.dashboard_port,
                              "serve the live dashboard (on dashboard.address, 127.0.0.1 by default) on PORT (default: "
                              "dashboard.port, 8080; 0: any free port)")
                   ->expected(0, 1)
                   ->check(CLI::Range(0, 65535));
  try {
    app.parse(argc, argv);
  } catch (const CLI::ParseError& e) {
    code = app.exit(e) == 0 ? 0 : csc::runtime::kExitConfig;
    return false;
  }
  a.dashboard = dash->count() > 0;
  return true;
}

}  // namespace

int main(int argc, char** argv) {
  using csc::runtime::kExitConfig;
  LaunchArgs a;
  if (int code = 0; !parse_args(argc, argv, a, code)) return code;
  if (!csc::cli::json_output_writable(a.json_path)) return kExitConfig;
  // Validate everything before anything starts or any file is written.
  auto trial = csc::cli::load_or_report(a.trial);
  if (!trial) return kExitConfig;
  if (trial->network.backend == "inprocess") {
    std::fprintf(stderr, "error: %s: network.backend is inprocess; csc-launch needs a DDS backend (use csc-sim)\n",
                 a.trial.trial.c_str());
    return kExitConfig;
  }
  a.dashboard = a.dashboard || trial->dashboard.enabled;
  if (a.dashboard && trial->monitor_every == 0) {
    std::fprintf(stderr, "error: %s: the dashboard needs the nodes' monitoring stream, but monitor.rate_hz is 0\n",
                 a.trial.trial.c_str());
    return kExitConfig;
  }
  if (a.dashboard && !dashboard_address_allowed(*trial, a.trial.trial)) return kExitConfig;
  const auto local = local_groups(*trial, a.host, a.trial.trial);
  if (local.empty()) return kExitConfig;
  std::vector<std::string> remote;  // nodes another machine runs
  for (const auto& n : trial->nodes)
    if (!a.host.empty() && n.host != a.host) remote.push_back(n.name);
  if (a.output.empty()) a.output = trial->output_dir;
  std::filesystem::create_directories(a.output);
  for (const auto& w : trial->report.warnings) std::fprintf(stderr, "warning: %s\n", w.c_str());

  std::signal(SIGINT, on_signal);
  std::signal(SIGTERM, on_signal);
  Supervision sv;
  if (const int code = open_supervision(*trial, a, *local.front(), sv); code != csc::runtime::kExitOk) return code;

  char run_for[64];
  if (trial->duration_s > 0) std::snprintf(run_for, sizeof run_for, "%g s", trial->duration_s);
  else std::snprintf(run_for, sizeof run_for, "until Ctrl-C");
  std::size_t local_nodes = 0;
  for (const auto* g : local) local_nodes += g->nodes.size();
  std::printf("csc-launch: trial %s (%s), %zu nodes in %zu processes%s%s, %s, %s, fingerprint %s\n", trial->id.c_str(),
              trial->arch->name().c_str(), local_nodes, local.size(), a.host.empty() ? "" : " on host ", a.host.c_str(),
              run_for, sv.transport->describe().c_str(), csc::runtime::fingerprint_hex(trial->fingerprint).c_str());
  if (!remote.empty()) {
    std::string r;
    for (const auto& n : remote) r += (r.empty() ? "" : ", ") + n + " (" + trial->node(n)->host + ")";
    std::printf("csc-launch: started on the other hosts: %s\n", r.c_str());
  }
  std::fflush(stdout);
  std::vector<Child> children;
  if (!start_children(*trial, a, local, children)) return csc::runtime::kExitInternal;
  supervise(*trial, a, sv, children, remote);
  const auto elsewhere = remote_rows(*trial, sv, remote);
  // Open pages get the nodes' final states before the stream ends.
  if (sv.server && sv.server->viewers() > 0) std::this_thread::sleep_for(std::chrono::milliseconds(400));
  sv.server.reset();
  sv.monitor.reset();
  sv.control.reset();
  sv.transport.reset();
  return finish(*trial, a, children, elsewhere);
}
