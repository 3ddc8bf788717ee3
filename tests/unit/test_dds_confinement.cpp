// csc-teleop — each DDS backend stays where its settings put it: what Fast DDS holds as its
// participant's configuration and announces, what Cyclone DDS is configured with, the UDP
// sockets each opens (IPv4, bound to the interface or, Cyclone 0.10's receive sockets,
// INADDR_ANY at its well-known ports; no multicast group joined), the RTPS packets of the
// domain (on lo, on no other interface), nothing in /dev/shm.
#include <arpa/inet.h>
#include <dirent.h>
#include <ifaddrs.h>
#include <netinet/in.h>
#include <sys/socket.h>
#include <unistd.h>

#include <gtest/gtest.h>

#include <algorithm>
#include <cstring>
#include <iostream>
#include <set>
#include <sstream>

#include "support/dds_backends.hpp"
#include "support/packet_counter.hpp"
#include "transport/dds/dds_limits.hpp"
#include "transport/fastdds/fastdds_qos.hpp"

namespace {

using namespace csc::transport;
using namespace csc::test;
using namespace std::chrono_literals;
namespace detail = csc::transport::fastdds_detail;

const auto* const g_env = ::testing::AddGlobalTestEnvironment(new ShmEnvironment);

bool fast_locators_loopback(const std::vector<FastDdsLocator>& v) {
  if (v.empty()) return false;
  return std::all_of(v.begin(), v.end(), [](const FastDdsLocator& l) {
    return l.kind == "UDPv4" && l.address == "127.0.0.1" && !l.multicast;
  });
}

// --- Fast DDS --------------------------------------------------------------------------------

struct ProcUdpSocket {
  std::string local;  // "0100007F:1CE8"
  bool v6 = false;
};

/// UDP sockets of this process (inode of /proc/self/fd matched against /proc/self/net/udp*).
std::vector<ProcUdpSocket> proc_udp_sockets() {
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
  std::vector<ProcUdpSocket> out;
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

TEST(FastDdsConfinement, ParticipantIsConfinedToLoopbackUnicast) {
  const NetworkSettings s = loopback(next_partition(), "fastdds");
  auto a = std::make_unique<FastDdsTransport>(s, "csc-test-a");
  auto b = std::make_unique<FastDdsTransport>(s, "csc-test-b");
  auto pub = a->open_publisher(stream_spec("csc_test_composite", StreamKind::Composite, "master"));
  auto sub = b->open_subscriber(stream_spec("csc_test_composite", StreamKind::Composite, "slave", "master"));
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
    EXPECT_TRUE(fast_locators_loopback(info.metatraffic_unicast));
    EXPECT_TRUE(fast_locators_loopback(info.default_unicast));
    EXPECT_TRUE(fast_locators_loopback(info.initial_peers));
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
  EXPECT_TRUE(fast_locators_loopback(it->metatraffic_unicast));
  EXPECT_TRUE(fast_locators_loopback(it->default_unicast));
  EXPECT_TRUE(it->metatraffic_multicast.empty());
  EXPECT_TRUE(it->default_multicast.empty());
  EXPECT_EQ(it->metatraffic_unicast.front().port,
            detail::metatraffic_unicast_port(s.domain, a_info.participant_id));
  std::cout << "[ info ] participant ids " << a_info.participant_id << "," << b_info.participant_id
            << "; B discovered A " << (it->discovered_ns - b_info.created_ns) / 1000
            << " us after B was created\n";

  // Every UDP socket of this process is bound to 127.0.0.1; none is IPv6.
  const auto sockets = proc_udp_sockets();
  EXPECT_GE(sockets.size(), 4u);
  for (const auto& u : sockets) {
    EXPECT_FALSE(u.v6) << u.local;
    EXPECT_EQ(u.local.substr(0, 9), "0100007F:") << u.local;
  }
  // No shared memory while the participants live and talk.
  EXPECT_TRUE(shm_in_use().empty());
}

// --- Cyclone DDS -----------------------------------------------------------------------------

TEST(CycloneSettings, ConfigurationIsConfinedToTheInterfaces) {
  NetworkSettings s = loopback(next_partition(), "cyclonedds");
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

TEST(CycloneConfinement, ParticipantIsConfinedToLoopbackUnicast) {
  const NetworkSettings s = loopback(next_partition(), "cyclonedds");
  csc::test::RtpsPacketCounter on_lo("lo", s.domain);
  std::vector<std::unique_ptr<csc::test::RtpsPacketCounter>> elsewhere;
  for (const auto& i : csc::test::RtpsPacketCounter::other_interfaces())
    elsewhere.push_back(std::make_unique<csc::test::RtpsPacketCounter>(i, s.domain));
  const auto sockets_before = own_udp_sockets();

  auto a = std::make_unique<CycloneDdsTransport>(s, "csc-test-a");
  auto b = std::make_unique<CycloneDdsTransport>(s, "csc-test-b");
  auto pub = a->open_publisher(stream_spec("csc_test_composite", StreamKind::Composite, "master"));
  auto sub = b->open_subscriber(stream_spec("csc_test_composite", StreamKind::Composite, "slave", "master"));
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
  EXPECT_TRUE(fast_locators_loopback(seen.metatraffic_unicast));
  EXPECT_TRUE(fast_locators_loopback(seen.default_unicast));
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

}  // namespace
