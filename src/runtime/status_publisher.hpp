// csc-teleop — a node's status, off the loop: a thread that publishes the node's NodeStatus at
// 10 Hz (state, trial time, ticks, rate, overruns, latency, position, message) and runs the
// node's slow duties each period (re-design coordination, reporting what its safety layer did).
// The loop only writes atomics it reads.
#pragma once

#include <atomic>
#include <cstdint>
#include <functional>
#include <memory>
#include <thread>

#include "runtime/node_lifecycle.hpp"
#include "runtime/node_messages.hpp"
#include "runtime/node_runtime.hpp"

namespace spdlog {
class logger;
}

namespace csc::runtime {

struct Trial;
struct TrialNode;

/// Says, once, what the node's safety layer did since the last period: a new fault (its message),
/// a re-engagement, a switch to re-designed gains, a tripped delay check — to the log and as the
/// node's message. An emergency stop's message stands. Status thread only.
class SafetyReporter {
 public:
  SafetyReporter(const Trial& trial, const NodeRuntime& rt, NodeMessage& message, std::shared_ptr<spdlog::logger> log);
  /// `estopped`: an emergency stop is in force (its message stays).
  void step(bool estopped);

 private:
  const Trial& trial_;
  const NodeRuntime& rt_;
  NodeMessage& message_;
  std::shared_ptr<spdlog::logger> log_;
  Fault reported_ = Fault::None;
  std::uint64_t losses_seen_ = 0, reengaged_seen_ = 0, redesigns_seen_ = 0, delay_trips_seen_ = 0;
};

class StatusPublisher {
 public:
  static constexpr std::int64_t kPeriodNs = 100'000'000;
  /// `each_period(t0_ns)` runs before every status (t0_ns: the trial's start, 0 before it).
  StatusPublisher(const Trial& trial, const TrialNode& node, const NodeRuntime& rt, transport::ControlChannel& control,
                  const NodeLifecycle& lifecycle, const NodeMessage& message,
                  std::function<void(std::int64_t t0_ns)> each_period);
  ~StatusPublisher();
  StatusPublisher(const StatusPublisher&) = delete;
  StatusPublisher& operator=(const StatusPublisher&) = delete;

  void start();
  /// Stops the thread after one last status (the final state).
  void stop();
  /// The trial started at clock time `t0_ns` (from the loop thread: lock-free).
  void trial_started(std::int64_t t0_ns) noexcept { t0_ns_.store(t0_ns, std::memory_order_release); }
  /// Overruns so far (from the loop thread: lock-free).
  void overruns(std::uint64_t n) noexcept { overruns_.store(n, std::memory_order_relaxed); }

 private:
  void run();
  void fill(transport::NodeStatus& st) const;

  const Trial& trial_;
  const TrialNode& node_;
  const NodeRuntime& rt_;
  transport::ControlChannel& control_;
  const NodeLifecycle& lifecycle_;
  const NodeMessage& message_;
  std::function<void(std::int64_t)> each_period_;
  std::atomic<std::int64_t> t0_ns_{0};
  std::atomic<std::uint64_t> overruns_{0};
  std::atomic<bool> run_{false};
  std::thread thread_;
};

}  // namespace csc::runtime
