// csc-teleop — one node's period, identical in a DDS node and in csc-sim.
//
// tick(now): drain every input stream into its delay line (validating each sample), run the
// peer-loss watchdogs on arrival time, read the device, run the law, apply the safety layer
// (non-finite commands, limits, ramp-down, re-engagement), write the device, publish, record.
// Only the transport and the clock differ between a node process and the offline simulator.
//
// Engagement: a lost peer (no arrival for peer_timeout) puts the node in its safe state — the
// last command ramps to zero over ramp_down. When every watched stream arrives steadily again
// (arrivals spanning reengage_hold with no gap above peer_timeout/2, the last one less than
// peer_timeout/2 ago, and its delayed value visible, so the law sees
// the returned peer and not the dead one's last sample) and the ramp-down is complete, the
// safety gain ramps 0 → 1 over reengage_ramp: the command changes per period by at most
// |Δ law command| + |command|·period/reengage_ramp (bumpless). A restarted peer's first values
// (device at rest, composite near 0) are far from its last ones, so the coupling is ramped in,
// never switched. Non-finite commands, device faults and stops latch.
#pragma once

#include <atomic>
#include <cstdint>
#include <limits>
#include <cstdlib>
#include <memory>
#include <string>
#include <mutex>
#include <vector>

#include "control/node_law.hpp"
#include "device/device.hpp"
#include "runtime/histogram.hpp"
#include "runtime/recorder.hpp"
#include "transport/delay_line.hpp"
#include "transport/transport.hpp"

namespace csc::runtime {

/// One incoming stream of a node.
struct InputPortSpec {
  std::string name;               ///< e.g. "slave_composite"
  std::string topic;
  transport::StreamKind kind = transport::StreamKind::Composite;
  std::string peer;               ///< sending node
  int width = 1;                  ///< primary values expected per sample
  transport::DelayProfile delay;  ///< injected at this receiver
  bool watchdog = true;           ///< losing this peer puts the node in its safe state
  /// One-way delay the gains were designed for on this link, ns (the delay guard compares the
  /// measured delay with it); -1: none known (no guard on this input).
  std::int64_t design_delay_ns = -1;
  /// The link carries the design's delay T (Architecture::redesign_links): a re-design for a
  /// measured delay moves this input's design delay to it (the operator's links stay).
  bool redesigned_link = false;
};

/// One outgoing stream of a node.
struct OutputPortSpec {
  std::string name;
  std::string topic;
  transport::StreamKind kind = transport::StreamKind::Composite;
  int width = 1;
  int echo_input = -1;  ///< input whose newest stamp is echoed back (round-trip time), -1: none
};

struct SafetySettings {
  std::int64_t peer_timeout_ns = 100'000'000;  ///< no arrival for this long: peer lost
  std::int64_t ramp_down_ns = 200'000'000;     ///< command ramps from its last value to 0
  bool reengage = true;                        ///< a lost peer whose samples come back is re-engaged
  std::int64_t reengage_hold_ns = 250'000'000;  ///< returned streams must arrive steadily this long first
  std::int64_t reengage_ramp_ns = 1'000'000'000;  ///< safety gain ramps 0 → 1 over this time (0: switch)
  /// Delay guard: the delay an input's samples are seen with (visible tick − sender stamp, the
  /// clock offset corrected from round trips: injected delay + network latency) may differ from
  /// the design delay by at most this much, ns; outside the band for `delay_hold_ns` the guard
  /// trips: with `delay_warn_only` the node keeps running and reports it (delay_warnings()),
  /// otherwise it ramps its command to zero and stays safe (Fault::DelayOutOfBand). 0: off.
  std::int64_t delay_band_ns = 0;
  std::int64_t delay_hold_ns = 100'000'000;
  /// The guard's trip only warns (the default check of the design's delay assumption).
  bool delay_warn_only = false;
  /// A received sample whose one-way latency (arrival − sender stamp, the clock offset corrected
  /// once a round trip was measured) exceeds this is discarded and counted (rejected_stale):
  /// stale control data is never shown to the law late. 0: off.
  std::int64_t max_latency_ns = 0;
  /// Delay guard action `redesign`: instead of staying safe, the trial re-designs the gains for
  /// the measured delay; every node ramps to its safe state, switches to the new gains at a
  /// common trial time and ramps back in (schedule_redesign). At most this many times per run.
  bool redesign = false;
  int max_redesigns = 3;
};

/// Motion limits of a node's device (`nodes.<n>.limits`), the same for every joint: a device
/// moved by a hand can exceed what the design assumed. Checked on every period's device state;
/// a violation ramps the command to zero and latches (Fault::MotionLimit).
struct MotionLimits {
  double velocity = 0.0;  ///< |ẋ| ≤ this, rad/s or m/s; 0: no velocity limit
  double position_min = -std::numeric_limits<double>::infinity();  ///< rad or m
  double position_max = std::numeric_limits<double>::infinity();   ///< rad or m
  bool active() const noexcept {
    return velocity > 0 || position_min > -std::numeric_limits<double>::infinity() ||
           position_max < std::numeric_limits<double>::infinity();
  }
};

/// Faults a node injects into what it SENDS (`nodes.<n>.inject_faults`), to exercise its peers'
/// input checks over a real transport: within the trial-time window, every outgoing sample
/// draws once (seeded, same numbers in csc-sim and over DDS) and is, with these probabilities,
/// sent with a NaN first value, held back and sent after the next sample of its stream
/// (out of order), or sent twice (duplicate). Off when every probability is 0.
struct SendFaults {
  double from_s = 0.0, for_s = 0.0;  ///< trial-time window, s
  double nonfinite = 0.0;            ///< P(first value replaced by NaN)
  double reorder = 0.0;              ///< P(held back behind the next sample)
  double duplicate = 0.0;            ///< P(sent twice)
  std::uint64_t seed = 1;
  bool active() const noexcept { return nonfinite > 0 || reorder > 0 || duplicate > 0; }
};

/// What a node's SendFaults did (summed over its outputs).
struct SendFaultCounters {
  std::uint64_t nonfinite = 0, reordered = 0, duplicated = 0;
};

struct NodeSpec {
  std::string name;          ///< node name (e.g. "slave")
  std::string role;          ///< "master", "slave", "operator"
  std::uint32_t index = 0;   ///< node index in the trial
  std::int64_t period_ns = 1'000'000;
  std::uint64_t fingerprint = 0;
  std::uint64_t incarnation = 0;
  std::vector<InputPortSpec> inputs;
  std::vector<OutputPortSpec> outputs;
  SafetySettings safety;
  SendFaults send_faults;    ///< fault injection on the outputs (tests, rehearsals)
  MotionLimits motion_limits;
  /// A recorded row every this many periods, counted from the start (`output.record_every`).
  std::uint32_t record_every = 1;
};

/// Why a node is in its safe state.
enum class Fault : std::uint8_t {
  None = 0,
  PeerLost,          ///< an input stopped arriving (see fault_input())
  NonFiniteCommand,  ///< the law produced NaN/inf: device zeroed at once
  DeviceFault,       ///< the device reported a fault
  Stopped,           ///< stop or emergency stop requested
  DelayOutOfBand,    ///< an input's measured delay left the design band (delay guard)
  MotionLimit,       ///< the device moved faster or farther than NodeSpec::motion_limits
  Redesigning,       ///< ramped to the safe state to switch to re-designed gains (delay guard)
};
const char* to_string(Fault f) noexcept;

/// Counters of one input, readable after (or, racily, during) the run.
struct InputCounters {
  std::uint64_t received = 0;
  std::uint64_t rejected_nonfinite = 0;
  std::uint64_t rejected_fingerprint = 0;
  std::uint64_t rejected_shape = 0;
  std::uint64_t rejected_stale = 0;  ///< older than SafetySettings::max_latency_ns on arrival
  std::uint64_t backend_dropped = 0;
  std::uint64_t peer_losses = 0;  ///< times this input's peer went silent for more than peer_timeout
  transport::DelayLineCounters delay;
  /// The link: sequence numbers of the peer never received (lost on the way, dropped by a full
  /// hand-off queue, or not sent: network.wan.send_rate_hz) and the newest accepted sample's
  /// value counts (its size on the wire).
  std::uint64_t missing = 0;
  std::uint64_t last_seq = 0;
  std::uint64_t last_incarnation = 0;
  bool seen = false;
  int last_n = 0, last_n_extra = 0;
};

/// Offset of the receiver's clock from a sender's, estimated NTP-style from the round trips
/// of an input: (arrival − stamp) − rtt/2 of the sample with the smallest round trip, the one
/// least inflated by queuing. Nodes need no synchronized clocks (delays are injected at the
/// receiver); the estimate makes the one-way latencies of hosts with different clocks readable.
struct ClockOffset {
  bool valid = false;            ///< false until a round trip has been measured
  std::int64_t offset_ns = 0;    ///< receiver clock − sender clock
  std::int64_t uncertainty_ns = 0;  ///< ±half the smallest round trip (the path asymmetry is unknown)
  /// True when the offset cannot be told from zero (same clock, e.g. one host): latencies are
  /// then taken as measured; otherwise they are corrected by the offset.
  /// (No std::abs: offset_ns comes from a peer's stamps and may be INT64_MIN.)
  bool shared_clock() const noexcept {
    return !valid || (offset_ns >= -uncertainty_ns - 1000 && offset_ns <= uncertainty_ns + 1000);
  }
};

class NodeRuntime {
 public:
  /// Creates publishers and subscribers on `transport` (not real-time).
  NodeRuntime(NodeSpec spec, device::Device& device, control::NodeLaw& law, transport::Transport& transport);

  /// Column names of this node's recording (runtime columns then the law's).
  std::vector<std::string> record_columns() const;
  /// The same for a node not running here (a viewer of its monitoring stream).
  static std::vector<std::string> record_columns(const NodeSpec& spec, int dof, const control::NodeLaw& law);
  /// Rows go to `rec` from now on (nullptr: no recording). `lossless` waits for room when
  /// the recorder is behind (csc-sim only: the real-time loop drops and counts instead).
  /// A row is built every NodeSpec::record_every periods.
  void attach_recorder(Recorder* rec, bool lossless = false) noexcept {
    recorder_ = rec;
    lossless_ = lossless;
  }
  /// Every `every_ticks`-th period's recording row (the columns of record_columns()) also goes
  /// to `mon` (nullptr: none), for live views; its publish never blocks, locks or allocates.
  void attach_monitor(transport::MonitorPublisher* mon, int every_ticks) noexcept {
    monitor_ = mon;
    monitor_every_ = every_ticks < 1 ? 1 : every_ticks;
    monitor_countdown_ = 0;
  }
  /// Builds the rows also without a recorder (csc-sim reads them with row()).
  void keep_rows(bool keep) noexcept { keep_rows_ = keep; }
  /// The row of the latest tick (record_columns() values), or nullptr when that tick built none.
  const double* row() const noexcept { return row_built_ ? row_.data() : nullptr; }

  /// Trial start at `t0_ns` (node clock): resets delay lines, starts the device.
  void start(std::int64_t t0_ns);
  /// Joins a trial that started at `t0_ns` (node clock) and is running (a restarted or late
  /// node): trial time and delay profiles keep the origin t0, the device starts at `now_ns`,
  /// the peer watchdogs count from `now_ns`, and the node starts disengaged (safety gain 0),
  /// ramping in like a re-engagement once its watched inputs are steady and visible.
  void join(std::int64_t t0_ns, std::int64_t now_ns);
  /// One period at clock time `now_ns`; `period_error_ns` and `last_compute_ns` are recorded.
  void tick(std::int64_t now_ns, std::int64_t period_error_ns, std::int64_t last_compute_ns) noexcept;
  /// Stops driving the device: zero output now (Ctrl-C, stop command, end of trial).
  void stop() noexcept;
  /// True once stop() has set the device's output to zero.
  bool device_zeroed() const noexcept { return device_zeroed_; }
  /// Discards samples queued in the backends (e.g. before the start).
  void flush_inputs() noexcept;

  /// Delay guard, action redesign (not real-time; any thread): from trial time `at_trial_ns`
  /// the node runs `law` (its role's law designed for the one-way delay `delay_ns`; null: the
  /// law stays, e.g. the operator's) and its delay guard compares the inputs with `delay_ns`.
  /// A node not already in its safe state ramps to it first (Fault::Redesigning), so the
  /// switch happens at zero command; at the switch the fault clears and the command ramps back
  /// in as after a re-engagement (bumpless). Another fault (a lost peer, a device fault)
  /// stays. Returns false when a switch is still pending.
  bool schedule_redesign(std::unique_ptr<control::NodeLaw> law, std::int64_t delay_ns, std::int64_t at_trial_ns);
  /// True while a scheduled re-design has not switched yet.
  bool redesign_pending() const noexcept { return pending_.load(std::memory_order_acquire); }
  /// Switches done (the law or the delay re-centred), and the delay of the latest one, ns.
  std::uint64_t redesigns() const noexcept { return redesigns_.load(std::memory_order_acquire); }
  std::int64_t redesign_delay_ns() const noexcept { return redesign_delay_ns_.load(std::memory_order_relaxed); }
  /// Trial time of the latest switch, ns.
  std::int64_t redesign_at_ns() const noexcept { return redesign_at_ns_.load(std::memory_order_relaxed); }
  /// Clock time of the trial's start (trial time 0).
  std::int64_t t0_ns() const noexcept { return t0_ns_; }
  /// Clock time the current fault began (a trip's identity for whoever proposes a re-design).
  std::int64_t fault_since_ns() const noexcept { return fault_since_ns_.load(std::memory_order_acquire); }

  const NodeSpec& spec() const noexcept { return spec_; }
  Fault fault() const noexcept { return fault_.load(std::memory_order_acquire); }
  /// Input whose peer was lost (valid when fault() == PeerLost).
  int fault_input() const noexcept { return fault_input_.load(std::memory_order_acquire); }
  /// Input of the latest peer loss, -1 if none (still valid after a re-engagement).
  int lost_input() const noexcept { return lost_input_.load(std::memory_order_acquire); }
  /// The measured value behind a DelayOutOfBand (delay, s) or MotionLimit (velocity or
  /// position of `fault_joint()`) fault; read after the fault was seen.
  double fault_value() const noexcept { return fault_value_; }
  /// Joint of a MotionLimit fault; whether it was the velocity (true) or the position.
  int fault_joint() const noexcept { return fault_joint_; }
  bool fault_was_velocity() const noexcept { return fault_velocity_; }
  /// Times the node entered Fault::PeerLost.
  std::uint64_t peer_losses() const noexcept { return peer_losses_.load(std::memory_order_relaxed); }
  /// Times the node left Fault::PeerLost because its peers came back (ramp-in started).
  std::uint64_t reengagements() const noexcept { return reengagements_.load(std::memory_order_relaxed); }
  /// Restarts the re-engaged input had seen at the last re-engagement (any thread: the status
  /// message; input_counters() is the loop's, or for after it stopped).
  std::uint64_t reengaged_restarts() const noexcept { return reengaged_restarts_.load(std::memory_order_relaxed); }
  /// Ticks late by more than half the peer timeout (the node's own stall): each restarted the
  /// peer watchdogs instead of declaring the peers lost.
  std::uint64_t own_stalls() const noexcept { return own_stalls_; }
  /// Delay guard trips that only warned (SafetySettings::delay_warn_only): how many excursions
  /// out of the band lasted the hold time, the first one's trial time, input and measured
  /// delay, and the largest |measured − design| delay seen outside the band.
  struct DelayWarnings {
    std::uint64_t trips = 0;
    double first_at_s = 0;
    int first_input = -1;
    double first_delay_s = 0;
    double worst_excess_s = 0;
  };
  /// Read after the loop stopped; while it runs, delay_warning_trips() and, once that is above
  /// zero, the first_* members (written before the first trip is published) may be read.
  DelayWarnings delay_warnings() const noexcept {
    DelayWarnings w = delay_warnings_;
    w.trips = delay_trips_.load(std::memory_order_acquire);
    return w;
  }
  std::uint64_t delay_warning_trips() const noexcept { return delay_trips_.load(std::memory_order_acquire); }
  /// True while the safety gain ramps in (after a re-engagement or a join).
  bool ramping_in() const noexcept { return engage_ == Engage::RampIn; }
  /// True when the run began with join() rather than start().
  bool joined() const noexcept { return joined_; }
  /// Safety gain applied to the command (1 engaged, ramps to 0 in the safe state).
  double safety_gain() const noexcept { return gain_; }
  std::uint64_t ticks() const noexcept { return ticks_.load(std::memory_order_relaxed); }
  std::uint64_t nonfinite_commands() const noexcept { return nonfinite_commands_; }
  /// Samples refused by the full hand-off queues of the outputs.
  std::uint64_t publish_dropped() const noexcept;
  /// Samples the outputs' middleware failed to send (peers see them as missing).
  std::uint64_t publish_write_errors() const noexcept;
  /// Samples the transport did not send because a newer one replaced them within the send
  /// interval (network.wan.send_rate_hz).
  std::uint64_t publish_skipped() const noexcept;
  /// Faults injected into the outputs (NodeSpec::send_faults; read after the loop stopped).
  const SendFaultCounters& send_fault_counters() const noexcept { return send_fault_counters_; }
  InputCounters input_counters(int i) const noexcept;
  /// One-way latency (arrival − stamp) histogram of an input, ns; corrected by the clock offset
  /// estimate once the peer's clock is seen to differ (see ClockOffset).
  const DurationHistogram& latency(int i) const noexcept { return inputs_[static_cast<std::size_t>(i)].latency; }
  /// Age at visibility (visible tick − stamp) histogram of an input, ns (offset-corrected likewise).
  const DurationHistogram& visible_age(int i) const noexcept { return inputs_[static_cast<std::size_t>(i)].age; }
  /// Round-trip time histogram measured through input i's echoes, ns.
  const DurationHistogram& rtt(int i) const noexcept { return inputs_[static_cast<std::size_t>(i)].rtt; }
  /// Clock offset of this node from input i's sender (read after the loop stopped).
  ClockOffset clock_offset(int i) const noexcept { return inputs_[static_cast<std::size_t>(i)].offset; }
  /// Latest device state (the loop thread's, or read after the loop stopped).
  const device::DeviceState& device_state() const noexcept { return state_; }
  /// Joint 1's position as of the last tick, for the status thread (any thread).
  double status_position() const noexcept { return status_position_.load(std::memory_order_relaxed); }
  device::Device& device() noexcept { return device_; }

 private:
  struct Input {
    InputPortSpec spec;
    std::unique_ptr<transport::Subscriber> sub;
    std::unique_ptr<transport::DelayLine> line;
    InputCounters counters;
    DurationHistogram latency, age, rtt;
    std::int64_t last_delay_ns = 0, last_latency_ns = 0, last_rtt_ns = 0;
    std::int64_t best_rtt_ns = INT64_MAX;  ///< smallest round trip so far (the offset's sample)
    std::int64_t steady_since_ns = 0;      ///< arrival that ended the last gap > peer_timeout/2
    bool silent = false;                   ///< no arrival for more than peer_timeout now
    std::int64_t out_of_band_since_ns = -1;  ///< delay guard: first tick outside the band, -1: inside
    bool warned = false;                      ///< delay guard (warn only): this excursion counted
    ClockOffset offset;
    /// What to subtract from (receiver time − sender stamp): 0 while the clocks look shared.
    std::int64_t stamp_correction_ns() const noexcept { return offset.shared_clock() ? 0 : offset.offset_ns; }
  };
  struct Output {
    OutputPortSpec spec;
    std::unique_ptr<transport::Publisher> pub;
    std::uint64_t seq = 0;
    bool holding = false;      ///< `held` waits to be sent after the next sample (reorder fault)
    transport::Sample held{};
  };
  /// Sends `s` through `out`, applying the send faults when `faulty` (see SendFaults).
  void send(Output& out, const transport::Sample& s, bool faulty) noexcept;
  /// Hands the row just built (`columns` values) to the monitoring stream.
  void publish_monitor(std::size_t columns, std::int64_t now_ns) noexcept;
  void drain(Input& in, std::int64_t now_ns) noexcept;
  void enter_fault(Fault f, int input) noexcept;
  /// Delay guard, warn only: input `i` is out of the band at `now_ns` with `delay_s`.
  void note_delay_warning(std::int64_t now_ns, int i, double delay_s) noexcept;
  /// True when every watched input arrives steadily and shows a value that arrived after its
  /// last gap (see the engagement note at the top).
  bool watched_inputs_steady(std::int64_t now_ns) const noexcept;
  /// Largest gap between arrivals of a steady stream: half the peer timeout.
  std::int64_t steady_gap_ns() const noexcept { return spec_.safety.peer_timeout_ns / 2; }
  void reset_inputs(std::int64_t t0_ns);
  /// Fills row_ (record_columns() order) from this tick's values.
  std::size_t build_row(std::int64_t period_error_ns, std::int64_t last_compute_ns) noexcept;  ///< columns used

  /// Engagement of the command while no fault is active.
  enum class Engage : std::uint8_t {
    Engaged,  ///< safety gain 1
    Waiting,  ///< gain 0 until the watched inputs are steady (a joined node)
    RampIn,   ///< gain ramps 0 → 1 from rampin_t_ns_
  };

  NodeSpec spec_;
  device::Device& device_;
  const device::DeviceInfo& info_;  ///< fixed once the device is open: read without a virtual call per tick
  control::NodeLaw* law_;  ///< the law in use (the trial's, or a re-designed one owned below)
  std::vector<Input> inputs_;
  std::vector<Output> outputs_;
  Recorder* recorder_ = nullptr;
  bool lossless_ = false;
  transport::MonitorPublisher* monitor_ = nullptr;
  int monitor_every_ = 1, monitor_countdown_ = 0;
  std::uint64_t monitor_seq_ = 0;
  bool keep_rows_ = false;
  bool row_built_ = false;
  std::uint32_t record_phase_ = 0;  ///< periods since the last row, modulo record_every
  std::array<double, Recorder::kMaxColumns> row_{};
  control::LawStep step_{};
  transport::Sample scratch_{};  ///< drain's received sample
  device::DeviceState state_{};
  std::atomic<double> status_position_{0.0};  // state_.position[0], published by the loop
  std::int64_t t0_ns_ = 0;
  std::atomic<std::uint64_t> ticks_{0};
  std::atomic<Fault> fault_{Fault::None};
  std::atomic<int> fault_input_{-1};
  std::int64_t fault_t_ns_ = 0;
  double fault_gain_ = 1.0;              ///< safety gain when the fault began (the ramp-down scales it)
  std::int64_t watch_from_ns_ = 0;       ///< watchdogs count silence from here (start or join)
  std::int64_t rampin_t_ns_ = 0;
  Engage engage_ = Engage::Engaged;
  bool joined_ = false;
  std::atomic<int> lost_input_{-1};
  std::atomic<std::uint64_t> peer_losses_{0}, reengagements_{0}, reengaged_restarts_{0};
  std::array<double, device::kMaxJoints> hold_command_{};  ///< last applied command (clamped, scaled)
  double gain_ = 1.0;
  std::uint64_t nonfinite_commands_ = 0;
  std::uint64_t own_stalls_ = 0;
  transport::DelayRandom fault_rng_{1};
  double fault_value_ = 0.0;
  int fault_joint_ = -1;
  bool fault_velocity_ = false;
  SendFaultCounters send_fault_counters_;
  DelayWarnings delay_warnings_;  // trips: see delay_trips_
  std::atomic<std::uint64_t> delay_trips_{0};
  int law_columns_ = 0;
  bool device_zeroed_ = false;
  // Re-design (schedule_redesign): the plan is written before `pending_` is released; the loop
  // reads it after acquiring. Laws are never destroyed in the loop: they live as long as this.
  std::vector<std::unique_ptr<control::NodeLaw>> laws_;
  control::NodeLaw* pending_law_ = nullptr;
  std::int64_t pending_delay_ns_ = 0, pending_at_ns_ = 0;
  std::atomic<bool> pending_{false};
  std::atomic<std::uint64_t> redesigns_{0};
  std::atomic<std::int64_t> redesign_delay_ns_{0}, redesign_at_ns_{0};
  std::atomic<std::int64_t> fault_since_ns_{0};
  std::mutex laws_mu_;  // schedule_redesign callers (never the loop)
};

}  // namespace csc::runtime
