// csc-teleop — keyed stream topics on the in-process transport (csc-sim): two writer nodes on
// one topic, subscribers selecting one writer's instance (TopicSpec::instance), an
// instance-less subscriber receiving both (the positive control).
#include <gtest/gtest.h>

#include <cstdint>
#include <memory>
#include <string>
#include <vector>

#include "transport/inprocess.hpp"

namespace {

using namespace csc::transport;

/// Spec of a stream endpoint: `node` writes, `instance` is the writer a reader selects.
TopicSpec keyed_spec(const std::string& topic, StreamKind kind, const std::string& node, const std::string& instance) {
  TopicSpec t;
  t.topic = topic;
  t.kind = kind;
  t.node = node;
  t.instance = instance;
  t.queue_capacity = 1024;
  return t;
}

struct Got {
  std::vector<std::uint64_t> a, b;  // seq of the samples of writer A (source 1), B (source 2)
};

Got drain(Subscriber& s) {
  Got g;
  Sample x;
  while (s.pop(x)) (x.h.source == 1 ? g.a : g.b).push_back(x.h.seq);
  return g;
}

TEST(InProcessKeys, SubscriberReceivesOnlyItsWritersInstance) {
  InProcessNetwork net(/*latency_ns=*/0);
  auto ta = net.transport_for("nodeA");
  auto tb = net.transport_for("nodeB");
  auto tr = net.transport_for("reader");
  const std::string topic = "csc_test_keyed";
  auto pa = ta->make_publisher(keyed_spec(topic, StreamKind::Composite, "nodeA", ""));
  auto pb = tb->make_publisher(keyed_spec(topic, StreamKind::Composite, "nodeB", ""));
  auto sa = tr->make_subscriber(keyed_spec(topic, StreamKind::Composite, "reader", "nodeA"));
  auto sb = tr->make_subscriber(keyed_spec(topic, StreamKind::Composite, "reader", "nodeB"));
  auto all = tr->make_subscriber(keyed_spec(topic, StreamKind::Composite, "reader", ""));
  // A subscriber of a writer that never publishes gets nothing (and is no error).
  auto none = tr->make_subscriber(keyed_spec(topic, StreamKind::Composite, "reader", "nodeC"));

  constexpr std::uint64_t n = 50;
  for (std::uint64_t k = 0; k < n; ++k) {
    Sample s;
    s.h.seq = k;
    s.h.source = 1;
    ASSERT_TRUE(pa->publish(s));
    s.h.source = 2;
    ASSERT_TRUE(pb->publish(s));
    net.deliver(static_cast<std::int64_t>(k) * 1'000'000);
  }
  std::vector<std::uint64_t> seq;
  for (std::uint64_t k = 0; k < n; ++k) seq.push_back(k);
  const Got ga = drain(*sa), gb = drain(*sb), gall = drain(*all), gnone = drain(*none);
  EXPECT_EQ(ga.a, seq);
  EXPECT_TRUE(ga.b.empty());
  EXPECT_EQ(gb.b, seq);
  EXPECT_TRUE(gb.a.empty());
  EXPECT_EQ(gall.a, seq);  // positive control: the topic carries both writers
  EXPECT_EQ(gall.b, seq);
  EXPECT_TRUE(gnone.a.empty() && gnone.b.empty());
  EXPECT_EQ(sa->dropped() + sb->dropped() + all->dropped(), 0u);
}

TEST(InProcessKeys, InstancesAreScopedToTheirTopic) {
  // Same writer node on two topics: a subscriber of nodeA on topic x gets nothing of topic y.
  InProcessNetwork net;
  auto t = net.transport_for("nodeA");
  auto px = t->make_publisher(keyed_spec("x", StreamKind::Force, "nodeA", ""));
  auto py = t->make_publisher(keyed_spec("y", StreamKind::Force, "nodeA", ""));
  auto sx = t->make_subscriber(keyed_spec("x", StreamKind::Force, "r", "nodeA"));
  Sample s;
  s.h.source = 1;
  s.h.seq = 7;
  ASSERT_TRUE(py->publish(s));
  net.deliver(0);
  EXPECT_FALSE(sx->pop(s));
  s.h.seq = 8;
  ASSERT_TRUE(px->publish(s));
  net.deliver(1);
  ASSERT_TRUE(sx->pop(s));
  EXPECT_EQ(s.h.seq, 8u);
}

}  // namespace
