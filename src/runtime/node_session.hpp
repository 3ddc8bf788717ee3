// csc-teleop — one node of a trial in a node process, from waiting for its peers to its summary.
//
// The parts: the node's lifecycle (NodeLifecycle), what it knows of its peers (PeerTable), the
// trial's commands (NodeCommands, EStopRelay), the re-design coordination (RedesignCoordinator),
// its status thread (StatusPublisher, SafetyReporter), and the real-time loop thread, which only
// runs the NodeRuntime. run():
//   1. connect the device, open the recording, lock memory;
//   2. wait until every peer is seen with the same trial and the start time is known (the
//      coordinator sets it and resends the Start command), or join a trial already running;
//   3. the loop: a period per tick until the end, a stop, a signal, an emergency stop, the loop
//      watchdog or a silent device servo clock;
//   4. the exit code and the final message, the summary, a last status.
#pragma once

#include <atomic>
#include <cstdint>
#include <memory>
#include <string>

#include "runtime/node_commands.hpp"
#include "runtime/node_lifecycle.hpp"
#include "runtime/node_messages.hpp"
#include "runtime/node_runtime.hpp"
#include "runtime/peer_table.hpp"
#include "runtime/periodic_loop.hpp"
#include "runtime/realtime.hpp"
#include "runtime/recorder.hpp"
#include "runtime/redesign_coordinator.hpp"
#include "runtime/status_publisher.hpp"

namespace spdlog {
class logger;
}

namespace csc::runtime {

struct Trial;
struct TrialNode;

class NodeSession {
 public:
  /// `interrupted`: set (non-zero) by the process's signal handler.
  NodeSession(Trial& trial, TrialNode& node, transport::Transport& transport, std::string out_dir,
              std::shared_ptr<spdlog::logger> log, const std::atomic<int>& interrupted);
  ~NodeSession();
  NodeSession(const NodeSession&) = delete;
  NodeSession& operator=(const NodeSession&) = delete;

  /// Runs the node to its end; returns an ExitCode. Exceptions (a device that cannot be
  /// opened, refused credentials) propagate to the caller, which maps them to exit codes.
  int run();

 private:
  /// How the loop ended.
  struct LoopOutcome {
    LoopStats stats;
    Fault end_fault = Fault::None;  ///< the fault that ended (or marked) the run, before the final stop
    double estop_t_s = -1;          ///< trial time of an emergency stop in the loop (< 0: none)
    double overrun_stop_t_s = -1;   ///< trial time the overrun policy or the watchdog stopped the loop
    bool watchdog_tripped = false;
    double servo_lost_t_s = -1;     ///< trial time the device's servo clock stopped ticking
    bool servo_fault = false;       ///< ... because the driver reported a fault (else: a timeout)
  };

  /// Step 2; kExitOk to run the loop (join_t0_ set when joining a running trial).
  int wait_for_start();
  /// One look at the peers and the commands while waiting: kExitOk and `go` true to start.
  int check_start(std::int64_t deadline_ns, std::int64_t& last_start_sent_ns, bool& go);
  void send_start(std::int64_t now_ns);
  /// Step 3, on its own thread with the real-time settings.
  void run_loop(std::int64_t t0_ns);
  std::int64_t first_deadline(std::int64_t t0_ns) const;
  /// One period: tick, injected busy work, the overrun check; false when the loop must end.
  bool period(PeriodicSchedule& sched, std::int64_t now_ns, std::int64_t t0_ns, std::int64_t& last_compute_ns);
  /// Step 4: the exit code from how the loop ended, with its message.
  int exit_code(int code);
  std::string final_message();
  void log_end() const;

  Trial& trial_;
  TrialNode& node_;
  transport::Transport& transport_;
  const std::string out_dir_;
  std::shared_ptr<spdlog::logger> log_;
  const std::atomic<int>& interrupted_;
  NodeRuntime rt_;
  Recorder rec_;
  /// Decimated recording rows for live views (nullptr: monitor.rate_hz 0, or no transport for it).
  std::unique_ptr<transport::MonitorPublisher> monitor_;
  RealtimeReport rr_;
  NodeMessage message_;
  NodeLifecycle lifecycle_;
  PeerTable peers_;
  std::unique_ptr<transport::ControlChannel> control_;
  EStopRelay estop_;
  RedesignCoordinator redesign_;
  NodeCommands commands_;
  SafetyReporter reporter_;
  StatusPublisher status_;
  std::int64_t join_t0_ = 0;  ///< != 0: the trial already runs; this node joins it
  bool estop_in_wait_ = false;
  LoopOutcome outcome_;
};

}  // namespace csc::runtime
