// csc-teleop — the seam between the DDS core (dds_transport.hpp) and one DDS implementation.
//
// A backend (transport/fastdds, transport/cyclonedds) implements only what needs the vendor's
// API: a confined participant, a stream writer that writes one Sample, a stream reader that
// decodes what it takes into Samples, and the control endpoints. Everything else — the
// real-time hand-off rings, the sender thread, counters, the control dispatch thread, string
// bounds and checks, topic naming — is the core's, written once.
//
// Threads: StreamWriter::write is called by the core's sender thread only. A StreamReader
// calls its StreamSink from the vendor's receive thread(s), one call at a time (the reader
// serialises them). ControlEndpoints call their ControlSink likewise. A reader or control
// endpoint, once destroyed, never calls its sink again.
#pragma once

#include <cstdint>
#include <memory>
#include <string>
#include <vector>

#include "transport/sample.hpp"
#include "transport/transport.hpp"

namespace csc::transport::dds {

/// A remote endpoint matched with one of ours, as the middleware's discovery data describes it.
/// GUIDs are printed like Fast DDS prints them ("01.0f.…(12 bytes)|0.0.1.c1"): the first two
/// bytes of a GUID prefix are the vendor id (Fast DDS 01.0f, Eclipse Cyclone 01.10).
struct MatchedEndpoint {
  std::string guid;
  std::string participant_guid;
  std::string topic;
  std::string type;
};

/// Where a stream reader hands what it took.
class StreamSink {
 public:
  /// A sample of the reader's writer, `arrival_ns` set (CLOCK_MONOTONIC right after the take).
  virtual void deliver(const Sample& s) noexcept = 0;
  /// A valid sample of another writer (instance key) than the one the reader names.
  virtual void deliver_foreign() noexcept = 0;
  /// A sample that does not fit a Sample (more values than the IDL bounds: not our IDL).
  virtual void deliver_rejected() noexcept = 0;

 protected:
  ~StreamSink() = default;
};

/// Writes one stream (one instance: the writing node).
class StreamWriter {
 public:
  virtual ~StreamWriter() = default;
  /// Writes `s` (it fits the wire: the core checked). The sender thread only. False when the
  /// middleware's write call failed.
  virtual bool write(const Sample& s) noexcept = 0;
  /// Readers currently matched (off the loop).
  virtual int matched() const = 0;
  virtual std::vector<MatchedEndpoint> matched_endpoints() const = 0;
};

/// Reads one stream; hands samples to the StreamSink it was created with.
class StreamReader {
 public:
  virtual ~StreamReader() = default;
  /// Writers currently matched (off the loop).
  virtual int matched() const = 0;
  /// Distinct instances (writer nodes) taken so far, up to the reader's instance limit.
  virtual int instances() const = 0;
  virtual std::vector<MatchedEndpoint> matched_endpoints() const = 0;
};

/// Where control endpoints hand what they took.
class ControlSink {
 public:
  virtual void deliver(NodeStatus&& s, std::int64_t arrival_ns) noexcept = 0;
  virtual void deliver(TrialCommand&& c, std::int64_t arrival_ns) noexcept = 0;

 protected:
  ~ControlSink() = default;
};

/// The writers and readers of "csc_status" and "csc_command" (RELIABLE, keep-last).
class ControlEndpoints {
 public:
  virtual ~ControlEndpoints() = default;
  /// Writes (strings already within the IDL bounds). Throws std::runtime_error when refused.
  virtual void write(const NodeStatus& s) = 0;
  virtual void write(const TrialCommand& c) = 0;
  virtual int status_matched() const = 0;   ///< status readers matched by our writer
  virtual int command_matched() const = 0;  ///< command readers matched by our writer
};

/// Where a monitoring reader hands what it took (every node of the trial).
class MonitorSink {
 public:
  virtual void deliver(MonitorUpdate&& u, std::int64_t arrival_ns) noexcept = 0;

 protected:
  ~MonitorSink() = default;
};

/// Writes one node's monitoring stream ("csc_monitor", keyed by node, best effort, latest wins).
class MonitorWriter {
 public:
  virtual ~MonitorWriter() = default;
  /// The sender thread only; false when the middleware's write failed.
  virtual bool write(const MonitorRow& row) noexcept = 0;
};

/// Reads every node's monitoring stream; once destroyed, never calls its sink again.
class MonitorReader {
 public:
  virtual ~MonitorReader() = default;
};

/// One confined participant (domain, partition, interfaces of a NetworkSettings).
class Participant {
 public:
  virtual ~Participant() = default;
  /// Endpoints of the DDS topic `topic` (already the core's per-writer name) of `kind`; `node`
  /// is the instance the writer writes (the sample key) or the reader keeps. Throws
  /// std::invalid_argument when `topic` carries another kind already, std::runtime_error when the
  /// middleware refuses an entity.
  virtual std::unique_ptr<StreamWriter> create_writer(const std::string& topic, StreamKind kind,
                                                      const std::string& node) = 0;
  virtual std::unique_ptr<StreamReader> create_reader(const std::string& topic, StreamKind kind,
                                                      const std::string& node, StreamSink& sink) = 0;
  virtual std::unique_ptr<ControlEndpoints> create_control(ControlSink& sink) = 0;
  /// The monitoring stream of `node` (samples carry `fingerprint`), and a reader of every node's.
  virtual std::unique_ptr<MonitorWriter> create_monitor_writer(const std::string& node, std::uint64_t fingerprint) = 0;
  virtual std::unique_ptr<MonitorReader> create_monitor_reader(MonitorSink& sink) = 0;
  /// "<vendor> domain=N partition=P interfaces=[..] peers=[..] ..." (one line).
  virtual std::string describe() const = 0;
};

}  // namespace csc::transport::dds
