// csc-teleop — Cyclone DDS transport: round trips, partitions, control, drops, confinement,
// and interoperation with the Fast DDS transport (mixed vendors in one process).
//
// Every participant here is confined to loopback: the Cyclone transports by their own domain
// configuration (127.0.0.1 only, no multicast, unicast peers, no shared memory), the Fast DDS
// ones (and the raw Fast DDS "observer" participant) by the Fast DDS backend's QoS. Each test
// process uses its own domain (100..199 from the pid) and partitions "cyc-<pid>-<n>". Two
// Cyclone transports of this process are two Cyclone domain instances (ExternalDomainId): they
// talk over UDP loopback like two nodes do.
#include <arpa/inet.h>
#include <dirent.h>
#include <ifaddrs.h>
#include <netinet/in.h>
#include <sys/socket.h>
#include <unistd.h>

#include <algorithm>
#include <atomic>
#include <chrono>
#include <cstdio>
#include <cstring>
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
#include <fastdds/dds/domain/DomainParticipantListener.hpp>
#include <fastdds/dds/publisher/DataWriter.hpp>
#include <fastdds/dds/publisher/Publisher.hpp>
#include <fastdds/dds/topic/Topic.hpp>
#include <fastdds/dds/topic/TypeSupport.hpp>
#include <gtest/gtest.h>

#include "csc_msgs.h"  // Fast DDS types (fastddsgen), for the raw Fast DDS writer
#include "csc_msgsPubSubTypes.h"
#include "support/keyed_topics.hpp"
#include "support/packet_counter.hpp"
#include "transport/cyclonedds/cyclonedds_transport.hpp"
#include "transport/fastdds/fastdds_qos.hpp"
#include "transport/fastdds/fastdds_transport.hpp"

namespace {

using namespace csc::transport;
using namespace std::chrono_literals;
namespace fdetail = csc::transport::fastdds_detail;
namespace fdds = eprosima::fastdds::dds;
namespace frtps = eprosima::fastrtps::rtps;

int test_domain() { return 100 + static_cast<int>(::getpid() % 100); }

std::string next_partition() {
  static int n = 0;
  return "cyc-" + std::to_string(::getpid()) + "-" + std::to_string(n++);
}

NetworkSettings loopback(const std::string& partition, const std::string& backend = "cyclonedds") {
  NetworkSettings s;
  s.backend = backend;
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

/// /dev/shm entries a DDS stack could have created for this test's domain: Fast DDS port
/// files of our ports, iceoryx / Cyclone segments (none expected at all).
std::vector<std::string> our_shm_files() {
  std::vector<std::string> out;
  const int d = test_domain();
  DIR* dir = ::opendir("/dev/shm");
  if (dir == nullptr) return out;
  while (dirent* e = ::readdir(dir)) {
    const std::string name = e->d_name;
    bool ours = name.find("iceoryx") != std::string::npos || name.find("cyclone") != std::string::npos;
    for (int port = 7400 + 250 * d; port < 7400 + 250 * (d + 1) && !ours; ++port) {
      const std::string tag = "fastrtps_port" + std::to_string(port);
      for (const std::string& pre : {tag, "sem." + tag})
        if (name.rfind(pre, 0) == 0 && (name.size() == pre.size() || name[pre.size()] == '_'))
          ours = true;
    }
    if (ours) out.push_back(name);
  }
  ::closedir(dir);
  return out;
}

class Environment final : public ::testing::Environment {
 public:
  void SetUp() override { before_ = our_shm_files(); }
  void TearDown() override {
    std::vector<std::string> left;
    for (const auto& f : our_shm_files())
      if (std::find(before_.begin(), before_.end(), f) == before_.end()) left.push_back(f);
    EXPECT_TRUE(left.empty()) << "DDS left /dev/shm files: " << left.size();
  }

 private:
  std::vector<std::string> before_;
};
const auto* const g_env = ::testing::AddGlobalTestEnvironment(new Environment);

// --- helpers ---------------------------------------------------------------------------------

std::unique_ptr<CycloneDdsTransport> make_cyclone(const NetworkSettings& s, const std::string& name) {
  return std::make_unique<CycloneDdsTransport>(s, name);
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
  // Shapes beyond a Sample (n + n_extra > 32) are for refusal tests: fill what fits.
  for (std::size_t i = 0; i < std::min(kMaxValues, std::size_t{n} + n_extra); ++i)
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

template <typename P, typename S>
bool wait_matched(P& p, S& s, int n = 1) {
  return wait_until([&] { return p.matched() >= n && s.matched() >= n; }, 5000ms);
}

/// Sends `count` samples of shapes cycling through `shapes` and checks that all arrive intact.
template <typename P>
void round_trip(P& pub, Subscriber& sub, const std::vector<std::pair<std::uint16_t, std::uint16_t>>& shapes,
                std::uint64_t count) {
  std::vector<Sample> sent;
  for (std::uint64_t k = 0; k < count; ++k) {
    const auto& sh = shapes[k % shapes.size()];
    sent.push_back(make_sample(k, sh.first, sh.second));
    ASSERT_TRUE(pub.publish(sent.back()));
    std::this_thread::sleep_for(1ms);
  }
  const auto got = receive(sub, sent.size(), 3000ms);
  ASSERT_EQ(got.size(), sent.size());
  for (std::size_t i = 0; i < got.size(); ++i) expect_same(sent[i], got[i]);
}

const std::vector<std::pair<std::uint16_t, std::uint16_t>> kCompositeShapes = {
    {6, 0}, {16, 16}, {0, 0}, {3, 29}, {1, 12}};

class Cyclone : public ::testing::Test {
 protected:
  void TearDown() override { EXPECT_TRUE(shm_in_use().empty()); }
};

// --- settings --------------------------------------------------------------------------------

TEST(CycloneSettings, InvalidSettingsThrowInvalidArgument) {
  const auto expect_invalid = [](NetworkSettings s, const std::string& needle) {
    try {
      CycloneDdsTransport t(s, "csc-test-invalid");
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
    s.backend = "fastdds";
    expect_invalid(s, "fastdds");
  }
  {
    NetworkSettings s = good;
    s.shared_memory = true;
    expect_invalid(s, "shared_memory");
  }
  for (int d : {0, 232}) {
    NetworkSettings s = good;
    s.domain = d;
    EXPECT_NO_THROW(CycloneDdsTransport::validate(s));
  }
  EXPECT_THROW(CycloneDdsTransport::config_xml(good, 32), std::invalid_argument);  // indices 0..31
  EXPECT_NO_THROW(CycloneDdsTransport::config_xml(good, 31));
}

TEST(CycloneSettings, ConfigurationIsConfinedToTheInterfaces) {
  NetworkSettings s = loopback(next_partition());
  s.domain = 7;
  s.peers = {"127.0.0.1", "10.1.2.3"};
  const std::string x = CycloneDdsTransport::config_xml(s, 3);
  const auto has = [&](const std::string& needle) { return x.find(needle) != std::string::npos; };
  const auto count = [&](const std::string& needle) {
    std::size_t n = 0;
    for (auto p = x.find(needle); p != std::string::npos; p = x.find(needle, p + 1)) ++n;
    return n;
  };
  EXPECT_TRUE(has("<Interfaces><NetworkInterface address=\"127.0.0.1\"/></Interfaces>")) << x;
  EXPECT_EQ(count("<NetworkInterface "), 1u);
  EXPECT_TRUE(has("<AllowMulticast>false</AllowMulticast>"));
  EXPECT_TRUE(has("<SharedMemory><Enable>false</Enable></SharedMemory>"));
  EXPECT_TRUE(has("<ExternalDomainId>7</ExternalDomainId>"));
  EXPECT_TRUE(has("<ParticipantIndex>3</ParticipantIndex>"));
  EXPECT_TRUE(has("<MaxAutoParticipantIndex>31</MaxAutoParticipantIndex>"));
  EXPECT_FALSE(has("239.")) << "no multicast address anywhere";
  // Peers: (interfaces ∪ peers) × the discovery ports of participant indices 0..31 (a 4 × 4
  // trial and its launcher on one host), exactly the Fast DDS backend's initial peers.
  EXPECT_EQ(count("<Peer "), 64u);
  for (int i = 0; i < 32; ++i) {
    const std::string port = std::to_string(7400 + 250 * 7 + 10 + 2 * i);
    EXPECT_TRUE(has("<Peer address=\"127.0.0.1:" + port + "\"/>")) << port;
    EXPECT_TRUE(has("<Peer address=\"10.1.2.3:" + port + "\"/>")) << port;
  }
}

TEST_F(Cyclone, DescribeIsOneLine) {
  NetworkSettings s = loopback(next_partition());
  s.peers = {"127.0.0.1"};
  auto t = make_cyclone(s, "csc-test-describe");
  const int idx = t->participant_info().participant_index;
  EXPECT_EQ(t->describe(), "cyclonedds domain=" + std::to_string(s.domain) + " partition=" +
                               s.partition + " interfaces=[127.0.0.1] peers=[127.0.0.1] index=" +
                               std::to_string(idx) + " shm=off");
  EXPECT_EQ(t->describe().find('\n'), std::string::npos);
}

// --- streams ---------------------------------------------------------------------------------

TEST_F(Cyclone, CompositeRoundTripKeepsEveryField) {
  const NetworkSettings s = loopback(next_partition());
  auto a = make_cyclone(s, "csc-test-a");
  auto b = make_cyclone(s, "csc-test-b");
  EXPECT_NE(a->participant_info().participant_index, b->participant_info().participant_index);
  auto pub = a->open_publisher(spec("csc_test_composite", StreamKind::Composite, "master", 0));
  auto sub = b->open_subscriber(spec("csc_test_composite", StreamKind::Composite, "slave", 1));
  const auto t0 = monotonic_ns();
  ASSERT_TRUE(wait_matched(*pub, *sub)) << "no match within 5 s";
  std::cout << "[ info ] cyclone composite match after " << (monotonic_ns() - t0) / 1000 << " us\n";

  round_trip(*pub, *sub, kCompositeShapes, 40);
  EXPECT_EQ(pub->dropped(), 0u);
  EXPECT_EQ(pub->rejected(), 0u);
  EXPECT_EQ(pub->write_errors(), 0u);
  EXPECT_EQ(pub->written(), 40u);
  EXPECT_EQ(sub->dropped(), 0u);
  EXPECT_EQ(sub->rejected(), 0u);
  EXPECT_EQ(sub->received(), 40u);
  // What each side's discovery says about the other endpoint.
  const auto w = sub->matched_endpoints();
  ASSERT_EQ(w.size(), 1u);
  EXPECT_EQ(w[0].participant_guid, a->participant_info().guid);
  EXPECT_EQ(w[0].topic, "csc_test_composite");
  EXPECT_EQ(w[0].type, "csc::msg::CompositeSample");
  const auto r = pub->matched_endpoints();
  ASSERT_EQ(r.size(), 1u);
  EXPECT_EQ(r[0].participant_guid, b->participant_info().guid);
}

TEST_F(Cyclone, ForceRoundTripKeepsEveryField) {
  const NetworkSettings s = loopback(next_partition());
  auto a = make_cyclone(s, "csc-test-a");
  auto b = make_cyclone(s, "csc-test-b");
  auto pub = a->open_publisher(spec("csc_test_force", StreamKind::Force, "operator", 2));
  auto sub = b->open_subscriber(spec("csc_test_force", StreamKind::Force, "master", 0));
  ASSERT_TRUE(wait_matched(*pub, *sub)) << "no match within 5 s";
  std::vector<std::pair<std::uint16_t, std::uint16_t>> shapes;
  for (std::uint16_t n = 0; n <= 16; ++n) shapes.emplace_back(n, 0);
  round_trip(*pub, *sub, shapes, 34);
  ASSERT_EQ(sub->matched_endpoints().size(), 1u);
  EXPECT_EQ(sub->matched_endpoints()[0].type, "csc::msg::ForceSample");
}

TEST_F(Cyclone, PublishRefusesSamplesBeyondTheWireBounds) {
  const NetworkSettings s = loopback(next_partition());
  auto a = make_cyclone(s, "csc-test-a");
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

TEST_F(Cyclone, PublishNeverBlocksWhenTheRingIsFull) {
  const NetworkSettings s = loopback(next_partition());
  auto a = make_cyclone(s, "csc-test-a");
  auto b = make_cyclone(s, "csc-test-b");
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
  EXPECT_LT(total, 100'000'000);
  EXPECT_TRUE(wait_until([&] { return pub->written() + pub->write_errors() == ok; }, 3000ms));
}

TEST_F(Cyclone, SubscriberCountsRingFullDrops) {
  const NetworkSettings s = loopback(next_partition());
  auto a = make_cyclone(s, "csc-test-a");
  auto b = make_cyclone(s, "csc-test-b");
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

TEST_F(Cyclone, PartitionsIsolateTrials) {
  const NetworkSettings p = loopback(next_partition());
  const NetworkSettings q = loopback(next_partition());
  auto a = make_cyclone(p, "csc-test-a");
  auto b = make_cyclone(p, "csc-test-b");
  auto c = make_cyclone(q, "csc-test-c");
  auto pub = a->open_publisher(spec("csc_test_composite", StreamKind::Composite, "master", 0));
  auto same = b->open_subscriber(spec("csc_test_composite", StreamKind::Composite, "slave", 1));
  auto other = c->open_subscriber(spec("csc_test_composite", StreamKind::Composite, "slave", 1));
  ASSERT_TRUE(wait_matched(*pub, *same));
  // C does see A's participant (same domain): only the partition keeps the stream apart.
  ASSERT_TRUE(wait_until(
      [&] {
        for (const auto& peer : c->discovered())
          if (peer.name == "csc-test-a" && peer.alive && peer.guid == a->participant_info().guid)
            return true;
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

NodeStatus full_status() {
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
  return st;
}

void expect_same_status(const NodeStatus& g, const NodeStatus& st) {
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
}

bool is_probe(const std::string& text) { return text.rfind("probe-", 0) == 0; }

/// Matching is not symmetric in time: a writer may have matched a reader before that reader
/// has matched the writer, and a VOLATILE sample written in between is (legitimately) not
/// delivered. Before counting samples, probe both directions of both control topics until one
/// probe of each arrived (bounded: 150 rounds of 20 ms). Handlers ignore probes afterwards.
bool probe_control(ControlChannel& ca, ControlChannel& cb) {
  struct Flags {
    std::atomic<bool> st_ab{false}, st_ba{false}, cmd_ab{false}, cmd_ba{false};
  };
  auto f = std::make_shared<Flags>();  // handlers may still run after we return
  ca.on_status([f](const NodeStatus& s, std::int64_t) { f->st_ba = f->st_ba || s.message == "probe-b"; });
  cb.on_status([f](const NodeStatus& s, std::int64_t) { f->st_ab = f->st_ab || s.message == "probe-a"; });
  ca.on_command([f](const TrialCommand& c, std::int64_t) { f->cmd_ba = f->cmd_ba || c.reason == "probe-b"; });
  cb.on_command([f](const TrialCommand& c, std::int64_t) { f->cmd_ab = f->cmd_ab || c.reason == "probe-a"; });
  const auto all = [&] { return f->st_ab && f->st_ba && f->cmd_ab && f->cmd_ba; };
  for (int i = 0; i < 150 && !all(); ++i) {
    NodeStatus pa, pb;
    pa.message = "probe-a";
    pb.message = "probe-b";
    TrialCommand qa, qb;
    qa.reason = "probe-a";
    qb.reason = "probe-b";
    if (!f->st_ab) ca.publish_status(pa);
    if (!f->st_ba) cb.publish_status(pb);
    if (!f->cmd_ab) ca.send_command(qa);
    if (!f->cmd_ba) cb.send_command(qb);
    wait_until(all, 20ms);
  }
  return all();
}

/// Status and commands between channel `ca` (node "master") and `cb` (node "launcher"),
/// whatever their backends: field by field, reliable and in order, bounds.
void control_round_trip(ControlChannel& ca, ControlChannel& cb,
                        const std::function<bool()>& all_matched) {
  ASSERT_TRUE(wait_until(all_matched, 5000ms));
  ASSERT_TRUE(probe_control(ca, cb));
  struct Seen {
    std::mutex mu;
    std::vector<std::pair<NodeStatus, std::int64_t>> b_status;
    std::vector<std::pair<TrialCommand, std::int64_t>> b_cmd, a_cmd;
  };
  auto seen = std::make_shared<Seen>();  // handlers may still run after we return
  auto& mu = seen->mu;
  auto& b_status = seen->b_status;
  auto& b_cmd = seen->b_cmd;
  auto& a_cmd = seen->a_cmd;
  cb.on_status([seen](const NodeStatus& st, std::int64_t t) {
    if (is_probe(st.message)) return;
    std::lock_guard<std::mutex> l(seen->mu);
    seen->b_status.emplace_back(st, t);
  });
  cb.on_command([seen](const TrialCommand& c, std::int64_t t) {
    if (is_probe(c.reason)) return;
    std::lock_guard<std::mutex> l(seen->mu);
    seen->b_cmd.emplace_back(c, t);
  });
  ca.on_command([seen](const TrialCommand& c, std::int64_t t) {
    if (is_probe(c.reason)) return;
    std::lock_guard<std::mutex> l(seen->mu);
    seen->a_cmd.emplace_back(c, t);
  });

  const NodeStatus st = full_status();
  const auto before = monotonic_ns();
  ca.publish_status(st);
  TrialCommand cmd;
  cmd.from = "master";
  cmd.kind = CommandKind::Start;
  cmd.fingerprint = st.fingerprint;
  cmd.stamp_ns = monotonic_ns();
  cmd.start_delay_ns = 250'000'000;
  cmd.reason = "go";
  ca.send_command(cmd);

  ASSERT_TRUE(wait_until(
      [&] {
        std::lock_guard<std::mutex> l(mu);
        return !b_status.empty() && !b_cmd.empty();
      },
      3000ms));
  {
    std::lock_guard<std::mutex> l(mu);
    const auto& [g, t] = b_status.front();
    expect_same_status(g, st);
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
    cb.send_command(c);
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

  // Bounds: 20 positions arrive as 16, a 300-character message as 256; an empty node is the
  // channel's node.
  NodeStatus big;
  big.position.assign(20, 1.5);
  big.message.assign(300, 'm');
  ca.publish_status(big);
  ASSERT_TRUE(wait_until(
      [&] {
        std::lock_guard<std::mutex> l(mu);
        return !b_status.empty();
      },
      3000ms));
  {
    std::lock_guard<std::mutex> l(mu);
    EXPECT_EQ(b_status.front().first.node, "master");
    EXPECT_EQ(b_status.front().first.position.size(), 16u);
    EXPECT_EQ(b_status.front().first.message, std::string(256, 'm'));
  }
  ca.on_command(nullptr);
  cb.on_status(nullptr);
  cb.on_command(nullptr);
}

TEST_F(Cyclone, StatusAndCommandRoundTrip) {
  const NetworkSettings s = loopback(next_partition());
  auto a = make_cyclone(s, "csc-test-a");
  auto b = make_cyclone(s, "csc-test-b");
  auto ca = a->open_control_channel("master");
  auto cb = b->open_control_channel("launcher");
  // Each writer matches its own participant's reader and the peer's.
  control_round_trip(*ca, *cb, [&] {
    return ca->status_matched() >= 2 && ca->command_matched() >= 2 && cb->status_matched() >= 2 &&
           cb->command_matched() >= 2;
  });
}

/// Handlers may publish from their callback, on their own channel too (they run on the
/// channel's thread, never inside a write). A watchdog ends the process if it deadlocks.
TEST_F(Cyclone, HandlersMayPublishFromTheirCallback) {
  struct Watchdog {  // joined on every way out of the test, ASSERTs included
    std::atomic<bool> done{false};
    std::thread t{[this] {
      for (int i = 0; i < 2000 && !done.load(); ++i) std::this_thread::sleep_for(10ms);
      if (!done.load()) {
        std::fprintf(stderr, "HandlersMayPublishFromTheirCallback: deadlock, aborting\n");
        std::_Exit(3);
      }
    }};
    ~Watchdog() {
      done = true;
      t.join();
    }
  } watchdog;
  const NetworkSettings s = loopback(next_partition());
  auto a = make_cyclone(s, "csc-test-a");
  auto b = make_cyclone(s, "csc-test-b");
  auto ca = a->open_control_channel("master");
  auto cb = b->open_control_channel("launcher");
  ASSERT_TRUE(wait_until([&] { return ca->status_matched() >= 2 && cb->command_matched() >= 2; },
                         5000ms));
  ASSERT_TRUE(probe_control(*ca, *cb));
  std::mutex mu;
  std::vector<std::string> a_seen, b_seen;
  ca->on_status([&](const NodeStatus& st, std::int64_t) {
    if (is_probe(st.message)) return;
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
    if (is_probe(st.message)) return;
    std::lock_guard<std::mutex> l(mu);
    b_seen.push_back(st.message);
  });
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
  ca.reset();  // joins the channel threads: no handler runs after this
  cb.reset();
  const auto text = [](const std::vector<std::string>& v) {
    std::string out;
    for (const auto& m : v) out += "'" + m + "' ";
    return out;
  };
  std::lock_guard<std::mutex> l(mu);
  EXPECT_TRUE(ok) << "A saw " << text(a_seen) << "; B saw " << text(b_seen);
}

TEST_F(Cyclone, TopicKindClashThrows) {
  const NetworkSettings s = loopback(next_partition());
  auto a = make_cyclone(s, "csc-test-a");
  auto pub = a->open_publisher(spec("csc_test_x", StreamKind::Composite, "master", 0));
  EXPECT_THROW(a->open_subscriber(spec("csc_test_x", StreamKind::Force, "master", 0)),
               std::invalid_argument);
  EXPECT_THROW(a->open_publisher(spec("", StreamKind::Force, "master", 0)), std::invalid_argument);
  EXPECT_THROW(a->open_publisher(spec("csc_test_y", StreamKind::Force, std::string(65, 'n'), 0)),
               std::invalid_argument);
  auto sub = a->open_subscriber(spec("csc_test_x", StreamKind::Composite, "master", 0));
  EXPECT_NE(sub, nullptr);
}

// --- lifecycle -------------------------------------------------------------------------------

TEST_F(Cyclone, DestroyingATransportWhileThePeerLivesIsClean) {
  const NetworkSettings s = loopback(next_partition());
  auto b = make_cyclone(s, "csc-test-b");
  auto sub = b->open_subscriber(spec("csc_test_force", StreamKind::Force, "slave", 1));
  auto cb = b->open_control_channel("slave");
  for (int round = 0; round < 2; ++round) {
    auto a = make_cyclone(s, "csc-test-a");
    auto pub = a->open_publisher(spec("csc_test_force", StreamKind::Force, "master", 0));
    auto ca = a->open_control_channel("master");
    ASSERT_TRUE(wait_matched(*pub, *sub)) << "round " << round;
    const std::string a_guid = a->participant_info().guid;
    const auto a_alive = [&] {
      for (const auto& p : b->discovered())
        if (p.guid == a_guid) return p.alive ? 1 : 0;
      return -1;
    };
    EXPECT_EQ(a_alive(), 1);
    std::atomic<bool> run{true};
    std::thread loop([&] {  // keep publishing while A goes away
      for (std::uint64_t k = 0; run.load() && k < 5000; ++k) {
        pub->publish(make_sample(k, 2, 0));
        std::this_thread::sleep_for(1ms);
      }
    });
    EXPECT_GT(receive(*sub, 10, 3000ms).size(), 0u);
    const auto t0 = monotonic_ns();
    a.reset();  // the transport goes first; pub and ca keep the domain alive
    ca.reset();
    run = false;
    loop.join();
    pub.reset();  // last endpoint: the domain is deleted here
    const auto dt = monotonic_ns() - t0;
    EXPECT_LT(dt, 3'000'000'000) << "teardown took " << dt / 1'000'000 << " ms";
    std::cout << "[ info ] round " << round << ": teardown " << dt / 1000 << " us\n";
    EXPECT_TRUE(wait_until([&] { return sub->matched() == 0; }, 5000ms))
        << "B still matches A's writer";
    EXPECT_TRUE(wait_until([&] { return a_alive() == 0; }, 5000ms)) << "B still sees A alive";
    Sample out;
    while (sub->pop(out)) {
    }
  }
}

// --- confinement -----------------------------------------------------------------------------

struct UdpSocket {
  int fd = -1;
  int family = 0;
  std::uint32_t address = 0;  // host order (IPv4)
  std::uint32_t port = 0;
};

/// UDP sockets this process has open.
std::vector<UdpSocket> own_udp_sockets() {
  std::vector<UdpSocket> out;
  DIR* dir = ::opendir("/proc/self/fd");
  if (dir == nullptr) return out;
  const int self = ::dirfd(dir);
  while (dirent* e = ::readdir(dir)) {
    if (e->d_name[0] == '.') continue;
    const int fd = std::atoi(e->d_name);
    if (fd == self) continue;
    int type = 0, domain = 0;
    socklen_t len = sizeof(type);
    if (::getsockopt(fd, SOL_SOCKET, SO_TYPE, &type, &len) != 0 || type != SOCK_DGRAM) continue;
    len = sizeof(domain);
    if (::getsockopt(fd, SOL_SOCKET, SO_DOMAIN, &domain, &len) != 0) continue;
    if (domain != AF_INET && domain != AF_INET6) continue;
    UdpSocket u;
    u.fd = fd;
    u.family = domain;
    sockaddr_storage ss{};
    len = sizeof(ss);
    if (::getsockname(fd, reinterpret_cast<sockaddr*>(&ss), &len) == 0 && ss.ss_family == AF_INET) {
      sockaddr_in sin{};
      std::memcpy(&sin, &ss, sizeof(sin));
      u.address = ntohl(sin.sin_addr.s_addr);
      u.port = ntohs(sin.sin_port);
    }
    out.push_back(u);
  }
  ::closedir(dir);
  return out;
}

std::vector<std::uint32_t> local_ipv4_addresses() {  // network order
  std::vector<std::uint32_t> out;
  ifaddrs* list = nullptr;
  if (getifaddrs(&list) != 0) return out;
  for (ifaddrs* i = list; i != nullptr; i = i->ifa_next) {
    if (i->ifa_addr == nullptr || i->ifa_addr->sa_family != AF_INET) continue;
    sockaddr_in sin{};
    std::memcpy(&sin, i->ifa_addr, sizeof(sin));
    out.push_back(sin.sin_addr.s_addr);
  }
  freeifaddrs(list);
  return out;
}

/// True if socket `fd` is a member of IPv4 group `group` on any local interface (the kernel's
/// per-socket membership list, read with IP_MSFILTER: EADDRNOTAVAIL when not joined).
bool joined(int fd, const char* group) {
  for (std::uint32_t ifa : local_ipv4_addresses()) {
    alignas(ip_msfilter) unsigned char buf[IP_MSFILTER_SIZE(8)] = {};
    auto* f = reinterpret_cast<ip_msfilter*>(buf);
    inet_pton(AF_INET, group, &f->imsf_multiaddr);
    f->imsf_interface.s_addr = ifa;
    f->imsf_numsrc = 8;
    socklen_t len = sizeof(buf);
    if (::getsockopt(fd, IPPROTO_IP, IP_MSFILTER, f, &len) == 0) return true;
  }
  return false;
}

bool fast_locators_loopback_unicast(const std::vector<FastDdsLocator>& v) {
  if (v.empty()) return false;
  return std::all_of(v.begin(), v.end(), [](const FastDdsLocator& l) {
    return l.kind == "UDPv4" && l.address == "127.0.0.1" && !l.multicast;
  });
}

TEST_F(Cyclone, ParticipantIsConfinedToLoopbackUnicast) {
  const NetworkSettings s = loopback(next_partition());
  csc::test::RtpsPacketCounter on_lo("lo", s.domain);
  std::vector<std::unique_ptr<csc::test::RtpsPacketCounter>> elsewhere;
  for (const auto& i : csc::test::RtpsPacketCounter::other_interfaces())
    elsewhere.push_back(std::make_unique<csc::test::RtpsPacketCounter>(i, s.domain));
  const auto sockets_before = own_udp_sockets();

  auto a = make_cyclone(s, "csc-test-a");
  auto b = make_cyclone(s, "csc-test-b");
  auto pub = a->open_publisher(spec("csc_test_composite", StreamKind::Composite, "master", 0));
  auto sub = b->open_subscriber(spec("csc_test_composite", StreamKind::Composite, "slave", 1));
  auto ctl = a->open_control_channel("master");
  ASSERT_TRUE(wait_matched(*pub, *sub));
  round_trip(*pub, *sub, kCompositeShapes, 10);
  const auto a_info = a->participant_info();
  const auto b_info = b->participant_info();
  std::cout << "[ info ] participant indices " << a_info.participant_index << ","
            << b_info.participant_index << "\n";

  // Sockets Cyclone opened: IPv4 only; bound to 127.0.0.1 (transmit), or - Cyclone 0.10's
  // receive sockets - to INADDR_ANY at exactly the well-known unicast ports of A and B.
  // None has joined a multicast group.
  std::set<int> old_fds;
  for (const auto& u : sockets_before) old_fds.insert(u.fd);
  const std::set<std::uint32_t> rx_ports = {a_info.discovery_port, a_info.data_port,
                                            b_info.discovery_port, b_info.data_port};
  std::size_t loopback_bound = 0, any_bound = 0;
  for (const auto& u : own_udp_sockets()) {
    EXPECT_EQ(u.family, AF_INET) << "fd " << u.fd;
    EXPECT_FALSE(joined(u.fd, "239.255.0.1")) << "fd " << u.fd << " port " << u.port;
    if (old_fds.count(u.fd)) continue;
    if (u.address == INADDR_LOOPBACK) {
      ++loopback_bound;
      continue;
    }
    ++any_bound;
    EXPECT_EQ(u.address, INADDR_ANY) << "fd " << u.fd;
    EXPECT_EQ(rx_ports.count(u.port), 1u) << "fd " << u.fd << " bound to port " << u.port;
  }
  EXPECT_EQ(any_bound, 4u);  // two receive sockets per Cyclone participant
  EXPECT_GE(loopback_bound, 2u);  // at least one transmit socket each
  // Positive control of the membership probe (a join on loopback only).
  {
    const int fd = ::socket(AF_INET, SOCK_DGRAM | SOCK_CLOEXEC, 0);
    ip_mreq m{};
    inet_pton(AF_INET, "239.255.0.1", &m.imr_multiaddr);
    m.imr_interface.s_addr = htonl(INADDR_LOOPBACK);
    ASSERT_EQ(::setsockopt(fd, IPPROTO_IP, IP_ADD_MEMBERSHIP, &m, sizeof(m)), 0);
    EXPECT_TRUE(joined(fd, "239.255.0.1"));
    ::close(fd);
  }

  // What A actually announces, as a Fast DDS participant (the other stack's decoder)
  // discovered it: unicast 127.0.0.1 locators at A's well-known ports, no multicast locator.
  auto f = std::make_unique<FastDdsTransport>(loopback(s.partition, "fastdds"), "csc-test-fast");
  FastDdsPeer seen;
  ASSERT_TRUE(wait_until(
      [&] {
        for (const auto& p : f->discovered())
          if (p.guid == a_info.guid) {
            seen = p;
            return true;
          }
        return false;
      },
      5000ms));
  EXPECT_EQ(seen.name, "csc-test-a");
  EXPECT_TRUE(fast_locators_loopback_unicast(seen.metatraffic_unicast));
  EXPECT_TRUE(fast_locators_loopback_unicast(seen.default_unicast));
  EXPECT_TRUE(seen.metatraffic_multicast.empty());
  EXPECT_TRUE(seen.default_multicast.empty());
  ASSERT_FALSE(seen.metatraffic_unicast.empty());
  EXPECT_EQ(seen.metatraffic_unicast.front().port, a_info.discovery_port);
  ASSERT_FALSE(seen.default_unicast.empty());
  EXPECT_EQ(seen.default_unicast.front().port, a_info.data_port);
  // Packets of our domain: on lo (positive control), nowhere else.
  f.reset();
  ASSERT_TRUE(on_lo.ok());
  EXPECT_GT(on_lo.count(), 0u);
  for (const auto& c : elsewhere) {
    if (!c->ok()) continue;
    EXPECT_EQ(c->count(), 0u) << "RTPS packets on " << c->interface_name();
  }
  EXPECT_TRUE(shm_in_use().empty());
}

// --- mixed vendors ---------------------------------------------------------------------------

/// A raw Fast DDS participant (the Fast DDS backend's confined QoS) that records, for every
/// participant of the domain it discovers, the vendor id that participant announced in its
/// SPDP data (PID_VENDORID, ParticipantProxyData::m_VendorId).
class VendorObserver final : public fdds::DomainParticipantListener {
 public:
  explicit VendorObserver(const NetworkSettings& s) : domain_(s.domain) {
    id_ = fdetail::acquire_participant_id(s.domain, s.interfaces);
    p_ = fdds::DomainParticipantFactory::get_instance()->create_participant(
        static_cast<fdds::DomainId_t>(s.domain), fdetail::participant_qos(s, "csc-test-observer", id_),
        this, fdds::StatusMask::none());
  }
  ~VendorObserver() override {
    if (p_ != nullptr) fdds::DomainParticipantFactory::get_instance()->delete_participant(p_);
    fdetail::release_participant_id(domain_, id_);
  }
  VendorObserver(const VendorObserver&) = delete;
  VendorObserver& operator=(const VendorObserver&) = delete;

  bool ok() const { return p_ != nullptr; }

  void on_participant_discovery(fdds::DomainParticipant*, frtps::ParticipantDiscoveryInfo&& info) override {
    if (info.status != frtps::ParticipantDiscoveryInfo::DISCOVERED_PARTICIPANT) return;
    std::ostringstream os;
    os << info.info.m_guid;
    const unsigned vendor = (static_cast<unsigned>(info.info.m_VendorId[0]) << 8) |
                            static_cast<unsigned>(info.info.m_VendorId[1]);
    std::lock_guard<std::mutex> lock(mu_);
    vendors_[os.str()] = vendor;
  }

  /// Vendor id announced by participant `guid`, 0 if not (yet) discovered.
  unsigned vendor_of(const std::string& guid) const {
    std::lock_guard<std::mutex> lock(mu_);
    const auto it = vendors_.find(guid);
    return it == vendors_.end() ? 0u : it->second;
  }

 private:
  int domain_;
  int id_ = -1;
  fdds::DomainParticipant* p_ = nullptr;
  mutable std::mutex mu_;
  std::map<std::string, unsigned> vendors_;
};

constexpr unsigned kVendorEprosima = 0x010F;
constexpr unsigned kVendorEclipse = 0x0110;

/// The mixed-vendor trial's core: a Fast DDS transport and a Cyclone transport of one domain
/// and partition exchange composites (Fast → Cyclone) and forces (Cyclone → Fast); each side
/// asserts, from discovery data, that the peer it talks to is the other vendor.
TEST_F(Cyclone, MixedVendorsExchangeBothWaysAndThePeerIsTheOtherVendor) {
  const std::string partition = next_partition();
  const NetworkSettings fs = loopback(partition, "fastdds");
  const NetworkSettings cs = loopback(partition, "cyclonedds");
  VendorObserver observer(fs);
  ASSERT_TRUE(observer.ok());
  const auto t0 = monotonic_ns();
  auto f = std::make_unique<FastDdsTransport>(fs, "csc-test-fast");
  auto c = make_cyclone(cs, "csc-test-cyclone");
  auto f2c_pub = f->open_publisher(spec("csc_test_f2c", StreamKind::Composite, "master", 0));
  auto f2c_sub = c->open_subscriber(spec("csc_test_f2c", StreamKind::Composite, "slave", 1));
  auto c2f_pub = c->open_publisher(spec("csc_test_c2f", StreamKind::Force, "slave", 1));
  auto c2f_sub = f->open_subscriber(spec("csc_test_c2f", StreamKind::Force, "master", 0));
  ASSERT_TRUE(wait_matched(*f2c_pub, *f2c_sub)) << "Fast DDS writer → Cyclone reader: no match";
  ASSERT_TRUE(wait_matched(*c2f_pub, *c2f_sub)) << "Cyclone writer → Fast DDS reader: no match";
  std::cout << "[ info ] mixed vendors: both streams matched " << (monotonic_ns() - t0) / 1000
            << " us after the transports were created\n";

  round_trip(*f2c_pub, *f2c_sub, kCompositeShapes, 40);
  std::vector<std::pair<std::uint16_t, std::uint16_t>> force_shapes;
  for (std::uint16_t n = 0; n <= 16; ++n) force_shapes.emplace_back(n, 0);
  round_trip(*c2f_pub, *c2f_sub, force_shapes, 34);
  EXPECT_EQ(f2c_sub->rejected(), 0u);
  EXPECT_EQ(c2f_sub->rejected(), 0u);

  const std::string fast_guid = f->participant_info().guid;
  const std::string cyc_guid = c->participant_info().guid;
  // Cyclone's discovery: the writer it reads and the reader it writes to both belong to the
  // Fast DDS participant, with the same type names as its own.
  const auto writers = f2c_sub->matched_endpoints();
  ASSERT_EQ(writers.size(), 1u);
  EXPECT_EQ(writers[0].participant_guid, fast_guid);
  EXPECT_EQ(writers[0].type, "csc::msg::CompositeSample");
  EXPECT_EQ(writers[0].topic, "csc_test_f2c");
  const auto readers = c2f_pub->matched_endpoints();
  ASSERT_EQ(readers.size(), 1u);
  EXPECT_EQ(readers[0].participant_guid, fast_guid);
  EXPECT_EQ(readers[0].type, "csc::msg::ForceSample");
  // Fast DDS's discovery: the Cyclone participant, by GUID and name.
  bool fast_sees_cyclone = false;
  for (const auto& p : f->discovered())
    if (p.guid == cyc_guid && p.name == "csc-test-cyclone" && p.alive) fast_sees_cyclone = true;
  EXPECT_TRUE(fast_sees_cyclone);
  bool cyclone_sees_fast = false;
  for (const auto& p : c->discovered())
    if (p.guid == fast_guid && p.name == "csc-test-fast" && p.alive) cyclone_sees_fast = true;
  EXPECT_TRUE(cyclone_sees_fast);

  // The vendor ids those participants announced on the wire (SPDP PID_VENDORID), decoded by
  // Fast DDS: the peer of each side is the other vendor. Positive control: with one stack on
  // both sides, the two ids would be equal.
  ASSERT_TRUE(wait_until([&] { return observer.vendor_of(fast_guid) && observer.vendor_of(cyc_guid); },
                         5000ms));
  EXPECT_EQ(observer.vendor_of(fast_guid), kVendorEprosima);
  EXPECT_EQ(observer.vendor_of(cyc_guid), kVendorEclipse);
  EXPECT_NE(observer.vendor_of(fast_guid), observer.vendor_of(cyc_guid));
  // And both stacks' GUID-prefix convention agrees (first two bytes = vendor id).
  EXPECT_EQ(fast_guid.substr(0, 5), "01.0f") << fast_guid;
  EXPECT_EQ(cyc_guid.substr(0, 5), "01.10") << cyc_guid;
  std::cout << "[ info ] fast " << fast_guid << " vendor 0x" << std::hex
            << observer.vendor_of(fast_guid) << ", cyclone " << cyc_guid << " vendor 0x"
            << observer.vendor_of(cyc_guid) << std::dec << "\n";
}

/// Late joiner: `first` has been announcing for 1.2 s (past either stack's initial SPDP burst)
/// when `second` is created; returns the time from then until the stream matched both ways.
template <typename First, typename Second>
std::int64_t late_join_ns(const NetworkSettings& s1, const NetworkSettings& s2) {
  auto first = std::make_unique<First>(s1, "csc-test-first");
  auto pub = first->open_publisher(spec("csc_test_join", StreamKind::Force, "master", 0));
  std::this_thread::sleep_for(1200ms);
  const auto t0 = monotonic_ns();
  auto second = std::make_unique<Second>(s2, "csc-test-second");
  auto sub = second->open_subscriber(spec("csc_test_join", StreamKind::Force, "slave", 1));
  if (!wait_until([&] { return pub->matched() >= 1 && sub->matched() >= 1; }, 5000ms)) return -1;
  return monotonic_ns() - t0;
}

/// Unicast discovery on loopback takes well under the 2 s bound whichever stack starts first
/// (Fast DDS 2.9 does not answer a new participant's announcement: a Cyclone late joiner
/// learns of it from its next periodic announcement, 500 ms at most).
TEST_F(Cyclone, DiscoveryOfALateJoinerTakesLessThanTwoSeconds) {
  const NetworkSettings c1 = loopback(next_partition());
  const auto cc = late_join_ns<CycloneDdsTransport, CycloneDdsTransport>(c1, c1);
  const NetworkSettings c2 = loopback(next_partition());
  const auto fc = late_join_ns<FastDdsTransport, CycloneDdsTransport>(loopback(c2.partition, "fastdds"), c2);
  const NetworkSettings c3 = loopback(next_partition());
  const auto cf = late_join_ns<CycloneDdsTransport, FastDdsTransport>(c3, loopback(c3.partition, "fastdds"));
  std::cout << "[ info ] late joiner matched after: cyclone then cyclone " << cc / 1000
            << " us, fast then cyclone " << fc / 1000 << " us, cyclone then fast " << cf / 1000
            << " us\n";
  for (const auto dt : {cc, fc, cf}) {
    EXPECT_GT(dt, 0) << "no match within 5 s";
    EXPECT_LT(dt, 2'000'000'000);
  }
}

TEST_F(Cyclone, MixedVendorsControlRoundTrip) {
  const std::string partition = next_partition();
  for (int dir = 0; dir < 2; ++dir) {
    SCOPED_TRACE(dir == 0 ? "Cyclone master, Fast DDS launcher" : "Fast DDS master, Cyclone launcher");
    auto f = std::make_unique<FastDdsTransport>(loopback(partition, "fastdds"), "csc-test-fast");
    auto c = make_cyclone(loopback(partition, "cyclonedds"), "csc-test-cyclone");
    std::unique_ptr<FastDdsControlChannel> fc = f->open_control_channel(dir == 0 ? "launcher" : "master");
    std::unique_ptr<CycloneDdsControlChannel> cc = c->open_control_channel(dir == 0 ? "master" : "launcher");
    const auto matched = [&] {
      return fc->status_matched() >= 2 && fc->command_matched() >= 2 && cc->status_matched() >= 2 &&
             cc->command_matched() >= 2;
    };
    if (dir == 0)
      control_round_trip(*cc, *fc, matched);
    else
      control_round_trip(*fc, *cc, matched);
  }
}

/// A raw Fast DDS writer sending a CompositeSample that fits the IDL (16 + 20 values) but not
/// a Sample (36 > 32): the Cyclone subscriber must refuse it, never hand over a truncated one.
TEST_F(Cyclone, SubscriberRefusesSamplesThatDoNotFit) {
  const NetworkSettings s = loopback(next_partition());
  auto b = make_cyclone(s, "csc-test-b");
  auto sub = b->open_subscriber(spec("csc_test_composite", StreamKind::Composite, "slave", 1));

  const NetworkSettings fs = loopback(s.partition, "fastdds");
  const int id = fdetail::acquire_participant_id(fs.domain, fs.interfaces);
  auto* factory = fdds::DomainParticipantFactory::get_instance();
  fdds::DomainParticipant* p = factory->create_participant(
      static_cast<fdds::DomainId_t>(fs.domain), fdetail::participant_qos(fs, "csc-test-raw", id));
  ASSERT_NE(p, nullptr);
  fdds::TypeSupport ts(new csc::msg::CompositeSamplePubSubType());
  ts.register_type(p);
  fdds::Topic* topic = p->create_topic("csc_test_composite", ts.get_type_name(), fdds::TOPIC_QOS_DEFAULT);
  fdds::Publisher* dp = p->create_publisher(fdetail::publisher_qos(fs.partition));
  fdds::DataWriter* w = dp->create_datawriter(topic, fdetail::stream_writer_qos());
  ASSERT_NE(w, nullptr);
  const bool matched = wait_until(
      [&] {
        fdds::PublicationMatchedStatus st;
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
  fdetail::release_participant_id(fs.domain, id);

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

// --- keyed topics ----------------------------------------------------------------------------

/// Two writers (nodes A, B) on ONE topic; readers for A, for B and for every writer (the
/// positive control). 100 samples per writer: more than the keep-last depth and the readers'
/// 64 instances, so a key that changed with every sample would show.
template <typename PA, typename PB, typename SA, typename SB, typename SAll>
void check_keyed(PA& pa, PB& pb, SA& sa, SB& sb, SAll& all) {
  ASSERT_TRUE(wait_until(
      [&] {
        return pa.matched() >= 3 && pb.matched() >= 3 && sa.matched() >= 2 && sb.matched() >= 2 &&
               all.matched() >= 2;
      },
      5000ms))
      << "no match within 5 s";
  constexpr std::uint64_t n = 100;
  const auto got = csc::test::exchange_keyed(pa, pb, {&sa, &sb, &all}, {n, n, 2 * n}, n);
  const auto seq = csc::test::iota_seq(n);
  EXPECT_EQ(got[0].seq_a, seq);
  EXPECT_TRUE(got[0].seq_b.empty()) << got[0].seq_b.size() << " samples of B reached A's subscriber";
  EXPECT_EQ(got[1].seq_b, seq);
  EXPECT_TRUE(got[1].seq_a.empty()) << got[1].seq_a.size() << " samples of A reached B's subscriber";
  EXPECT_EQ(got[2].seq_a, seq);  // positive control: the topic carries both writers
  EXPECT_EQ(got[2].seq_b, seq);
  for (const auto& g : got) EXPECT_EQ(g.other, 0u);
  EXPECT_EQ(sa.foreign(), n);  // the other writer's samples: counted, not handed over
  EXPECT_EQ(sb.foreign(), n);
  EXPECT_EQ(all.foreign(), 0u);
  EXPECT_EQ(sa.instances(), 2);  // one DDS instance per writer node
  EXPECT_EQ(sb.instances(), 2);
  EXPECT_EQ(all.instances(), 2);
  EXPECT_EQ(sa.dropped() + sb.dropped() + all.dropped(), 0u);
  EXPECT_EQ(sa.rejected() + sb.rejected() + all.rejected(), 0u);
}

TEST_F(Cyclone, KeyedTopicHandsEachSubscriberItsWritersInstanceOnly) {
  using csc::test::keyed_spec;
  const NetworkSettings cs = loopback(next_partition(), "cyclonedds");
  auto wa = make_cyclone(cs, "csc-test-wa");
  auto wb = make_cyclone(cs, "csc-test-wb");
  auto r = make_cyclone(cs, "csc-test-r");
  const std::string topic = "csc_test_keyed";
  auto pa = wa->open_publisher(keyed_spec(topic, StreamKind::Force, "nodeA", ""));
  auto pb = wb->open_publisher(keyed_spec(topic, StreamKind::Force, "nodeB", ""));
  auto sa = r->open_subscriber(keyed_spec(topic, StreamKind::Force, "reader", "nodeA"));
  auto sb = r->open_subscriber(keyed_spec(topic, StreamKind::Force, "reader", "nodeB"));
  auto all = r->open_subscriber(keyed_spec(topic, StreamKind::Force, "reader", ""));
  check_keyed(*pa, *pb, *sa, *sb, *all);
  auto t = keyed_spec(topic, StreamKind::Force, "reader", std::string(65, 'x'));
  EXPECT_THROW(r->open_subscriber(t), std::invalid_argument);
}

// Mixed vendors on one keyed topic: writer A on Fast DDS, writer B on Cyclone DDS; Cyclone
// readers select A (the Fast DDS writer), B, or both; a Fast DDS reader selects B (the
// Cyclone writer). The key (the writer's node) is read the same way by both stacks.
TEST_F(Cyclone, MixedVendorsKeyedTopicSelectsInstances) {
  using csc::test::keyed_spec;
  const std::string partition = next_partition();
  auto f = std::make_unique<FastDdsTransport>(loopback(partition, "fastdds"), "csc-test-fast");
  auto fr = std::make_unique<FastDdsTransport>(loopback(partition, "fastdds"), "csc-test-fast-r");
  auto c = make_cyclone(loopback(partition, "cyclonedds"), "csc-test-cyclone");
  auto cr = make_cyclone(loopback(partition, "cyclonedds"), "csc-test-cyclone-r");
  const std::string topic = "csc_test_keyed_mixed";
  auto pa = f->open_publisher(keyed_spec(topic, StreamKind::Composite, "nodeA", ""));
  auto pb = c->open_publisher(keyed_spec(topic, StreamKind::Composite, "nodeB", ""));
  auto sa = cr->open_subscriber(keyed_spec(topic, StreamKind::Composite, "reader", "nodeA"));
  auto sb = cr->open_subscriber(keyed_spec(topic, StreamKind::Composite, "reader", "nodeB"));
  auto all = cr->open_subscriber(keyed_spec(topic, StreamKind::Composite, "reader", ""));
  auto fb = fr->open_subscriber(keyed_spec(topic, StreamKind::Composite, "freader", "nodeB"));
  // The writers really are the two vendors (Cyclone's discovery data of A's writer). Matching
  // is seen from each side on its own schedule: the Fast DDS writer may count the Cyclone
  // reader before that reader lists the writer, so wait for both views.
  auto a_is_fast = [&] {
    for (const auto& w : sa->matched_endpoints())
      if (w.participant_guid == f->participant_info().guid) return true;
    return false;
  };
  ASSERT_TRUE(wait_until([&] { return fb->matched() >= 2 && pa->matched() >= 4 && pb->matched() >= 4 && a_is_fast(); },
                         5000ms))
      << "a_is_fast " << a_is_fast();
  EXPECT_EQ(f->participant_info().guid.substr(0, 5), "01.0f");
  EXPECT_EQ(c->participant_info().guid.substr(0, 5), "01.10");
  check_keyed(*pa, *pb, *sa, *sb, *all);
  // Cyclone writer → Fast DDS reader: only B's samples, A's counted as foreign.
  Sample smp;
  std::vector<std::uint64_t> fseq;
  std::size_t fother = 0;
  while (fb->pop(smp)) (smp.h.source == 2 ? fseq.push_back(smp.h.seq) : void(++fother));
  EXPECT_EQ(fseq, csc::test::iota_seq(100));
  EXPECT_EQ(fother, 0u);
  EXPECT_EQ(fb->foreign(), 100u);
  EXPECT_EQ(fb->instances(), 2);
}

}  // namespace
