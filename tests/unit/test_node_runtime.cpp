// The node period against fakes: bad samples are dropped and counted, a lost peer ramps the
// command to zero from its last value, a peer that restarts is re-engaged without a jump (and
// a node joining a running trial ramps in), a non-finite command zeroes the device at once,
// and stop() leaves the device at zero.
#include <gtest/gtest.h>

#include <algorithm>
#include <cmath>
#include <functional>
#include <limits>

#include "config/value.hpp"
#include "runtime/clock.hpp"
#include "runtime/node_runtime.hpp"
#include "runtime/periodic_loop.hpp"
#include "runtime/trial.hpp"
#include "support/reference.hpp"
#include "transport/inprocess.hpp"

using namespace csc;

namespace {

// A device that records what it is told.
class FakeDevice final : public device::Device {
 public:
  FakeDevice() {
    info_.type = "fake";
    info_.dof = 1;
    info_.command_limit[0] = 5.0;
  }
  const device::DeviceInfo& info() const noexcept override { return info_; }
  void start(std::int64_t) override {}
  void read(std::int64_t now, device::DeviceState& out) noexcept override {
    out = {};
    out.t_ns = now;
    out.position[0] = x;
    out.velocity[0] = v;
  }
  void write(std::int64_t, const double* c) noexcept override {
    last = c[0];
    ++writes;
  }
  void zero_output() noexcept override {
    last = 0;
    ++zeroed;
  }
  double x = 0.1, v = 0.0, last = std::nan("");
  int writes = 0, zeroed = 0;

 private:
  device::DeviceInfo info_;
};

// A law whose command is whatever the test sets, and which echoes input 0.
class ScriptedLaw final : public control::NodeLaw {
 public:
  std::vector<std::string> record_columns() const override { return {"seen"}; }
  void step(control::LawStep& io) noexcept override {
    seen = io.in[0].value(0);
    t = io.t_s;
    io.command[0] = command;
    io.out[0].n = 1;
    io.out[0].v[0] = 1.0;
    io.record[0] = seen;
  }
  double command = 1.0, seen = 0, t = 0;
};

runtime::NodeSpec spec(std::uint64_t fp) {
  runtime::NodeSpec s;
  s.name = "master";
  s.role = "master";
  s.fingerprint = fp;
  s.incarnation = 1;
  s.period_ns = 1'000'000;
  s.safety.peer_timeout_ns = 50'000'000;
  s.safety.ramp_down_ns = 100'000'000;
  runtime::InputPortSpec in;
  in.name = "peer_value";
  in.topic = "t_in";
  in.peer = "slave";
  s.inputs.push_back(in);
  runtime::OutputPortSpec out;
  out.name = "mine";
  out.topic = "t_out";
  s.outputs.push_back(out);
  return s;
}

transport::Sample sample(std::uint64_t seq, double v, std::uint64_t fp, std::uint64_t incarnation = 9) {
  transport::Sample s;
  s.h.seq = seq;
  s.h.fingerprint = fp;
  s.h.incarnation = incarnation;
  s.n = 1;
  s.v[0] = v;
  return s;
}

constexpr std::int64_t ms = 1'000'000;

}  // namespace

TEST(NodeRuntime, DropsAndCountsNonFiniteWrongShapeAndForeignSamples) {
  transport::InProcessNetwork net;
  auto tr = net.transport_for("master");
  auto peer = net.transport_for("slave");
  auto pub = peer->make_publisher({"t_in", transport::StreamKind::Composite, "slave", 1, 64});
  FakeDevice dev;
  ScriptedLaw law;
  runtime::NodeRuntime rt(spec(42), dev, law, *tr);
  rt.start(0);
  std::uint64_t seq = 0;
  auto send = [&](transport::Sample s, std::int64_t t) {
    pub->publish(s);
    net.deliver(t);
  };
  send(sample(seq++, 2.0, 42), 0);
  rt.tick(1 * ms, 0, 0);
  EXPECT_EQ(law.seen, 2.0);
  send(sample(seq++, std::nan(""), 42), 1 * ms);
  send(sample(seq++, std::numeric_limits<double>::infinity(), 42), 1 * ms);
  send(sample(seq++, 3.0, 7), 1 * ms);  // another trial's fingerprint
  auto wide = sample(seq++, 4.0, 42);
  wide.n = 2;  // not the width this input carries
  send(wide, 1 * ms);
  rt.tick(2 * ms, 0, 0);
  EXPECT_EQ(law.seen, 2.0) << "an invalid sample reached the law";
  const auto c = rt.input_counters(0);
  EXPECT_EQ(c.rejected_nonfinite, 2u);
  EXPECT_EQ(c.rejected_fingerprint, 1u);
  EXPECT_EQ(c.rejected_shape, 1u);
  send(sample(seq++, 5.0, 42), 2 * ms);
  rt.tick(3 * ms, 0, 0);
  EXPECT_EQ(law.seen, 5.0);  // valid samples still flow
  EXPECT_EQ(rt.fault(), runtime::Fault::None);
}

TEST(NodeRuntime, LostPeerRampsTheLastCommandToZero) {
  transport::InProcessNetwork net;
  auto tr = net.transport_for("master");
  auto peer = net.transport_for("slave");
  auto pub = peer->make_publisher({"t_in", transport::StreamKind::Composite, "slave", 1, 64});
  FakeDevice dev;
  ScriptedLaw law;
  law.command = 2.0;
  runtime::NodeRuntime rt(spec(1), dev, law, *tr);
  rt.start(0);
  std::int64_t t = 0;
  for (int k = 0; k < 100; ++k, t += ms) {  // the peer talks for 100 ms
    pub->publish(sample(static_cast<std::uint64_t>(k), 1.0, 1));
    net.deliver(t);
    rt.tick(t, 0, 0);
  }
  EXPECT_EQ(rt.fault(), runtime::Fault::None);
  EXPECT_DOUBLE_EQ(dev.last, 2.0);
  law.command = 4.0;  // the last command while still engaged: the ramp starts from it
  double prev = 4.0;
  std::int64_t lost_at = -1, zero_at = -1;
  for (int k = 0; k < 300; ++k, t += ms) {  // then silence
    rt.tick(t, 0, 0);
    if (rt.fault() == runtime::Fault::PeerLost && lost_at < 0) lost_at = t;
    if (lost_at >= 0) {
      EXPECT_LE(dev.last, prev + 1e-12) << "the command must only decrease in the ramp";
      EXPECT_LE(prev - dev.last, 4.0 / 100.0 + 1e-9) << "no step larger than one ramp increment";
    }
    if (lost_at >= 0 && dev.last == 0.0 && zero_at < 0) zero_at = t;
    prev = dev.last;
    if (lost_at >= 0) law.command = 100.0;  // stale inputs may drive the law anywhere: ignored
  }
  ASSERT_GE(lost_at, 0);
  EXPECT_NEAR(static_cast<double>(lost_at - 99 * ms) / ms, 51, 1.5);  // timeout 50 ms after the last arrival
  ASSERT_GE(zero_at, 0);
  EXPECT_NEAR(static_cast<double>(zero_at - lost_at) / ms, 100, 1.5);  // ramp 100 ms
  EXPECT_EQ(rt.fault_input(), 0);
}

// A node that did not run for longer than the peer timeout (its own stall, e.g. the whole VM
// frozen) cannot tell a silent peer from its stall: the watchdogs restart instead of tripping.
// Positive control: the same silence with the loop on time is a peer loss; a peer that stays
// silent after the stall is lost one timeout later.
TEST(NodeRuntime, TheNodesOwnStallIsNoPeerLoss) {
  for (const bool stalled : {true, false}) {
    transport::InProcessNetwork net;
    auto tr = net.transport_for("master");
    auto peer = net.transport_for("slave");
    auto pub = peer->make_publisher({"t_in", transport::StreamKind::Composite, "slave", 1, 64});
    FakeDevice dev;
    ScriptedLaw law;
    runtime::NodeRuntime rt(spec(1), dev, law, *tr);  // peer timeout 50 ms
    rt.start(0);
    std::int64_t t = 0;
    for (int k = 0; k < 100; ++k, t += ms) {
      pub->publish(sample(static_cast<std::uint64_t>(k), 1.0, 1));
      net.deliver(t);
      rt.tick(t, 0, 0);
    }
    // 80 ms without a tick (stalled) or without an arrival (on time).
    if (stalled) {
      t += 80 * ms;
      rt.tick(t, 80 * ms, 0);
    } else {
      for (int k = 0; k < 80; ++k, t += ms) rt.tick(t, 0, 0);
    }
    EXPECT_EQ(rt.fault() == runtime::Fault::PeerLost, !stalled) << (stalled ? "stalled" : "on time");
    EXPECT_EQ(rt.own_stalls(), stalled ? 1u : 0u);
    if (!stalled) continue;
    // After the stall the peer stays silent: lost one timeout (50 ms) after the stalled tick.
    const std::int64_t resumed = t;
    std::int64_t lost_at = -1;
    for (int k = 1; k <= 100 && lost_at < 0; ++k) {
      rt.tick(resumed + k * ms, 0, 0);
      if (rt.fault() == runtime::Fault::PeerLost) lost_at = k;
    }
    EXPECT_NEAR(static_cast<double>(lost_at), 51, 1.5);
  }
}

TEST(NodeRuntime, NonFiniteCommandZeroesTheDeviceAtOnce) {
  transport::InProcessNetwork net;
  auto tr = net.transport_for("master");
  FakeDevice dev;
  ScriptedLaw law;
  runtime::NodeRuntime rt(spec(1), dev, law, *tr);
  rt.start(0);
  rt.tick(0, 0, 0);
  EXPECT_DOUBLE_EQ(dev.last, 1.0);
  law.command = std::nan("");
  rt.tick(ms, 0, 0);
  EXPECT_EQ(rt.fault(), runtime::Fault::NonFiniteCommand);
  EXPECT_EQ(dev.last, 0.0);
  EXPECT_GE(dev.zeroed, 1);
  law.command = 1.0;  // latched: a fault does not clear itself
  rt.tick(2 * ms, 0, 0);
  EXPECT_EQ(dev.last, 0.0);
  EXPECT_EQ(rt.nonfinite_commands(), 1u);
}

TEST(NodeRuntime, CommandsAreClampedToTheDeviceLimitAndStopZeroes) {
  transport::InProcessNetwork net;
  auto tr = net.transport_for("master");
  FakeDevice dev;
  ScriptedLaw law;
  law.command = 50.0;
  runtime::NodeRuntime rt(spec(1), dev, law, *tr);
  rt.start(0);
  rt.tick(0, 0, 0);
  EXPECT_DOUBLE_EQ(dev.last, 5.0);
  rt.stop();
  EXPECT_EQ(dev.last, 0.0);
  EXPECT_TRUE(rt.device_zeroed());
}

TEST(NodeRuntime, EchoesGiveTheRoundTripTime) {
  // Two runtimes talking through a 3 ms transport latency: each measures 6 ms round trips.
  auto trial = runtime::load_trial(test::source_path("config/ch6_delay.yaml"), {});
  transport::InProcessNetwork net(3 * ms);
  std::vector<std::unique_ptr<transport::Transport>> tr;
  std::vector<std::unique_ptr<runtime::NodeRuntime>> rts;
  for (auto& n : trial->nodes) {
    tr.push_back(net.transport_for(n.name));
    rts.push_back(std::make_unique<runtime::NodeRuntime>(n.spec, *n.device, *n.law, *tr.back()));
    rts.back()->start(0);
  }
  for (int k = 0; k < 2000; ++k)
    for (auto& rt : rts) {
      rt->tick(k * ms, 0, 0);
      net.deliver(k * ms);
    }
  const auto& master = *rts[1];
  // Input 1 of the master is the slave composite; the echo rides on the master composite.
  EXPECT_GT(master.rtt(1).count(), 1000u);
  EXPECT_NEAR(static_cast<double>(master.rtt(1).quantile_ns(0.5)) / ms, 6.0, 1.01);
  EXPECT_NEAR(static_cast<double>(master.latency(1).quantile_ns(0.5)) / ms, 3.0, 0.01);
}

namespace {

// A peer that talks, goes silent (killed), and comes back as a new incarnation from seq 0
// (restarted), on a 1 ms virtual clock. What the master's device was told, period by period.
struct RestartRun {
  std::int64_t last_arrival = 0, lost_at = -1, zero_at = -1, reengaged_at = -1, full_at = -1;
  double max_step_after_resume = 0;  ///< largest |Δ command| per period once the peer is back
  double final_command = std::nan(""), seen_after_resume = std::nan("");
  runtime::InputCounters counters;
  std::uint64_t peer_losses = 0, reengagements = 0;
  runtime::Fault final_fault = runtime::Fault::None;
};

constexpr std::int64_t kResumeAt = 400 * ms;  // the restarted peer's first sample
constexpr double kWanted = 3.0;               // what the law commands once the peer is back

// A master node with one input from a "slave" peer on the in-process transport (1 ms virtual
// clock), with the restart safety settings: the set-up every restart test shares.
struct OnePeerNode {
  transport::InProcessNetwork net;
  std::unique_ptr<transport::Transport> tr = net.transport_for("master"), peer = net.transport_for("slave");
  std::unique_ptr<transport::Publisher> pub =
      peer->make_publisher({"t_in", transport::StreamKind::Composite, "slave", 1, 64});
  FakeDevice dev;
  ScriptedLaw law;
  runtime::NodeSpec sp;
  std::unique_ptr<runtime::NodeRuntime> rt;
  explicit OnePeerNode(const runtime::SafetySettings& safety, double delay_s = 0.0,
                       const std::function<void(runtime::NodeSpec&)>& edit = {})
      : sp(spec(1)) {
    sp.safety = safety;
    sp.inputs[0].delay.T_s = delay_s;
    if (edit) edit(sp);
    rt = std::make_unique<runtime::NodeRuntime>(sp, dev, law, *tr);
  }
};

RestartRun run_restart(runtime::SafetySettings safety, double delay_s = 0.0) {
  OnePeerNode n(safety, delay_s);
  auto& net = n.net;
  auto& pub = n.pub;
  auto& dev = n.dev;
  auto& law = n.law;
  auto& rt = *n.rt;
  rt.start(0);
  RestartRun r;
  law.command = 2.0;
  double prev = 0;
  std::uint64_t seq = 0;
  for (std::int64_t t = 0; t < 1000 * ms; t += ms) {
    const bool first_life = t < 100 * ms, second_life = t >= kResumeAt;
    if (t == kResumeAt) seq = 0;  // the new process numbers from zero again
    if (first_life || second_life) {
      pub->publish(sample(seq++, second_life ? 7.0 : 1.0, 1, second_life ? 10 : 9));
      net.deliver(t);
      if (first_life) r.last_arrival = t;
    }
    if (t >= 100 * ms && t < kResumeAt) law.command = 100.0;  // stale inputs: the law may say anything
    if (second_life) law.command = kWanted;
    rt.tick(t, 0, 0);
    if (rt.fault() == runtime::Fault::PeerLost && r.lost_at < 0) r.lost_at = t;
    if (r.lost_at >= 0 && r.zero_at < 0 && dev.last == 0.0) r.zero_at = t;
    if (second_life) {
      r.max_step_after_resume = std::max(r.max_step_after_resume, std::abs(dev.last - prev));
      if (r.reengaged_at < 0 && rt.reengagements() > 0) r.reengaged_at = t;
      if (r.full_at < 0 && rt.safety_gain() == 1.0) r.full_at = t;
      if (std::isnan(r.seen_after_resume) && law.seen == 7.0) r.seen_after_resume = law.seen;
    }
    prev = dev.last;
  }
  r.final_command = dev.last;
  r.counters = rt.input_counters(0);
  r.peer_losses = rt.peer_losses();
  r.reengagements = rt.reengagements();
  r.final_fault = rt.fault();
  return r;
}

runtime::SafetySettings restart_safety() {
  runtime::SafetySettings s;
  s.peer_timeout_ns = 50 * ms;
  s.ramp_down_ns = 100 * ms;
  s.reengage = true;
  s.reengage_hold_ns = 30 * ms;
  s.reengage_ramp_ns = 200 * ms;
  return s;
}

// Bumpless bound while the law's command is constant: the ramp adds |command|·period/ramp.
double bumpless_bound(const runtime::SafetySettings& s) {
  return kWanted * static_cast<double>(ms) / static_cast<double>(s.reengage_ramp_ns) + 1e-9;
}

}  // namespace

TEST(NodeRuntime, RestartedPeerIsReengagedWithoutAJump) {
  const auto safety = restart_safety();
  const RestartRun r = run_restart(safety);
  // Loss: the command is at zero within peer_timeout + ramp_down of the last arrival.
  ASSERT_GE(r.lost_at, 0);
  ASSERT_GE(r.zero_at, 0);
  EXPECT_LE(r.zero_at - r.last_arrival, safety.peer_timeout_ns + safety.ramp_down_ns + 2 * ms);
  // The new incarnation's samples from seq 0 are accepted (the law sees them) and counted.
  EXPECT_EQ(r.seen_after_resume, 7.0);
  EXPECT_EQ(r.counters.delay.restarts, 1u);
  EXPECT_EQ(r.counters.peer_losses, 1u);
  // Re-engagement after the hold time, full gain one ramp later.
  ASSERT_GE(r.reengaged_at, 0) << "the returned peer was never re-engaged";
  EXPECT_NEAR(static_cast<double>(r.reengaged_at - kResumeAt) / ms, 30, 1.5);
  ASSERT_GE(r.full_at, 0);
  EXPECT_NEAR(static_cast<double>(r.full_at - r.reengaged_at) / ms, 200, 1.5);
  // Bumpless: no per-period change above |command|·period/ramp; the law's command at the end.
  EXPECT_LE(r.max_step_after_resume, bumpless_bound(safety));
  EXPECT_DOUBLE_EQ(r.final_command, kWanted);
  EXPECT_EQ(r.peer_losses, 1u);
  EXPECT_EQ(r.reengagements, 1u);
  EXPECT_EQ(r.final_fault, runtime::Fault::None);
}

TEST(NodeRuntime, ReengagementPositiveControlsSwitchOrStaySafe) {
  // Ramp-in 0 switches the coupling on: the step is the whole command, far above the bound
  // the bumpless check uses — so that check can fail.
  auto sw = restart_safety();
  sw.reengage_ramp_ns = 0;
  const RestartRun s = run_restart(sw);
  ASSERT_GE(s.reengaged_at, 0);
  EXPECT_NEAR(s.max_step_after_resume, kWanted, 1e-12);
  EXPECT_GT(s.max_step_after_resume, 100 * bumpless_bound(restart_safety()));
  // reengage off: the node stays in its safe state although the peer is back.
  auto off = restart_safety();
  off.reengage = false;
  const RestartRun o = run_restart(off);
  EXPECT_EQ(o.reengagements, 0u);
  EXPECT_EQ(o.final_fault, runtime::Fault::PeerLost);
  EXPECT_EQ(o.final_command, 0.0);
  EXPECT_EQ(o.seen_after_resume, 7.0);  // its samples were accepted all the same
}

TEST(NodeRuntime, ReengagementWaitsUntilTheReturnedStreamIsVisible) {
  // With 80 ms injected delay the law would see the dead peer's last value for 80 ms after
  // the restart: re-engagement waits for the new incarnation's first visible sample.
  const auto safety = restart_safety();
  const RestartRun r = run_restart(safety, 0.08);
  ASSERT_GE(r.reengaged_at, 0);
  EXPECT_NEAR(static_cast<double>(r.reengaged_at - kResumeAt) / ms, 80, 1.5);
  EXPECT_LE(r.max_step_after_resume, bumpless_bound(safety));
}

TEST(NodeRuntime, AFlickeringPeerIsNotReengagedBeforeTheHoldTime) {
  OnePeerNode n(restart_safety());
  auto& net = n.net;
  auto& pub = n.pub;
  auto& dev = n.dev;
  auto& law = n.law;
  auto& rt = *n.rt;
  rt.start(0);
  std::uint64_t seq = 0;
  for (std::int64_t t = 0; t < 800 * ms; t += ms) {
    // Alive 0-100 ms; then bursts of 20 ms (< hold 30 ms) every 80 ms (60 ms gaps: > timeout).
    const bool talk = t < 100 * ms || (t >= 300 * ms && (t - 300 * ms) % (80 * ms) < 20 * ms);
    if (talk) {
      pub->publish(sample(seq++, 1.0, 1));
      net.deliver(t);
    }
    rt.tick(t, 0, 0);
    if (t > 250 * ms) EXPECT_EQ(dev.last, 0.0) << "t = " << t / ms << " ms";
  }
  EXPECT_EQ(rt.reengagements(), 0u);
  EXPECT_EQ(rt.fault(), runtime::Fault::PeerLost);
}

TEST(NodeRuntime, AJoiningNodeKeepsTheTrialClockAndRampsIn) {
  OnePeerNode n(restart_safety());
  auto& net = n.net;
  auto& pub = n.pub;
  auto& dev = n.dev;
  auto& rt = *n.rt;
  n.law.command = 2.0;
  const std::int64_t join_at = 5000 * ms;  // the trial started at 0; we come in at 5 s
  rt.join(0, join_at);
  EXPECT_TRUE(rt.joined());
  std::int64_t ramp_start = -1, full = -1;
  double prev = 0, max_step = 0;
  for (std::int64_t t = join_at; t < join_at + 400 * ms; t += ms) {
    pub->publish(sample(static_cast<std::uint64_t>(t / ms), 1.0, 1));
    net.deliver(t);
    rt.tick(t, 0, 0);
    if (t == join_at) {
      EXPECT_DOUBLE_EQ(n.law.t, 5.0) << "trial time keeps the trial's origin";
      EXPECT_EQ(rt.fault(), runtime::Fault::None) << "silence counts from the join, not from t0";
      EXPECT_EQ(dev.last, 0.0) << "a joining node starts disengaged";
    }
    if (ramp_start < 0 && rt.ramping_in()) ramp_start = t;
    if (full < 0 && rt.safety_gain() == 1.0) full = t;
    max_step = std::max(max_step, std::abs(dev.last - prev));
    prev = dev.last;
  }
  EXPECT_EQ(rt.fault(), runtime::Fault::None);
  ASSERT_GE(ramp_start, 0);
  EXPECT_NEAR(static_cast<double>(ramp_start - join_at) / ms, 30, 1.5);  // the hold time
  ASSERT_GE(full, 0);
  EXPECT_NEAR(static_cast<double>(full - ramp_start) / ms, 200, 1.5);
  EXPECT_LE(max_step, 2.0 / 200 + 1e-9);
  EXPECT_DOUBLE_EQ(dev.last, 2.0);
  EXPECT_EQ(rt.reengagements(), 0u);  // a join is not a re-engagement

  // No peer at all: the joined node reports the loss one timeout after the join.
  FakeDevice dev2;
  ScriptedLaw law2;
  auto lone_tr = net.transport_for("lonely");
  runtime::NodeRuntime lone(n.sp, dev2, law2, *lone_tr);
  lone.join(0, join_at);
  std::int64_t lost = -1;
  for (std::int64_t t = join_at; t < join_at + 100 * ms && lost < 0; t += ms) {
    lone.tick(t, 0, 0);
    if (lone.fault() == runtime::Fault::PeerLost) lost = t;
  }
  EXPECT_NEAR(static_cast<double>(lost - join_at) / ms, 51, 1.5);
}

TEST(NodeRuntime, DeviceFaultsAndNonFiniteCommandsStayLatchedWhenThePeerIsBack) {
  OnePeerNode n(restart_safety());
  auto& net = n.net;
  auto& pub = n.pub;
  auto& dev = n.dev;
  auto& law = n.law;
  auto& rt = *n.rt;
  rt.start(0);
  for (std::int64_t t = 0; t < 600 * ms; t += ms) {  // the peer talks throughout
    pub->publish(sample(static_cast<std::uint64_t>(t / ms), 1.0, 1));
    net.deliver(t);
    law.command = t == 100 * ms ? std::nan("") : 1.0;
    rt.tick(t, 0, 0);
  }
  EXPECT_EQ(rt.fault(), runtime::Fault::NonFiniteCommand);
  EXPECT_EQ(dev.last, 0.0);
}

TEST(NodeRuntime, ReengagementKeysAreReadTypedAndRangeChecked) {
  const std::string f = test::source_path("config/ch6_delay.yaml");
  const auto dflt = runtime::load_trial(f, {});
  EXPECT_TRUE(dflt->safety.reengage);  // on by default
  EXPECT_EQ(dflt->safety.reengage_hold_ns, 250 * ms);
  EXPECT_EQ(dflt->safety.reengage_ramp_ns, 1000 * ms);
  const auto t = runtime::load_trial(
      f, {"safety.reengage=false", "safety.reengage_hold_s=0.5", "safety.reengage_ramp_s=2.5"});
  EXPECT_FALSE(t->safety.reengage);
  EXPECT_EQ(t->safety.reengage_hold_ns, 500 * ms);
  EXPECT_EQ(t->safety.reengage_ramp_ns, 2500 * ms);
  for (const auto& n : t->nodes) EXPECT_EQ(n.spec.safety.reengage_ramp_ns, 2500 * ms) << n.name;
  EXPECT_NE(t->fingerprint, dflt->fingerprint) << "safety settings are part of the fingerprint";
  for (const char* bad : {"safety.reengage_ramp_s=-1", "safety.reengage_ramp_s=61", "safety.reengage_hold_s=abc",
                          "safety.reengage=maybe"}) {
    try {
      runtime::load_trial(f, {bad});
      ADD_FAILURE() << bad << ": accepted";
    } catch (const config::ConfigError& e) {
      const std::string b(bad);
      EXPECT_EQ(e.key(), b.substr(0, b.find('='))) << e.what();
    }
  }
}

// The loop watchdog of PeriodicSchedule on deadlines in the past (wait() returns at once, the
// tick "ends" when the test says): it stops after exactly N overruns in a row under every
// policy, and never when every other tick is on time (the positive control: the same number
// of overruns, not in a row).
TEST(PeriodicSchedule, WatchdogStopsAfterNConsecutiveOverrunsOnly) {
  using runtime::OverrunPolicy;
  using runtime::PeriodicSchedule;
  constexpr std::int64_t kPeriod = 1'000'000;  // ns
  const std::int64_t t0 = runtime::monotonic_ns() - 10'000'000'000;  // 10 s ago: no sleeping
  for (OverrunPolicy pol : {OverrunPolicy::Skip, OverrunPolicy::CatchUp}) {
    PeriodicSchedule s(t0, kPeriod, pol, 5);
    int ticks = 0;
    bool go = true;
    while (go && ticks < 100) {
      s.wait();
      ++ticks;
      go = s.finish(s.deadline_ns() + 3 * kPeriod);  // every tick ends 2 periods late
    }
    EXPECT_FALSE(go) << runtime::to_string(pol);
    EXPECT_EQ(ticks, 5) << runtime::to_string(pol);
    EXPECT_TRUE(s.watchdog_tripped());
    EXPECT_EQ(s.stats().max_consecutive_overruns, 5u);

    PeriodicSchedule alt(t0, kPeriod, pol, 5);
    for (int i = 0; i < 40; ++i) {
      alt.wait();
      const bool late = i % 2 == 0;
      ASSERT_TRUE(alt.finish(late ? alt.deadline_ns() + 3 * kPeriod : alt.deadline_ns() + kPeriod / 2))
          << runtime::to_string(pol) << " tick " << i;
    }
    EXPECT_FALSE(alt.watchdog_tripped());
    EXPECT_EQ(alt.stats().overruns, 20u);
    EXPECT_EQ(alt.stats().max_consecutive_overruns, 1u);
  }
  // 0 = no watchdog; the "stop" policy still stops at the first overrun, without the watchdog.
  PeriodicSchedule off(t0, kPeriod, OverrunPolicy::Skip, 0);
  for (int i = 0; i < 50; ++i) {
    off.wait();
    ASSERT_TRUE(off.finish(off.deadline_ns() + 3 * kPeriod));
  }
  PeriodicSchedule stop(t0, kPeriod, OverrunPolicy::Stop, 5);
  stop.wait();
  EXPECT_FALSE(stop.finish(stop.deadline_ns() + 3 * kPeriod));
  EXPECT_FALSE(stop.watchdog_tripped());
}

// A device whose servo loop is a script: tick i (index idx[i]) at time t[i]; after the script
// it times out (or reports a fault).
class ScriptedServo final : public device::Device {
 public:
  ScriptedServo(std::vector<device::ServoTick> ticks, device::TickWait after) : ticks_(std::move(ticks)), after_(after) {
    info_.type = "scripted_servo";
  }
  const device::DeviceInfo& info() const noexcept override { return info_; }
  void start(std::int64_t) override {}
  void read(std::int64_t, device::DeviceState&) noexcept override {}
  void write(std::int64_t, const double*) noexcept override {}
  void zero_output() noexcept override {}
  std::int64_t servo_period_ns() const noexcept override { return 1'000'000; }
  device::TickWait wait_servo_tick(std::int64_t timeout_at_ns, device::ServoTick& t) noexcept override {
    timeouts.push_back(timeout_at_ns);
    if (next_ >= ticks_.size()) return after_;
    t = ticks_[next_++];
    return device::TickWait::Tick;
  }
  std::vector<std::int64_t> timeouts;  // the timeout each wait was given

 private:
  device::DeviceInfo info_;
  std::vector<device::ServoTick> ticks_;
  std::size_t next_ = 0;
  device::TickWait after_;
};

// PeriodicSchedule paced by a device's servo clock (loop_clock: device): each tick's deadline
// is the device's tick time, ticks before the schedule's start are not the run's, a jump of the
// tick index counts the ticks the loop missed, an overrun is a tick that ends after the next
// device tick is due, and a device that stops ticking (timeout, fault) ends the loop
// (servo_lost) — with the timeout measured from the last tick.
TEST(PeriodicSchedule, AServoClockPacesTheLoopAndItsSilenceStopsIt) {
  using runtime::OverrunPolicy;
  using runtime::PeriodicSchedule;
  constexpr std::int64_t kPeriod = 1'000'000, kTimeout = 20'000'000;
  // In the future: the scripted device does not sleep, and ticks before t0 are skipped only
  // while the clock has not passed t0 + the timeout.
  const std::int64_t t0 = runtime::monotonic_ns() + 10'000'000'000;
  // Two ticks before t0 (skipped), then 1, 2, 3, 6 (ticks 4 and 5 missed), 7.
  std::vector<device::ServoTick> script = {{1, t0 - 2 * kPeriod}, {2, t0 - kPeriod}, {3, t0}, {4, t0 + kPeriod},
                                           {5, t0 + 2 * kPeriod}, {8, t0 + 5 * kPeriod}, {9, t0 + 6 * kPeriod}};
  ScriptedServo dev(script, device::TickWait::Timeout);
  PeriodicSchedule s(t0, kPeriod, OverrunPolicy::Skip, 0);
  s.use_servo_clock(dev, kTimeout);
  EXPECT_TRUE(s.servo_paced());
  std::vector<std::int64_t> deadlines;
  for (int i = 0; i < 5; ++i) {
    s.wait();
    ASSERT_FALSE(s.servo_lost()) << "tick " << i;
    deadlines.push_back(s.deadline_ns());
    // The third tick overruns (ends 1.5 periods after its tick); the others are on time.
    ASSERT_TRUE(s.finish(s.deadline_ns() + (i == 2 ? 3 * kPeriod / 2 : kPeriod / 4)));
  }
  EXPECT_EQ(deadlines, (std::vector<std::int64_t>{t0, t0 + kPeriod, t0 + 2 * kPeriod, t0 + 5 * kPeriod, t0 + 6 * kPeriod}));
  EXPECT_EQ(s.stats().ticks, 5u);
  EXPECT_EQ(s.stats().missed_deadlines, 2u) << "index 5 → 8: two device ticks the loop never saw";
  EXPECT_EQ(s.stats().overruns, 1u);
  // The first waits time out relative to t0, later ones relative to the last tick.
  ASSERT_GE(dev.timeouts.size(), 7u);
  EXPECT_EQ(dev.timeouts[0], t0 + kTimeout);
  EXPECT_EQ(dev.timeouts[2], t0 + kTimeout) << "the skipped ticks are no tick of the run: still relative to t0";
  EXPECT_EQ(dev.timeouts[4], t0 + kPeriod + kTimeout) << "relative to the last tick";
  EXPECT_EQ(dev.timeouts[6], t0 + 5 * kPeriod + kTimeout);
  // The script ends: the next wait gets no tick and the loop must stop.
  s.wait();
  EXPECT_TRUE(s.servo_lost());
  EXPECT_EQ(s.servo_result(), device::TickWait::Timeout);
  EXPECT_EQ(dev.timeouts.back(), t0 + 6 * kPeriod + kTimeout);

  // A fault of the servo loop is reported as such; the Stop policy stops at an overrun.
  ScriptedServo faulty({{1, t0}}, device::TickWait::Fault);
  PeriodicSchedule f(t0, kPeriod, OverrunPolicy::Stop, 0);
  f.use_servo_clock(faulty, kTimeout);
  f.wait();
  ASSERT_FALSE(f.servo_lost());
  EXPECT_FALSE(f.finish(f.deadline_ns() + 2 * kPeriod)) << "overrun under the stop policy";
  f.wait();
  EXPECT_EQ(f.servo_result(), device::TickWait::Fault);
  // Positive control: the timer-paced schedule knows no servo loss.
  PeriodicSchedule timer(runtime::monotonic_ns() - 1'000'000'000, kPeriod, OverrunPolicy::Skip, 0);
  timer.wait();
  EXPECT_FALSE(timer.servo_paced());
  EXPECT_FALSE(timer.servo_lost());
}

// Send faults (NodeSpec::send_faults) against the receiver's input checks, on the in-process
// transport: every fault the sender injects is seen, discarded and counted by the receiver as
// the matching kind — NaN samples as rejected_nonfinite, repeats as duplicates, held-back
// samples (behind an accepted one) as overtaken — and the rates follow the configured probabilities (5 σ binomial
// bounds). The receiver's law only ever sees finite values in sequence order.
TEST(NodeRuntime, SendFaultsAreDiscardedAndCountedByTheReceiver) {
  transport::InProcessNetwork net;
  auto tr_m = net.transport_for("master"), tr_s = net.transport_for("slave");
  runtime::NodeSpec sm = spec(3);
  sm.inputs[0].watchdog = false;  // nobody sends to the master here
  constexpr double kP = 0.05;
  constexpr int kTicks = 4000, kFaultTicks = 3000;  // faults in the first 3 s, then clean
  sm.send_faults = {0.0, kFaultTicks * 1e-3, kP, kP, kP, 11};
  runtime::NodeSpec ss = spec(3);
  ss.name = ss.role = "slave";
  ss.inputs[0].topic = "t_out";
  ss.inputs[0].peer = "master";
  ss.outputs[0].topic = "t_back";
  FakeDevice dm, ds;
  ScriptedLaw lm, ls;
  runtime::NodeRuntime rm(sm, dm, lm, *tr_m), rs(ss, ds, ls, *tr_s);
  rm.start(0);
  rs.start(0);
  int nonfinite_seen = 0;
  for (int k = 0; k < kTicks; ++k) {
    const std::int64_t t = k * ms;
    rm.tick(t, 0, 0);
    net.deliver(t);
    rs.tick(t, 0, 0);
    if (!std::isfinite(ls.seen)) ++nonfinite_seen;
  }
  const runtime::SendFaultCounters f = rm.send_fault_counters();
  const auto c = rs.input_counters(0);
  std::printf("injected: %llu NaN, %llu reordered, %llu duplicated of %d; receiver: %llu rejected, %llu overtaken, "
              "%llu duplicates, %llu visible\n",
              static_cast<unsigned long long>(f.nonfinite), static_cast<unsigned long long>(f.reordered),
              static_cast<unsigned long long>(f.duplicated), kFaultTicks,
              static_cast<unsigned long long>(c.rejected_nonfinite), static_cast<unsigned long long>(c.delay.overtaken),
              static_cast<unsigned long long>(c.delay.duplicates), static_cast<unsigned long long>(c.delay.visible));
  const double mean = kP * kFaultTicks, sd = std::sqrt(kFaultTicks * kP * (1 - kP));
  for (std::uint64_t n : {f.nonfinite, f.reordered, f.duplicated}) {
    EXPECT_GT(static_cast<double>(n), mean - 5 * sd);
    EXPECT_LT(static_cast<double>(n), mean + 5 * sd);
  }
  EXPECT_EQ(c.rejected_nonfinite, f.nonfinite);
  EXPECT_EQ(c.delay.duplicates, f.duplicated);
  // A held-back sample is overtaken unless the sample sent before it was a NaN one (rejected):
  // then nothing newer was accepted and it is simply late (≈ p of the reorders).
  EXPECT_LE(c.delay.overtaken, f.reordered);
  EXPECT_GE(static_cast<double>(c.delay.overtaken), 0.85 * static_cast<double>(f.reordered));
  EXPECT_EQ(c.received, static_cast<std::uint64_t>(kTicks) + f.duplicated);
  EXPECT_EQ(c.delay.visible, kTicks - f.nonfinite - c.delay.overtaken) << "every other sample became current once";
  EXPECT_EQ(nonfinite_seen, 0);
  EXPECT_EQ(rs.fault(), runtime::Fault::None);
  // Positive control: without faults nothing is discarded.
  EXPECT_EQ(rs.input_counters(0).rejected_shape, 0u);
}

// Motion limits (NodeSpec::motion_limits): a device moved beyond its position range or faster
// than its velocity limit — as a hand can move a haptic device — is detected in the period
// whose device state shows it, and the command ramps from its last value to zero over
// ramp_down and stays there (latched, no re-engagement). Positive control: inside the limits
// (up to the limit itself) the node stays engaged.
TEST(NodeRuntime, MotionLimitsAreDetectedWithinOnePeriodAndRampTheCommandDown) {
  for (const bool velocity : {false, true}) {
    OnePeerNode n(restart_safety(), 0.0, [](runtime::NodeSpec& sp) {
      sp.motion_limits.velocity = 2.0;
      sp.motion_limits.position_min = -0.5;
      sp.motion_limits.position_max = 0.5;
    });
    n.rt->start(0);
    n.law.command = 2.0;
    std::int64_t fault_at = -1, zero_at = -1;
    double max_step = 0, prev = 0;
    const std::int64_t exceed_at = 300 * ms;
    for (std::int64_t t = 0; t < 800 * ms; t += ms) {
      n.pub->publish(sample(static_cast<std::uint64_t>(t / ms), 1.0, 1));
      n.net.deliver(t);
      // Up to the limit itself before exceed_at, beyond it from then on.
      if (velocity) n.dev.v = t < exceed_at ? -2.0 : -2.01;
      else n.dev.x = t < exceed_at ? 0.5 : 0.5001;
      n.rt->tick(t, 0, 0);
      if (fault_at < 0 && n.rt->fault() == runtime::Fault::MotionLimit) fault_at = t;
      if (fault_at >= 0 && zero_at < 0 && n.dev.last == 0.0) zero_at = t;
      if (t > 0) max_step = std::max(max_step, std::abs(n.dev.last - prev));
      prev = n.dev.last;
    }
    EXPECT_EQ(fault_at, exceed_at) << (velocity ? "velocity" : "position") << ": detected in the first period beyond";
    EXPECT_EQ(n.rt->fault_joint(), 0);
    EXPECT_EQ(n.rt->fault_was_velocity(), velocity);
    EXPECT_NEAR(zero_at - fault_at, restart_safety().ramp_down_ns, 2 * ms) << "ramped over ramp_down";
    EXPECT_LE(max_step, 2.0 * static_cast<double>(ms) / static_cast<double>(restart_safety().ramp_down_ns) + 1e-12)
        << "no command step: a linear ramp from the last command (2) to 0";
    EXPECT_EQ(n.dev.last, 0.0);
    EXPECT_EQ(n.rt->fault(), runtime::Fault::MotionLimit) << "latched";
  }
}

// The delay guard on the node period: samples stamped 30 ms older than the design delay (a
// slower network) for longer than the hold put the node in its safe state; the same shift
// inside the band, or outside it for less than the hold, does not.
TEST(NodeRuntime, DelayGuardTripsOnlyOutsideTheBandForLongerThanTheHold) {
  auto run = [](std::int64_t extra_ns, std::int64_t for_ns) {
    runtime::SafetySettings sf = restart_safety();
    sf.delay_band_ns = 10 * ms;
    sf.delay_hold_ns = 50 * ms;
    OnePeerNode n(sf, 0.02, [](runtime::NodeSpec& sp) { sp.inputs[0].design_delay_ns = 20 * ms; });
    n.rt->start(0);
    std::int64_t fault_at = -1;
    for (std::int64_t t = 0; t < 600 * ms; t += ms) {
      auto s = sample(static_cast<std::uint64_t>(t / ms), 1.0, 1);
      const bool shifted = t >= 200 * ms && t < 200 * ms + for_ns;
      s.h.stamp_ns = t - (shifted ? extra_ns : 0);  // the sample left the sender earlier
      n.pub->publish(s);
      n.net.deliver(t);
      n.rt->tick(t, 0, 0);
      if (fault_at < 0 && n.rt->fault() == runtime::Fault::DelayOutOfBand) fault_at = t;
    }
    return std::make_pair(fault_at, n.rt->fault_value());
  };
  const auto [at, seen] = run(30 * ms, 300 * ms);
  // Shifted samples become visible 20 ms after arriving (from 220 ms), then the hold runs.
  EXPECT_NEAR(static_cast<double>(at), static_cast<double>(220 * ms + 50 * ms), static_cast<double>(2 * ms));
  EXPECT_NEAR(seen, 0.050, 0.0015) << "the delay seen: 20 ms injected + 30 ms older stamps";
  EXPECT_EQ(run(8 * ms, 300 * ms).first, -1) << "inside the band";
  EXPECT_EQ(run(30 * ms, 40 * ms).first, -1) << "outside the band for less than the hold";
}

// Percentiles of long durations: the age of a sample with 0.5 s injected delay is far beyond
// the default 1 µs × 50 000 bins; in the overflow bin every percentile would read the maximum
// (the summaries once printed "age p50 652 ms" for a 0.5 s link with one 0.65 s spike). The
// node sizes its age histograms from the link's longest delay; checked on the node and on the
// histogram against exact order statistics.
TEST(DurationHistogram, WideBinsResolvePercentilesOfLongDelays) {
  runtime::DurationHistogram h(30'000);  // 30 µs bins: up to 1.5 s
  for (int i = 0; i < 1000; ++i) h.add(500'000'000 + i * 1000);  // 500.000 … 500.999 ms
  h.add(650'000'000);
  EXPECT_NEAR(static_cast<double>(h.quantile_ns(0.5)), 500.5e6, 30e3 + 1);
  EXPECT_NEAR(static_cast<double>(h.quantile_ns(0.99)), 500.99e6, 30e3 + 1);
  EXPECT_EQ(h.max_ns(), 650'000'000);
  runtime::DurationHistogram narrow;  // positive control: the default bins cannot
  for (int i = 0; i < 1000; ++i) narrow.add(500'000'000 + i * 1000);
  narrow.add(650'000'000);
  EXPECT_EQ(narrow.quantile_ns(0.5), 650'000'000);

  OnePeerNode n(restart_safety(), 0.5);
  n.rt->start(0);
  for (std::int64_t t = 0; t < 1500 * ms; t += ms) {
    auto s = sample(static_cast<std::uint64_t>(t / ms), 1.0, 1);
    s.h.stamp_ns = t;
    n.pub->publish(s);
    n.net.deliver(t);
    n.rt->tick(t, 0, 0);
  }
  const auto& age = n.rt->visible_age(0);
  ASSERT_GT(age.count(), 900u);
  EXPECT_NEAR(static_cast<double>(age.quantile_ns(0.5)), 500e6, static_cast<double>(age.bin_ns()) + 1);
}

// The default check of the design's delay assumption only warns: the node keeps its command,
// counts one trip per excursion that outlasts the hold, and keeps the first one and the largest
// excess. The same shifted stamps as above.
TEST(NodeRuntime, TheDefaultDelayCheckWarnsOncePerExcursionAndKeepsRunning) {
  auto run = [](std::int64_t extra_ns, std::vector<std::pair<std::int64_t, std::int64_t>> windows) {
    runtime::SafetySettings sf = restart_safety();
    sf.delay_band_ns = 10 * ms;
    sf.delay_hold_ns = 50 * ms;
    sf.delay_warn_only = true;
    OnePeerNode n(sf, 0.02, [](runtime::NodeSpec& sp) { sp.inputs[0].design_delay_ns = 20 * ms; });
    n.rt->start(0);
    double min_gain = 1.0;
    for (std::int64_t t = 0; t < 900 * ms; t += ms) {
      auto s = sample(static_cast<std::uint64_t>(t / ms), 1.0, 1);
      bool shifted = false;
      for (const auto& [from, len] : windows) shifted = shifted || (t >= from && t < from + len);
      s.h.stamp_ns = t - (shifted ? extra_ns : 0);
      n.pub->publish(s);
      n.net.deliver(t);
      n.rt->tick(t, 0, 0);
      min_gain = std::min(min_gain, n.rt->safety_gain());
    }
    EXPECT_EQ(n.rt->fault(), runtime::Fault::None);
    EXPECT_EQ(min_gain, 1.0) << "a warning never touches the command";
    return n.rt->delay_warnings();
  };
  const auto w = run(30 * ms, {{200 * ms, 300 * ms}, {600 * ms, 200 * ms}});
  EXPECT_EQ(w.trips, 2u);
  EXPECT_NEAR(w.first_at_s, 0.270, 0.002);
  EXPECT_EQ(w.first_input, 0);
  EXPECT_NEAR(w.first_delay_s, 0.050, 0.0015);
  EXPECT_NEAR(w.worst_excess_s, 0.030, 0.0015);
  EXPECT_EQ(run(8 * ms, {{200 * ms, 300 * ms}}).trips, 0u) << "inside the band";
  EXPECT_EQ(run(30 * ms, {{200 * ms, 40 * ms}}).trips, 0u) << "outside the band for less than the hold";
}

// Stale samples: a Ch 6 trial whose transport takes 6 ms each way, against safety.max_latency_s
// of 4 ms. The first samples are taken (no round trip yet: their transit cannot be told from a
// clock offset); once a round trip is measured every later one is discarded and counted, and
// the master loses its peer. Positive controls: 3 ms of transit, or the check off, take all.
TEST(NodeRuntime, SamplesOlderThanTheMaximumLatencyAreDiscardedOnceARoundTripIsKnown) {
  auto run = [](std::int64_t transit_ns, const std::string& max_latency) {
    auto trial = runtime::load_trial(test::source_path("config/ch6_delay.yaml"), {"safety.max_latency_s=" + max_latency});
    transport::InProcessNetwork net(transit_ns);
    std::vector<std::unique_ptr<transport::Transport>> tr;
    std::vector<std::unique_ptr<runtime::NodeRuntime>> rts;
    for (auto& n : trial->nodes) {
      tr.push_back(net.transport_for(n.name));
      rts.push_back(std::make_unique<runtime::NodeRuntime>(n.spec, *n.device, *n.law, *tr.back()));
      rts.back()->start(0);
    }
    for (int k = 0; k < 2000; ++k)
      for (auto& rt : rts) {
        rt->tick(k * ms, 0, 0);
        net.deliver(k * ms);
      }
    return std::make_pair(rts[1]->input_counters(1), rts[1]->fault());  // master, slave_composite
  };
  const auto [stale, fault] = run(6 * ms, "0.004");
  EXPECT_GT(stale.rejected_stale, 1900u);
  EXPECT_LT(stale.received - stale.rejected_stale, 50u) << "only those before the first round trip";
  EXPECT_EQ(fault, runtime::Fault::PeerLost);
  for (const auto& [transit, limit] : {std::make_pair(3 * ms, std::string("0.004")), std::make_pair(6 * ms, std::string("0"))}) {
    const auto [c, f] = run(transit, limit);
    EXPECT_EQ(c.rejected_stale, 0u) << transit << " ns transit, max_latency_s " << limit;
    EXPECT_GT(c.received, 1900u);
    EXPECT_EQ(f, runtime::Fault::None);
  }
}
