// csc-teleop — Fast DDS transport: round trips, partitions, control, drops, confinement.
//
// Every participant here is confined to loopback (the transport's own QoS: UDPv4 whitelisted to
// 127.0.0.1, unicast locators, unicast initial peers, no multicast, no SHM, no data sharing).
// Each test process uses its own domain (10..99 from the pid) and partitions "test-<pid>-<n>".
// The transport keeps Fast DDS intraprocess delivery off, so two participants of this process
// talk over UDP loopback like two nodes do (IntraprocessDeliveryAlsoWorks turns it on).
#include <dirent.h>
#include <unistd.h>

#include <algorithm>
#include <atomic>
#include <chrono>
#include <cstdio>
#include <fstream>
#include <iostream>
#include <map>
#include <memory>
#include <mutex>
#include <set>
#include <sstream>
#include <stdexcept>
#include <string>
#include <thread>
#include <vector>

#include <fastdds/dds/domain/DomainParticipant.hpp>
#include <fastdds/dds/domain/DomainParticipantFactory.hpp>
#include <fastdds/dds/publisher/DataWriter.hpp>
#include <fastdds/dds/publisher/Publisher.hpp>
#include <fastdds/dds/topic/Topic.hpp>
#include <fastdds/dds/topic/TypeSupport.hpp>
#include <fastrtps/xmlparser/XMLProfileManager.h>
#include <gtest/gtest.h>

#include "csc_msgs.h"
#include "csc_msgsPubSubTypes.h"
#include "support/keyed_topics.hpp"
#include "transport/fastdds/fastdds_qos.hpp"
#include "transport/fastdds/fastdds_transport.hpp"

namespace {

using namespace csc::transport;
using namespace std::chrono_literals;
namespace detail = csc::transport::fastdds_detail;

int test_domain() { return 10 + static_cast<int>(::getpid() % 90); }

std::string next_partition() {
  static int n = 0;
  return "test-" + std::to_string(::getpid()) + "-" + std::to_string(n++);
}

NetworkSettings loopback(const std::string& partition) {
  NetworkSettings s;
  s.backend = "fastdds";
  s.domain = test_domain();
  s.partition = partition;
  s.interfaces = {"127.0.0.1"};
  s.peers = {};
  s.shared_memory = false;
  return s;
}

/// Polls `pred` every 2 ms for at most `timeout`.
template <typename Pred>
bool wait_until(Pred pred, std::chrono::milliseconds timeout) {
  const auto end = std::chrono::steady_clock::now() + timeout;
  while (std::chrono::steady_clock::now() < end) {
    if (pred()) return true;
    std::this_thread::sleep_for(2ms);
  }
  return pred();
}

// --- /dev/shm hygiene ------------------------------------------------------------------------

std::mutex g_prefix_mu;
std::set<std::string> g_guid_prefixes;  // of every participant this process created

void remember(const FastDdsTransport& t) {
  const std::string guid = t.participant_info().guid;
  std::lock_guard<std::mutex> lock(g_prefix_mu);
  g_guid_prefixes.insert(guid.substr(0, guid.find('|')));
}

/// /dev/shm entries Fast DDS would have created for our participants: SHM port files of our
/// domain's ports and data-sharing segments of our GUID prefixes.
std::vector<std::string> our_shm_files() {
  std::vector<std::string> out;
  std::set<std::string> prefixes;
  {
    std::lock_guard<std::mutex> lock(g_prefix_mu);
    prefixes = g_guid_prefixes;
  }
  const int d = test_domain();
  DIR* dir = ::opendir("/dev/shm");
  if (dir == nullptr) return out;
  while (dirent* e = ::readdir(dir)) {
    const std::string name = e->d_name;
    bool ours = false;
    for (const auto& p : prefixes)
      ours = ours || name.rfind("fast_datasharing_" + p, 0) == 0;
    for (int port = 7400 + 250 * d; port < 7400 + 250 * (d + 1) && !ours; ++port) {
      const std::string tag = "fastrtps_port" + std::to_string(port);
      for (const std::string& pre : {tag, "sem." + tag}) {
        if (name.rfind(pre, 0) == 0 &&
            (name.size() == pre.size() || name[pre.size()] == '_'))
          ours = true;
      }
    }
    if (ours) out.push_back(name);
  }
  ::closedir(dir);
  return out;
}

void remove_our_shm_files() {
  for (const auto& f : our_shm_files()) std::remove(("/dev/shm/" + f).c_str());
}

/// Files under /dev/shm this process has open or mapped.
std::vector<std::string> shm_in_use() {
  std::vector<std::string> out;
  std::ifstream maps("/proc/self/maps");
  for (std::string line; std::getline(maps, line);)
    if (line.find("/dev/shm/") != std::string::npos) out.push_back(line);
  if (DIR* dir = ::opendir("/proc/self/fd")) {
    while (dirent* e = ::readdir(dir)) {
      char buf[512];
      const std::string p = std::string("/proc/self/fd/") + e->d_name;
      const ssize_t n = ::readlink(p.c_str(), buf, sizeof(buf) - 1);
      if (n <= 0) continue;
      const std::string target(buf, static_cast<std::size_t>(n));
      if (target.rfind("/dev/shm/", 0) == 0) out.push_back(target);
    }
    ::closedir(dir);
  }
  return out;
}

class Environment final : public ::testing::Environment {
 public:
  void SetUp() override { remove_our_shm_files(); }
  void TearDown() override {
    const auto left = our_shm_files();
    remove_our_shm_files();
    EXPECT_TRUE(left.empty()) << "Fast DDS left /dev/shm files: " << left.size();
  }
};
const auto* const g_env = ::testing::AddGlobalTestEnvironment(new Environment);

// --- helpers ---------------------------------------------------------------------------------

std::unique_ptr<FastDdsTransport> make_transport(const NetworkSettings& s, const std::string& name) {
  auto t = std::make_unique<FastDdsTransport>(s, name);
  remember(*t);
  return t;
}

TopicSpec spec(const std::string& topic, StreamKind kind, const std::string& node,
               std::uint32_t source, std::size_t capacity = 256) {
  TopicSpec t;
  t.topic = topic;
  t.kind = kind;
  t.node = node;
  t.source = source;
  t.queue_capacity = capacity;
  return t;
}

Sample make_sample(std::uint64_t k, std::uint16_t n, std::uint16_t n_extra) {
  Sample s;
  s.h.fingerprint = 0xDEADBEEFCAFEF00Dull + k;
  s.h.incarnation = 0x0123456789ABCDEFull ^ k;
  s.h.seq = k;
  s.h.stamp_ns = monotonic_ns();
  s.h.echo_stamp_ns = -static_cast<std::int64_t>(k + 1) * 1000 - 7;
  s.h.echo_hold_ns = static_cast<std::int64_t>(k) * 3 + 1;
  s.h.source = 0xFFFFFFF0u + static_cast<std::uint32_t>(k % 8);
  s.n = n;
  s.n_extra = n_extra;
  // Only the values that fit are written: a sample claiming more (to test refusals) must not
  // write past the array.
  for (std::size_t i = 0; i < std::min<std::size_t>(std::size_t{n} + n_extra, kMaxValues); ++i)
    s.v[i] = static_cast<double>(k) * 100.0 + static_cast<double>(i) + 0.25 - (i % 2 ? 1e9 : 0.0);
  return s;
}

void expect_same(const Sample& sent, const Sample& got) {
  EXPECT_EQ(got.h.fingerprint, sent.h.fingerprint);
  EXPECT_EQ(got.h.incarnation, sent.h.incarnation);
  EXPECT_EQ(got.h.seq, sent.h.seq);
  EXPECT_EQ(got.h.stamp_ns, sent.h.stamp_ns);
  EXPECT_EQ(got.h.echo_stamp_ns, sent.h.echo_stamp_ns);
  EXPECT_EQ(got.h.echo_hold_ns, sent.h.echo_hold_ns);
  EXPECT_EQ(got.h.source, sent.h.source);
  ASSERT_EQ(got.n, sent.n);
  ASSERT_EQ(got.n_extra, sent.n_extra);
  for (std::size_t i = 0; i < kMaxValues; ++i) {
    if (i < std::size_t{sent.n} + sent.n_extra)
      EXPECT_EQ(got.v[i], sent.v[i]) << "value " << i << " of seq " << sent.h.seq;
    else
      EXPECT_EQ(got.v[i], 0.0) << "value " << i << " beyond n+n_extra";
  }
  EXPECT_GE(got.arrival_ns, sent.h.stamp_ns);
  EXPECT_LE(got.arrival_ns, monotonic_ns());
}

/// Pops until `count` samples arrived or `timeout` passed.
std::vector<Sample> receive(Subscriber& sub, std::size_t count, std::chrono::milliseconds timeout) {
  std::vector<Sample> out;
  Sample s;
  wait_until(
      [&] {
        while (sub.pop(s)) out.push_back(s);
        return out.size() >= count;
      },
      timeout);
  return out;
}

bool wait_matched(FastDdsPublisher& p, FastDdsSubscriber& s, int n = 1) {
  return wait_until([&] { return p.matched() >= n && s.matched() >= n; }, 5000ms);
}

bool locators_are_loopback_unicast(const std::vector<FastDdsLocator>& v) {
  if (v.empty()) return false;
  return std::all_of(v.begin(), v.end(), [](const FastDdsLocator& l) {
    return l.kind == "UDPv4" && l.address == "127.0.0.1" && !l.multicast;
  });
}

class FastDds : public ::testing::Test {
 protected:
  void TearDown() override {
    // Entities of the test are gone by now: nothing of Fast DDS may stay mapped in /dev/shm.
    EXPECT_TRUE(shm_in_use().empty());
  }
};

// --- settings --------------------------------------------------------------------------------

TEST(FastDdsSettings, InvalidSettingsThrowInvalidArgument) {
  const auto expect_invalid = [](NetworkSettings s, const std::string& needle) {
    try {
      FastDdsTransport t(s, "csc-test-invalid");
      ADD_FAILURE() << "no exception for '" << needle << "'";
    } catch (const std::invalid_argument& e) {
      EXPECT_NE(std::string(e.what()).find(needle), std::string::npos) << e.what();
    }
  };
  const NetworkSettings good = loopback(next_partition());
  for (const std::string bad : {"not-an-ip", "127.0.0.256", "lo", "", "127.0.0.1 ", "::1",
                                "0.0.0.0", "239.255.0.1", "192.0.2.77"}) {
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
    s.backend = "cyclonedds";
    expect_invalid(s, "cyclonedds");
  }
  for (int d : {0, 232}) {
    NetworkSettings s = good;
    s.domain = d;
    EXPECT_NO_THROW(FastDdsTransport::validate(s));
  }
}

TEST_F(FastDds, DescribeIsOneLine) {
  NetworkSettings s = loopback(next_partition());
  s.peers = {"127.0.0.1"};
  auto t = make_transport(s, "csc-test-describe");
  EXPECT_EQ(t->describe(), "fastdds domain=" + std::to_string(s.domain) + " partition=" +
                               s.partition + " interfaces=[127.0.0.1] peers=[127.0.0.1] shm=off");
}

// --- streams ---------------------------------------------------------------------------------

TEST_F(FastDds, CompositeRoundTripKeepsEveryField) {
  const NetworkSettings s = loopback(next_partition());
  auto a = make_transport(s, "csc-test-a");
  auto b = make_transport(s, "csc-test-b");
  auto pub = a->open_publisher(spec("csc_test_composite", StreamKind::Composite, "master", 0));
  auto sub = b->open_subscriber(spec("csc_test_composite", StreamKind::Composite, "slave", 1));
  const auto t0 = monotonic_ns();
  ASSERT_TRUE(wait_matched(*pub, *sub)) << "no match within 5 s";
  std::cout << "[ info ] composite match after " << (monotonic_ns() - t0) / 1000 << " us\n";

  const std::uint16_t shapes[][2] = {{6, 0}, {16, 16}, {0, 0}, {3, 29}, {1, 12}};
  std::vector<Sample> sent;
  for (std::uint64_t k = 0; k < 40; ++k) {
    const auto& sh = shapes[k % 5];
    sent.push_back(make_sample(k, sh[0], sh[1]));
    ASSERT_TRUE(pub->publish(sent.back()));
    std::this_thread::sleep_for(1ms);
  }
  const auto got = receive(*sub, sent.size(), 3000ms);
  ASSERT_EQ(got.size(), sent.size());
  for (std::size_t i = 0; i < got.size(); ++i) expect_same(sent[i], got[i]);
  EXPECT_EQ(pub->dropped(), 0u);
  EXPECT_EQ(pub->rejected(), 0u);
  EXPECT_EQ(pub->write_errors(), 0u);
  EXPECT_EQ(pub->written(), sent.size());
  EXPECT_EQ(sub->dropped(), 0u);
  EXPECT_EQ(sub->rejected(), 0u);
  EXPECT_EQ(sub->received(), sent.size());
}

TEST_F(FastDds, ForceRoundTripKeepsEveryField) {
  const NetworkSettings s = loopback(next_partition());
  auto a = make_transport(s, "csc-test-a");
  auto b = make_transport(s, "csc-test-b");
  auto pub = a->open_publisher(spec("csc_test_force", StreamKind::Force, "operator", 2));
  auto sub = b->open_subscriber(spec("csc_test_force", StreamKind::Force, "master", 0));
  ASSERT_TRUE(wait_matched(*pub, *sub)) << "no match within 5 s";
  std::vector<Sample> sent;
  for (std::uint64_t k = 0; k < 34; ++k) {
    sent.push_back(make_sample(k, static_cast<std::uint16_t>(k % 17), 0));
    ASSERT_TRUE(pub->publish(sent.back()));
    std::this_thread::sleep_for(1ms);
  }
  const auto got = receive(*sub, sent.size(), 3000ms);
  ASSERT_EQ(got.size(), sent.size());
  for (std::size_t i = 0; i < got.size(); ++i) expect_same(sent[i], got[i]);
}

TEST_F(FastDds, PublishRefusesSamplesBeyondTheWireBounds) {
  const NetworkSettings s = loopback(next_partition());
  auto a = make_transport(s, "csc-test-a");
  auto comp = a->open_publisher(spec("csc_test_composite", StreamKind::Composite, "master", 0));
  auto force = a->open_publisher(spec("csc_test_force", StreamKind::Force, "master", 0));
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

TEST_F(FastDds, PublishNeverBlocksWhenTheRingIsFull) {
  const NetworkSettings s = loopback(next_partition());
  auto a = make_transport(s, "csc-test-a");
  auto b = make_transport(s, "csc-test-b");
  auto pub = a->open_publisher(spec("csc_test_composite", StreamKind::Composite, "master", 0, 4));
  auto sub = b->open_subscriber(spec("csc_test_composite", StreamKind::Composite, "slave", 1));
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
  std::cout << "[ info ] " << kCalls << " publish() in " << total / 1000 << " us, p99.9 "
            << p999 << " ns, max " << dt.back() << " ns, accepted " << ok << ", dropped "
            << pub->dropped() << "\n";
  EXPECT_GT(pub->dropped(), 0u);
  EXPECT_EQ(ok + pub->dropped(), static_cast<std::uint64_t>(kCalls));
  EXPECT_LT(p999, 50'000) << "publish() waited for the sender";
  // A blocking publish would have taken one write() (~10 µs) per call: 200 ms or more.
  EXPECT_LT(total, 100'000'000);
  EXPECT_TRUE(wait_until([&] { return pub->written() + pub->write_errors() == ok; }, 3000ms));
}

TEST_F(FastDds, SubscriberCountsRingFullDrops) {
  const NetworkSettings s = loopback(next_partition());
  auto a = make_transport(s, "csc-test-a");
  auto b = make_transport(s, "csc-test-b");
  auto pub = a->open_publisher(spec("csc_test_force", StreamKind::Force, "master", 0));
  auto sub = b->open_subscriber(spec("csc_test_force", StreamKind::Force, "slave", 1, 4));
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
    EXPECT_EQ(out.h.seq, k);  // the oldest are kept, the newest refused
  }
  EXPECT_FALSE(sub->pop(out));
}

/// A plain Fast DDS writer (same confined QoS) sending CompositeSamples that do not fit a
/// Sample: the transport must refuse them, never hand over a truncated one.
TEST_F(FastDds, SubscriberRefusesSamplesThatDoNotFit) {
  namespace dds = eprosima::fastdds::dds;
  const NetworkSettings s = loopback(next_partition());
  auto b = make_transport(s, "csc-test-b");
  auto sub = b->open_subscriber(spec("csc_test_composite", StreamKind::Composite, "slave", 1));

  const int id = detail::acquire_participant_id(s.domain, s.interfaces);
  auto* factory = dds::DomainParticipantFactory::get_instance();
  dds::DomainParticipant* p =
      factory->create_participant(static_cast<dds::DomainId_t>(s.domain),
                                  detail::participant_qos(s, "csc-test-raw", id));
  ASSERT_NE(p, nullptr);
  {
    const std::string guid = [&] {
      std::ostringstream os;
      os << p->guid().guidPrefix;
      return os.str();
    }();
    std::lock_guard<std::mutex> lock(g_prefix_mu);
    g_guid_prefixes.insert(guid);
  }
  dds::TypeSupport ts(new csc::msg::CompositeSamplePubSubType());
  ts.register_type(p);
  dds::Topic* topic = p->create_topic("csc_test_composite", ts.get_type_name(), dds::TOPIC_QOS_DEFAULT);
  dds::Publisher* dp = p->create_publisher(detail::publisher_qos(s.partition));
  dds::DataWriter* w = dp->create_datawriter(topic, detail::stream_writer_qos());
  ASSERT_NE(w, nullptr);
  // Best effort: both sides must have matched, or the first write goes nowhere.
  const bool matched = wait_until(
      [&] {
        dds::PublicationMatchedStatus st;
        w->get_publication_matched_status(st);
        return st.current_count >= 1 && sub->matched() >= 1;
      },
      5000ms);

  csc::msg::CompositeSample m;
  m.node("raw");
  m.h().seq(1);
  m.s().assign(16, 1.0);
  m.state().assign(20, 2.0);  // 36 values: more than kMaxValues
  const bool wrote_big = matched && w->write(&m);
  std::this_thread::sleep_for(20ms);
  m.h().seq(2);
  m.s().assign(4, 3.0);
  m.state().assign(4, 4.0);  // positive control
  const bool wrote_ok = matched && w->write(&m);
  const bool got_both = wait_until([&] { return sub->received() >= 2; }, 3000ms);

  p->delete_contained_entities();
  factory->delete_participant(p);
  detail::release_participant_id(s.domain, id);

  ASSERT_TRUE(matched);
  ASSERT_TRUE(wrote_big && wrote_ok);
  ASSERT_TRUE(got_both) << sub->received();
  EXPECT_EQ(sub->rejected(), 1u);
  Sample out;
  ASSERT_TRUE(sub->pop(out));
  EXPECT_EQ(out.h.seq, 2u);
  EXPECT_EQ(out.n, 4);
  EXPECT_EQ(out.n_extra, 4);
  EXPECT_FALSE(sub->pop(out));
}

TEST_F(FastDds, PartitionsIsolateTrials) {
  const NetworkSettings p = loopback(next_partition());
  const NetworkSettings q = loopback(next_partition());
  auto a = make_transport(p, "csc-test-a");
  auto b = make_transport(p, "csc-test-b");
  auto c = make_transport(q, "csc-test-c");
  auto pub = a->open_publisher(spec("csc_test_composite", StreamKind::Composite, "master", 0));
  auto same = b->open_subscriber(spec("csc_test_composite", StreamKind::Composite, "slave", 1));
  auto other = c->open_subscriber(spec("csc_test_composite", StreamKind::Composite, "slave", 1));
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

// --- control ---------------------------------------------------------------------------------

TEST_F(FastDds, StatusAndCommandRoundTrip) {
  const NetworkSettings s = loopback(next_partition());
  auto a = make_transport(s, "csc-test-a");
  auto b = make_transport(s, "csc-test-b");
  auto ca = a->open_control_channel("master");
  auto cb = b->open_control_channel("launcher");

  std::mutex mu;
  std::vector<std::pair<NodeStatus, std::int64_t>> b_status;
  std::vector<std::pair<TrialCommand, std::int64_t>> b_cmd, a_cmd;
  cb->on_status([&](const NodeStatus& st, std::int64_t t) {
    std::lock_guard<std::mutex> l(mu);
    b_status.emplace_back(st, t);
  });
  cb->on_command([&](const TrialCommand& c, std::int64_t t) {
    std::lock_guard<std::mutex> l(mu);
    b_cmd.emplace_back(c, t);
  });
  ca->on_command([&](const TrialCommand& c, std::int64_t t) {
    std::lock_guard<std::mutex> l(mu);
    a_cmd.emplace_back(c, t);
  });
  // Each writer matches its own participant's reader and the peer's.
  ASSERT_TRUE(wait_until(
      [&] {
        return ca->status_matched() >= 2 && ca->command_matched() >= 2 &&
               cb->status_matched() >= 2 && cb->command_matched() >= 2;
      },
      5000ms));

  NodeStatus st;
  st.node = "master";
  st.role = "master";
  st.fingerprint = 0xFEEDFACE12345678ull;
  st.incarnation = 77;
  st.state = NodeState::Ready;
  st.stamp_ns = monotonic_ns();
  st.trial_time_s = 12.5;
  st.ticks = 123456789;
  st.overruns = 3;
  st.rate_hz = 999.75;
  st.period_error_p99_us = 12.25;
  st.latency_ms = 0.5;
  st.position = {0.1, -0.2, 0.3};
  st.message = "all good";
  const auto before = monotonic_ns();
  ca->publish_status(st);

  TrialCommand cmd;
  cmd.from = "master";
  cmd.kind = CommandKind::Start;
  cmd.fingerprint = st.fingerprint;
  cmd.stamp_ns = monotonic_ns();
  cmd.start_delay_ns = 250'000'000;
  cmd.reason = "go";
  ca->send_command(cmd);

  ASSERT_TRUE(wait_until(
      [&] {
        std::lock_guard<std::mutex> l(mu);
        return !b_status.empty() && !b_cmd.empty();
      },
      3000ms));
  {
    std::lock_guard<std::mutex> l(mu);
    const auto& [g, t] = b_status.front();
    EXPECT_EQ(g.node, st.node);
    EXPECT_EQ(g.role, st.role);
    EXPECT_EQ(g.fingerprint, st.fingerprint);
    EXPECT_EQ(g.incarnation, st.incarnation);
    EXPECT_EQ(g.state, st.state);
    EXPECT_EQ(g.stamp_ns, st.stamp_ns);
    EXPECT_EQ(g.trial_time_s, st.trial_time_s);
    EXPECT_EQ(g.ticks, st.ticks);
    EXPECT_EQ(g.overruns, st.overruns);
    EXPECT_EQ(g.rate_hz, st.rate_hz);
    EXPECT_EQ(g.period_error_p99_us, st.period_error_p99_us);
    EXPECT_EQ(g.latency_ms, st.latency_ms);
    EXPECT_EQ(g.position, st.position);
    EXPECT_EQ(g.message, st.message);
    EXPECT_GE(t, before);
    EXPECT_LE(t, monotonic_ns());
    const auto& [gc, tc] = b_cmd.front();
    EXPECT_EQ(gc.from, cmd.from);
    EXPECT_EQ(gc.kind, cmd.kind);
    EXPECT_EQ(gc.fingerprint, cmd.fingerprint);
    EXPECT_EQ(gc.stamp_ns, cmd.stamp_ns);
    EXPECT_EQ(gc.start_delay_ns, cmd.start_delay_ns);
    EXPECT_EQ(gc.reason, cmd.reason);
    EXPECT_GE(tc, before);
    b_status.clear();
  }

  // Reverse direction, reliable and in order; an empty `from` is the channel's node.
  for (int i = 0; i < 10; ++i) {
    TrialCommand c;
    c.kind = i == 9 ? CommandKind::Stop : CommandKind::EmergencyStop;
    c.stamp_ns = i;
    c.reason = "r" + std::to_string(i);
    cb->send_command(c);
  }
  ASSERT_TRUE(wait_until(
      [&] {
        std::lock_guard<std::mutex> l(mu);
        return a_cmd.size() >= 11;  // its own Start + B's 10
      },
      3000ms));
  {
    std::lock_guard<std::mutex> l(mu);
    std::vector<TrialCommand> from_b;
    for (const auto& [c, t] : a_cmd)
      if (c.from == "launcher") from_b.push_back(c);
    ASSERT_EQ(from_b.size(), 10u);
    for (int i = 0; i < 10; ++i) {
      EXPECT_EQ(from_b[static_cast<std::size_t>(i)].stamp_ns, i);
      EXPECT_EQ(from_b[static_cast<std::size_t>(i)].reason, "r" + std::to_string(i));
    }
    EXPECT_EQ(from_b.back().kind, CommandKind::Stop);
  }

  // Bounds: 20 positions arrive as 16; an empty node is the channel's node.
  NodeStatus big;
  big.position.assign(20, 1.5);
  ca->publish_status(big);
  ASSERT_TRUE(wait_until(
      [&] {
        std::lock_guard<std::mutex> l(mu);
        return !b_status.empty();
      },
      3000ms));
  std::lock_guard<std::mutex> l(mu);
  EXPECT_EQ(b_status.front().first.node, "master");
  EXPECT_EQ(b_status.front().first.position.size(), 16u);
}

// --- confinement -----------------------------------------------------------------------------

struct UdpSocket {
  std::string local;  // "0100007F:1CE8"
  bool v6 = false;
};

/// UDP sockets of this process (inode of /proc/self/fd matched against /proc/self/net/udp*).
std::vector<UdpSocket> own_udp_sockets() {
  std::set<std::string> inodes;
  if (DIR* dir = ::opendir("/proc/self/fd")) {
    while (dirent* e = ::readdir(dir)) {
      char buf[128];
      const std::string p = std::string("/proc/self/fd/") + e->d_name;
      const ssize_t n = ::readlink(p.c_str(), buf, sizeof(buf) - 1);
      if (n <= 0) continue;
      const std::string t(buf, static_cast<std::size_t>(n));
      if (t.rfind("socket:[", 0) == 0) inodes.insert(t.substr(8, t.size() - 9));
    }
    ::closedir(dir);
  }
  std::vector<UdpSocket> out;
  for (const char* file : {"/proc/self/net/udp", "/proc/self/net/udp6"}) {
    std::ifstream in(file);
    std::string line;
    std::getline(in, line);  // header
    while (std::getline(in, line)) {
      std::istringstream is(line);
      std::vector<std::string> f;
      for (std::string w; is >> w;) f.push_back(w);
      if (f.size() < 10) continue;
      if (inodes.count(f[9])) out.push_back({f[1], std::string(file).back() == '6'});
    }
  }
  return out;
}

TEST_F(FastDds, ParticipantIsConfinedToLoopbackUnicast) {
  const NetworkSettings s = loopback(next_partition());
  auto a = make_transport(s, "csc-test-a");
  auto b = make_transport(s, "csc-test-b");
  auto pub = a->open_publisher(spec("csc_test_composite", StreamKind::Composite, "master", 0));
  auto sub = b->open_subscriber(spec("csc_test_composite", StreamKind::Composite, "slave", 1));
  auto ctl = a->open_control_channel("master");
  ASSERT_TRUE(wait_matched(*pub, *sub));

  for (const auto* t : {a.get(), b.get()}) {
    const FastDdsParticipantInfo info = t->participant_info();
    EXPECT_FALSE(info.builtin_transports);
    EXPECT_EQ(info.user_transports, 1u);
    EXPECT_FALSE(info.shm_transport);
    EXPECT_EQ(info.udp_whitelist, std::vector<std::string>{"127.0.0.1"});
    EXPECT_TRUE(info.metatraffic_multicast.empty());
    EXPECT_TRUE(info.default_multicast.empty());
    EXPECT_TRUE(locators_are_loopback_unicast(info.metatraffic_unicast));
    EXPECT_TRUE(locators_are_loopback_unicast(info.default_unicast));
    EXPECT_TRUE(locators_are_loopback_unicast(info.initial_peers));
    ASSERT_EQ(info.initial_peers.size(), static_cast<std::size_t>(detail::kParticipantIdRange));
    for (int i = 0; i < detail::kParticipantIdRange; ++i)
      EXPECT_EQ(info.initial_peers[static_cast<std::size_t>(i)].port,
                7400u + 250u * static_cast<unsigned>(s.domain) + 10u + 2u * static_cast<unsigned>(i));
  }

  // What A actually announced, as B discovered it.
  const auto a_info = a->participant_info();
  const auto b_info = b->participant_info();
  const auto peers = b->discovered();
  const auto it = std::find_if(peers.begin(), peers.end(),
                               [](const FastDdsPeer& p) { return p.name == "csc-test-a"; });
  ASSERT_NE(it, peers.end());
  EXPECT_TRUE(locators_are_loopback_unicast(it->metatraffic_unicast));
  EXPECT_TRUE(locators_are_loopback_unicast(it->default_unicast));
  EXPECT_TRUE(it->metatraffic_multicast.empty());
  EXPECT_TRUE(it->default_multicast.empty());
  EXPECT_EQ(it->metatraffic_unicast.front().port,
            detail::metatraffic_unicast_port(s.domain, a_info.participant_id));
  std::cout << "[ info ] participant ids " << a_info.participant_id << "," << b_info.participant_id
            << "; B discovered A " << (it->discovered_ns - b_info.created_ns) / 1000
            << " us after B was created\n";

  // Every UDP socket of this process is bound to 127.0.0.1; none is IPv6.
  const auto sockets = own_udp_sockets();
  EXPECT_GE(sockets.size(), 4u);
  for (const auto& u : sockets) {
    EXPECT_FALSE(u.v6) << u.local;
    EXPECT_EQ(u.local.substr(0, 9), "0100007F:") << u.local;
  }
  // No shared memory while the participants live and talk.
  EXPECT_TRUE(shm_in_use().empty());
}

// --- lifecycle -------------------------------------------------------------------------------

TEST_F(FastDds, DestroyingATransportWhileThePeerLivesIsClean) {
  const NetworkSettings s = loopback(next_partition());
  auto b = make_transport(s, "csc-test-b");
  auto sub = b->open_subscriber(spec("csc_test_force", StreamKind::Force, "slave", 1));
  auto cb = b->open_control_channel("slave");
  for (int round = 0; round < 2; ++round) {
    auto a = make_transport(s, "csc-test-a");
    auto pub = a->open_publisher(spec("csc_test_force", StreamKind::Force, "master", 0));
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
    EXPECT_TRUE(wait_until([&] { return sub->matched() == 0; }, 5000ms))
        << "B still matches A's writer";
    Sample out;
    while (sub->pop(out)) {
    }
  }
}

TEST_F(FastDds, IntraprocessDeliveryAlsoWorks) {
  struct Restore {
    ~Restore() { FastDdsTransport::set_intraprocess_delivery(false); }
  } restore;
  FastDdsTransport::set_intraprocess_delivery(true);
  const NetworkSettings s = loopback(next_partition());
  auto a = make_transport(s, "csc-test-a");
  auto b = make_transport(s, "csc-test-b");
  auto pub = a->open_publisher(spec("csc_test_composite", StreamKind::Composite, "master", 0));
  auto sub = b->open_subscriber(spec("csc_test_composite", StreamKind::Composite, "slave", 1));
  ASSERT_TRUE(wait_matched(*pub, *sub));
  std::vector<Sample> sent;
  for (std::uint64_t k = 0; k < 10; ++k) {
    sent.push_back(make_sample(k, 4, 8));
    ASSERT_TRUE(pub->publish(sent.back()));
    std::this_thread::sleep_for(1ms);
  }
  const auto got = receive(*sub, sent.size(), 3000ms);
  ASSERT_EQ(got.size(), sent.size());
  for (std::size_t i = 0; i < got.size(); ++i) expect_same(sent[i], got[i]);
}

/// Handlers may publish from their callback, on their own channel too (the transport keeps
/// Fast DDS intraprocess delivery off, so a handler never runs nested inside a write()). A
/// watchdog ends the process if it deadlocks, so the test cannot hang.
TEST_F(FastDds, HandlersMayPublishFromTheirCallback) {
  std::atomic<bool> done{false};
  std::thread watchdog([&] {
    for (int i = 0; i < 1500 && !done.load(); ++i) std::this_thread::sleep_for(10ms);
    if (!done.load()) {
      std::fprintf(stderr, "HandlersMayPublishFromTheirCallback: deadlock, aborting\n");
      std::_Exit(3);
    }
  });
  const NetworkSettings s = loopback(next_partition());
  auto a = make_transport(s, "csc-test-a");
  auto b = make_transport(s, "csc-test-b");
  EXPECT_EQ(eprosima::fastrtps::xmlparser::XMLProfileManager::library_settings().intraprocess_delivery,
            eprosima::fastrtps::INTRAPROCESS_OFF);
  auto ca = a->open_control_channel("master");
  auto cb = b->open_control_channel("launcher");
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
  ASSERT_TRUE(wait_until([&] { return ca->status_matched() >= 2 && cb->command_matched() >= 2; },
                         5000ms));
  NodeStatus ping;
  ping.message = "ping";
  ca->publish_status(ping);
  TrialCommand c;
  c.reason = "status please";
  cb->send_command(c);
  const bool ok = wait_until(
      [&] {
        std::lock_guard<std::mutex> l(mu);
        const auto has = [](const std::vector<std::string>& v, const char* m) {
          return std::find(v.begin(), v.end(), m) != v.end();
        };
        return has(a_seen, "ping") && has(a_seen, "pong") && has(b_seen, "ping") &&
               has(b_seen, "pong") && has(b_seen, "on command");
      },
      3000ms);
  done = true;
  watchdog.join();
  EXPECT_TRUE(ok);
}

TEST_F(FastDds, TopicKindClashThrows) {
  const NetworkSettings s = loopback(next_partition());
  auto a = make_transport(s, "csc-test-a");
  auto pub = a->open_publisher(spec("csc_test_x", StreamKind::Composite, "master", 0));
  EXPECT_THROW(a->open_subscriber(spec("csc_test_x", StreamKind::Force, "master", 0)),
               std::invalid_argument);
  EXPECT_THROW(a->open_publisher(spec("", StreamKind::Force, "master", 0)), std::invalid_argument);
  auto sub = a->open_subscriber(spec("csc_test_x", StreamKind::Composite, "master", 0));
  EXPECT_NE(sub, nullptr);
}

// Keyed topics: two writer nodes on ONE topic, readers selecting one instance each. 100 samples
// per writer: more than the keep-last depth and than the reader's 64 instances, so a key that
// changed with every sample (the whole header) would show as lost samples and > 2 instances.
TEST_F(FastDds, KeyedTopicHandsEachSubscriberItsWritersInstanceOnly) {
  using csc::test::keyed_spec;
  const NetworkSettings s = loopback(next_partition());
  auto wa = make_transport(s, "csc-test-wa");
  auto wb = make_transport(s, "csc-test-wb");
  auto r = make_transport(s, "csc-test-r");
  const std::string topic = "csc_test_keyed";
  auto pa = wa->open_publisher(keyed_spec(topic, StreamKind::Composite, "nodeA", ""));
  auto pb = wb->open_publisher(keyed_spec(topic, StreamKind::Composite, "nodeB", ""));
  auto sa = r->open_subscriber(keyed_spec(topic, StreamKind::Composite, "reader", "nodeA"));
  auto sb = r->open_subscriber(keyed_spec(topic, StreamKind::Composite, "reader", "nodeB"));
  auto all = r->open_subscriber(keyed_spec(topic, StreamKind::Composite, "reader", ""));
  ASSERT_TRUE(wait_until(
      [&] {
        return pa->matched() >= 3 && pb->matched() >= 3 && sa->matched() >= 2 &&
               sb->matched() >= 2 && all->matched() >= 2;
      },
      5000ms))
      << "no match within 5 s";

  constexpr std::uint64_t n = 100;
  const auto got = csc::test::exchange_keyed(*pa, *pb, {sa.get(), sb.get(), all.get()}, {n, n, 2 * n}, n);
  const auto seq = csc::test::iota_seq(n);
  EXPECT_EQ(got[0].seq_a, seq);
  EXPECT_TRUE(got[0].seq_b.empty()) << got[0].seq_b.size() << " samples of nodeB reached nodeA's subscriber";
  EXPECT_EQ(got[1].seq_b, seq);
  EXPECT_TRUE(got[1].seq_a.empty()) << got[1].seq_a.size() << " samples of nodeA reached nodeB's subscriber";
  // Positive control: the same topic carries both writers to an instance-less subscriber.
  EXPECT_EQ(got[2].seq_a, seq);
  EXPECT_EQ(got[2].seq_b, seq);
  for (const auto& g : got) EXPECT_EQ(g.other, 0u);
  // The other writer's samples reached the selecting readers and were counted, not handed over.
  EXPECT_EQ(sa->foreign(), n);
  EXPECT_EQ(sb->foreign(), n);
  EXPECT_EQ(all->foreign(), 0u);
  EXPECT_EQ(sa->received(), 2 * n);
  // One DDS instance per writer node, whatever its seq and stamps.
  EXPECT_EQ(sa->instances(), 2);
  EXPECT_EQ(sb->instances(), 2);
  EXPECT_EQ(all->instances(), 2);
  for (auto* sub : {sa.get(), sb.get(), all.get()}) {
    EXPECT_EQ(sub->dropped(), 0u);
    EXPECT_EQ(sub->rejected(), 0u);
  }
}

TEST_F(FastDds, InstanceNameLongerThanTheKeyBoundThrows) {
  const NetworkSettings s = loopback(next_partition());
  auto a = make_transport(s, "csc-test-a");
  auto t = csc::test::keyed_spec("csc_test_keyed", StreamKind::Force, "reader", std::string(65, 'x'));
  EXPECT_THROW(a->open_subscriber(t), std::invalid_argument);
  t.instance = std::string(64, 'x');
  EXPECT_NE(a->open_subscriber(t), nullptr);
}

}  // namespace
