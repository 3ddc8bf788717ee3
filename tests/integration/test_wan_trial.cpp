// A trial between two sites behind NAT (network.profile: wan, config/ch6_two_sites.yaml, the
// delayed Ch 6 design of ch6_delay.yaml): operator and master at site A, the slave at site B,
// one csc-launch per site as users run them, over the WAN test bed (tests/support/
// wan_testbed.hpp: namespaces, a router that masquerades, forwards one TCP port to each site,
// drops packets and limits an uplink). Fast DDS over TCPv4 through the forwarded ports,
// discovery through the server site A's node process runs. Without loss the slave follows
// csc-sim as on a LAN (tests/integration/test_multihost.cpp).
#include <gtest/gtest.h>
#include <yaml-cpp/yaml.h>

#include <cmath>
#include <filesystem>

#include "runtime/recording.hpp"
#include "support/dds_trial.hpp"
#include "support/follows_sim.hpp"
#include "support/process.hpp"
#include "support/reference.hpp"
#include "support/wan_testbed.hpp"

using namespace csc;
using namespace std::chrono_literals;

namespace {

const std::string kTrial = test::source_path("config/ch6_two_sites.yaml");
constexpr double kDuration_s = 8.0;

std::string exe(const std::string& name) { return test::binary_path("nodes/" + name); }

/// The trial file's placeholders replaced by the test bed's addresses and ports.
std::vector<std::string> site_sets(const test::WanTestbed& bed, const test::Isolation& iso) {
  std::vector<std::string> s = test::cat(iso.sets(), {"--set", "trial.duration_s=" + std::to_string(kDuration_s)});
  for (const char* n : {"operator", "master"}) {
    const std::string k = std::string("nodes.") + n + ".network.";
    s = test::cat(s, {"--set", k + "interfaces=[" + bed.host_a() + "]", "--set", k + "wan.public_address=" + bed.public_a(), "--set",
                      k + "wan.listen_port=" + std::to_string(bed.port_a())});
  }
  const std::string k = "nodes.slave.network.";
  return test::cat(s, {"--set", k + "interfaces=[" + bed.host_b() + "]", "--set", k + "wan.public_address=" + bed.public_b(),
                       "--set", k + "wan.listen_port=" + std::to_string(bed.port_b()), "--set",
                       k + "wan.discovery_server.address=" + bed.public_a(), "--set",
                       k + "wan.discovery_server.port=" + std::to_string(bed.port_a())});
}

struct SiteRun {
  int code[2] = {-1, -1};
  std::string out[2];
};

/// One csc-launch --host per site, site B first (the server comes later: its clients wait).
SiteRun run_sites(const test::WanTestbed& bed, const test::TempDir& dir, const std::vector<std::string>& sets) {
  SiteRun r;
  pid_t pid[2];
  for (int h : {1, 0}) {
    const std::string site = h ? "b" : "a";
    pid[h] = test::spawn_tagged(
        bed.in(site[0], test::cat({exe("csc-launch"), kTrial, "--host", site, "--output", dir / site, "--no-live"}, sets)),
        dir / (site + ".out"));
    std::this_thread::sleep_for(500ms);
  }
  for (int h = 0; h < 2; ++h) {
    r.code[h] = test::wait_or_kill(pid[h], 150s);
    r.out[h] = test::text_of(dir / (h ? "b.out" : "a.out"));
  }
  return r;
}

/// One input's line of the link summary: what arrived of what the peer sent, stale
/// rejections, age at visibility (beyond the injected delay's 500 ms).
void print_input(const std::string& summary, const char* input) {
  const YAML::Node in = YAML::LoadFile(summary)["inputs"][input];
  std::printf("  %-18s received %6llu, rejected_stale %5llu, peer_losses %llu, age at visibility p50 %.2f ms p99 %.2f ms\n",
              input, in["received"].as<unsigned long long>(), in["rejected_stale"].as<unsigned long long>(),
              in["peer_losses"].as<unsigned long long>(), in["age_at_visibility_ms"]["p50"].as<double>(),
              in["age_at_visibility_ms"]["p99"].as<double>());
}

void print_link(const test::WanTestbed& bed) {
  for (char from : {'a', 'b'}) {
    const auto c = bed.counts(from);
    std::printf("  router %c->%c: %llu packets (%.0f kbit/s), lost %llu (%.2f %%), uplink queue dropped %llu, refused %llu\n",
                from, from == 'a' ? 'b' : 'a', static_cast<unsigned long long>(c.forwarded),
                8e-3 * static_cast<double>(c.forwarded_bytes) / kDuration_s, static_cast<unsigned long long>(c.lost),
                100.0 * static_cast<double>(c.lost) / static_cast<double>(std::max<std::uint64_t>(1, c.lost + c.forwarded)),
                static_cast<unsigned long long>(c.queue_dropped), static_cast<unsigned long long>(c.refused));
  }
}

}  // namespace

TEST(WanTrial, TwoSitesThroughNatFollowTheOfflineSimulation) {
  test::Leftovers guard;
  test::TempDir dir("wan-trial");
  test::WanTestbed bed(dir.path(), {});
  ASSERT_TRUE(bed.ok()) << "cannot build the WAN test bed (needs root, veth, nftables): " << bed.error();
  const test::Isolation iso(13);
  const auto sets = site_sets(bed, iso);
  const SiteRun r = run_sites(bed, dir, sets);
  for (int h = 0; h < 2; ++h) {
    std::printf("--- launcher at site %c:\n%s\n", h ? 'b' : 'a', r.out[h].c_str());
    EXPECT_EQ(r.code[h], 0) << "launcher at site " << (h ? 'b' : 'a');
  }
  guard.expect_none();
  print_link(bed);
  // 1 kHz both ways for 8 s crossed the router, through the forwarded ports only.
  EXPECT_GT(bed.counts('a').forwarded, static_cast<std::uint64_t>(500 * kDuration_s)) << "the master's samples did not cross";
  EXPECT_GT(bed.counts('b').forwarded, static_cast<std::uint64_t>(500 * kDuration_s)) << "the slave's samples did not cross";
  // Site B's launcher connected out to the serving site: every node's status reaches it over
  // that connection. Site A's launcher cannot hear the slave: nothing of site A opens a
  // connection to site B, and site B cannot connect to a port of site A that is not forwarded
  // (README "Trials between two sites"); each site's own nodes and the exit codes are there.
  EXPECT_NE(r.out[1].find("operator  (on host a, last status: done"), std::string::npos) << "site B's summary lacks the operator";
  EXPECT_NE(r.out[1].find("master    (on host a, last status: done"), std::string::npos) << "site B's summary lacks the master";
  EXPECT_NE(r.out[0].find("operator+master exit 0"), std::string::npos) << "site A's summary lacks its own nodes";
  ASSERT_TRUE(std::filesystem::exists(dir / "b/slave.summary.yaml"));
  print_input(dir / "b/slave.summary.yaml", "master_composite");
  print_input(dir / "a/master.summary.yaml", "slave_composite");

  const auto sim = test::run(test::cat({exe("csc-sim"), kTrial, "--output", dir / "sim", "--no-plot"}, sets), 60s, dir / "sim.out");
  ASSERT_EQ(sim.exit_code, 0) << sim.output;
  test::expect_slave_follows_sim(dir / "b/slave.csv", dir / "sim/slave.csv", kDuration_s, "two sites through NAT");
}
