// csc-teleop — what a node says about its safe state: the messages of its log, its status and
// its summary, from the node runtime's fault and counters; and the node's current message, the
// one its status shows and its summary keeps (NodeMessage).
#pragma once

#include <mutex>
#include <string>

#include "runtime/node_runtime.hpp"

namespace csc::runtime {

struct Trial;

/// Why the node is in its safe state (rt.fault()), with the numbers behind it; "" when it is not.
std::string fault_message(const NodeRuntime& rt, const Trial& trial);
/// After a re-engagement: which peer came back and how the command ramped in.
std::string reengaged_message(const NodeRuntime& rt, const Trial& trial);
/// The default delay check tripped (safety.delay_guard action warn): the first excursion.
std::string delay_check_message(const NodeRuntime& rt, const Trial& trial);

/// The node's current message (thread-safe): the last warning or fault, what its status reports
/// and its summary keeps. Some messages stand once set (an emergency stop's acknowledgement).
class NodeMessage {
 public:
  void set(std::string m) {
    std::lock_guard<std::mutex> l(mu_);
    if (!locked_) text_ = std::move(m);
  }
  /// Sets `m` and keeps it: later set() calls change nothing (the emergency stop's message, which
  /// csc-estop waits for).
  void set_and_keep(std::string m) {
    std::lock_guard<std::mutex> l(mu_);
    text_ = std::move(m);
    locked_ = true;
  }
  /// Sets `m` only when there is no message yet.
  void set_if_empty(std::string m) {
    std::lock_guard<std::mutex> l(mu_);
    if (!locked_ && text_.empty()) text_ = std::move(m);
  }
  std::string get() const {
    std::lock_guard<std::mutex> l(mu_);
    return text_;
  }

 private:
  mutable std::mutex mu_;
  std::string text_;
  bool locked_ = false;
};

}  // namespace csc::runtime
