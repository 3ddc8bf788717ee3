#include "runtime/status_publisher.hpp"

#include <spdlog/spdlog.h>

#include <algorithm>
#include <chrono>
#include <cstdio>
#include <utility>

#include "runtime/clock.hpp"
#include "runtime/trial.hpp"

namespace csc::runtime {

SafetyReporter::SafetyReporter(const Trial& trial, const NodeRuntime& rt, NodeMessage& message,
                               std::shared_ptr<spdlog::logger> log)
    : trial_(trial), rt_(rt), message_(message), log_(std::move(log)) {}

void SafetyReporter::step(bool estopped) {
  if (rt_.redesigns() != redesigns_seen_) {
    redesigns_seen_ = rt_.redesigns();
    char m[200];
    std::snprintf(m, sizeof m, "delay guard: running the gains re-designed for T = %.1f ms since t = %.3f s",
                  static_cast<double>(rt_.redesign_delay_ns()) * 1e-6, static_cast<double>(rt_.redesign_at_ns()) * 1e-9);
    log_->info("{}", m);
    reported_ = Fault::None;  // the next trip is news again
    message_.set(m);
  }
  const Fault f = rt_.fault();
  const std::uint64_t losses = rt_.peer_losses(), reengaged = rt_.reengagements();
  if (estopped) {
    // The emergency stop's message stands: it is what csc-estop waits for.
  } else if (f != Fault::None && f != Fault::Stopped && (f != reported_ || losses != losses_seen_)) {
    reported_ = f;
    const std::string m = fault_message(rt_, trial_);
    log_->warn("{}", m);
    message_.set(m);
  } else if (f == Fault::None && reengaged != reengaged_seen_) {
    reported_ = f;
    const std::string m = reengaged_message(rt_, trial_);
    log_->info("{}", m);
    message_.set(m);
  }
  losses_seen_ = losses;
  reengaged_seen_ = reengaged;
  if (const std::uint64_t trips = rt_.delay_warning_trips(); trips != delay_trips_seen_ && !estopped) {
    delay_trips_seen_ = trips;
    const std::string m = delay_check_message(rt_, trial_);
    log_->warn("{}", m);
    message_.set_if_empty(m);  // a fault's message stands
  }
}

StatusPublisher::StatusPublisher(const Trial& trial, const TrialNode& node, const NodeRuntime& rt,
                                 transport::ControlChannel& control, const NodeLifecycle& lifecycle,
                                 const NodeMessage& message, std::function<void(std::int64_t)> each_period)
    : trial_(trial),
      node_(node),
      rt_(rt),
      control_(control),
      lifecycle_(lifecycle),
      message_(message),
      each_period_(std::move(each_period)) {}

StatusPublisher::~StatusPublisher() { stop(); }

void StatusPublisher::start() {
  run_.store(true);
  thread_ = std::thread([this] { run(); });
}

void StatusPublisher::stop() {
  run_.store(false);
  if (thread_.joinable()) thread_.join();
}

void StatusPublisher::fill(transport::NodeStatus& st) const {
  st.state = lifecycle_.state();
  st.stamp_ns = monotonic_ns();
  const std::int64_t t0 = t0_ns_.load(std::memory_order_acquire);
  st.trial_time_s = t0 ? static_cast<double>(st.stamp_ns - t0) * 1e-9 : 0.0;
  st.ticks = rt_.ticks();
  st.overruns = overruns_.load(std::memory_order_relaxed);
  st.rate_hz = st.trial_time_s > 0.5 ? static_cast<double>(st.ticks) / st.trial_time_s : 0.0;
  st.position.assign(1, rt_.status_position());
  std::int64_t lat = 0;
  for (std::size_t i = 0; i < node_.spec.inputs.size(); ++i)
    lat = std::max(lat, rt_.latency(static_cast<int>(i)).quantile_ns(0.5));
  st.latency_ms = static_cast<double>(lat) * 1e-6;
  st.message = message_.get();
}

void StatusPublisher::run() {
  transport::NodeStatus st;
  st.node = node_.name;
  st.role = node_.role;
  st.fingerprint = trial_.fingerprint;
  st.incarnation = node_.spec.incarnation;
  // A refused write (the middleware's queue full) loses one status of ten per second; the next
  // one follows, so it is not worth ending the thread over.
  auto publish = [&] {
    try {
      fill(st);
      control_.publish_status(st);
    } catch (const std::exception&) {
    }
  };
  while (run_.load()) {
    try {
      if (each_period_) each_period_(t0_ns_.load(std::memory_order_acquire));
    } catch (const std::exception&) {  // e.g. a refused command write: the next period retries
    }
    publish();
    std::this_thread::sleep_for(std::chrono::nanoseconds(kPeriodNs));
  }
  publish();  // the final state, for the launcher and the peers
}

}  // namespace csc::runtime
