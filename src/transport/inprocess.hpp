// csc-teleop — the in-process transport: every node of a trial in one process on a virtual
// clock (csc-sim, tests). Samples published are queued until the simulator calls
// `deliver(now)` (after each node's tick), arriving at `now + latency`. The receiving side
// then applies the same DelayLine as a DDS node. Topics are keyed like the DDS ones: each
// sample carries its writer's instance (TopicSpec::node) and reaches only the subscribers
// whose TopicSpec::instance names that writer (or is empty).
#pragma once

#include <functional>
#include <memory>
#include <string>
#include <vector>

#include "transport/spsc_ring.hpp"
#include "transport/transport.hpp"

namespace csc::transport {

/// The shared "network" of one in-process trial.
class InProcessNetwork {
 public:
  /// `latency_ns`: transport latency added to every arrival (0: ideal network).
  explicit InProcessNetwork(std::int64_t latency_ns = 0, std::size_t queue_capacity = 1 << 14);
  ~InProcessNetwork();
  InProcessNetwork(const InProcessNetwork&) = delete;
  InProcessNetwork& operator=(const InProcessNetwork&) = delete;

  /// Moves every sample published since the last call to the subscribers of its topic.
  void deliver(std::int64_t now_ns) noexcept;
  /// Samples that could not be queued (capacity).
  std::uint64_t dropped() const noexcept { return dropped_; }

  /// A transport view of this network for one node.
  std::unique_ptr<Transport> transport_for(const std::string& node);

 private:
  friend class InProcessTransport;
  friend class InProcessPublisher;
  friend class InProcessSubscriber;
  friend class InProcessControl;
  struct Topic;
  struct Queued {
    int topic;
    int instance;  ///< index of the writer node in instances_
    Sample sample;
  };
  int topic_index(const std::string& name);
  /// Index of writer node `name` (interned on first use, off the loop).
  int instance_index(const std::string& name);

  std::int64_t latency_ns_;
  std::vector<std::unique_ptr<Topic>> topics_;
  std::vector<std::string> instances_;  ///< writer node names seen by make_publisher/subscriber
  SpscRing<Queued> queue_;
  std::uint64_t dropped_ = 0;
  std::vector<class InProcessControl*> controls_;
};

}  // namespace csc::transport
