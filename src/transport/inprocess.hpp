// csc-teleop — the in-process transport: every node of a trial in one process on a virtual
// clock (csc-sim, tests). A published sample is queued at once in the ring of every subscriber
// that wants it, pending until the simulator calls `deliver(now)` (after each node's tick): it
// then arrives at `now + latency`. The receiving side applies the same DelayLine as a DDS
// node. Topics are keyed like the DDS ones: each sample carries its writer's instance
// (TopicSpec::node) and reaches only the subscribers whose TopicSpec::instance names that
// writer (or is empty). One thread drives a network: publishers, deliver and subscribers.
#pragma once

#include <functional>
#include <memory>
#include <string>
#include <vector>

#include "transport/transport.hpp"

namespace csc::transport {

/// The shared "network" of one in-process trial.
class InProcessNetwork {
 public:
  /// `latency_ns`: transport latency added to every arrival (0: ideal network).
  explicit InProcessNetwork(std::int64_t latency_ns = 0);
  ~InProcessNetwork();
  InProcessNetwork(const InProcessNetwork&) = delete;
  InProcessNetwork& operator=(const InProcessNetwork&) = delete;

  /// Makes every sample published since the last call arrive (visible to pop) at now + latency.
  void deliver(std::int64_t now_ns) noexcept;
  /// Samples a subscriber could not queue (its ring full).
  std::uint64_t dropped() const noexcept { return dropped_; }

  /// A transport view of this network for one node.
  std::unique_ptr<Transport> transport_for(const std::string& node);

 private:
  friend class InProcessTransport;
  friend class InProcessPublisher;
  friend class InProcessSubscriber;
  friend class InProcessControl;
  struct Topic;
  int topic_index(const std::string& name);
  /// Index of writer node `name` (interned on first use, off the loop).
  int instance_index(const std::string& name);

  std::int64_t latency_ns_;
  std::vector<std::unique_ptr<Topic>> topics_;
  std::vector<std::string> instances_;  ///< writer node names seen by make_publisher/subscriber
  /// Subscribers holding samples not yet delivered (capacity reserved: never allocates).
  std::vector<class InProcessSubscriber*> pending_;
  std::size_t subscribers_ = 0;
  std::uint64_t dropped_ = 0;
  std::vector<class InProcessControl*> controls_;
};

}  // namespace csc::transport
