// csc-teleop — Fast DDS backend of the transport seam (transport/transport.hpp).
//
// One DomainParticipant per FastDdsTransport, confined to the interfaces of NetworkSettings:
// no builtin transports, one UDPv4 transport whitelisted to `interfaces` (plus SHM only when
// `shared_memory`), unicast locators only, no multicast, discovery through unicast initial peers
// (interfaces ∪ peers) × participant ids 0..9, data sharing off on every endpoint.
//
//  * Publisher::publish() (real-time loop) only copies the sample into an SpscRing and
//    sem_post()s the publisher's sender thread, which fills the wire type and calls write().
//  * Subscriber: the DDS listener thread take()s each sample, stamps arrival_ns
//    (CLOCK_MONOTONIC), and pushes it into an SpscRing the loop pop()s. Stream topics are
//    keyed by the writer node (CompositeSample.node / ForceSample.node); a subscriber with a
//    TopicSpec::instance keeps that writer's samples and counts the others (foreign()).
//  * ControlChannel: NodeStatus on "csc_status", TrialCommand on "csc_command", RELIABLE;
//    handlers run on a DDS receive thread, one at a time per channel and topic, and must not
//    block. A channel also receives what its own transport publishes (DDS semantics), through
//    loopback like any peer's.
//
// Fast DDS intraprocess delivery (a process-wide library setting, on by default in Fast DDS)
// is switched OFF when the first transport is created, unless set_intraprocess_delivery() was
// called before: with it on, a reader of the same process is called synchronously inside the
// writer's write(), under the writer's lock, so a control handler that publishes on the same
// channel re-enters the writer (Fast DDS 2.9 asserts in ReaderProxy::from_unsent_to_status).
//
// Endpoints keep the participant alive: destroying the transport before its endpoints is fine
// (the participant goes when the last of them goes). Fast DDS headers stay out of this file.
#pragma once

#include <time.h>

#include <cstdint>
#include <memory>
#include <string>
#include <vector>

#include "transport/clock.hpp"
#include "transport/sample.hpp"
#include "transport/transport.hpp"

namespace csc::transport {


namespace fastdds_detail {
struct Core;
struct PublisherImpl;
struct SubscriberImpl;
struct ControlImpl;
}  // namespace fastdds_detail

/// One locator as configured or as announced by a participant.
struct FastDdsLocator {
  std::string kind;     ///< "UDPv4", "UDPv6", "SHM", "TCPv4", ...
  std::string address;  ///< dotted address for UDPv4/TCPv4, empty otherwise
  std::uint32_t port = 0;
  bool multicast = false;
};

/// A remote participant seen by discovery (what it announced).
struct FastDdsPeer {
  std::string name;
  std::string guid;
  std::int64_t discovered_ns = 0;  ///< CLOCK_MONOTONIC when first discovered
  bool alive = true;               ///< false once removed or dropped
  std::vector<FastDdsLocator> metatraffic_unicast, metatraffic_multicast;
  std::vector<FastDdsLocator> default_unicast, default_multicast;
};

/// The local participant's configuration as Fast DDS holds it (DomainParticipant::get_qos()).
struct FastDdsParticipantInfo {
  int domain = 0;
  int participant_id = 0;
  std::string guid;
  bool builtin_transports = true;
  std::vector<std::string> udp_whitelist;  ///< whitelist of the UDPv4 transport
  std::size_t user_transports = 0;
  bool shm_transport = false;
  std::vector<FastDdsLocator> metatraffic_unicast, metatraffic_multicast;
  std::vector<FastDdsLocator> default_unicast, default_multicast;
  std::vector<FastDdsLocator> initial_peers;
  std::int64_t created_ns = 0;  ///< CLOCK_MONOTONIC when the participant was enabled
};

class FastDdsPublisher final : public Publisher {
 public:
  explicit FastDdsPublisher(std::unique_ptr<fastdds_detail::PublisherImpl> impl);
  ~FastDdsPublisher() override;
  FastDdsPublisher(const FastDdsPublisher&) = delete;
  FastDdsPublisher& operator=(const FastDdsPublisher&) = delete;

  /// Real-time safe; one calling thread at a time (single-producer ring). False when the ring
  /// is full (dropped()) or the sample exceeds the wire bounds (rejected(): n > 16; Composite
  /// n_extra > 32; Force n_extra != 0).
  bool publish(const Sample& s) noexcept override;
  std::uint64_t dropped() const noexcept override;
  std::uint64_t rejected() const noexcept;
  std::uint64_t written() const noexcept;       ///< DataWriter::write() calls that succeeded
  std::uint64_t write_errors() const noexcept override;  ///< ... that failed
  int matched() const;                          ///< readers currently matched (off the loop)

 private:
  std::unique_ptr<fastdds_detail::PublisherImpl> impl_;
};

class FastDdsSubscriber final : public Subscriber {
 public:
  explicit FastDdsSubscriber(std::unique_ptr<fastdds_detail::SubscriberImpl> impl);
  ~FastDdsSubscriber() override;
  FastDdsSubscriber(const FastDdsSubscriber&) = delete;
  FastDdsSubscriber& operator=(const FastDdsSubscriber&) = delete;

  bool pop(Sample& out) noexcept override;       ///< real-time safe
  std::uint64_t dropped() const noexcept override;  ///< ring full
  /// Samples refused because they do not fit a Sample (Composite s+state > 32 values or
  /// s > 16; Force f > 16): the loop never sees a truncated sample.
  std::uint64_t rejected() const noexcept;
  std::uint64_t received() const noexcept;  ///< valid samples taken from DDS (every instance)
  /// Valid samples of instances other than TopicSpec::instance that reached this reader and
  /// were not handed to the loop (a keyed topic's other writers).
  std::uint64_t foreign() const noexcept;
  int matched() const;                      ///< writers currently matched (off the loop)
  /// Distinct instances (DDS instance handles, i.e. writer nodes) this reader has taken valid
  /// samples of, up to the reader's instance limit (off the loop).
  int instances() const;

 private:
  std::unique_ptr<fastdds_detail::SubscriberImpl> impl_;
};

class FastDdsControlChannel final : public ControlChannel {
 public:
  explicit FastDdsControlChannel(std::unique_ptr<fastdds_detail::ControlImpl> impl);
  ~FastDdsControlChannel() override;
  FastDdsControlChannel(const FastDdsControlChannel&) = delete;
  FastDdsControlChannel& operator=(const FastDdsControlChannel&) = delete;

  /// An empty s.node / c.from is filled with the channel's node name. Strings longer than the
  /// IDL bounds (node/from 64, role 16, message/reason 256) and more than 16 positions are
  /// truncated. Throws std::runtime_error if the DataWriter refuses the sample.
  void publish_status(const NodeStatus& s) override;
  void send_command(const TrialCommand& c) override;
  void on_status(std::function<void(const NodeStatus&, std::int64_t arrival_ns)> h) override;
  void on_command(std::function<void(const TrialCommand&, std::int64_t arrival_ns)> h) override;

  int status_matched() const;   ///< remote+local status readers matched by our writer
  int command_matched() const;  ///< command readers matched by our writer

 private:
  std::unique_ptr<fastdds_detail::ControlImpl> impl_;
};

class FastDdsTransport final : public Transport {
 public:
  /// Validates `settings` (std::invalid_argument: backend, domain 0..232, interface/peer
  /// address strings, interface not on this host, wildcard partition, unreadable security
  /// file), then creates and enables the confined participant (std::runtime_error if Fast DDS
  /// refuses; with security, the message names the files and what Fast DDS's security plugins
  /// logged, e.g. a bad signature or expired permissions).
  FastDdsTransport(const NetworkSettings& settings, const std::string& participant_name);
  ~FastDdsTransport() override;
  FastDdsTransport(const FastDdsTransport&) = delete;
  FastDdsTransport& operator=(const FastDdsTransport&) = delete;

  std::unique_ptr<Publisher> make_publisher(const TopicSpec& spec) override;
  std::unique_ptr<Subscriber> make_subscriber(const TopicSpec& spec) override;
  std::unique_ptr<ControlChannel> make_control_channel(const std::string& node) override;
  /// "fastdds domain=N partition=P interfaces=[a,b] peers=[c] shm=off", then, for a secured
  /// participant, " security=builtin.PKI-DH+builtin.Access-Permissions+builtin.AES-GCM-GMAC
  /// certificate=PATH".
  std::string describe() const override;

  /// Same endpoints with their concrete type (diagnostics: matched(), rejected(), ...).
  /// Throws std::invalid_argument on an empty topic or when a topic name is reused with
  /// another kind; std::runtime_error if Fast DDS refuses an entity.
  std::unique_ptr<FastDdsPublisher> open_publisher(const TopicSpec& spec);
  std::unique_ptr<FastDdsSubscriber> open_subscriber(const TopicSpec& spec);
  std::unique_ptr<FastDdsControlChannel> open_control_channel(const std::string& node);

  FastDdsParticipantInfo participant_info() const;
  /// Participants discovered so far (with what they announced), in discovery order.
  std::vector<FastDdsPeer> discovered() const;

  /// Scheduling of this transport's sender threads (one per publisher), now and for publishers
  /// opened later: SCHED_FIFO `fifo_priority` (1..99), or 0 for SCHED_OTHER. By default a
  /// sender inherits the scheduling of the thread that opened the publisher. Measure before
  /// raising it (bench_latency): on a 2-vCPU VM a SCHED_FIFO 80 loop waking a SCHED_FIFO 79
  /// sender costs ~40 µs median (RT push IPI to the other vCPU) against ~10 µs for a
  /// SCHED_OTHER sender; FIFO only pays off against CPU hogs on real RT hosts. False if the OS
  /// refused (EPERM); throws std::invalid_argument outside 0..99.
  bool set_sender_priority(int fifo_priority);

  /// Throws std::invalid_argument exactly as the constructor would; creates nothing.
  static void validate(const NetworkSettings& settings);
  /// Fast DDS intraprocess delivery (process-wide; off once a transport exists unless chosen
  /// here). Off: participants of one process talk over their transports (UDP loopback) like
  /// two processes. On: in-process readers are called inside write() on the writer's thread
  /// (control handlers must then not publish on their own channel). Takes effect for endpoints
  /// matched afterwards.
  static void set_intraprocess_delivery(bool enabled);

 private:
  std::shared_ptr<fastdds_detail::Core> core_;
};

}  // namespace csc::transport
