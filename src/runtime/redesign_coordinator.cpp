#include "runtime/redesign_coordinator.hpp"

#include <spdlog/spdlog.h>

#include <algorithm>
#include <utility>

#include "runtime/clock.hpp"
#include "runtime/trial.hpp"

namespace csc::runtime {

RedesignCoordinator::RedesignCoordinator(const Trial& trial, const TrialNode& node, NodeRuntime& rt,
                                         transport::ControlChannel& control, std::shared_ptr<spdlog::logger> log,
                                         NodeMessage& message)
    : trial_(trial),
      node_(node),
      rt_(rt),
      control_(control),
      log_(std::move(log)),
      message_(message),
      coordinates_(node.name == trial.coordinator()) {}

void RedesignCoordinator::on_command(const transport::TrialCommand& c) {
  const bool plan = c.stamp_ns > 0;
  if (plan ? c.from != trial_.coordinator() : !coordinates_) return;
  RedesignPlan p;
  p.delay_ns = c.start_delay_ns;
  p.at_trial_ns = c.stamp_ns;
  p.by = c.reason;
  std::lock_guard<std::mutex> l(inbox_mu_);
  inbox_.push_back(std::move(p));
}

void RedesignCoordinator::send(const RedesignPlan& p) {
  transport::TrialCommand c;
  c.from = node_.name;
  c.kind = transport::CommandKind::Redesign;
  c.fingerprint = trial_.fingerprint;
  c.stamp_ns = p.at_trial_ns;  // 0: a request
  c.start_delay_ns = p.delay_ns;
  c.reason = p.by;
  control_.send_command(c);
}

bool RedesignCoordinator::plan_pending(std::int64_t now_trial_ns) const {
  return rt_.redesign_pending() || (outgoing_ && now_trial_ns < outgoing_->at_trial_ns);
}

void RedesignCoordinator::step(std::int64_t t0_ns) {
  if (!trial_.safety.redesign) return;
  const std::int64_t now_trial = t0_ns ? monotonic_ns() - t0_ns : 0;
  std::vector<RedesignPlan> inbox;
  if (t0_ns)
    if (auto p = propose_redesign(trial_, node_, rt_, now_trial, last_trip_ns_)) {
      if (coordinates_) {
        inbox.push_back(*p);
      } else {
        p->at_trial_ns = 0;
        request_ = p;
      }
    }
  if (request_ && (rt_.fault() != Fault::DelayOutOfBand || rt_.redesign_pending())) request_.reset();
  if (request_) send(*request_);
  {
    std::lock_guard<std::mutex> l(inbox_mu_);
    inbox.insert(inbox.end(), inbox_.begin(), inbox_.end());
    inbox_.clear();
  }
  for (auto& p : inbox) handle(std::move(p), now_trial);
  if (outgoing_ && now_trial < outgoing_->at_trial_ns) send(*outgoing_);
}

void RedesignCoordinator::handle(RedesignPlan p, std::int64_t now_trial_ns) {
  if (p.at_trial_ns == 0) {  // a request (we coordinate)
    if (plan_pending(now_trial_ns) || rt_.redesigns() >= static_cast<std::uint64_t>(trial_.safety.max_redesigns)) return;
    p = plan_for_delay(trial_, p.delay_ns, p.by, now_trial_ns);
  }
  if (coordinates_) {
    if (plan_pending(now_trial_ns)) return;
    // Bounded even when no design succeeds (each failed plan is answered by a new request).
    if (++plans_made_ > trial_.safety.max_redesigns) return;
    outgoing_ = p;
  }
  if (std::find(applied_.begin(), applied_.end(), p) != applied_.end()) return;
  applied_.push_back(p);
  try {
    log_->warn("{}", apply_redesign(trial_, node_, rt_, p));
  } catch (const std::exception& e) {  // design::DesignError: no stable design
    const std::string m = "delay guard: no re-design for T = " + std::to_string(static_cast<double>(p.delay_ns) * 1e-6) +
                          " ms (" + p.by + "): " + e.what() + "; the node stays in its safe state";
    log_->error("{}", m);
    message_.set(m);
  }
}

}  // namespace csc::runtime
