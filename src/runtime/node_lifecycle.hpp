// csc-teleop — the states of a node process's node, one small state machine.
//
//   Waiting ──peers_ready──▶ Ready ──started──▶ Running ◀──recovered── SafeStop
//      │                                          │  └──────faulted──────▶ │
//      └──────────────started (joins a running trial)─┘                    │
//   any state ──finished(exit code)──▶ Done (exit 0, or interrupted) | Failed (otherwise)
//
// Running → SafeStop: a fault of the node runtime (peer lost, delay guard, motion limit, device
// fault, non-finite command, the ramp to zero of a re-design or an emergency stop);
// SafeStop → Running: the peer came back and the command ramped in, or the re-designed gains
// took over. The state is what the node's status reports (transport::NodeState). Transitions
// are lock-free: the loop thread makes the fault transitions.
#pragma once

#include <atomic>

#include "transport/transport.hpp"

namespace csc::runtime {

class NodeLifecycle {
 public:
  using State = transport::NodeState;

  State state() const noexcept { return state_.load(std::memory_order_acquire); }
  /// Waiting → Ready: every peer seen with the same trial. False (nothing changes) otherwise.
  bool peers_ready() noexcept { return move(State::Waiting, State::Waiting, State::Ready); }
  /// Waiting or Ready → Running: the trial starts (Ready), or this node joins it (Waiting).
  bool started() noexcept { return move(State::Waiting, State::Ready, State::Running); }
  /// Running → SafeStop.
  bool faulted() noexcept { return move(State::Running, State::Running, State::SafeStop); }
  /// SafeStop → Running.
  bool recovered() noexcept { return move(State::SafeStop, State::SafeStop, State::Running); }
  /// Any state → Done (exit code 0, or interrupted by a signal or stop command) or Failed.
  void finished(int exit_code) noexcept;
  /// "waiting", "ready", "running", "safe-stop", "done", "failed" ("starting" before Waiting).
  static const char* name(State s) noexcept;

 private:
  /// `a` or `b` → `to`; false when the state is neither.
  bool move(State a, State b, State to) noexcept;

  std::atomic<State> state_{State::Waiting};
};

}  // namespace csc::runtime
