// csc-teleop — the DDS core: the transport seam (transport/transport.hpp) over any DDS
// implementation that provides a dds::Participant (transport/dds/vendor.hpp).
//
// In the spirit of realtime_tools' RealtimePublisher: the real-time loop only try-publishes and
// pops, a non-real-time thread talks to the middleware.
//  * DdsPublisher::publish() (the loop) checks the IDL bounds, copies the sample into a
//    single-producer ring and wakes the transport's one sender thread through an event count
//    (at most one futex wake per wake-up of the sender, however many streams a tick publishes).
//    The sender drains every publisher's ring into its vendor writer.
//  * DdsSubscriber: the vendor reader's receive thread decodes each sample and hands it over;
//    it lands in a single-consumer ring the loop pops. Counters: received, foreign instances,
//    rejected shapes, ring-full drops.
//  * DdsControlChannel: statuses and commands the vendor takes are queued and handed to the
//    handlers by the channel's own dispatch thread ("csc-dds-ctl") — never on a middleware
//    thread, never under a middleware lock — so a handler may publish on its own channel, and
//    no lock of ours is ever taken inside a middleware callback that holds one of its own.
//    Outgoing strings are cut to the IDL bounds at a UTF-8 character boundary.
//
// Stream topics: one DDS topic per writer (dds::stream_topic): a sample goes only to the
// participants that read that writer. Endpoints keep their participant alive, so destroying
// the transport before its endpoints is fine.
#pragma once

#include <atomic>
#include <cstdint>
#include <functional>
#include <memory>
#include <mutex>
#include <string>
#include <vector>

#include "transport/dds/vendor.hpp"
#include "transport/spsc_ring.hpp"
#include "transport/transport.hpp"

namespace csc::transport::dds {

class SenderThread;
class DispatchThread;

/// What the sender thread drains: a real-time side's hand-off ring into its vendor writer.
class Drainable {
 public:
  /// Writes what was queued; true if anything was (the sender thread only).
  virtual bool drain() noexcept = 0;
  /// True when something waits in the ring.
  virtual bool queued() const noexcept = 0;

 protected:
  ~Drainable() = default;
};

/// Real-time side of an outgoing stream over DDS.
class DdsPublisher final : public Publisher, private Drainable {
 public:
  DdsPublisher(std::shared_ptr<Participant> participant, std::shared_ptr<SenderThread> sender, const TopicSpec& spec);
  ~DdsPublisher() override;
  DdsPublisher(const DdsPublisher&) = delete;
  DdsPublisher& operator=(const DdsPublisher&) = delete;

  /// Real-time safe; one calling thread at a time (single-producer ring). False when the ring
  /// is full (dropped()) or the sample exceeds the wire bounds (rejected(): n > 16; Composite
  /// n_extra > 32; Force n_extra != 0).
  bool publish(const Sample& s) noexcept override;
  std::uint64_t dropped() const noexcept override { return dropped_.load(std::memory_order_relaxed); }
  std::uint64_t rejected() const noexcept { return rejected_.load(std::memory_order_relaxed); }
  std::uint64_t written() const noexcept { return written_.load(std::memory_order_relaxed); }  ///< writes that succeeded
  std::uint64_t write_errors() const noexcept override { return write_errors_.load(std::memory_order_relaxed); }
  int matched() const { return writer_->matched(); }  ///< readers matched (off the loop)
  std::vector<MatchedEndpoint> matched_endpoints() const { return writer_->matched_endpoints(); }
  const TopicSpec& spec() const noexcept { return spec_; }

 private:
  bool drain() noexcept override;
  bool queued() const noexcept override { return ring_.size() > 0; }

  TopicSpec spec_;
  std::shared_ptr<Participant> participant_;
  std::shared_ptr<SenderThread> sender_;
  std::unique_ptr<StreamWriter> writer_;
  SpscRing<Sample> ring_;
  alignas(64) std::atomic<std::uint64_t> dropped_{0};  // loop side
  std::atomic<std::uint64_t> rejected_{0};             // loop side
  alignas(64) std::atomic<std::uint64_t> written_{0};  // sender side
  std::atomic<std::uint64_t> write_errors_{0};         // sender side
};

/// Real-time side of an incoming stream over DDS.
class DdsSubscriber final : public Subscriber, private StreamSink {
 public:
  /// `spec.instance` (the writer node) is required: it names the DDS topic read.
  DdsSubscriber(std::shared_ptr<Participant> participant, const TopicSpec& spec);
  ~DdsSubscriber() override;
  DdsSubscriber(const DdsSubscriber&) = delete;
  DdsSubscriber& operator=(const DdsSubscriber&) = delete;

  bool pop(Sample& out) noexcept override { return ring_.pop(out); }  ///< real-time safe
  std::uint64_t dropped() const noexcept override { return dropped_.load(std::memory_order_relaxed); }  ///< ring full
  /// Samples refused because they do not fit a Sample (a writer not built from our IDL): the
  /// loop never sees a truncated sample.
  std::uint64_t rejected() const noexcept { return rejected_.load(std::memory_order_relaxed); }
  std::uint64_t received() const noexcept { return received_.load(std::memory_order_relaxed); }  ///< valid samples taken
  /// Valid samples of another instance (writer key) than TopicSpec::instance that reached this
  /// reader (a writer on our topic that claims another node's name): counted, not handed over.
  std::uint64_t foreign() const noexcept { return foreign_.load(std::memory_order_relaxed); }
  int matched() const { return reader_->matched(); }      ///< writers matched (off the loop)
  int instances() const { return reader_->instances(); }  ///< distinct instances taken (off the loop)
  std::vector<MatchedEndpoint> matched_endpoints() const { return reader_->matched_endpoints(); }
  const TopicSpec& spec() const noexcept { return spec_; }

 private:
  void deliver(const Sample& s) noexcept override;
  void deliver_foreign() noexcept override { foreign_.fetch_add(1, std::memory_order_relaxed); }
  void deliver_rejected() noexcept override { rejected_.fetch_add(1, std::memory_order_relaxed); }

  TopicSpec spec_;
  SpscRing<Sample> ring_;
  std::shared_ptr<Participant> participant_;
  std::unique_ptr<StreamReader> reader_;  // last: destroyed first, so no delivery outlives the ring
  alignas(64) std::atomic<std::uint64_t> dropped_{0};
  std::atomic<std::uint64_t> rejected_{0};
  std::atomic<std::uint64_t> received_{0};
  std::atomic<std::uint64_t> foreign_{0};
};

/// Control traffic over DDS (off the loop). Handlers run on the channel's dispatch thread,
/// one at a time, in arrival order.
class DdsControlChannel final : public ControlChannel, private ControlSink {
 public:
  DdsControlChannel(std::shared_ptr<Participant> participant, const std::string& node);
  ~DdsControlChannel() override;
  DdsControlChannel(const DdsControlChannel&) = delete;
  DdsControlChannel& operator=(const DdsControlChannel&) = delete;

  /// An empty s.node / c.from is filled with the channel's node name. Strings longer than the
  /// IDL bounds (node/from 64, role 16, message/reason 256 bytes) are cut at a character
  /// boundary, positions beyond 16 dropped. Throws std::runtime_error if the middleware refuses.
  void publish_status(const NodeStatus& s) override;
  void send_command(const TrialCommand& c) override;
  void on_status(std::function<void(const NodeStatus&, std::int64_t arrival_ns)> h) override;
  void on_command(std::function<void(const TrialCommand&, std::int64_t arrival_ns)> h) override;

  int status_matched() const { return endpoints_->status_matched(); }
  int command_matched() const { return endpoints_->command_matched(); }
  /// Received items dropped because the dispatch queue was full (a handler that blocks).
  std::uint64_t dispatch_dropped() const noexcept;

 private:
  void deliver(NodeStatus&& s, std::int64_t arrival_ns) noexcept override;
  void deliver(TrialCommand&& c, std::int64_t arrival_ns) noexcept override;

  using StatusHandler = std::function<void(const NodeStatus&, std::int64_t)>;
  using CommandHandler = std::function<void(const TrialCommand&, std::int64_t)>;

  std::string node_;
  std::shared_ptr<Participant> participant_;
  std::mutex handlers_mu_;
  std::shared_ptr<const StatusHandler> status_handler_;
  std::shared_ptr<const CommandHandler> command_handler_;
  std::unique_ptr<DispatchThread> dispatch_;
  std::unique_ptr<ControlEndpoints> endpoints_;  // last: destroyed first, then the dispatch thread
};

/// Real-time side of a node's monitoring stream over DDS (a ring the sender thread drains).
class DdsMonitorPublisher final : public MonitorPublisher, private Drainable {
 public:
  DdsMonitorPublisher(std::shared_ptr<Participant> participant, std::shared_ptr<SenderThread> sender,
                      const std::string& node, std::uint64_t fingerprint);
  ~DdsMonitorPublisher() override;
  DdsMonitorPublisher(const DdsMonitorPublisher&) = delete;
  DdsMonitorPublisher& operator=(const DdsMonitorPublisher&) = delete;

  bool publish(const MonitorRow& row) noexcept override;  ///< real-time safe
  std::uint64_t dropped() const noexcept override { return dropped_.load(std::memory_order_relaxed); }
  std::uint64_t written() const noexcept { return written_.load(std::memory_order_relaxed); }

 private:
  bool drain() noexcept override;
  bool queued() const noexcept override { return ring_.size() > 0; }

  std::shared_ptr<Participant> participant_;
  std::shared_ptr<SenderThread> sender_;
  std::unique_ptr<MonitorWriter> writer_;
  SpscRing<MonitorRow> ring_;
  std::atomic<std::uint64_t> dropped_{0}, written_{0};
};

/// Every node's monitoring stream, handed to the handler on a dispatch thread of its own.
class DdsMonitorSubscription final : public MonitorSubscription, private MonitorSink {
 public:
  DdsMonitorSubscription(std::shared_ptr<Participant> participant,
                         std::function<void(const MonitorUpdate&, std::int64_t)> handler);
  ~DdsMonitorSubscription() override;

 private:
  void deliver(MonitorUpdate&& u, std::int64_t arrival_ns) noexcept override;

  std::shared_ptr<Participant> participant_;
  std::function<void(const MonitorUpdate&, std::int64_t)> handler_;
  std::unique_ptr<DispatchThread> dispatch_;
  std::unique_ptr<MonitorReader> reader_;  // last: destroyed first
};

/// A transport bound to one DDS participant.
class DdsTransport : public Transport {
 public:
  explicit DdsTransport(std::shared_ptr<Participant> participant);
  ~DdsTransport() override;
  DdsTransport(const DdsTransport&) = delete;
  DdsTransport& operator=(const DdsTransport&) = delete;

  std::unique_ptr<Publisher> make_publisher(const TopicSpec& spec) override { return open_publisher(spec); }
  std::unique_ptr<Subscriber> make_subscriber(const TopicSpec& spec) override { return open_subscriber(spec); }
  std::unique_ptr<ControlChannel> make_control_channel(const std::string& node) override {
    return open_control_channel(node);
  }
  std::string describe() const override { return participant_->describe(); }
  std::unique_ptr<MonitorPublisher> make_monitor_publisher(const std::string& node, std::uint64_t fingerprint) override;
  std::unique_ptr<MonitorSubscription> subscribe_monitor(
      std::function<void(const MonitorUpdate&, std::int64_t arrival_ns)> handler) override;

  /// Same endpoints with their concrete type (diagnostics: matched(), rejected(), ...).
  /// Throws std::invalid_argument on an empty topic, a node name longer than 64 characters, a
  /// subscriber naming no writer (TopicSpec::instance), a topic reused with another kind;
  /// std::runtime_error when the middleware refuses an entity.
  std::unique_ptr<DdsPublisher> open_publisher(const TopicSpec& spec);
  std::unique_ptr<DdsSubscriber> open_subscriber(const TopicSpec& spec);
  std::unique_ptr<DdsControlChannel> open_control_channel(const std::string& node);

  /// Scheduling of the sender thread, now and for publishers opened later: SCHED_FIFO
  /// `fifo_priority` (1..99) or 0 for SCHED_OTHER (default: inherited from the thread that
  /// opened the first publisher). False if the OS refused (EPERM); throws std::invalid_argument
  /// outside 0..99. Measure before raising it (bench_latency): on a 2-vCPU VM a SCHED_FIFO loop
  /// waking a SCHED_FIFO sender pays an RT push IPI to the other vCPU.
  bool set_sender_priority(int fifo_priority);
  /// The CPU the sender thread runs on, now and later (-1: any). On the loop's CPU, a publish
  /// wakes the sender on the same core (no inter-processor interrupt): it runs as soon as the
  /// loop sleeps. False if the OS refused; throws std::invalid_argument for a CPU that does not
  /// exist.
  bool set_sender_cpu(int cpu);

  Participant& participant() noexcept { return *participant_; }
  const Participant& participant() const noexcept { return *participant_; }

 private:
  std::shared_ptr<Participant> participant_;
  std::shared_ptr<SenderThread> sender_;
};

/// `s` cut to at most `max_bytes` bytes at a UTF-8 character boundary.
std::string bounded_text(const std::string& s, std::size_t max_bytes);

}  // namespace csc::transport::dds
