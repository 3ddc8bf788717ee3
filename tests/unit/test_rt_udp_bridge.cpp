// The udp_bridge device (device/udp_bridge.hpp) against a fake device peer in this process:
// raw UDP sockets on 127.0.0.1 that speak the packet layout of device/udp_packet.hpp by hand
// (an independent encoder: the bytes are written here, not by udp_encode). Byte order,
// sequence checks, malformed and non-finite packets, limits, timeouts, and the start-up error.
#include <arpa/inet.h>
#include <netinet/in.h>
#include <poll.h>
#include <sys/socket.h>
#include <unistd.h>

#include <gtest/gtest.h>

#include <bit>
#include <thread>
#include <cmath>
#include <cstring>
#include <vector>

#include "config/section.hpp"
#include "device/udp_bridge.hpp"
#include "runtime/trial.hpp"
#include "support/reference.hpp"

using namespace csc;

namespace {

// Ports from the pid, so parallel test processes do not collide.
int base_port() { return 30000 + static_cast<int>(::getpid() % 10000) * 2; }

// The fake peer: a bound socket that sends raw doubles in the byte order it is told.
struct FakePeer {
  int fd = -1;
  sockaddr_in to{};
  bool big = false;
  FakePeer(int listen_port, int node_port, bool big_endian) : big(big_endian) {
    fd = ::socket(AF_INET, SOCK_DGRAM, 0);
    sockaddr_in a{};
    a.sin_family = AF_INET;
    a.sin_port = htons(static_cast<std::uint16_t>(listen_port));
    a.sin_addr.s_addr = htonl(INADDR_LOOPBACK);
    EXPECT_EQ(::bind(fd, reinterpret_cast<sockaddr*>(&a), sizeof a), 0);
    to = a;
    to.sin_port = htons(static_cast<std::uint16_t>(node_port));
  }
  ~FakePeer() { ::close(fd); }
  void send(const std::vector<double>& v) const {
    std::vector<unsigned char> bytes(8 * v.size());
    for (std::size_t i = 0; i < v.size(); ++i) {
      std::uint64_t b;
      std::memcpy(&b, &v[i], 8);
      for (int k = 0; k < 8; ++k) {  // byte k of the value, most significant first when big
        const int shift = big ? 8 * (7 - k) : 8 * k;
        bytes[8 * i + static_cast<std::size_t>(k)] = static_cast<unsigned char>((b >> shift) & 0xff);
      }
    }
    ::sendto(fd, bytes.data(), bytes.size(), 0, reinterpret_cast<const sockaddr*>(&to), sizeof to);
  }
  // One state packet of one joint: [version, seq, t, n, flags, x, v, f].
  void state(double seq, double x, double v, double f, unsigned flags = 1) const {
    send({1.0, seq, 0.001 * seq, 1.0, static_cast<double>(flags), x, v, f});
  }
  // The next command packet, decoded; empty if none within 1 s.
  std::vector<double> command() const {
    pollfd p{fd, POLLIN, 0};
    if (::poll(&p, 1, 1000) <= 0) return {};
    unsigned char buf[1024];
    const ssize_t n = ::recv(fd, buf, sizeof buf, 0);
    std::vector<double> out(static_cast<std::size_t>(n) / 8);
    for (std::size_t i = 0; i < out.size(); ++i) {
      std::uint64_t b = 0;
      for (int k = 0; k < 8; ++k) {
        const int shift = big ? 8 * (7 - k) : 8 * k;
        b |= static_cast<std::uint64_t>(buf[8 * i + static_cast<std::size_t>(k)]) << shift;
      }
      std::memcpy(&out[i], &b, 8);
    }
    return out;
  }
};

device::UdpBridgeDevice::Params params(int local, int remote, bool big, double limit = 5.0) {
  device::UdpBridgeDevice::Params p;
  p.info.type = "udp_bridge";
  p.info.dof = 1;
  p.info.command_limit[0] = limit;
  p.info.has_button = true;
  p.local = {"127.0.0.1", local};
  p.remote = {"127.0.0.1", remote};
  p.order = big ? device::UdpByteOrder::Big : device::UdpByteOrder::Little;
  p.timeout_ns = 100'000'000;
  p.connect_timeout_ns = 400'000'000;
  return p;
}

// Gives the kernel a moment to deliver loopback datagrams.
void settle() { ::usleep(20000); }

}  // namespace

TEST(UdpBridge, BigEndianStatesAreDecodedStaleAndBadPacketsDroppedCommandsEncoded) {
  const int P = base_port(), Q = base_port() + 1;
  FakePeer peer(P, Q, true);
  device::UdpBridgeDevice dev(params(Q, P, true));
  peer.state(0, 0.1, 0.0, 0.0);  // before start: a late bind would lose it, so resend below
  std::thread feeder([&] {
    for (int k = 1; k <= 20; ++k) {
      ::usleep(10000);
      peer.state(k, 0.25, -1.5, 0.75, 1 | 2);
    }
  });
  dev.start(0);
  feeder.join();
  settle();
  device::DeviceState s;
  dev.read(1'000'000, s);
  EXPECT_EQ(s.position[0], 0.25);
  EXPECT_EQ(s.velocity[0], -1.5);
  EXPECT_EQ(s.force[0], 0.75);
  EXPECT_TRUE(s.button);
  EXPECT_TRUE(s.ok);
  const auto c0 = dev.counters();
  EXPECT_GE(c0.received, 1u);
  EXPECT_EQ(c0.malformed, 0u);

  peer.state(20, 9.0, 0, 0);                          // same sequence: stale
  peer.state(3, 9.0, 0, 0);                           // older: stale
  peer.send({1.0, 21, 0.021, 1.0, 1.0, 9.0, 0.0});    // 7 doubles: malformed
  peer.send({2.0, 22, 0.022, 1.0, 1.0, 9.0, 0, 0});   // version 2: malformed
  peer.send({1.0, 23, 0.023, 2.0, 1.0, 9.0, 0, 0});   // 2 joints announced: malformed
  peer.state(24, std::nan(""), 0, 0);                  // non-finite
  settle();
  dev.read(2'000'000, s);
  EXPECT_EQ(s.position[0], 0.25) << "none of the bad packets was taken";
  const auto c1 = dev.counters();
  EXPECT_EQ(c1.stale - c0.stale, 2u);
  EXPECT_EQ(c1.malformed, 3u);
  EXPECT_EQ(c1.nonfinite, 1u);
  peer.state(25, 0.3, 0, 0);  // a newer valid one is taken again
  settle();
  dev.read(3'000'000, s);
  EXPECT_EQ(s.position[0], 0.3);

  // Commands: [version, seq, t, n, u]; clamped to the limit, NaN → 0, zero_output → 0.
  const double big_cmd = 7.0, nan_cmd = std::nan("");
  dev.write(3'000'000, &big_cmd);
  dev.write(4'000'000, &nan_cmd);
  dev.zero_output();
  std::vector<std::vector<double>> got;
  for (int k = 0; k < 3; ++k) got.push_back(peer.command());
  ASSERT_EQ(got[0].size(), 5u);
  EXPECT_EQ(got[0][0], 1.0);
  EXPECT_EQ(got[0][3], 1.0);
  EXPECT_EQ(got[0][4], 5.0) << "clamped to the limit";
  ASSERT_EQ(got[1].size(), 5u);
  EXPECT_EQ(got[1][4], 0.0) << "never a NaN to the actuator";
  ASSERT_EQ(got[2].size(), 5u);
  EXPECT_EQ(got[2][4], 0.0);
  EXPECT_LT(got[0][1], got[1][1]);
  EXPECT_LT(got[1][1], got[2][1]) << "sequence numbers increase";
  EXPECT_EQ(dev.counters().sent, 3u);
}

TEST(UdpBridge, SilenceBecomesADeviceFaultAfterTheTimeout) {
  const int P = base_port() + 2, Q = base_port() + 3;
  FakePeer peer(P, Q, false);
  device::UdpBridgeDevice dev(params(Q, P, false));
  std::thread feeder([&] {
    for (int k = 0; k < 20; ++k) {
      ::usleep(10000);
      peer.state(k, 0.1, 0, 0);
    }
  });
  dev.start(0);
  feeder.join();
  settle();
  device::DeviceState s;
  const std::int64_t t = 1'000'000'000;
  dev.read(t, s);  // drains: the last arrival is "now" = t
  EXPECT_TRUE(s.ok);
  dev.read(t + 90'000'000, s);
  EXPECT_TRUE(s.ok) << "90 ms < timeout 100 ms";
  dev.read(t + 110'000'000, s);
  EXPECT_FALSE(s.ok) << "110 ms of silence";
  dev.read(t + 120'000'000, s);
  EXPECT_EQ(dev.counters().timeouts, 1u) << "one silence, counted once";
  peer.state(100, 0.2, 0, 0);
  settle();
  dev.read(t + 130'000'000, s);
  EXPECT_TRUE(s.ok) << "states again: the device is ok (the node's DeviceFault latch is the runtime's)";
  EXPECT_EQ(s.position[0], 0.2);
}

TEST(UdpBridge, AByteOrderMismatchIsRefusedAtStartWithAClearError) {
  const int P = base_port() + 4, Q = base_port() + 5;
  FakePeer peer(P, Q, true);                        // the peer speaks big endian …
  device::UdpBridgeDevice dev(params(Q, P, false));  // … the node expects little
  std::thread feeder([&] {
    for (int k = 0; k < 30; ++k) {
      ::usleep(10000);
      peer.state(k, 0.1, 0, 0);
    }
  });
  try {
    dev.start(0);
    FAIL() << "expected start() to throw";
  } catch (const device::DeviceOpenError& e) {
    const std::string m = e.what();
    EXPECT_NE(m.find("no valid state packet on 127.0.0.1:" + std::to_string(Q)), std::string::npos) << m;
    EXPECT_NE(m.find("byte order"), std::string::npos) << m;
  }
  feeder.join();
  EXPECT_GT(dev.counters().malformed, 0u) << "the packets came and were refused (not merely absent)";
  EXPECT_EQ(dev.counters().received, 0u);
}

TEST(UdpBridge, EndpointsAndKeysAreCheckedAtLoad) {
  device::UdpEndpoint e;
  EXPECT_TRUE(device::parse_udp_endpoint("127.0.0.1:25000", e));
  EXPECT_EQ(e.port, 25000);
  for (const char* bad : {"127.0.0.1", "127.0.0.1:0", "127.0.0.1:70000", "localhost:25000", ":25000", "127.0.0.1:25x"})
    EXPECT_FALSE(device::parse_udp_endpoint(bad, e)) << bad;
  try {
    runtime::load_trial(test::source_path("config/ch6_delay.yaml"),
                        {"nodes.slave.device={type: udp_bridge, local: '127.0.0.1:25001', remote: '127.0.0.1', command_limit: 5}"});
    FAIL() << "expected a ConfigError";
  } catch (const config::ConfigError& err) {
    const std::string m = err.what();
    EXPECT_NE(m.find("nodes.slave.device.remote"), std::string::npos) << m;
    EXPECT_NE(m.find("address and port"), std::string::npos) << m;
  }
  // Positive control: well-formed keys load (no socket is opened at load).
  EXPECT_NO_THROW(runtime::load_trial(
      test::source_path("config/ch6_delay.yaml"),
      {"nodes.slave.device={type: udp_bridge, local: '127.0.0.1:25001', remote: '127.0.0.1:25000', command_limit: 5}"}));
}
