// csc-teleop — the DDS transport on both backends (one typed test suite): round trips of every
// field, the IDL bounds, hand-off rings that never block and count their drops, partitions,
// control (reliable, ordered, bounded, handlers that publish), per-writer topics, teardown.
//
// Every participant is confined to loopback (127.0.0.1, unicast, no multicast, no shared
// memory); each test process uses its own domain and partitions "test-<pid>-<n>". Two
// transports of this process talk over UDP loopback like two nodes do (Fast DDS intraprocess
// delivery off, Cyclone DDS: two domain instances). The backends' own confinement (sockets,
// locators, packets on the wire) is tested in test_dds_confinement.cpp, mixed vendors in
// test_dds_mixed.cpp.
#include <gtest/gtest.h>

#include <atomic>
#include <cstdio>
#include <iostream>
#include <memory>
#include <mutex>
#include <string>
#include <thread>
#include <vector>

#include "support/dds_backends.hpp"
#include "support/dds_control.hpp"
#include "support/raw_fastdds_writer.hpp"
#include "transport/dds/dds_limits.hpp"

namespace {

using namespace csc::transport;
using namespace csc::test;
using namespace std::chrono_literals;

const auto* const g_env = ::testing::AddGlobalTestEnvironment(new ShmEnvironment);

template <typename Backend>
class DdsTransportTest : public ::testing::Test {
 protected:
  using Transport = typename Backend::Transport;
  NetworkSettings settings(const std::string& partition = next_partition()) const {
    return loopback(partition, Backend::kName);
  }
  std::unique_ptr<Transport> make(const NetworkSettings& s, const std::string& name) const {
    return std::make_unique<Transport>(s, name);
  }
  void TearDown() override { EXPECT_TRUE(shm_in_use().empty()) << "a DDS stack maps /dev/shm"; }
};

using Backends = ::testing::Types<FastDdsBackend, CycloneBackend>;
struct BackendNames {
  template <typename T>
  static std::string GetName(int) {
    return std::is_same_v<T, FastDdsBackend> ? "FastDds" : "CycloneDds";
  }
};
TYPED_TEST_SUITE(DdsTransportTest, Backends, BackendNames);

// --- settings --------------------------------------------------------------------------------

TYPED_TEST(DdsTransportTest, InvalidSettingsThrowInvalidArgumentNamingTheValue) {
  using Transport = typename TypeParam::Transport;
  const auto expect_invalid = [](NetworkSettings s, const std::string& needle) {
    try {
      Transport t(s, "csc-test-invalid");
      ADD_FAILURE() << "no exception for '" << needle << "'";
    } catch (const std::invalid_argument& e) {
      EXPECT_NE(std::string(e.what()).find(needle), std::string::npos) << e.what();
    }
  };
  const NetworkSettings good = this->settings();
  for (const std::string bad : {"not-an-ip", "127.0.0.256", "lo", "", "127.0.0.1 ", "::1", "0.0.0.0", "239.255.0.1",
                                "192.0.2.77"}) {
    NetworkSettings s = good;
    s.interfaces = {"127.0.0.1", bad};
    expect_invalid(s, "'" + bad + "'");
  }
  {
    NetworkSettings s = good;
    s.interfaces.clear();
    expect_invalid(s, "interfaces is empty");
  }
  for (int d : {-1, 233, 1000}) {
    NetworkSettings s = good;
    s.domain = d;
    expect_invalid(s, "domain " + std::to_string(d));
  }
  {
    NetworkSettings s = good;
    s.peers = {"127.0.0.1", "peer.example"};
    expect_invalid(s, "'peer.example'");
  }
  {
    NetworkSettings s = good;
    s.partition = "trial*";
    expect_invalid(s, "wildcard");
  }
  {
    NetworkSettings s = good;
    s.backend = std::string(TypeParam::kName) == "fastdds" ? "cyclonedds" : "fastdds";
    expect_invalid(s, s.backend);
  }
  for (int d : {0, 232}) {
    NetworkSettings s = good;
    s.domain = d;
    EXPECT_NO_THROW(Transport::validate(s));
  }
}

TYPED_TEST(DdsTransportTest, DescribeIsOneLineNamingTheBackendDomainPartitionAndAddresses) {
  NetworkSettings s = this->settings();
  s.peers = {"127.0.0.1"};
  auto t = this->make(s, "csc-test-describe");
  const std::string d = t->describe();
  EXPECT_EQ(d.rfind(std::string(TypeParam::kName) + " domain=" + std::to_string(s.domain) + " partition=" + s.partition +
                        " interfaces=[127.0.0.1] peers=[127.0.0.1] ",
                    0),
            0u)
      << d;
  EXPECT_NE(d.find("shm=off"), std::string::npos) << d;
  EXPECT_EQ(d.find('\n'), std::string::npos);
}

// --- streams ---------------------------------------------------------------------------------

TYPED_TEST(DdsTransportTest, CompositeRoundTripKeepsEveryField) {
  const NetworkSettings s = this->settings();
  auto a = this->make(s, "csc-test-a");
  auto b = this->make(s, "csc-test-b");
  auto pub = a->open_publisher(stream_spec("csc_test_composite", StreamKind::Composite, "master"));
  auto sub = b->open_subscriber(stream_spec("csc_test_composite", StreamKind::Composite, "slave", "master"));
  const auto t0 = monotonic_ns();
  ASSERT_TRUE(wait_matched(*pub, *sub)) << "no match within 5 s";
  std::cout << "[ info ] composite match after " << (monotonic_ns() - t0) / 1000 << " us\n";
  round_trip(*pub, *sub, kCompositeShapes, 40);
  EXPECT_EQ(pub->dropped(), 0u);
  EXPECT_EQ(pub->rejected(), 0u);
  EXPECT_EQ(pub->write_errors(), 0u);
  EXPECT_EQ(pub->written(), 40u);
  EXPECT_EQ(sub->dropped(), 0u);
  EXPECT_EQ(sub->rejected(), 0u);
  EXPECT_EQ(sub->foreign(), 0u);
  EXPECT_EQ(sub->received(), 40u);
}

TYPED_TEST(DdsTransportTest, ForceRoundTripKeepsEveryField) {
  const NetworkSettings s = this->settings();
  auto a = this->make(s, "csc-test-a");
  auto b = this->make(s, "csc-test-b");
  auto pub = a->open_publisher(stream_spec("csc_test_force", StreamKind::Force, "operator"));
  auto sub = b->open_subscriber(stream_spec("csc_test_force", StreamKind::Force, "master", "operator"));
  ASSERT_TRUE(wait_matched(*pub, *sub)) << "no match within 5 s";
  std::vector<std::pair<std::uint16_t, std::uint16_t>> shapes;
  for (std::uint16_t n = 0; n <= 16; ++n) shapes.emplace_back(n, 0);
  round_trip(*pub, *sub, shapes, 34);
}

TYPED_TEST(DdsTransportTest, PublishRefusesSamplesBeyondTheWireBounds) {
  auto a = this->make(this->settings(), "csc-test-a");
  auto comp = a->open_publisher(stream_spec("csc_test_composite", StreamKind::Composite, "master"));
  auto force = a->open_publisher(stream_spec("csc_test_force", StreamKind::Force, "master"));
  EXPECT_FALSE(comp->publish(make_sample(0, 17, 0)));   // s holds 16
  EXPECT_FALSE(comp->publish(make_sample(1, 16, 17)));  // 33 values
  EXPECT_FALSE(force->publish(make_sample(2, 17, 0)));  // f holds 16
  EXPECT_FALSE(force->publish(make_sample(3, 4, 1)));   // no room for extras
  EXPECT_EQ(comp->rejected(), 2u);
  EXPECT_EQ(force->rejected(), 2u);
  EXPECT_EQ(comp->dropped(), 0u);
  EXPECT_TRUE(comp->publish(make_sample(4, 16, 16)));
  EXPECT_TRUE(force->publish(make_sample(5, 16, 0)));
  EXPECT_TRUE(wait_until([&] { return comp->written() == 1 && force->written() == 1; }, 2000ms));
}

TYPED_TEST(DdsTransportTest, PublishNeverBlocksWhenTheRingIsFull) {
  const NetworkSettings s = this->settings();
  auto a = this->make(s, "csc-test-a");
  auto b = this->make(s, "csc-test-b");
  auto pub = a->open_publisher(stream_spec("csc_test_composite", StreamKind::Composite, "master", "", 4));
  auto sub = b->open_subscriber(stream_spec("csc_test_composite", StreamKind::Composite, "slave", "master"));
  ASSERT_TRUE(wait_matched(*pub, *sub));
  constexpr int kCalls = 20000;
  const Sample sample = make_sample(1, 16, 16);
  std::vector<std::int64_t> dt(kCalls);
  std::uint64_t ok = 0;
  const auto t0 = monotonic_ns();
  for (int i = 0; i < kCalls; ++i) {
    const auto c0 = monotonic_ns();
    ok += pub->publish(sample) ? 1 : 0;
    dt[static_cast<std::size_t>(i)] = monotonic_ns() - c0;
  }
  const auto total = monotonic_ns() - t0;
  std::sort(dt.begin(), dt.end());
  const auto p999 = dt[static_cast<std::size_t>(kCalls * 0.999)];
  std::cout << "[ info ] " << kCalls << " publish() in " << total / 1000 << " us, p99.9 " << p999 << " ns, max "
            << dt.back() << " ns, accepted " << ok << ", dropped " << pub->dropped() << "\n";
  EXPECT_GT(pub->dropped(), 0u);
  EXPECT_EQ(ok + pub->dropped(), static_cast<std::uint64_t>(kCalls));
  EXPECT_LT(p999, 50'000) << "publish() waited for the sender";
  // A blocking publish would have taken one write (~10 µs) per call: 200 ms or more.
  EXPECT_LT(total, 100'000'000);
  EXPECT_TRUE(wait_until([&] { return pub->written() + pub->write_errors() == ok; }, 3000ms));
}

// network.wan.send_rate_hz: a stream sends at most one sample per interval, the newest; the
// ones a newer sample replaced are counted as skipped and never written.
TYPED_TEST(DdsTransportTest, ASendRateWritesTheNewestSampleOncePerInterval) {
  const NetworkSettings s = this->settings();
  auto a = this->make(s, "csc-test-a");
  auto b = this->make(s, "csc-test-b");
  a->set_stream_send_rate(100);  // one sample per 10 ms
  EXPECT_THROW(a->set_stream_send_rate(-1), std::invalid_argument);
  auto pub = a->open_publisher(stream_spec("csc_test_composite", StreamKind::Composite, "master"));
  auto sub = b->open_subscriber(stream_spec("csc_test_composite", StreamKind::Composite, "slave", "master"));
  ASSERT_TRUE(wait_matched(*pub, *sub));
  constexpr int kSamples = 200;  // 1 kHz for 200 ms
  const auto t0 = monotonic_ns();
  for (int k = 0; k < kSamples; ++k) {
    ASSERT_TRUE(pub->publish(make_sample(static_cast<std::uint64_t>(k), 1, 0)));
    std::this_thread::sleep_until(std::chrono::steady_clock::time_point(std::chrono::nanoseconds(t0 + (k + 1) * 1'000'000)));
  }
  ASSERT_TRUE(wait_until([&] { return pub->written() + pub->skipped() >= kSamples - 1; }, 3000ms));
  std::cout << "[ info ] " << kSamples << " samples at 1 kHz, 100 Hz cap: written " << pub->written() << ", skipped "
            << pub->skipped() << "\n";
  EXPECT_GE(pub->written(), 15u);  // 20 intervals in 200 ms; a slow sender thread writes fewer
  EXPECT_LE(pub->written(), 22u);
  EXPECT_LE(pub->written() + pub->skipped(), static_cast<std::uint64_t>(kSamples));
  ASSERT_TRUE(wait_until([&] { return sub->received() == pub->written(); }, 3000ms));
  Sample out;
  std::uint64_t last = 0;
  int n = 0;
  while (sub->pop(out)) {
    if (n++ > 0) EXPECT_GE(out.h.seq, last + 5) << "two samples closer than the interval";
    last = out.h.seq;
  }
  EXPECT_EQ(static_cast<std::uint64_t>(n), pub->written());
}

TYPED_TEST(DdsTransportTest, SubscriberCountsRingFullDropsAndKeepsTheOldest) {
  const NetworkSettings s = this->settings();
  auto a = this->make(s, "csc-test-a");
  auto b = this->make(s, "csc-test-b");
  auto pub = a->open_publisher(stream_spec("csc_test_force", StreamKind::Force, "master"));
  auto sub = b->open_subscriber(stream_spec("csc_test_force", StreamKind::Force, "slave", "master", 4));
  ASSERT_TRUE(wait_matched(*pub, *sub));
  for (std::uint64_t k = 0; k < 30; ++k) {
    ASSERT_TRUE(pub->publish(make_sample(k, 3, 0)));
    std::this_thread::sleep_for(1ms);
  }
  ASSERT_TRUE(wait_until([&] { return sub->received() == 30; }, 3000ms)) << sub->received();
  EXPECT_EQ(sub->dropped(), 26u);
  Sample out;
  for (std::uint64_t k = 0; k < 4; ++k) {
    ASSERT_TRUE(sub->pop(out));
    EXPECT_EQ(out.h.seq, k);
  }
  EXPECT_FALSE(sub->pop(out));
}

/// A plain Fast DDS writer (the same confined QoS) on the writer's topic sends a sample that
/// fits the IDL (16 + 20 values) but not a Sample (36 > 32), then one with another node's key:
/// the subscriber refuses the first, counts the second as foreign, never hands either over.
TYPED_TEST(DdsTransportTest, SubscriberRefusesSamplesThatDoNotFitAndCountsForeignKeys) {
  const NetworkSettings s = this->settings();
  auto b = this->make(s, "csc-test-b");
  auto sub = b->open_subscriber(stream_spec("csc_test_composite", StreamKind::Composite, "slave", "master"));
  RawFastDdsCompositeWriter raw(loopback(s.partition, "fastdds"), csc::transport::dds::stream_topic("csc_test_composite", "master"));
  ASSERT_TRUE(raw.ok());
  // Best effort: both sides must have matched, or the first write goes nowhere.
  ASSERT_TRUE(wait_until([&] { return raw.matched() >= 1 && sub->matched() >= 1; }, 5000ms));
  ASSERT_TRUE(raw.write("master", 1, 16, 20));  // 36 values: more than kMaxValues
  std::this_thread::sleep_for(20ms);
  ASSERT_TRUE(raw.write("intruder", 2, 4, 4));  // another node's key on master's topic
  std::this_thread::sleep_for(20ms);
  ASSERT_TRUE(raw.write("master", 3, 4, 4));    // positive control
  ASSERT_TRUE(wait_until([&] { return sub->received() >= 1 && sub->rejected() + sub->foreign() >= 2; }, 3000ms))
      << sub->received() << " received, " << sub->rejected() << " rejected, " << sub->foreign() << " foreign";
  EXPECT_EQ(sub->rejected(), 1u);
  EXPECT_EQ(sub->foreign(), 1u);
  Sample out;
  ASSERT_TRUE(sub->pop(out));
  EXPECT_EQ(out.h.seq, 3u);
  EXPECT_EQ(out.n, 4);
  EXPECT_EQ(out.n_extra, 4);
  EXPECT_FALSE(sub->pop(out));
}

TYPED_TEST(DdsTransportTest, PartitionsIsolateTrials) {
  const std::string p = next_partition(), q = next_partition();
  auto a = this->make(this->settings(p), "csc-test-a");
  auto b = this->make(this->settings(p), "csc-test-b");
  auto c = this->make(this->settings(q), "csc-test-c");
  auto pub = a->open_publisher(stream_spec("csc_test_composite", StreamKind::Composite, "master"));
  auto same = b->open_subscriber(stream_spec("csc_test_composite", StreamKind::Composite, "slave", "master"));
  auto other = c->open_subscriber(stream_spec("csc_test_composite", StreamKind::Composite, "slave", "master"));
  ASSERT_TRUE(wait_matched(*pub, *same));
  // C does see A's participant (same domain): only the partition keeps the stream apart.
  ASSERT_TRUE(wait_until(
      [&] {
        for (const auto& peer : c->discovered())
          if (peer.name == "csc-test-a" && peer.alive) return true;
        return false;
      },
      5000ms));
  std::this_thread::sleep_for(200ms);  // give endpoint discovery time to (wrongly) match C
  for (std::uint64_t k = 0; k < 20; ++k) {
    ASSERT_TRUE(pub->publish(make_sample(k, 6, 6)));
    std::this_thread::sleep_for(1ms);
  }
  EXPECT_EQ(receive(*same, 20, 3000ms).size(), 20u);  // positive control
  std::this_thread::sleep_for(300ms);
  Sample out;
  EXPECT_FALSE(other->pop(out));
  EXPECT_EQ(other->received(), 0u);
  EXPECT_EQ(other->matched(), 0);
  EXPECT_EQ(pub->matched(), 1);
}

/// Two writers of one stream kind (nodeA, nodeB: "csc_test_stream"), one reading participant
/// with a port per writer: each port gets its writer's samples, all of them, in order, and no
/// sample of the other writer ever reaches its reader (each writer has its own topic, so the
/// other's samples are not even sent to it).
TYPED_TEST(DdsTransportTest, EachWriterHasItsOwnTopicAndReachesOnlyItsReaders) {
  const NetworkSettings s = this->settings();
  auto wa = this->make(s, "csc-test-wa");
  auto wb = this->make(s, "csc-test-wb");
  auto r = this->make(s, "csc-test-r");
  auto pa = wa->open_publisher(stream_spec("csc_test_stream", StreamKind::Composite, "nodeA", "", 1024));
  auto pb = wb->open_publisher(stream_spec("csc_test_stream", StreamKind::Composite, "nodeB", "", 1024));
  auto sa = r->open_subscriber(stream_spec("csc_test_stream", StreamKind::Composite, "reader", "nodeA", 1024));
  auto sb = r->open_subscriber(stream_spec("csc_test_stream", StreamKind::Composite, "reader", "nodeB", 1024));
  ASSERT_TRUE(wait_matched(*pa, *sa) && wait_matched(*pb, *sb)) << "no match within 5 s";
  std::this_thread::sleep_for(200ms);  // time to (wrongly) match the other writer
  EXPECT_EQ(pa->matched(), 1);
  EXPECT_EQ(sa->matched(), 1);
  constexpr std::uint64_t n = 100;  // more than the keep-last depth
  for (std::uint64_t k = 0; k < n; ++k) {
    Sample a = make_sample(k, 2, 0), b = make_sample(k, 3, 0);
    a.h.source = 1;
    b.h.source = 2;
    ASSERT_TRUE(pa->publish(a));
    ASSERT_TRUE(pb->publish(b));
    std::this_thread::sleep_for(1ms);
  }
  const auto got_a = receive(*sa, n, 3000ms), got_b = receive(*sb, n, 3000ms);
  std::this_thread::sleep_for(100ms);  // a sample of the wrong writer arriving late must show
  ASSERT_EQ(got_a.size(), n);
  ASSERT_EQ(got_b.size(), n);
  for (std::uint64_t k = 0; k < n; ++k) {
    EXPECT_EQ(got_a[k].h.source, 1u);
    EXPECT_EQ(got_a[k].h.seq, k);
    EXPECT_EQ(got_b[k].h.source, 2u);
    EXPECT_EQ(got_b[k].h.seq, k);
  }
  Sample extra;
  EXPECT_FALSE(sa->pop(extra));
  EXPECT_FALSE(sb->pop(extra));
  for (auto* sub : {sa.get(), sb.get()}) {
    EXPECT_EQ(sub->received(), n);
    EXPECT_EQ(sub->foreign(), 0u);
    EXPECT_EQ(sub->instances(), 1);  // one writer, one DDS instance, whatever its seq and stamps
    EXPECT_EQ(sub->dropped(), 0u);
    EXPECT_EQ(sub->rejected(), 0u);
  }
}

TYPED_TEST(DdsTransportTest, EndpointsAreRefusedForBadSpecs) {
  auto a = this->make(this->settings(), "csc-test-a");
  auto pub = a->open_publisher(stream_spec("csc_test_x", StreamKind::Composite, "master"));
  // The same writer's topic with another kind.
  EXPECT_THROW(a->open_subscriber(stream_spec("csc_test_x", StreamKind::Force, "slave", "master")), std::invalid_argument);
  EXPECT_THROW(a->open_publisher(stream_spec("", StreamKind::Force, "master")), std::invalid_argument);
  EXPECT_THROW(a->open_publisher(stream_spec("csc_test_y", StreamKind::Force, "")), std::invalid_argument);
  // A subscriber names the writer it reads (its topic).
  EXPECT_THROW(a->open_subscriber(stream_spec("csc_test_x", StreamKind::Composite, "slave")), std::invalid_argument);
  EXPECT_THROW(a->open_subscriber(stream_spec("csc_test_x", StreamKind::Composite, "slave", std::string(65, 'x'))),
               std::invalid_argument);
  EXPECT_NE(a->open_subscriber(stream_spec("csc_test_x", StreamKind::Composite, "slave", "master")), nullptr);
  EXPECT_NE(a->open_subscriber(stream_spec("csc_test_z", StreamKind::Force, "slave", std::string(64, 'x'))), nullptr);
}

// --- control ---------------------------------------------------------------------------------

TYPED_TEST(DdsTransportTest, StatusAndCommandRoundTripReliablyInOrderWithinTheBounds) {
  const NetworkSettings s = this->settings();
  auto a = this->make(s, "csc-test-a");
  auto b = this->make(s, "csc-test-b");
  auto ca = a->open_control_channel("master");
  auto cb = b->open_control_channel("launcher");
  control_round_trip(*ca, *cb, [&] {
    return ca->status_matched() >= 2 && ca->command_matched() >= 2 && cb->status_matched() >= 2 &&
           cb->command_matched() >= 2;
  });
  EXPECT_EQ(ca->dispatch_dropped() + cb->dispatch_dropped(), 0u);
}

/// Handlers run on the channel's dispatch thread, never inside a middleware callback: they may
/// publish on their own channel and on others. A watchdog ends the process on a deadlock, so
/// the test cannot hang.
void handlers_may_publish(csc::transport::dds::DdsTransport& a, csc::transport::dds::DdsTransport& b) {
  std::atomic<bool> done{false};
  std::thread watchdog([&] {
    for (int i = 0; i < 1500 && !done.load(); ++i) std::this_thread::sleep_for(10ms);
    if (!done.load()) {
      std::fprintf(stderr, "handlers_may_publish: deadlock, aborting\n");
      std::_Exit(3);
    }
  });
  auto ca = a.open_control_channel("master");
  auto cb = b.open_control_channel("launcher");
  std::mutex mu;
  std::vector<std::string> a_seen, b_seen;
  ca->on_status([&](const NodeStatus& st, std::int64_t) {
    {
      std::lock_guard<std::mutex> l(mu);
      a_seen.push_back(st.message);
    }
    if (st.message == "ping") {
      NodeStatus pong;
      pong.message = "pong";
      ca->publish_status(pong);  // A's own reader receives it too
    }
  });
  ca->on_command([&](const TrialCommand& c, std::int64_t) {
    if (c.reason == "status please") {
      NodeStatus st;
      st.message = "on command";
      ca->publish_status(st);
    }
  });
  cb->on_status([&](const NodeStatus& st, std::int64_t) {
    std::lock_guard<std::mutex> l(mu);
    b_seen.push_back(st.message);
  });
  const bool matched = wait_until([&] { return ca->status_matched() >= 2 && cb->command_matched() >= 2; }, 5000ms);
  bool ok = false;
  if (matched) {
    ok = wait_until(
        [&] {
          NodeStatus ping;
          ping.message = "ping";
          ca->publish_status(ping);
          TrialCommand c;
          c.reason = "status please";
          cb->send_command(c);
          return wait_until(
              [&] {
                std::lock_guard<std::mutex> l(mu);
                const auto has = [](const std::vector<std::string>& v, const char* m) {
                  return std::find(v.begin(), v.end(), m) != v.end();
                };
                return has(a_seen, "ping") && has(a_seen, "pong") && has(b_seen, "ping") && has(b_seen, "pong") &&
                       has(b_seen, "on command");
              },
              200ms);
        },
        3000ms);
  }
  ca->on_status(nullptr);
  ca->on_command(nullptr);
  cb->on_status(nullptr);
  done = true;
  watchdog.join();
  EXPECT_TRUE(matched);
  EXPECT_TRUE(ok);
}

TYPED_TEST(DdsTransportTest, HandlersMayPublishFromTheirCallback) {
  const NetworkSettings s = this->settings();
  auto a = this->make(s, "csc-test-a");
  auto b = this->make(s, "csc-test-b");
  handlers_may_publish(*a, *b);
}

// --- lifecycle -------------------------------------------------------------------------------

TYPED_TEST(DdsTransportTest, DestroyingATransportWhileThePeerLivesIsClean) {
  const NetworkSettings s = this->settings();
  auto b = this->make(s, "csc-test-b");
  auto sub = b->open_subscriber(stream_spec("csc_test_force", StreamKind::Force, "slave", "master"));
  auto cb = b->open_control_channel("slave");
  for (int round = 0; round < 2; ++round) {
    auto a = this->make(s, "csc-test-a");
    auto pub = a->open_publisher(stream_spec("csc_test_force", StreamKind::Force, "master"));
    auto ca = a->open_control_channel("master");
    ASSERT_TRUE(wait_matched(*pub, *sub)) << "round " << round;
    std::atomic<bool> run{true};
    std::thread loop([&] {  // keep publishing while A goes away
      for (std::uint64_t k = 0; run.load() && k < 5000; ++k) {
        pub->publish(make_sample(k, 2, 0));
        std::this_thread::sleep_for(1ms);
      }
    });
    EXPECT_GT(receive(*sub, 10, 3000ms).size(), 0u);
    const auto t0 = monotonic_ns();
    a.reset();  // the transport goes first; pub and ca keep the participant alive
    ca.reset();
    run = false;
    loop.join();
    pub.reset();  // last endpoint: the participant is deleted here
    const auto dt = monotonic_ns() - t0;
    EXPECT_LT(dt, 3'000'000'000) << "teardown took " << dt / 1'000'000 << " ms";
    std::cout << "[ info ] round " << round << ": teardown " << dt / 1000 << " us\n";
    EXPECT_TRUE(wait_until([&] { return sub->matched() == 0; }, 5000ms)) << "B still matches A's writer";
    Sample out;
    while (sub->pop(out)) {
    }
  }
}

/// Endpoints of one transport (nodes sharing a process and its participant) exchange samples
/// inside the process: Cyclone DDS always, Fast DDS with intraprocess delivery chosen.
TYPED_TEST(DdsTransportTest, EndpointsOfOneTransportExchangeSamples) {
  struct Restore {
    ~Restore() { FastDdsTransport::set_intraprocess_delivery(false); }
  } restore;
  if constexpr (std::is_same_v<TypeParam, FastDdsBackend>) FastDdsTransport::set_intraprocess_delivery(true);
  const NetworkSettings s = this->settings();
  auto a = this->make(s, "csc-test-a");
  auto pub = a->open_publisher(stream_spec("csc_test_composite", StreamKind::Composite, "master"));
  auto sub = a->open_subscriber(stream_spec("csc_test_composite", StreamKind::Composite, "slave", "master"));
  ASSERT_TRUE(wait_matched(*pub, *sub));
  round_trip(*pub, *sub, kCompositeShapes, 10);
  // And the control handlers of one participant may still publish (Fast DDS: inside write()).
  auto b = this->make(s, "csc-test-b");
  handlers_may_publish(*a, *b);
}

}  // namespace
