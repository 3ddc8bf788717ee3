#include "runtime/node_runtime.hpp"

#include <algorithm>
#include <cmath>
#include <limits>
#include <stdexcept>

#include "runtime/sample_acceptance.hpp"

namespace csc::runtime {

const char* to_string(Fault f) noexcept {
  switch (f) {
    case Fault::None: return "none";
    case Fault::PeerLost: return "peer lost";
    case Fault::NonFiniteCommand: return "non-finite command";
    case Fault::DeviceFault: return "device fault";
    case Fault::Stopped: return "stopped";
    case Fault::DelayOutOfBand: return "delay out of band";
    case Fault::MotionLimit: return "motion limit";
    case Fault::Redesigning: return "re-designing";
  }
  return "?";
}

NodeRuntime::NodeRuntime(NodeSpec spec, device::Device& device, control::NodeLaw& law, transport::Transport& transport)
    : spec_(std::move(spec)), device_(device), info_(device.info()), law_(&law) {
  if (spec_.inputs.size() > control::kMaxPorts || spec_.outputs.size() > control::kMaxPorts)
    throw std::invalid_argument("node " + spec_.name + ": too many ports");
  law_columns_ = static_cast<int>(law_->record_columns().size());
  if (law_columns_ > control::kMaxLawColumns) throw std::invalid_argument("node " + spec_.name + ": too many law columns");
  const double rate_hz = 1e9 / static_cast<double>(spec_.period_ns);
  auto topic_spec = [&](const std::string& topic, transport::StreamKind kind) {
    transport::TopicSpec ts;
    ts.topic = topic;
    ts.kind = kind;
    ts.node = spec_.name;
    ts.source = spec_.index;
    return ts;
  };
  inputs_.reserve(spec_.inputs.size());
  for (const auto& ip : spec_.inputs) {
    Input in;
    in.spec = ip;
    // Keyed topics: several peers may write this topic; the port takes its peer's instance.
    auto ts = topic_spec(ip.topic, ip.kind);
    ts.instance = ip.peer;
    in.sub = transport.make_subscriber(ts);
    // In flight at once: every sample of the longest delay, with margin for a faster sender.
    const auto cap = static_cast<std::size_t>(ip.delay.max_delay_s() * rate_hz * 2.0) + 256;
    in.line = std::make_unique<transport::DelayLine>(ip.delay, cap);
    // The age at visibility is the injected delay plus latency: bins wide enough that the
    // longest delay (plus 1 s of network and stalls) stays below the overflow bin.
    const double age_range_ns = (ip.delay.max_delay_s() + 1.0) * 1e9;
    in.age = DurationHistogram(static_cast<std::int64_t>(
        std::ceil(age_range_ns / static_cast<double>(DurationHistogram::kBins))));
    inputs_.push_back(std::move(in));
  }
  outputs_.reserve(spec_.outputs.size());
  for (const auto& op : spec_.outputs) {
    Output out;
    out.spec = op;
    out.pub = transport.make_publisher(topic_spec(op.topic, op.kind));
    outputs_.push_back(std::move(out));
  }
}

std::vector<std::string> NodeRuntime::record_columns() const {
  return record_columns(spec_, device_.info().dof, *law_);
}

std::vector<std::string> NodeRuntime::record_columns(const NodeSpec& spec, int dof, const control::NodeLaw& law) {
  std::vector<std::string> c{"t_s", "period_error_us", "compute_us", "safety_gain"};
  // The command written to the device (after the safety layer), per joint: what the law's
  // own column would be without ramps, scaling and limits.
  for (int j = 0; j < dof; ++j) c.push_back("command_" + std::to_string(j + 1));
  for (const auto& in : spec.inputs) {
    c.push_back(in.name + "_delay_ms");
    c.push_back(in.name + "_latency_ms");
    c.push_back(in.name + "_rtt_ms");
  }
  for (const auto& l : law.record_columns()) c.push_back(l);
  return c;
}

void NodeRuntime::reset_inputs(std::int64_t t0_ns) {
  t0_ns_ = t0_ns;
  for (auto& in : inputs_) {
    in.line->reset(t0_ns);
    in.counters = {};
    in.latency.reset();
    in.age.reset();
    in.rtt.reset();
    in.best_rtt_ns = INT64_MAX;
    in.offset = {};
    in.steady_since_ns = 0;
    in.silent = false;
    in.out_of_band_since_ns = -1;
    in.warned = false;
  }
  delay_warnings_ = {};
  delay_trips_.store(0);
  fault_value_ = 0.0;
  fault_joint_ = -1;
  fault_velocity_ = false;
  fault_.store(Fault::None);
  fault_input_.store(-1);
  lost_input_.store(-1);
  peer_losses_.store(0);
  reengagements_.store(0);
  reengaged_restarts_.store(0);
  device_zeroed_ = false;
  hold_command_.fill(0.0);
  fault_gain_ = 1.0;
  // Each node of a trial draws its own fault sequence from the one configured seed.
  fault_rng_ = transport::DelayRandom(spec_.send_faults.seed + 0x9E3779B97F4A7C15ull * (spec_.index + 1ull));
  send_fault_counters_ = {};
  for (auto& out : outputs_) out.holding = false;
}

bool NodeRuntime::schedule_redesign(std::unique_ptr<control::NodeLaw> law, std::int64_t delay_ns,
                                    std::int64_t at_trial_ns) {
  std::lock_guard<std::mutex> l(laws_mu_);
  if (pending_.load(std::memory_order_acquire)) return false;
  if (law && static_cast<int>(law->record_columns().size()) != law_columns_)
    throw std::invalid_argument("node " + spec_.name + ": a re-designed law must record the same columns");
  pending_law_ = law.get();
  if (law) laws_.push_back(std::move(law));
  pending_delay_ns_ = delay_ns;
  pending_at_ns_ = at_trial_ns;
  pending_.store(true, std::memory_order_release);
  return true;
}

void NodeRuntime::start(std::int64_t t0_ns) {
  reset_inputs(t0_ns);
  record_phase_ = 0;
  watch_from_ns_ = t0_ns;
  engage_ = Engage::Engaged;
  joined_ = false;
  gain_ = 1.0;
  device_.start(t0_ns);
}

void NodeRuntime::join(std::int64_t t0_ns, std::int64_t now_ns) {
  reset_inputs(t0_ns);
  record_phase_ = 0;
  // The peers have been running since t0: silence counts from now, not from t0, and the
  // device (at rest, just switched on) starts now; a simulated plant would otherwise have to
  // integrate the whole elapsed trial in its first read.
  watch_from_ns_ = now_ns;
  engage_ = Engage::Waiting;
  joined_ = true;
  gain_ = 0.0;
  device_.start(now_ns);
}

void NodeRuntime::flush_inputs() noexcept {
  transport::Sample s;
  for (auto& in : inputs_)
    while (in.sub->pop(s)) {
    }
}

namespace {

// The link's counters of an accepted sample: the sequence numbers skipped since the newest one
// of the same incarnation (an older one, overtaken on the way, skips none).
void note_link(InputCounters& c, const transport::Sample& s) noexcept {
  const bool first = !c.seen;
  c.seen = true;
  c.last_n = s.n;
  c.last_n_extra = s.n_extra;
  if (first || s.h.incarnation != c.last_incarnation) {
    c.last_incarnation = s.h.incarnation;
    c.last_seq = s.h.seq;
    return;
  }
  if (s.h.seq <= c.last_seq) return;
  c.missing += s.h.seq - c.last_seq - 1;
  c.last_seq = s.h.seq;
}

}  // namespace

void NodeRuntime::drain(Input& in, std::int64_t now_ns) noexcept {
  transport::Sample& s = scratch_;  // a member: a local Sample would be zeroed (328 bytes) per call
  while (in.sub->pop(s)) {
    ++in.counters.received;
    // The same checks the received-sample fuzz target runs (runtime/sample_acceptance.hpp).
    switch (accept_sample(s, spec_.fingerprint, in.spec.width)) {
      case SampleVerdict::Accepted: break;
      case SampleVerdict::WrongFingerprint: ++in.counters.rejected_fingerprint; continue;
      case SampleVerdict::WrongShape: ++in.counters.rejected_shape; continue;
      case SampleVerdict::NonFinite: ++in.counters.rejected_nonfinite; continue;
    }
    // Stamps are the sender's (any 64-bit value a peer, or a corrupt packet, puts on the wire):
    // differences with them wrap instead of overflowing (found by fuzz/fuzz_sample_*.cpp;
    // a wrapped value is a meaningless latency in the statistics, never undefined behaviour).
    if (s.h.echo_stamp_ns != 0) {
      in.last_rtt_ns = wrapping_sub_ns(wrapping_sub_ns(s.arrival_ns, s.h.echo_stamp_ns), s.h.echo_hold_ns);
      in.rtt.add(in.last_rtt_ns);
      if (in.last_rtt_ns >= 0 && in.last_rtt_ns < in.best_rtt_ns) {
        // This sample is the return leg of the round trip: its one-way time is taken as rtt/2.
        in.best_rtt_ns = in.last_rtt_ns;
        in.offset = {true, wrapping_sub_ns(wrapping_sub_ns(s.arrival_ns, s.h.stamp_ns), in.last_rtt_ns / 2),
                     in.last_rtt_ns / 2};
      }
    }
    in.last_latency_ns = wrapping_sub_ns(wrapping_sub_ns(s.arrival_ns, s.h.stamp_ns), in.stamp_correction_ns());
    in.latency.add(in.last_latency_ns);
    // Stale: it spent longer in transit (a starved receiver's socket queue) than a link may.
    // Only once a round trip gave the sender's clock offset: before that a peer's stamps on
    // another clock say nothing about the transit.
    if (spec_.safety.max_latency_ns > 0 && in.offset.valid && in.last_latency_ns > spec_.safety.max_latency_ns) {
      ++in.counters.rejected_stale;
      continue;
    }
    note_link(in.counters, s);
    // A gap longer than half the peer timeout (or the first sample) restarts the steadiness clock.
    const transport::Sample* prev = in.line->last_arrived();
    if (!prev || s.arrival_ns - prev->arrival_ns > steady_gap_ns()) in.steady_since_ns = s.arrival_ns;
    in.line->push(s);
  }
  if (in.line->update(now_ns)) {
    const transport::Sample* c = in.line->current();
    in.last_delay_ns = wrapping_sub_ns(wrapping_sub_ns(now_ns, c->h.stamp_ns), in.stamp_correction_ns());
    in.age.add(in.last_delay_ns);
  }
}

void NodeRuntime::note_delay_warning(std::int64_t now_ns, int i, double delay_s) noexcept {
  Input& in = inputs_[static_cast<std::size_t>(i)];
  DelayWarnings& w = delay_warnings_;
  w.worst_excess_s = std::max(w.worst_excess_s, std::abs(delay_s - static_cast<double>(in.spec.design_delay_ns) * 1e-9));
  if (in.warned || now_ns - in.out_of_band_since_ns < spec_.safety.delay_hold_ns) return;
  in.warned = true;  // one trip per excursion out of the band
  if (delay_trips_.load(std::memory_order_relaxed) == 0) {
    w.first_at_s = static_cast<double>(now_ns - t0_ns_) * 1e-9;
    w.first_input = i;
    w.first_delay_s = delay_s;
  }
  delay_trips_.fetch_add(1, std::memory_order_release);
}

void NodeRuntime::enter_fault(Fault f, int input) noexcept {
  if (fault_.load(std::memory_order_relaxed) != Fault::None) return;  // first fault wins
  fault_since_ns_.store(fault_t_ns_, std::memory_order_release);
  fault_input_.store(input, std::memory_order_release);
  fault_.store(f, std::memory_order_release);
}

bool NodeRuntime::watched_inputs_steady(std::int64_t now_ns) const noexcept {
  for (const auto& in : inputs_) {
    if (!in.spec.watchdog) continue;
    const transport::Sample* a = in.line->last_arrived();
    const transport::Sample* c = in.line->current();
    if (!a || !c) return false;
    if (now_ns - a->arrival_ns > steady_gap_ns()) return false;  // not arriving now
    // Arrivals (not just time) must span the hold: a burst shorter than it does not count.
    if (a->arrival_ns - in.steady_since_ns < spec_.safety.reengage_hold_ns) return false;
    if (c->arrival_ns < in.steady_since_ns) return false;  // the law would still see the old value
  }
  return true;
}

void NodeRuntime::tick(std::int64_t now_ns, std::int64_t period_error_ns, std::int64_t last_compute_ns) noexcept {
  ticks_.store(ticks_.load(std::memory_order_relaxed) + 1, std::memory_order_relaxed);  // one writer: no locked add
  step_.t_s = static_cast<double>(now_ns - t0_ns_) * 1e-9;

  // A tick this late means the node itself did not run (its process, or the whole machine,
  // stalled): what arrived meanwhile may not even be delivered yet, so the node cannot tell a
  // silent peer from its own stall. The peer watchdogs count afresh from now; a peer that
  // really died during the stall is seen one timeout later.
  if (period_error_ns > steady_gap_ns()) {
    watch_from_ns_ = now_ns;
    ++own_stalls_;
  }
  for (std::size_t i = 0; i < inputs_.size(); ++i) {
    Input& in = inputs_[i];
    drain(in, now_ns);
    step_.in[i].sample = in.line->current();
    if (in.spec.watchdog) {
      const std::int64_t last = in.line->last_arrival_ns();
      const std::int64_t ref = last > watch_from_ns_ ? last : watch_from_ns_;
      const bool silent = now_ns - ref > spec_.safety.peer_timeout_ns;
      if (silent && !in.silent) ++in.counters.peer_losses;
      in.silent = silent;
      if (silent && fault_.load(std::memory_order_relaxed) == Fault::None) {
        fault_t_ns_ = now_ns;
        fault_gain_ = gain_;
        lost_input_.store(static_cast<int>(i), std::memory_order_release);
        peer_losses_.fetch_add(1, std::memory_order_relaxed);
        enter_fault(Fault::PeerLost, static_cast<int>(i));
      }
    }
    // Delay guard (SafetySettings::delay_band_ns): the gains hold for the design delay only.
    if (spec_.safety.delay_band_ns > 0 && in.spec.design_delay_ns >= 0 && in.line->current()) {
      const std::int64_t err = in.last_delay_ns - in.spec.design_delay_ns;
      if (err > spec_.safety.delay_band_ns || err < -spec_.safety.delay_band_ns) {
        if (in.out_of_band_since_ns < 0) in.out_of_band_since_ns = now_ns;
        const double delay_s = static_cast<double>(in.last_delay_ns) * 1e-9;
        if (spec_.safety.delay_warn_only) {
          note_delay_warning(now_ns, static_cast<int>(i), delay_s);
        } else if (now_ns - in.out_of_band_since_ns >= spec_.safety.delay_hold_ns &&
                   fault_.load(std::memory_order_relaxed) == Fault::None) {
          fault_t_ns_ = now_ns;
          fault_gain_ = gain_;
          fault_value_ = delay_s;
          enter_fault(Fault::DelayOutOfBand, static_cast<int>(i));
        }
      } else {
        in.out_of_band_since_ns = -1;
        in.warned = false;
      }
    }
  }

  // A re-design pending: ramp to the safe state first, then switch at the planned time once
  // the command is at zero (the laws of every node switch at the same trial time).
  if (pending_.load(std::memory_order_acquire)) {
    const Fault f = fault_.load(std::memory_order_relaxed);
    if (f == Fault::None) {
      fault_t_ns_ = now_ns;
      fault_gain_ = gain_;
      enter_fault(Fault::Redesigning, -1);
    } else if (now_ns - t0_ns_ >= pending_at_ns_ &&
               ((f != Fault::DelayOutOfBand && f != Fault::Redesigning) || now_ns - fault_t_ns_ >= spec_.safety.ramp_down_ns)) {
      if (pending_law_ != nullptr) law_ = pending_law_;
      for (std::size_t i = 0; i < inputs_.size(); ++i) {
        Input& in = inputs_[i];
        if (in.spec.redesigned_link) in.spec.design_delay_ns = spec_.inputs[i].design_delay_ns = pending_delay_ns_;
        in.out_of_band_since_ns = -1;
      }
      redesign_delay_ns_.store(pending_delay_ns_, std::memory_order_relaxed);
      redesign_at_ns_.store(now_ns - t0_ns_, std::memory_order_relaxed);
      redesigns_.fetch_add(1, std::memory_order_release);
      if (f == Fault::DelayOutOfBand || f == Fault::Redesigning) {
        fault_input_.store(-1, std::memory_order_release);
        fault_.store(Fault::None, std::memory_order_release);
        engage_ = Engage::RampIn;
        rampin_t_ns_ = now_ns;
      }
      pending_.store(false, std::memory_order_release);
    }
  }

  device_.read(now_ns, state_);
  status_position_.store(state_.position[0], std::memory_order_relaxed);
  if (spec_.motion_limits.active() && fault_.load(std::memory_order_relaxed) == Fault::None) {
    const MotionLimits& ml = spec_.motion_limits;
    for (int j = 0; j < info_.dof; ++j) {
      const double x = state_.position[static_cast<std::size_t>(j)], v = state_.velocity[static_cast<std::size_t>(j)];
      const bool fast = ml.velocity > 0 && std::abs(v) > ml.velocity;
      if (fast || x < ml.position_min || x > ml.position_max) {
        fault_t_ns_ = now_ns;
        fault_gain_ = gain_;
        fault_joint_ = j;
        fault_velocity_ = fast;
        fault_value_ = fast ? v : x;
        enter_fault(Fault::MotionLimit, -1);
        break;
      }
    }
  }
  if (!state_.ok) {
    if (fault_.load(std::memory_order_relaxed) == Fault::None) {
      fault_t_ns_ = now_ns;
      fault_gain_ = gain_;
    }
    enter_fault(Fault::DeviceFault, -1);
  }
  step_.device = &state_;
  law_->step(step_);

  const int dof = info_.dof;
  auto& cmd = step_.command;
  bool finite = true;
  for (int j = 0; j < dof; ++j) finite = finite && std::isfinite(cmd[static_cast<std::size_t>(j)]);
  if (!finite) {
    ++nonfinite_commands_;
    if (fault_.load(std::memory_order_relaxed) == Fault::None) {
      fault_t_ns_ = now_ns;
      fault_gain_ = gain_;
    }
    enter_fault(Fault::NonFiniteCommand, -1);
  }
  const auto& lim = info_.command_limit;
  if (finite) {
    // Limit first, so the held command (and any ramp of it) stays within the device limit.
    for (int j = 0; j < dof; ++j) {
      const double L = lim[static_cast<std::size_t>(j)];
      if (L > 0) cmd[static_cast<std::size_t>(j)] = std::clamp(cmd[static_cast<std::size_t>(j)], -L, L);
    }
  }

  // Re-engagement: only a peer loss clears itself, once the ramp to zero is complete (the
  // node passed through its safe state) and every watched stream is back and steady.
  if (fault_.load(std::memory_order_relaxed) == Fault::PeerLost && spec_.safety.reengage &&
      now_ns - fault_t_ns_ >= spec_.safety.ramp_down_ns && watched_inputs_steady(now_ns)) {
    const int lost = lost_input_.load(std::memory_order_relaxed);
    reengaged_restarts_.store(lost >= 0 ? inputs_[static_cast<std::size_t>(lost)].line->counters().restarts : 0,
                              std::memory_order_relaxed);
    fault_input_.store(-1, std::memory_order_release);
    fault_.store(Fault::None, std::memory_order_release);
    reengagements_.fetch_add(1, std::memory_order_relaxed);
    engage_ = Engage::RampIn;
    rampin_t_ns_ = now_ns;
  }

  switch (fault_.load(std::memory_order_relaxed)) {
    case Fault::None: {
      if (engage_ == Engage::Waiting && watched_inputs_steady(now_ns)) {
        engage_ = Engage::RampIn;
        rampin_t_ns_ = now_ns;
      }
      double g = 1.0;
      if (engage_ == Engage::Waiting) {
        g = 0.0;
      } else if (engage_ == Engage::RampIn) {
        // Linear ramp: the gain's change per period is period/reengage_ramp (bumpless).
        g = spec_.safety.reengage_ramp_ns > 0
                ? static_cast<double>(now_ns - rampin_t_ns_) / static_cast<double>(spec_.safety.reengage_ramp_ns)
                : 1.0;
        if (g >= 1.0) {
          g = 1.0;
          engage_ = Engage::Engaged;
        }
      }
      gain_ = g;
      for (int j = 0; j < dof; ++j) {
        cmd[static_cast<std::size_t>(j)] *= g;
        hold_command_[static_cast<std::size_t>(j)] = cmd[static_cast<std::size_t>(j)];
      }
      break;
    }
    case Fault::PeerLost:
    case Fault::DeviceFault:
    case Fault::DelayOutOfBand:
    case Fault::Redesigning:
    case Fault::MotionLimit: {
      // Holding stale remote inputs can diverge: ramp the last applied command to zero instead.
      const double r = spec_.safety.ramp_down_ns > 0
                           ? 1.0 - static_cast<double>(now_ns - fault_t_ns_) / static_cast<double>(spec_.safety.ramp_down_ns)
                           : 0.0;
      const double rc = std::clamp(r, 0.0, 1.0);
      gain_ = rc * fault_gain_;
      for (int j = 0; j < dof; ++j) cmd[static_cast<std::size_t>(j)] = rc * hold_command_[static_cast<std::size_t>(j)];
      break;
    }
    case Fault::NonFiniteCommand:
    case Fault::Stopped:
      gain_ = 0.0;
      for (int j = 0; j < dof; ++j) cmd[static_cast<std::size_t>(j)] = 0.0;
      break;
  }
  for (int j = 0; j < dof; ++j) {
    const double L = lim[static_cast<std::size_t>(j)];
    if (L > 0) cmd[static_cast<std::size_t>(j)] = std::clamp(cmd[static_cast<std::size_t>(j)], -L, L);
  }
  if (gain_ == 0.0) device_.zero_output();
  else device_.write(now_ns, cmd.data());

  const SendFaults& sf = spec_.send_faults;
  const bool faults_on = sf.active() && step_.t_s >= sf.from_s && step_.t_s < sf.from_s + sf.for_s;
  for (std::size_t o = 0; o < outputs_.size(); ++o) {
    Output& out = outputs_[o];
    transport::Sample& s = step_.out[o];
    if (!finite_values(s)) continue;  // never put a NaN on the wire
    s.h.fingerprint = spec_.fingerprint;
    s.h.incarnation = spec_.incarnation;
    s.h.seq = out.seq++;
    s.h.stamp_ns = now_ns;
    s.h.source = spec_.index;
    s.h.echo_stamp_ns = 0;
    s.h.echo_hold_ns = 0;
    if (out.spec.echo_input >= 0) {
      if (const transport::Sample* a = inputs_[static_cast<std::size_t>(out.spec.echo_input)].line->last_arrived()) {
        s.h.echo_stamp_ns = a->h.stamp_ns;
        s.h.echo_hold_ns = now_ns - a->arrival_ns;
      }
    }
    send(out, s, faults_on);
  }

  // A row every record_every periods from the start (output.record_every); the monitoring
  // stream takes every monitor_every_-th period's row (built for it when not recorded).
  row_built_ = false;
  const bool row_due = record_phase_ == 0;
  if (++record_phase_ >= spec_.record_every) record_phase_ = 0;
  const bool monitor_due = monitor_ && ++monitor_countdown_ >= monitor_every_;
  const bool record = row_due && (recorder_ || keep_rows_);
  if (record || monitor_due) {
    const std::size_t columns = build_row(period_error_ns, last_compute_ns);
    if (monitor_due) publish_monitor(columns, now_ns);
    row_built_ = record;
  }
  if (record) {
    if (recorder_ && lossless_) {
      try {
        recorder_->push_wait(row_.data());
      } catch (...) {
      }
    } else if (recorder_) {
      recorder_->push(row_.data());
    }
  }
}

std::size_t NodeRuntime::build_row(std::int64_t period_error_ns, std::int64_t last_compute_ns) noexcept {
  double* row = row_.data();
  std::size_t c = 0;
  row[c++] = step_.t_s;
  row[c++] = static_cast<double>(period_error_ns) * 1e-3;
  row[c++] = static_cast<double>(last_compute_ns) * 1e-3;
  row[c++] = gain_;
  const auto& cmd = step_.command;
  for (int j = 0; j < info_.dof; ++j) row[c++] = gain_ == 0.0 ? 0.0 : cmd[static_cast<std::size_t>(j)];
  for (const auto& in : inputs_) {
    const bool have = in.line->current() != nullptr;
    row[c++] = have ? static_cast<double>(in.last_delay_ns) * 1e-6 : std::nan("");
    row[c++] = in.counters.received ? static_cast<double>(in.last_latency_ns) * 1e-6 : std::nan("");
    row[c++] = in.rtt.count() ? static_cast<double>(in.last_rtt_ns) * 1e-6 : std::nan("");
  }
  for (int k = 0; k < law_columns_; ++k) row[c++] = step_.record[static_cast<std::size_t>(k)];
  return c;
}

void NodeRuntime::publish_monitor(std::size_t columns, std::int64_t now_ns) noexcept {
  static_assert(Recorder::kMaxColumns <= transport::kMaxMonitorValues, "a recording row must fit a monitor row");
  monitor_countdown_ = 0;
  transport::MonitorRow m;
  m.seq = monitor_seq_++;
  m.stamp_ns = now_ns;
  m.trial_time_s = step_.t_s;
  const Fault f = fault_.load(std::memory_order_relaxed);
  m.state = f == Fault::None ? transport::NodeState::Running : transport::NodeState::SafeStop;
  m.fault = static_cast<std::uint8_t>(f);
  m.n = static_cast<std::uint16_t>(columns);
  std::copy(row_.begin(), row_.begin() + static_cast<std::ptrdiff_t>(columns), m.v);
  monitor_->publish(m);
}

void NodeRuntime::stop() noexcept {
  if (fault_.load(std::memory_order_relaxed) == Fault::None) fault_t_ns_ = 0;
  enter_fault(Fault::Stopped, -1);
  gain_ = 0.0;
  device_.zero_output();
  device_zeroed_ = true;
}

void NodeRuntime::send(Output& out, const transport::Sample& s, bool faulty) noexcept {
  const SendFaults& sf = spec_.send_faults;
  if (faulty) {
    // One draw per sample selects at most one fault, so the three rates add up exactly.
    const double u = fault_rng_.uniform();
    if (u < sf.nonfinite) {
      transport::Sample bad = s;
      bad.v[0] = std::numeric_limits<double>::quiet_NaN();
      out.pub->publish(bad);
      ++send_fault_counters_.nonfinite;
    } else if (u < sf.nonfinite + sf.reorder && !out.holding) {
      out.held = s;  // sent after the next sample of this stream
      out.holding = true;
      ++send_fault_counters_.reordered;
      return;
    } else if (u < sf.nonfinite + sf.reorder + sf.duplicate) {
      out.pub->publish(s);
      out.pub->publish(s);
      ++send_fault_counters_.duplicated;
    } else {
      out.pub->publish(s);
    }
  } else {
    out.pub->publish(s);
  }
  if (out.holding) {
    out.pub->publish(out.held);
    out.holding = false;
  }
}

std::uint64_t NodeRuntime::publish_dropped() const noexcept {
  std::uint64_t d = 0;
  for (const auto& o : outputs_) d += o.pub->dropped();
  return d;
}

std::uint64_t NodeRuntime::publish_skipped() const noexcept {
  std::uint64_t n = 0;
  for (const auto& o : outputs_) n += o.pub->skipped();
  return n;
}

std::uint64_t NodeRuntime::publish_write_errors() const noexcept {
  std::uint64_t e = 0;
  for (const auto& o : outputs_) e += o.pub->write_errors();
  return e;
}

InputCounters NodeRuntime::input_counters(int i) const noexcept {
  const Input& in = inputs_[static_cast<std::size_t>(i)];
  InputCounters c = in.counters;
  c.backend_dropped = in.sub->dropped();
  c.delay = in.line->counters();
  return c;
}

}  // namespace csc::runtime
