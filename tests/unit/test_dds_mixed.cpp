// csc-teleop — Fast DDS and Cyclone DDS nodes of one trial talk to each other: streams both
// ways (every field), control both ways, per-writer topics read across vendors, a late joiner
// of either stack discovered quickly; each side sees, from discovery data and the vendor id on
// the wire, that its peer is the other vendor.
#include <gtest/gtest.h>

#include <fastdds/dds/domain/DomainParticipant.hpp>
#include <fastdds/dds/domain/DomainParticipantFactory.hpp>
#include <fastdds/dds/domain/DomainParticipantListener.hpp>

#include <iostream>
#include <map>
#include <mutex>
#include <sstream>

#include "support/dds_backends.hpp"
#include "support/dds_control.hpp"
#include "transport/dds/dds_limits.hpp"
#include "transport/fastdds/fastdds_qos.hpp"

namespace {

using namespace csc::transport;
using namespace csc::test;
using namespace std::chrono_literals;
namespace fdetail = csc::transport::fastdds_detail;
namespace fdds = eprosima::fastdds::dds;
namespace frtps = eprosima::fastrtps::rtps;

const auto* const g_env = ::testing::AddGlobalTestEnvironment(new ShmEnvironment);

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
TEST(MixedVendors, MixedVendorsExchangeBothWaysAndThePeerIsTheOtherVendor) {
  const std::string partition = next_partition();
  const NetworkSettings fs = loopback(partition, "fastdds");
  const NetworkSettings cs = loopback(partition, "cyclonedds");
  VendorObserver observer(fs);
  ASSERT_TRUE(observer.ok());
  const auto t0 = monotonic_ns();
  auto f = std::make_unique<FastDdsTransport>(fs, "csc-test-fast");
  auto c = std::make_unique<CycloneDdsTransport>(cs, "csc-test-cyclone");
  auto f2c_pub = f->open_publisher(stream_spec("csc_test_f2c", StreamKind::Composite, "master"));
  auto f2c_sub = c->open_subscriber(stream_spec("csc_test_f2c", StreamKind::Composite, "slave", "master"));
  auto c2f_pub = c->open_publisher(stream_spec("csc_test_c2f", StreamKind::Force, "slave"));
  auto c2f_sub = f->open_subscriber(stream_spec("csc_test_c2f", StreamKind::Force, "master", "slave"));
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
  EXPECT_EQ(writers[0].topic, csc::transport::dds::stream_topic("csc_test_f2c", "master"));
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
  auto pub = first->open_publisher(stream_spec("csc_test_join", StreamKind::Force, "master"));
  std::this_thread::sleep_for(1200ms);
  const auto t0 = monotonic_ns();
  auto second = std::make_unique<Second>(s2, "csc-test-second");
  auto sub = second->open_subscriber(stream_spec("csc_test_join", StreamKind::Force, "slave", "master"));
  if (!wait_until([&] { return pub->matched() >= 1 && sub->matched() >= 1; }, 5000ms)) return -1;
  return monotonic_ns() - t0;
}

/// Unicast discovery on loopback takes well under the 2 s bound whichever stack starts first
/// (Fast DDS 2.9 does not answer a new participant's announcement: a Cyclone late joiner
/// learns of it from its next periodic announcement, 500 ms at most).
TEST(MixedVendors, DiscoveryOfALateJoinerTakesLessThanTwoSeconds) {
  const NetworkSettings c1 = loopback(next_partition(), "cyclonedds");
  const auto cc = late_join_ns<CycloneDdsTransport, CycloneDdsTransport>(c1, c1);
  const NetworkSettings c2 = loopback(next_partition(), "cyclonedds");
  const auto fc = late_join_ns<FastDdsTransport, CycloneDdsTransport>(loopback(c2.partition, "fastdds"), c2);
  const NetworkSettings c3 = loopback(next_partition(), "cyclonedds");
  const auto cf = late_join_ns<CycloneDdsTransport, FastDdsTransport>(c3, loopback(c3.partition, "fastdds"));
  std::cout << "[ info ] late joiner matched after: cyclone then cyclone " << cc / 1000
            << " us, fast then cyclone " << fc / 1000 << " us, cyclone then fast " << cf / 1000
            << " us\n";
  for (const auto dt : {cc, fc, cf}) {
    EXPECT_GT(dt, 0) << "no match within 5 s";
    EXPECT_LT(dt, 2'000'000'000);
  }
}

TEST(MixedVendors, MixedVendorsControlRoundTrip) {
  const std::string partition = next_partition();
  for (int dir = 0; dir < 2; ++dir) {
    SCOPED_TRACE(dir == 0 ? "Cyclone master, Fast DDS launcher" : "Fast DDS master, Cyclone launcher");
    auto f = std::make_unique<FastDdsTransport>(loopback(partition, "fastdds"), "csc-test-fast");
    auto c = std::make_unique<CycloneDdsTransport>(loopback(partition, "cyclonedds"), "csc-test-cyclone");
    auto fc = f->open_control_channel(dir == 0 ? "launcher" : "master");
    auto cc = c->open_control_channel(dir == 0 ? "master" : "launcher");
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

/// Per-writer topics across vendors: writer A on Fast DDS and writer B on Cyclone DDS of one
/// stream kind; a Cyclone participant reads both (a port each), a Fast DDS one reads B. Every
/// port gets its writer's samples only, all of them in order.
TEST(MixedVendors, PerWriterTopicsReachTheirReadersAcrossVendors) {
  const std::string partition = next_partition();
  auto f = std::make_unique<FastDdsTransport>(loopback(partition, "fastdds"), "csc-test-fast");
  auto fr = std::make_unique<FastDdsTransport>(loopback(partition, "fastdds"), "csc-test-fast-r");
  auto c = std::make_unique<CycloneDdsTransport>(loopback(partition, "cyclonedds"), "csc-test-cyclone");
  auto cr = std::make_unique<CycloneDdsTransport>(loopback(partition, "cyclonedds"), "csc-test-cyclone-r");
  const std::string topic = "csc_test_mixed";
  auto pa = f->open_publisher(stream_spec(topic, StreamKind::Composite, "nodeA", "", 1024));
  auto pb = c->open_publisher(stream_spec(topic, StreamKind::Composite, "nodeB", "", 1024));
  auto sa = cr->open_subscriber(stream_spec(topic, StreamKind::Composite, "reader", "nodeA", 1024));
  auto sb = cr->open_subscriber(stream_spec(topic, StreamKind::Composite, "reader", "nodeB", 1024));
  auto fb = fr->open_subscriber(stream_spec(topic, StreamKind::Composite, "freader", "nodeB", 1024));
  // The Cyclone reader of A really reads the Fast DDS writer (its discovery data).
  auto a_is_fast = [&] {
    for (const auto& w : sa->matched_endpoints())
      if (w.participant_guid == f->participant_info().guid) return true;
    return false;
  };
  ASSERT_TRUE(wait_until([&] { return pa->matched() >= 1 && pb->matched() >= 2 && sb->matched() >= 1 &&
                                      fb->matched() >= 1 && a_is_fast(); },
                         5000ms))
      << "a_is_fast " << a_is_fast();
  constexpr std::uint64_t n = 100;
  for (std::uint64_t k = 0; k < n; ++k) {
    Sample a = make_sample(k, 2, 0), b = make_sample(k, 3, 1);
    a.h.source = 1;
    b.h.source = 2;
    ASSERT_TRUE(pa->publish(a));
    ASSERT_TRUE(pb->publish(b));
    std::this_thread::sleep_for(1ms);
  }
  const auto got_a = receive(*sa, n, 3000ms), got_b = receive(*sb, n, 3000ms), got_fb = receive(*fb, n, 3000ms);
  ASSERT_EQ(got_a.size(), n);
  ASSERT_EQ(got_b.size(), n);
  ASSERT_EQ(got_fb.size(), n);
  for (std::uint64_t k = 0; k < n; ++k) {
    EXPECT_EQ(got_a[k].h.source, 1u);
    EXPECT_EQ(got_a[k].h.seq, k);
    EXPECT_EQ(got_b[k].h.source, 2u);
    EXPECT_EQ(got_fb[k].h.source, 2u);
    EXPECT_EQ(got_fb[k].h.seq, k);
  }
  for (auto* s : {sa.get(), sb.get(), fb.get()}) {
    EXPECT_EQ(s->foreign(), 0u);
    EXPECT_EQ(s->rejected(), 0u);
    EXPECT_EQ(s->instances(), 1);
  }
}

}  // namespace
