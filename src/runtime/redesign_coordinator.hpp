// csc-teleop — the delay guard's re-design across node processes (safety.delay_guard.action
// redesign; the plan itself: runtime/delay_redesign.hpp).
//
// One plan at a time for the whole trial: a node whose guard tripped proposes one; the trial's
// coordinator (Trial::coordinator()) makes it the plan, the others send it to the coordinator as a
// request, resent while they stay tripped. The coordinator broadcasts its plan (a TrialCommand of
// kind Redesign) until the switch time; every node applies each plan once. Requests are ignored
// while a plan is pending. Designs take milliseconds: all of this runs on the status thread
// (step()), the control channel's thread only queues (on_command()).
#pragma once

#include <cstdint>
#include <memory>
#include <mutex>
#include <optional>
#include <string>
#include <vector>

#include "runtime/delay_redesign.hpp"
#include "runtime/node_messages.hpp"

namespace spdlog {
class logger;
}

namespace csc::runtime {

class RedesignCoordinator {
 public:
  RedesignCoordinator(const Trial& trial, const TrialNode& node, NodeRuntime& rt, transport::ControlChannel& control,
                      std::shared_ptr<spdlog::logger> log, NodeMessage& message);

  /// A Redesign command (any thread): a plan (switch time > 0) counts from the coordinator only,
  /// a request (switch time 0) only at the coordinator.
  void on_command(const transport::TrialCommand& c);
  /// Once per status period (the status thread); `t0_ns`: the trial's start (0: not started).
  void step(std::int64_t t0_ns);
  /// True when this node is the trial's coordinator.
  bool coordinates() const noexcept { return coordinates_; }

 private:
  void send(const RedesignPlan& p);
  /// A plan or request received or proposed: turned into the plan (coordinator), applied once.
  void handle(RedesignPlan p, std::int64_t now_trial_ns);
  bool plan_pending(std::int64_t now_trial_ns) const;

  const Trial& trial_;
  const TrialNode& node_;
  NodeRuntime& rt_;
  transport::ControlChannel& control_;
  std::shared_ptr<spdlog::logger> log_;
  NodeMessage& message_;
  const bool coordinates_;
  std::mutex inbox_mu_;
  std::vector<RedesignPlan> inbox_;     // plans and requests received (under inbox_mu_)
  std::int64_t last_trip_ns_ = -1;      // the trip proposed last (status thread)
  std::optional<RedesignPlan> outgoing_;  // the coordinator's plan, broadcast until its switch time
  std::optional<RedesignPlan> request_;   // a tripped non-coordinator's proposal, sent until answered
  int plans_made_ = 0;                    // by the coordinator
  std::vector<RedesignPlan> applied_;
};

}  // namespace csc::runtime
