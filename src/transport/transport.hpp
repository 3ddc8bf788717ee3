// csc-teleop — the publish/subscribe seam between a node and its peers.
//
// A node sees only these interfaces. Two kinds of traffic cross them:
//  * streams (composites, forces): real-time, best-effort, keep-last; the loop publishes
//    and drains `Sample`s without blocking, locking or allocating; stream topics are keyed by
//    the writer node (see TopicSpec), each subscriber selecting one writer's instance;
//  * control (node status, trial commands): low-rate, reliable, used off the loop.
// Backends: Fast DDS (transport/fastdds), Cyclone DDS (transport/cyclonedds), in-process on a
// virtual clock (transport/inprocess).
#pragma once

#include <cerrno>
#include <cstdint>
#include <cstdio>
#include <cstring>
#include <functional>
#include <memory>
#include <stdexcept>
#include <string>
#include <utility>
#include <vector>

#include "transport/sample.hpp"

namespace csc::transport {

/// One stream endpoint.
///
/// Stream topics are keyed by the writing node: one topic per stream kind of a role (e.g.
/// "csc_ml_master_composite", written by master1, master2, ...), one instance per writer. A
/// publisher writes the instance `node`; a subscriber hands its loop only the instance
/// `instance` (the peer its input port names), so several peers share one topic.
struct TopicSpec {
  std::string topic;             ///< topic name, e.g. "csc_master_composite"
  StreamKind kind = StreamKind::Composite;
  std::string node;              ///< name of the local node: the instance a publisher writes
  std::uint32_t source = 0;      ///< index of the local node in the trial
  std::size_t queue_capacity = 4096;  ///< hand-off ring size (samples)
  /// Subscribers: the writer node whose instance this subscriber receives; empty: every
  /// writer of the topic. Samples of other instances are never handed to the loop (a DDS
  /// backend counts those that still reach its reader). Ignored by publishers. (Last member:
  /// brace-initialised specs written before keyed topics keep their meaning.)
  std::string instance;
};

/// Real-time side of an outgoing stream.
class Publisher {
 public:
  virtual ~Publisher() = default;
  /// Queues `s` for sending. Never blocks, locks or allocates; false (and counted) when the
  /// hand-off queue is full.
  virtual bool publish(const Sample& s) noexcept = 0;
  /// Samples refused because the hand-off queue was full.
  virtual std::uint64_t dropped() const noexcept = 0;
  /// Queued samples the middleware then failed to send (its write call returned an error).
  virtual std::uint64_t write_errors() const noexcept = 0;
};

/// Real-time side of an incoming stream.
class Subscriber {
 public:
  virtual ~Subscriber() = default;
  /// Pops the oldest sample received and not yet popped (its `arrival_ns` set by the backend
  /// on the receiver clock). Never blocks, locks or allocates.
  virtual bool pop(Sample& out) noexcept = 0;
  /// Samples lost because the hand-off queue was full.
  virtual std::uint64_t dropped() const noexcept = 0;
};

/// Lifecycle state a node reports.
enum class NodeState : std::uint8_t {
  Starting = 0,  ///< loading, designing, opening the device
  Waiting = 1,   ///< waiting for its peers
  Ready = 2,     ///< all peers seen with the same fingerprint, waiting for the start
  Running = 3,   ///< control loop engaged
  SafeStop = 4,  ///< a fault (peer lost, non-finite command, …): device ramped to zero
  Done = 5,      ///< finished cleanly
  Failed = 6,    ///< finished with an error
};

/// Low-rate status a node publishes (about 10 Hz) and the launcher shows.
struct NodeStatus {
  std::string node;               ///< node name (key)
  std::string role;               ///< "master", "slave", "operator"
  std::uint64_t fingerprint = 0;  ///< trial fingerprint
  std::uint64_t incarnation = 0;
  NodeState state = NodeState::Starting;
  std::int64_t stamp_ns = 0;      ///< sender clock
  double trial_time_s = 0;        ///< time since the start of the trial
  std::uint64_t ticks = 0;
  std::uint64_t overruns = 0;
  double rate_hz = 0;             ///< measured loop rate
  double period_error_p99_us = 0;
  double latency_ms = 0;          ///< median arrival latency of received streams (stamps)
  std::vector<double> position;   ///< device positions (rad or m)
  std::string message;            ///< last warning or fault, empty if none
};

/// Trial-wide commands.
enum class CommandKind : std::uint8_t {
  Start = 0,          ///< engage: loops start `start_delay_ns` after the command's arrival
  Stop = 1,           ///< orderly stop: devices to zero, recordings flushed, exit
  EmergencyStop = 2,  ///< immediate: devices to zero now
  /// Delay guard re-design (runtime/delay_redesign.hpp): gains for the one-way delay
  /// `start_delay_ns`, switched at trial time `stamp_ns`; `reason` says who measured what.
  Redesign = 3,
};

struct TrialCommand {
  std::string from;               ///< sending node or "launcher"
  CommandKind kind = CommandKind::Start;
  std::uint64_t fingerprint = 0;
  std::int64_t stamp_ns = 0;
  std::int64_t start_delay_ns = 0;
  std::string reason;
};

/// Control traffic (off the real-time loop). Handlers run on a backend thread.
class ControlChannel {
 public:
  virtual ~ControlChannel() = default;
  virtual void publish_status(const NodeStatus& s) = 0;
  virtual void send_command(const TrialCommand& c) = 0;
  /// `arrival_ns` is the receiver's CLOCK_MONOTONIC (or virtual) time.
  virtual void on_status(std::function<void(const NodeStatus&, std::int64_t arrival_ns)> h) = 0;
  virtual void on_command(std::function<void(const TrialCommand&, std::int64_t arrival_ns)> h) = 0;
};

/// Most values one monitoring sample carries (a node's recording columns).
inline constexpr std::size_t kMaxMonitorValues = 192;

/// One decimated row of a node's recorded signals, as its loop hands it over (fixed size: the
/// loop never allocates).
struct MonitorRow {
  std::uint64_t seq = 0;
  std::int64_t stamp_ns = 0;   ///< sender clock
  double trial_time_s = 0;
  NodeState state = NodeState::Running;
  std::uint8_t fault = 0;      ///< runtime::Fault
  std::uint16_t n = 0;         ///< values used
  double v[kMaxMonitorValues] = {};
};

/// Real-time side of a node's monitoring stream (live views; see MonitorUpdate).
class MonitorPublisher {
 public:
  virtual ~MonitorPublisher() = default;
  /// Queues `row` (first `row.n` values). Never blocks, locks or allocates; false (and counted)
  /// when the hand-off queue is full or `row.n` exceeds kMaxMonitorValues.
  virtual bool publish(const MonitorRow& row) noexcept = 0;
  virtual std::uint64_t dropped() const noexcept = 0;
};

/// A monitoring row as a viewer receives it (off the loop).
struct MonitorUpdate {
  std::string node;
  std::uint64_t fingerprint = 0;
  std::uint64_t seq = 0;
  std::int64_t stamp_ns = 0;   ///< sender clock
  double trial_time_s = 0;
  NodeState state = NodeState::Starting;
  std::uint8_t fault = 0;
  std::vector<double> values;  ///< in the order of the node's recording columns
};

/// Receives every node's monitoring stream of the trial; the handler runs on a thread of the
/// transport, one call at a time. Destroying it stops the calls.
class MonitorSubscription {
 public:
  virtual ~MonitorSubscription() = default;
};

/// A factory of endpoints bound to one trial (domain, partition, interfaces).
class Transport {
 public:
  virtual ~Transport() = default;
  virtual std::unique_ptr<Publisher> make_publisher(const TopicSpec& spec) = 0;
  virtual std::unique_ptr<Subscriber> make_subscriber(const TopicSpec& spec) = 0;
  virtual std::unique_ptr<ControlChannel> make_control_channel(const std::string& node) = 0;
  /// The monitoring stream of node `node` (its samples carry the trial `fingerprint`); nullptr
  /// when the transport has none (the in-process transport of csc-sim: nobody watches it live).
  virtual std::unique_ptr<MonitorPublisher> make_monitor_publisher(const std::string& /*node*/,
                                                                   std::uint64_t /*fingerprint*/) {
    return nullptr;
  }
  /// Every node's monitoring stream, to `handler` (with the receiver's arrival time); nullptr
  /// when the transport has none.
  virtual std::unique_ptr<MonitorSubscription> subscribe_monitor(
      std::function<void(const MonitorUpdate&, std::int64_t arrival_ns)> /*handler*/) {
    return nullptr;
  }
  /// One line for logs: backend, domain, partition, interfaces.
  virtual std::string describe() const = 0;
};

/// DDS-Security credentials of one participant (`network.security`), all file paths (absolute
/// once the trial loader has resolved them). Every path empty: an unsecured participant.
/// With them set, a DDS backend loads the builtin plugins (authentication PKI-DH, access
/// control Permissions, cryptography AES-GCM-GMAC) and refuses to create the participant when
/// the middleware rejects a document (std::runtime_error naming the files).
struct SecuritySettings {
  std::string identity_ca;     ///< CA certificate that signed every identity (PEM)
  std::string permissions_ca;  ///< CA certificate that signed governance and permissions (PEM)
  std::string governance;      ///< signed governance document (S/MIME, .p7s)
  std::string certificate;     ///< this participant's identity certificate (PEM)
  std::string private_key;     ///< its private key (PEM)
  std::string permissions;     ///< its signed permissions document (S/MIME, .p7s)

  /// True when any path is set (the loader requires then all six).
  bool enabled() const noexcept {
    return !identity_ca.empty() || !permissions_ca.empty() || !governance.empty() || !certificate.empty() ||
           !private_key.empty() || !permissions.empty();
  }
  bool operator==(const SecuritySettings&) const = default;
  /// "certificate=..., private_key=..., ..." for messages.
  std::string describe() const {
    return "identity_ca=" + identity_ca + ", permissions_ca=" + permissions_ca + ", governance=" + governance +
           ", certificate=" + certificate + ", private_key=" + private_key + ", permissions=" + permissions;
  }
};

/// A participant its DDS-Security plugins refused (a bad signature, expired permissions, a
/// certificate of another CA, ...): bad input, not a bug (node processes exit 2 on it). The
/// message names the credential files and, when the middleware says, why.
class SecurityRefused : public std::runtime_error {
 public:
  using std::runtime_error::runtime_error;
};

/// Throws std::invalid_argument naming the key and the path when a security path is empty or
/// its file cannot be read (the middleware's own messages about a missing file are vague).
inline void check_security_files(const SecuritySettings& s) {
  const std::pair<const char*, const std::string*> files[] = {
      {"identity_ca", &s.identity_ca}, {"permissions_ca", &s.permissions_ca}, {"governance", &s.governance},
      {"certificate", &s.certificate}, {"private_key", &s.private_key},       {"permissions", &s.permissions}};
  for (const auto& [key, path] : files) {
    if (path->empty())
      throw std::invalid_argument(std::string("network.security.") + key +
                                  " is empty: DDS-Security needs all six credential files");
    std::FILE* f = std::fopen(path->c_str(), "rb");
    if (f == nullptr)
      throw std::invalid_argument(std::string("network.security.") + key + ": cannot read " + *path + ": " +
                                  std::strerror(errno));
    std::fclose(f);
  }
}

/// Network settings of one node (the `network:` section of a trial file).
struct NetworkSettings {
  std::string backend = "fastdds";           ///< "fastdds" or "cyclonedds" ("inprocess": csc-sim)
  int domain = 0;                            ///< DDS domain id
  std::string partition;                     ///< DDS partition (one per trial)
  std::vector<std::string> interfaces{"127.0.0.1"};  ///< allowed interface addresses
  std::vector<std::string> peers;            ///< unicast discovery peers (addresses)
  bool shared_memory = false;                ///< Fast DDS shared-memory transport (same host only)
  /// UDP socket receive buffer, bytes (the kernel doubles it for bookkeeping). Small on
  /// purpose: a receiver starved of CPU then drops datagrams instead of queueing hundreds of
  /// milliseconds of stale control data (best-effort streams: the newest sample is what counts).
  /// 0: the operating system's default. Fast DDS sets it on every socket of the participant;
  /// Cyclone DDS 0.10 can only raise a socket's buffer above the system default, so there the
  /// node discards samples older than safety.max_latency_s instead.
  std::uint32_t receive_buffer_bytes = 0;
  SecuritySettings security;                 ///< DDS-Security; empty: unsecured
};

}  // namespace csc::transport
