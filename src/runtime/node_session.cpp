#include "runtime/node_session.hpp"

#include <spdlog/spdlog.h>

#include <chrono>
#include <cstdio>
#include <thread>
#include <utility>

#include "runtime/clock.hpp"
#include "runtime/node_process.hpp"
#include "runtime/node_summary.hpp"
#include "runtime/trial.hpp"

namespace csc::runtime {

namespace {

double us(std::int64_t ns) { return static_cast<double>(ns) * 1e-3; }
double msec(std::int64_t ns) { return static_cast<double>(ns) * 1e-6; }

std::vector<std::string> peers_of(const Trial& trial, const std::string& self) {
  std::vector<std::string> v;
  for (const auto& n : trial.nodes)
    if (n.name != self) v.push_back(n.name);
  return v;
}

// First deadline of a joining node: on the trial's grid (t0 + phase + k·period), at least
// `not_before_ns`, so its loop keeps the phase the trial's loops have.
std::int64_t first_deadline_after(std::int64_t grid0_ns, std::int64_t period_ns, std::int64_t not_before_ns) {
  if (not_before_ns <= grid0_ns) return grid0_ns;
  const std::int64_t k = (not_before_ns - grid0_ns + period_ns - 1) / period_ns;
  return grid0_ns + k * period_ns;
}

}  // namespace

NodeSession::NodeSession(Trial& trial, TrialNode& node, transport::Transport& transport, std::string out_dir,
                         std::shared_ptr<spdlog::logger> log, const std::atomic<int>& interrupted)
    : trial_(trial),
      node_(node),
      transport_(transport),
      out_dir_(std::move(out_dir)),
      log_(std::move(log)),
      interrupted_(interrupted),
      rt_(node.spec, *node.device, *node.law, transport),
      rec_(out_dir_ + "/" + node.name + ".csv", rt_.record_columns()),
      peers_(node.name, peers_of(trial, node.name), trial.fingerprint),
      control_(transport.make_control_channel(node.name)),
      estop_(node.name, *control_, message_),
      redesign_(trial, node, rt_, *control_, log_, message_),
      commands_(trial.fingerprint, estop_, redesign_),
      reporter_(trial, rt_, message_, log_),
      status_(trial, node, rt_, *control_, lifecycle_, message_, [this](std::int64_t t0) {
        redesign_.step(t0);
        reporter_.step(estop_.stopped());
      }) {
  rt_.attach_recorder(&rec_);
  if (trial.monitor_every > 0) monitor_ = transport.make_monitor_publisher(node.name, trial.fingerprint);
  if (monitor_) rt_.attach_monitor(monitor_.get(), trial.monitor_every);
  control_->on_status([this](const transport::NodeStatus& s, std::int64_t at) { peers_.on_status(s, at); });
  control_->on_command([this](const transport::TrialCommand& c, std::int64_t at) { commands_.on_command(c, at); });
}

NodeSession::~NodeSession() {
  status_.stop();
  rt_.attach_monitor(nullptr, 1);  // the loop has ended: nothing publishes to it any more
  control_.reset();  // no handler runs after this: the parts they call may go
}

int NodeSession::run() {
  lock_process_memory(trial_.realtime, rr_);  // now, not in the first periods
  status_.start();
  int code = wait_for_start();
  if (code == kExitOk) run_loop(join_t0_ != 0 ? join_t0_ : commands_.start_at_ns());
  code = exit_code(code);
  rt_.stop();
  rec_.close();
  lifecycle_.finished(code);
  const std::string msg = final_message();
  write_summary(out_dir_ + "/" + node_.name + ".summary.yaml", trial_, node_, rt_, outcome_.end_fault, outcome_.stats, rr_,
                &rec_, code, msg, static_cast<double>(trial_.period_ns) * 1e-9);
  log_end();
  // Let the launcher and the peers see the final state; after an emergency stop (device already
  // zero, recording closed) long enough for a csc-estop that discovers this node late to see
  // the acknowledgement.
  std::this_thread::sleep_for(std::chrono::milliseconds(estop_.stopped() ? 1500 : 300));
  status_.stop();
  log_->info("done: exit code {}{}", code, msg.empty() ? "" : " (" + msg + ")");
  return code;
}

int NodeSession::wait_for_start() {
  const std::int64_t deadline = monotonic_ns() + static_cast<std::int64_t>(trial_.ready_timeout_s * 1e9);
  std::int64_t last_start_sent = 0;
  for (bool go = false; !go;) {
    if (const int code = check_start(deadline, last_start_sent, go); code != kExitOk) return code;
    if (!go) std::this_thread::sleep_for(std::chrono::milliseconds(5));
  }
  return kExitOk;
}

int NodeSession::check_start(std::int64_t deadline_ns, std::int64_t& last_start_sent_ns, bool& go) {
  if (estop_.stopped()) {
    estop_in_wait_ = true;
    return kExitSafeStop;  // before the start: the device was never driven
  }
  if (interrupted_.load() || commands_.stop_requested()) return kExitInterrupted;
  const PeerTable::Readiness r = peers_.readiness();
  if (!r.mismatch.empty()) {
    log_->error("peer '{}' runs a different trial configuration (fingerprint {}, ours {}): refusing to pair; compare "
                "`csc-design --format yaml` of both sides",
                r.mismatch, fingerprint_hex(r.mismatch_fingerprint), fingerprint_hex(trial_.fingerprint));
    return kExitPeerMismatch;
  }
  const std::int64_t now = monotonic_ns();
  // Peers already running our trial: no Start will come; join at once.
  if (r.missing.empty() && commands_.start_at_ns() == 0) join_t0_ = peers_.running_trial_t0(trial_.duration_s, now);
  if (join_t0_ != 0) {
    log_->info("peers are running the trial (t = {:.3f} s): joining it", msec(now - join_t0_) * 1e-3);
    return go = true, kExitOk;
  }
  if (r.missing.empty()) lifecycle_.peers_ready();
  if (redesign_.coordinates() && r.all_ready && commands_.start_at_ns() == 0)
    commands_.propose_start(now + static_cast<std::int64_t>(trial_.start_delay_s * 1e9));
  const std::int64_t start = commands_.start_at_ns();
  // Resent until the start: a peer whose command reader matched late still gets it.
  if (redesign_.coordinates() && start != 0 && now < start && now - last_start_sent_ns > 50'000'000) {
    send_start(now);
    last_start_sent_ns = now;
  }
  // Leave the loop thread time to set itself up before the first deadline.
  if (start != 0 && now >= start - 100'000'000) return go = true, kExitOk;
  if (now > deadline_ns) {
    std::string m;
    for (const auto& x : r.missing) m += (m.empty() ? "" : ", ") + x;
    log_->error("no start after {:.0f} s: {}", trial_.ready_timeout_s,
                r.missing.empty() ? std::string("peers seen but the start command never came") : "missing peers: " + m);
    return kExitPeerTimeout;
  }
  return kExitOk;
}

void NodeSession::send_start(std::int64_t now_ns) {
  transport::TrialCommand c;
  c.from = node_.name;
  c.kind = transport::CommandKind::Start;
  c.fingerprint = trial_.fingerprint;
  c.stamp_ns = now_ns;
  c.start_delay_ns = commands_.start_at_ns() - now_ns;
  control_->send_command(c);
}

std::int64_t NodeSession::first_deadline(std::int64_t t0_ns) const {
  // A joining node's first deadline is the next one of the trial's grid (10 ms lead).
  const std::int64_t grid0 = t0_ns + trial_.loop_phase_ns(node_.spec.index);
  return join_t0_ != 0 ? first_deadline_after(grid0, trial_.period_ns, monotonic_ns() + 10'000'000) : grid0;
}

void NodeSession::run_loop(std::int64_t t0_ns) {
  std::thread loop([&] {
    const RealtimeReport thread_rr = apply_realtime(trial_.realtime);
    rr_.fifo = thread_rr.fifo;
    rr_.pinned = thread_rr.pinned;
    rr_.warnings.insert(rr_.warnings.end(), thread_rr.warnings.begin(), thread_rr.warnings.end());
    rt_.flush_inputs();
    const std::int64_t first = first_deadline(t0_ns);
    PeriodicSchedule sched(first, trial_.period_ns, trial_.overrun, trial_.max_consecutive_overruns);
    if (node_.servo_clock) sched.use_servo_clock(*node_.device, node_.servo_timeout_ns);
    // Device and delay lines start just before the first deadline.
    if (join_t0_ != 0) {
      sleep_until_ns(first - 1'000'000);
      rt_.join(t0_ns, first - 1'000'000);
    } else {
      sleep_until_ns(t0_ns - 1'000'000);
      rt_.start(t0_ns);
    }
    status_.trial_started(t0_ns);
    lifecycle_.started();
    std::int64_t last_compute = 0;
    while (period(sched, sched.wait(), t0_ns, last_compute)) {
    }
    outcome_.end_fault = rt_.fault();
    rt_.stop();
    outcome_.stats = sched.stats();
  });
  loop.join();
  for (const auto& w : rr_.warnings) log_->warn("realtime: {}", w);
}

bool NodeSession::period(PeriodicSchedule& sched, std::int64_t now, std::int64_t t0, std::int64_t& last_compute) {
  const auto trial_s = [t0](std::int64_t t) { return static_cast<double>(t - t0) * 1e-9; };
  if (sched.servo_lost()) {  // the device's servo loop stopped ticking (or failed): zero it, end
    rt_.stop();
    outcome_.servo_lost_t_s = trial_s(now);
    outcome_.servo_fault = sched.servo_result() == device::TickWait::Fault;
    return false;
  }
  const std::int64_t end = trial_.duration_s > 0 ? t0 + static_cast<std::int64_t>(trial_.duration_s * 1e9) : INT64_MAX;
  if (now >= end || interrupted_.load(std::memory_order_relaxed) || commands_.stop_requested()) return false;
  if (estop_.stopped()) {  // zero the device now, record that period (command 0), end
    rt_.stop();
    rt_.tick(now, now - sched.deadline_ns(), last_compute);
    outcome_.estop_t_s = trial_s(now);
    return false;
  }
  rt_.tick(now, now - sched.deadline_ns(), last_compute);
  const auto& inj = node_.inject_busy;
  const std::int64_t busy_from = t0 + static_cast<std::int64_t>(inj.from_s * 1e9);
  if (inj.extra_ns > 0 && now >= busy_from && now < busy_from + static_cast<std::int64_t>(std::min(inj.for_s, 1e6) * 1e9))
    for (const std::int64_t until = monotonic_ns() + inj.extra_ns; monotonic_ns() < until;) {
    }
  const std::int64_t done = monotonic_ns();
  last_compute = done - now;
  if (!sched.finish(done)) {  // overrun policy "stop", or the loop watchdog: zero the device, record it
    rt_.stop();
    const std::int64_t z = monotonic_ns();
    rt_.tick(z, z - sched.deadline_ns(), last_compute);
    outcome_.overrun_stop_t_s = trial_s(z);
    outcome_.watchdog_tripped = sched.watchdog_tripped();
    return false;
  }
  status_.overruns(sched.stats().overruns);
  const Fault f = rt_.fault();
  if (f != Fault::None && f != Fault::Stopped) lifecycle_.faulted();
  else if (f == Fault::None) lifecycle_.recovered();  // re-engaged
  return true;
}

int NodeSession::exit_code(int code) {
  const auto& o = outcome_;
  if (code == kExitOk) {
    if (interrupted_.load() || commands_.stop_requested()) code = kExitInterrupted;
    if (o.end_fault != Fault::None && o.end_fault != Fault::Stopped) code = kExitSafeStop;
    char m[256];
    if (o.servo_lost_t_s >= 0) {
      code = kExitSafeStop;
      if (o.servo_fault)
        std::snprintf(m, sizeof m, "device servo clock: the driver reported a fault of its servo loop at t = %.3f s: device zeroed",
                      o.servo_lost_t_s);
      else
        std::snprintf(m, sizeof m, "device servo clock: no tick for %.3f s (servo_timeout_s) at t = %.3f s: device zeroed",
                      static_cast<double>(node_.servo_timeout_ns) * 1e-9, o.servo_lost_t_s);
      log_->warn("{}", m);
      message_.set(m);
    }
    if (o.overrun_stop_t_s >= 0) {
      code = kExitSafeStop;
      if (o.watchdog_tripped)
        std::snprintf(m, sizeof m,
                      "loop watchdog: %llu overruns in a row (runtime.max_consecutive_overruns %llu): device zeroed at t = %.3f s",
                      static_cast<unsigned long long>(o.stats.max_consecutive_overruns),
                      static_cast<unsigned long long>(trial_.max_consecutive_overruns), o.overrun_stop_t_s);
      else
        std::snprintf(m, sizeof m, "overrun policy stop: the loop overran at t = %.3f s: device zeroed", o.overrun_stop_t_s);
      log_->warn("{}", m);
      message_.set(m);
    }
  }
  if (estop_in_wait_ || o.estop_t_s >= 0) {
    code = kExitSafeStop;
    char m[256];
    if (o.estop_t_s >= 0)
      std::snprintf(m, sizeof m, "emergency stop from %s at t = %.3f s: device zeroed", estop_.by().c_str(), o.estop_t_s);
    else
      std::snprintf(m, sizeof m, "emergency stop from %s before the start: device never driven", estop_.by().c_str());
    log_->warn("{}", m);
    message_.set_and_keep(m);
  }
  return code;
}

std::string NodeSession::final_message() {
  const auto& o = outcome_;
  // Another message stands: the emergency stop's, the loop watchdog's, the servo clock's.
  if (estop_in_wait_ || o.estop_t_s >= 0 || o.overrun_stop_t_s >= 0 || o.servo_lost_t_s >= 0) return message_.get();
  // Peer-loss history with the final counts (the status thread may have missed the last change).
  if (o.end_fault == Fault::PeerLost) message_.set(fault_message(rt_, trial_));
  else if (o.end_fault == Fault::None && rt_.reengagements() > 0) message_.set(reengaged_message(rt_, trial_));
  else if (message_.get().empty() && o.end_fault != Fault::None && o.end_fault != Fault::Stopped)
    message_.set(fault_message(rt_, trial_));
  return message_.get();
}

void NodeSession::log_end() const {
  const auto& ls = outcome_.stats;
  if (ls.ticks) {
    const auto& pe = ls.period_error;
    log_->info("loop: {} ticks at {:.2f} Hz, period error p50 {:.1f} us p99 {:.1f} us max {:.1f} us, overruns {} ({:.3f}%), "
               "stalls > 1 ms: {}",
               ls.ticks, ls.rate_hz(), us(pe.quantile_ns(0.5)), us(pe.quantile_ns(0.99)), us(pe.max_ns()), ls.overruns,
               100.0 * static_cast<double>(ls.overruns) / static_cast<double>(ls.ticks), pe.count_above(1'000'000));
  }
  if (rt_.publish_dropped() > 0 || rt_.publish_write_errors() > 0)
    log_->warn("outputs: {} samples dropped (hand-off queue full), {} refused by the middleware; peers saw them missing",
               rt_.publish_dropped(), rt_.publish_write_errors());
}

}  // namespace csc::runtime
