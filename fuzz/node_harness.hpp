// csc-teleop fuzzing — a real NodeRuntime fed one decoded sample, as a node's loop gets it.
//
// The received-sample targets decode wire bytes with the backend's own code, then hand the
// result to this harness: a NodeRuntime (the production class) with one input of the given
// width, on a transport whose only subscriber pops that sample, ticked twice. So the node's
// acceptance checks (runtime/sample_acceptance.hpp: fingerprint, shape, non-finite values),
// its latency / round-trip / clock-offset arithmetic on the sender's stamps and the delay
// line all see what a peer put on the wire.
#pragma once

#include <cmath>
#include <cstdint>
#include <cstdio>
#include <cstdlib>
#include <memory>
#include <string>

#include "control/node_law.hpp"
#include "device/device.hpp"
#include "runtime/node_runtime.hpp"
#include "transport/transport.hpp"

namespace csc::fuzz {

/// Fingerprint of the harness node's trial: the seed corpus's valid samples carry it.
inline constexpr std::uint64_t kFingerprint = 0x0123456789abcdefULL;
/// Node clock at the trial start (ns); the seeds' stamps are near it.
inline constexpr std::int64_t kT0 = 1'000'000'000'000;
inline constexpr std::int64_t kPeriod = 1'000'000;

/// Subscriber handing the loop at most one sample.
class OneShotSubscriber final : public transport::Subscriber {
 public:
  bool pop(transport::Sample& out) noexcept override {
    if (!full_) return false;
    out = s_;
    full_ = false;
    return true;
  }
  std::uint64_t dropped() const noexcept override { return 0; }
  void put(const transport::Sample& s) noexcept {
    s_ = s;
    full_ = true;
  }

 private:
  transport::Sample s_{};
  bool full_ = false;
};

class NullPublisher final : public transport::Publisher {
 public:
  bool publish(const transport::Sample& s) noexcept override {
    // The node never publishes a NaN (NodeRuntime::tick): check what it sends.
    for (int i = 0; i < s.n + s.n_extra; ++i)
      if (!std::isfinite(s.v[i])) {
        std::fprintf(stderr, "fuzz: the node published a non-finite value\n");
        std::abort();
      }
    return true;
  }
  std::uint64_t dropped() const noexcept override { return 0; }
  std::uint64_t write_errors() const noexcept override { return 0; }
};

class OneInputTransport final : public transport::Transport {
 public:
  std::unique_ptr<transport::Publisher> make_publisher(const transport::TopicSpec&) override {
    return std::make_unique<NullPublisher>();
  }
  std::unique_ptr<transport::Subscriber> make_subscriber(const transport::TopicSpec&) override {
    auto s = std::make_unique<OneShotSubscriber>();
    sub = s.get();
    return s;
  }
  std::unique_ptr<transport::ControlChannel> make_control_channel(const std::string&) override { return nullptr; }
  std::string describe() const override { return "fuzz"; }
  OneShotSubscriber* sub = nullptr;
};

/// One joint, no limits; records what the loop writes.
class NullDevice final : public device::Device {
 public:
  NullDevice() {
    info_.type = "fuzz";
    info_.dof = 1;
  }
  const device::DeviceInfo& info() const noexcept override { return info_; }
  void start(std::int64_t) override {}
  void read(std::int64_t now, device::DeviceState& out) noexcept override {
    out = {};
    out.t_ns = now;
  }
  void write(std::int64_t, const double* c) noexcept override { last = c[0]; }
  void zero_output() noexcept override { last = 0; }
  double last = 0;

 private:
  device::DeviceInfo info_;
};

/// A law that uses every visible value (so a value the checks let through is read).
class SumLaw final : public control::NodeLaw {
 public:
  explicit SumLaw(int width) : width_(width) {}
  std::vector<std::string> record_columns() const override { return {"sum"}; }
  void step(control::LawStep& io) noexcept override {
    double sum = 0;
    if (const transport::Sample* s = io.in[0].sample)
      for (int i = 0; i < s->n + s->n_extra; ++i) sum += s->v[i];
    // The node accepted only finite values; a sum of them may still overflow to inf, which
    // NodeRuntime turns into its NonFiniteCommand fault (also a path worth running).
    io.command[0] = sum;
    io.out[0].n = static_cast<std::uint16_t>(width_);
    for (int i = 0; i < width_; ++i) io.out[0].v[i] = 0.5 * sum;
    io.record[0] = sum;
    last_sum = sum;
  }
  double last_sum = 0;

 private:
  int width_;
};

/// One node with an input of `width` values of `kind` from "slave" (and an output echoing its
/// stamps, as a bilateral node does). Built once per (kind, width): NodeRuntime::start resets
/// every per-trial state (delay line, counters, histograms, engagement), so each input still
/// runs against a node in its initial state, without reallocating its histograms.
struct Harness {
  OneInputTransport tr;
  NullDevice dev;
  SumLaw law;
  std::unique_ptr<runtime::NodeRuntime> rt;

  Harness(int width, transport::StreamKind kind) : law(width) {
    runtime::NodeSpec spec;
    spec.name = "master";
    spec.role = "master";
    spec.fingerprint = kFingerprint;
    spec.incarnation = 1;
    spec.period_ns = kPeriod;
    runtime::InputPortSpec in;
    in.name = "peer_value";
    in.topic = "fuzz_in";
    in.kind = kind;
    in.peer = "slave";
    in.width = width;
    in.delay.T_s = 0.002;  // a constant delay: the sample becomes visible on a later tick
    spec.inputs.push_back(in);
    runtime::OutputPortSpec out;
    out.name = "mine";
    out.topic = "fuzz_out";
    out.width = width;
    out.echo_input = 0;
    spec.outputs.push_back(out);
    rt = std::make_unique<runtime::NodeRuntime>(spec, dev, law, tr);
  }
};

/// Delivers `decoded` (a sample a backend decoded, its arrival_ns set here as the backend
/// does on receipt) to a node in its initial state whose input expects `width` values, over
/// five ticks. Aborts on a broken invariant.
inline void run_node(const transport::Sample& decoded, int width, transport::StreamKind kind) {
  static std::unique_ptr<Harness> cache[2][4];
  auto& slot = cache[kind == transport::StreamKind::Force ? 1 : 0][width - 1];
  if (!slot) slot = std::make_unique<Harness>(width, kind);
  Harness& h = *slot;
  runtime::NodeRuntime& rt = *h.rt;
  h.dev.last = 0;
  rt.start(kT0);
  rt.tick(kT0, 0, 0);
  transport::Sample s = decoded;
  s.arrival_ns = kT0 + kPeriod / 2;
  h.tr.sub->put(s);
  for (int k = 1; k <= 4; ++k) rt.tick(kT0 + k * kPeriod, 0, 0);
  const runtime::InputCounters c = rt.input_counters(0);
  const std::uint64_t rejected = c.rejected_fingerprint + c.rejected_shape + c.rejected_nonfinite;
  if (c.received != 1 || rejected > 1) {
    std::fprintf(stderr, "fuzz: counters broken: received %llu, rejected %llu\n",
                 static_cast<unsigned long long>(c.received), static_cast<unsigned long long>(rejected));
    std::abort();
  }
  // An accepted sample is visible to the law after the 2 ms delay (ticks at +3, +4 ms).
  if (rejected == 0 && rt.fault() == runtime::Fault::None && !std::isfinite(h.law.last_sum)) {
    std::fprintf(stderr, "fuzz: the law saw a non-finite sum without the node faulting\n");
    std::abort();
  }
  if (!std::isfinite(h.dev.last)) {
    std::fprintf(stderr, "fuzz: a non-finite command reached the device\n");
    std::abort();
  }
}

}  // namespace csc::fuzz
