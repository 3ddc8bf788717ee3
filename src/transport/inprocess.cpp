#include "transport/inprocess.hpp"

#include <algorithm>

#include "transport/text_checks.hpp"

namespace csc::transport {

struct InProcessNetwork::Topic {
  std::string name;
  std::vector<class InProcessSubscriber*> subscribers;
};

class InProcessSubscriber final : public Subscriber {
 public:
  /// `instance`: the writer whose samples this subscriber receives, −1: every writer.
  InProcessSubscriber(InProcessNetwork& net, int topic, int instance, std::size_t cap)
      : net_(net), topic_(topic), instance_(instance), cap_(cap < 1 ? 1 : cap), slots_(uninitialized_array<Sample>(cap_)) {
    net_.topics_[static_cast<std::size_t>(topic_)]->subscribers.push_back(this);
    net_.pending_.reserve(++net_.subscribers_);
  }
  ~InProcessSubscriber() override {
    auto& subs = net_.topics_[static_cast<std::size_t>(topic_)]->subscribers;
    subs.erase(std::remove(subs.begin(), subs.end(), this), subs.end());
    auto& p = net_.pending_;
    p.erase(std::remove(p.begin(), p.end(), this), p.end());
    --net_.subscribers_;
  }
  bool pop(Sample& out) noexcept override {
    if (arrived_ == 0) return false;
    copy_sample(out, slots_[first_]);
    first_ = first_ + 1 == cap_ ? 0 : first_ + 1;
    --arrived_;
    if (--queued_ == 0) first_ = 0;  // an empty ring restarts at slot 0: the few slots in use stay in cache
    return true;
  }
  std::uint64_t dropped() const noexcept override { return dropped_; }
  /// Queues `s`, written by instance `instance`, if this subscriber wants that instance; it
  /// arrives at the next deliver().
  void offer(int instance, const Sample& s) noexcept {
    if (instance_ >= 0 && instance != instance_) return;
    if (queued_ == cap_) {
      ++dropped_;
      ++net_.dropped_;
      return;
    }
    copy_sample_used(slot(queued_++), s);
    if (!pending_) {
      pending_ = true;
      net_.pending_.push_back(this);  // capacity reserved for every subscriber
    }
  }
  /// The samples offered since the last call arrive now.
  void deliver(std::int64_t arrival_ns) noexcept {
    for (std::size_t i = arrived_; i < queued_; ++i) slot(i).arrival_ns = arrival_ns;
    arrived_ = queued_;
    pending_ = false;
  }

 private:
  Sample& slot(std::size_t i) noexcept {
    const std::size_t k = first_ + i;
    return slots_[k < cap_ ? k : k - cap_];
  }

  InProcessNetwork& net_;
  int topic_;
  int instance_;
  std::size_t cap_;
  std::unique_ptr<Sample[], FreeDeleter<Sample>> slots_;  // written before read
  std::size_t first_ = 0;    // oldest queued sample
  std::size_t queued_ = 0;   // samples in the ring, arrived first
  std::size_t arrived_ = 0;  // of which arrived (visible to pop)
  bool pending_ = false;     // listed in the network's pending_
  std::uint64_t dropped_ = 0;
};

class InProcessPublisher final : public Publisher {
 public:
  InProcessPublisher(InProcessNetwork& net, int topic, int instance)
      : net_(net), topic_(topic), instance_(instance) {}
  bool publish(const Sample& s) noexcept override {
    for (auto* sub : net_.topics_[static_cast<std::size_t>(topic_)]->subscribers) sub->offer(instance_, s);
    return true;
  }
  std::uint64_t dropped() const noexcept override { return 0; }        // subscribers count their drops
  std::uint64_t write_errors() const noexcept override { return 0; }  // a queued sample is delivered

 private:
  InProcessNetwork& net_;
  int topic_;
  int instance_;  // the writer node (TopicSpec::node)
};

class InProcessControl final : public ControlChannel {
 public:
  InProcessControl(InProcessNetwork& net, std::string node) : net_(net), node_(std::move(node)) {
    net_.controls_.push_back(this);
  }
  ~InProcessControl() override {
    auto& c = net_.controls_;
    c.erase(std::remove(c.begin(), c.end(), this), c.end());
  }
  // Receivers see what a DDS backend hands them: the text checked (text_checks.hpp).
  void publish_status(const NodeStatus& s) override {
    NodeStatus clean = s;
    sanitize(clean);
    for (auto* c : net_.controls_)
      if (c != this && c->status_) c->status_(clean, clean.stamp_ns + net_.latency_ns_);
  }
  void send_command(const TrialCommand& cmd) override {
    TrialCommand clean = cmd;
    sanitize(clean);
    for (auto* c : net_.controls_)
      if (c != this && c->command_) c->command_(clean, clean.stamp_ns + net_.latency_ns_);
  }
  void on_status(std::function<void(const NodeStatus&, std::int64_t)> h) override { status_ = std::move(h); }
  void on_command(std::function<void(const TrialCommand&, std::int64_t)> h) override { command_ = std::move(h); }

 private:
  InProcessNetwork& net_;
  std::string node_;
  std::function<void(const NodeStatus&, std::int64_t)> status_;
  std::function<void(const TrialCommand&, std::int64_t)> command_;
};

class InProcessTransport final : public Transport {
 public:
  InProcessTransport(InProcessNetwork& net, std::string node) : net_(net), node_(std::move(node)) {}
  std::unique_ptr<Publisher> make_publisher(const TopicSpec& spec) override {
    return std::make_unique<InProcessPublisher>(net_, net_.topic_index(spec.topic),
                                                net_.instance_index(spec.node));
  }
  std::unique_ptr<Subscriber> make_subscriber(const TopicSpec& spec) override {
    const int instance = spec.instance.empty() ? -1 : net_.instance_index(spec.instance);
    return std::make_unique<InProcessSubscriber>(net_, net_.topic_index(spec.topic), instance,
                                                 spec.queue_capacity);
  }
  std::unique_ptr<ControlChannel> make_control_channel(const std::string& node) override {
    return std::make_unique<InProcessControl>(net_, node);
  }
  std::string describe() const override {
    return "inprocess latency=" + std::to_string(net_.latency_ns_) + "ns";
  }

 private:
  InProcessNetwork& net_;
  std::string node_;
};

InProcessNetwork::InProcessNetwork(std::int64_t latency_ns) : latency_ns_(latency_ns) {}

InProcessNetwork::~InProcessNetwork() = default;

int InProcessNetwork::topic_index(const std::string& name) {
  for (std::size_t i = 0; i < topics_.size(); ++i)
    if (topics_[i]->name == name) return static_cast<int>(i);
  topics_.push_back(std::make_unique<Topic>());
  topics_.back()->name = name;
  return static_cast<int>(topics_.size() - 1);
}

int InProcessNetwork::instance_index(const std::string& name) {
  for (std::size_t i = 0; i < instances_.size(); ++i)
    if (instances_[i] == name) return static_cast<int>(i);
  instances_.push_back(name);
  return static_cast<int>(instances_.size() - 1);
}

void InProcessNetwork::deliver(std::int64_t now_ns) noexcept {
  for (auto* sub : pending_) sub->deliver(now_ns + latency_ns_);
  pending_.clear();
}

std::unique_ptr<Transport> InProcessNetwork::transport_for(const std::string& node) {
  return std::make_unique<InProcessTransport>(*this, node);
}

}  // namespace csc::transport
