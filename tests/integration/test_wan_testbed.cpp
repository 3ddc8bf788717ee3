// The WAN test bed itself (tests/support/wan_testbed.hpp), with real packets: one TCP port
// reaches each site and nothing else does, each site sees the other at its public address
// (masquerade), the router drops the configured share of packets and holds a site's uplink to
// its rate, no namespace has a route out, and everything is gone afterwards.
#include <gtest/gtest.h>

#include <cmath>
#include <regex>

#include "support/process.hpp"
#include "support/reference.hpp"
#include "support/wan_testbed.hpp"

using namespace csc;
using namespace std::chrono_literals;

namespace {

const std::string kProbe = test::source_path("tests/support/tcp_probe.py");

struct Transfer {
  bool connected = false;
  std::string peer;  ///< the address the server saw
  std::uint64_t bytes = 0;
  double seconds = 0;
  std::string output;
};

/// Sends `bytes` from site `from` to the other site's public address and `port`, a server
/// listening on `port` of the other site's host.
Transfer transfer(const test::WanTestbed& bed, char from, std::uint32_t port, std::uint64_t bytes, const std::string& dir,
                  int timeout_s = 10) {
  const char to = from == 'a' ? 'b' : 'a';
  const std::string host = to == 'a' ? bed.host_a() : bed.host_b();
  const std::string target = to == 'a' ? bed.public_a() : bed.public_b();
  const pid_t server = test::spawn_tagged(bed.in(to, {"/usr/bin/python3", kProbe, "serve", host, std::to_string(port), std::to_string(timeout_s + 3)}),
                                          dir + "/serve.out");
  std::this_thread::sleep_for(300ms);  // the server binds
  const auto r = test::run(bed.in(from, {"/usr/bin/python3", kProbe, "send", target, std::to_string(port), std::to_string(bytes), std::to_string(timeout_s)}),
                           20s, dir + "/send.out");
  test::wait_or_kill(server, 20s);
  Transfer t;
  t.output = r.output;
  std::smatch m;
  if (r.exit_code == 0 && std::regex_search(r.output, m, std::regex("peer=(\\S+) bytes=(\\d+) seconds=([0-9.]+)"))) {
    t.connected = true;
    t.peer = m[1];
    t.bytes = std::stoull(m[2]);
    t.seconds = std::stod(m[3]);
  }
  return t;
}

}  // namespace

TEST(WanTestbed, OnePortPerSiteThroughNatWithLossAndAThinUplink) {
  test::TempDir dir("wan-testbed");
  std::string names[3];
  {
    test::WanTestbed bed(dir.path(), {});
    ASSERT_TRUE(bed.ok()) << "cannot build the test bed (needs root, veth, nftables): " << bed.error();
    names[0] = bed.ns_a(), names[1] = bed.ns_r(), names[2] = bed.ns_b();
    // No route out of the two subnets anywhere: no packet can leave the namespaces.
    for (char s : {'a', 'r', 'b'}) {
      const auto r = test::run(bed.in(s, {"/bin/ip", "route", "show", "default"}), 20s, dir / "route.out");
      EXPECT_EQ(r.exit_code, 0);
      EXPECT_EQ(r.output, "") << s << " has a default route";
    }

    // The forwarded port reaches site B's host; B sees A at A's public address.
    const Transfer ab = transfer(bed, 'a', bed.port_b(), 100000, dir.path());
    ASSERT_TRUE(ab.connected) << ab.output;
    EXPECT_EQ(ab.bytes, 100000u);
    EXPECT_EQ(ab.peer, bed.public_a());
    const Transfer ba = transfer(bed, 'b', bed.port_a(), 100000, dir.path());
    ASSERT_TRUE(ba.connected) << ba.output;
    EXPECT_EQ(ba.peer, bed.public_b());
    // Any other port does not reach the site.
    const Transfer other = transfer(bed, 'a', bed.port_b() + 1, 1000, dir.path(), 2);
    EXPECT_FALSE(other.connected) << other.output;
    // A site's LAN address is not reachable from the other site.
    const auto direct = test::run(
        bed.in('a', {"/usr/bin/python3", kProbe, "send", bed.host_b(), std::to_string(bed.port_b()), "10", "2"}), 20s, dir / "direct.out");
    EXPECT_NE(direct.exit_code, 0) << direct.output;

    // Loss: 20 % of what A sends is dropped (TCP repairs it; the rule counts it).
    ASSERT_TRUE(bed.set_loss(20, 0)) << bed.error();
    const Transfer lossy = transfer(bed, 'a', bed.port_b(), 1000000, dir.path());
    ASSERT_TRUE(lossy.connected) << lossy.output;
    EXPECT_EQ(lossy.bytes, 1000000u);
    const auto c = bed.counts('a');
    const double share = static_cast<double>(c.lost) / static_cast<double>(c.lost + c.forwarded);
    std::printf("loss 20 %%: %llu of %llu packets dropped (%.1f %%), %.2f s for 1 MB\n", static_cast<unsigned long long>(c.lost),
                static_cast<unsigned long long>(c.lost + c.forwarded), 100 * share, lossy.seconds);
    // The kernel coalesces segments (a few hundred packets for 1 MB): within four standard
    // deviations of a 20 % Bernoulli share over that many packets.
    const double n = static_cast<double>(c.lost + c.forwarded);
    EXPECT_GT(n, 100);
    EXPECT_NEAR(share, 0.20, 4 * std::sqrt(0.2 * 0.8 / n));
    ASSERT_TRUE(bed.set_loss(0, 0)) << bed.error();

    // A 1 Mbit/s uplink at site B: 250 kB take about 2 s.
    ASSERT_TRUE(bed.set_uplink('b', 1000)) << bed.error();
    const Transfer thin = transfer(bed, 'b', bed.port_a(), 250000, dir.path());
    ASSERT_TRUE(thin.connected) << thin.output;
    const double kbit_s = 8.0 * 250000 / thin.seconds / 1000;
    std::printf("uplink 1000 kbit/s: 250 kB in %.2f s (%.0f kbit/s)\n", thin.seconds, kbit_s);
    EXPECT_LT(kbit_s, 1100);
    EXPECT_GT(kbit_s, 600);
    // ... and site A's uplink is not limited.
    const Transfer wide = transfer(bed, 'a', bed.port_b(), 250000, dir.path());
    ASSERT_TRUE(wide.connected) << wide.output;
    EXPECT_GT(8.0 * 250000 / wide.seconds / 1000, 5000);
  }
  // The namespaces (and with them the veths, rules and queues) are gone.
  const auto list = test::run({"/bin/ip", "netns", "list"}, 20s, dir / "after.out");
  for (const auto& n : names) EXPECT_EQ(list.output.find(n), std::string::npos) << list.output;
}
