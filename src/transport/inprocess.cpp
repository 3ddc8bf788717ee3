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
      : net_(net), topic_(topic), instance_(instance), ring_(cap) {
    net_.topics_[static_cast<std::size_t>(topic_)]->subscribers.push_back(this);
  }
  ~InProcessSubscriber() override {
    auto& subs = net_.topics_[static_cast<std::size_t>(topic_)]->subscribers;
    subs.erase(std::remove(subs.begin(), subs.end(), this), subs.end());
  }
  bool pop(Sample& out) noexcept override { return ring_.pop(out); }
  std::uint64_t dropped() const noexcept override { return dropped_; }
  /// Queues `s`, written by instance `instance`, if this subscriber wants that instance.
  void offer(int instance, const Sample& s) noexcept {
    if (instance_ >= 0 && instance != instance_) return;
    if (!ring_.push(s)) ++dropped_;
  }

 private:
  InProcessNetwork& net_;
  int topic_;
  int instance_;
  SpscRing<Sample> ring_;
  std::uint64_t dropped_ = 0;
};

class InProcessPublisher final : public Publisher {
 public:
  InProcessPublisher(InProcessNetwork& net, int topic, int instance)
      : net_(net), topic_(topic), instance_(instance) {}
  bool publish(const Sample& s) noexcept override {
    if (net_.queue_.push(InProcessNetwork::Queued{topic_, instance_, s})) return true;
    ++dropped_;
    ++net_.dropped_;
    return false;
  }
  std::uint64_t dropped() const noexcept override { return dropped_; }
  std::uint64_t write_errors() const noexcept override { return 0; }  // a queued sample is delivered

 private:
  InProcessNetwork& net_;
  int topic_;
  int instance_;  // the writer node (TopicSpec::node)
  std::uint64_t dropped_ = 0;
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

InProcessNetwork::InProcessNetwork(std::int64_t latency_ns, std::size_t queue_capacity)
    : latency_ns_(latency_ns), queue_(queue_capacity) {}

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
  Queued q;
  while (queue_.pop(q)) {
    q.sample.arrival_ns = now_ns + latency_ns_;
    for (auto* sub : topics_[static_cast<std::size_t>(q.topic)]->subscribers) sub->offer(q.instance, q.sample);
  }
}

std::unique_ptr<Transport> InProcessNetwork::transport_for(const std::string& node) {
  return std::make_unique<InProcessTransport>(*this, node);
}

}  // namespace csc::transport
