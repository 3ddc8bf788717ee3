// csc-teleop — what the trial's commands ask of one node: when to start, to stop, to stop now
// (emergency stop, relayed), to re-design. The control channel's dispatch thread delivers them;
// the node's session, its loop and its status thread read the result.
#pragma once

#include <atomic>
#include <cstdint>
#include <mutex>
#include <string>

#include "runtime/node_messages.hpp"
#include "transport/transport.hpp"

namespace csc::runtime {

class RedesignCoordinator;

/// The emergency stop of one node: the first EmergencyStop command wins — the node stops, its
/// message says who stopped it (and stands: it is the acknowledgement csc-estop waits for) —
/// and is relayed on this node's own writer, matched with every peer since the trial began, so
/// a peer the sender has not discovered yet stops now, not when discovery completes.
class EStopRelay {
 public:
  EStopRelay(std::string node, transport::ControlChannel& control, NodeMessage& message);
  /// An EmergencyStop command of our trial. True for the first one (the node stops).
  bool on_emergency_stop(const transport::TrialCommand& c);
  bool stopped() const noexcept { return stopped_.load(std::memory_order_acquire); }
  /// Who stopped the node, and why ("" before an emergency stop).
  std::string by() const;

 private:
  const std::string node_;
  transport::ControlChannel& control_;
  NodeMessage& message_;
  mutable std::mutex mu_;
  std::string by_;
  std::atomic<bool> stopped_{false};
};

/// Every command of the node's trial (another fingerprint is ignored).
class NodeCommands {
 public:
  NodeCommands(std::uint64_t fingerprint, EStopRelay& estop, RedesignCoordinator& redesign);
  /// The control channel's command handler.
  void on_command(const transport::TrialCommand& c, std::int64_t arrival_ns);
  /// Clock time of the trial's start (0: none yet): a Start command's arrival plus its delay.
  std::int64_t start_at_ns() const noexcept { return start_at_.load(std::memory_order_acquire); }
  /// The coordinator's own start time; false when a start is known already (the first wins).
  bool propose_start(std::int64_t at_ns) noexcept;
  bool stop_requested() const noexcept { return stop_.load(std::memory_order_acquire); }

 private:
  const std::uint64_t fingerprint_;
  EStopRelay& estop_;
  RedesignCoordinator& redesign_;
  std::atomic<std::int64_t> start_at_{0};
  std::atomic<bool> stop_{false};
};

}  // namespace csc::runtime
