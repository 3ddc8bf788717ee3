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
#include <map>
#include <thread>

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
// The lossy trial's streams: 50 samples per second each, a quarter of the 1 Mbit/s uplink
// (csc-design), so the uplink's queue seldom overflows on top of the 5 % loss.
constexpr double kLossySendRateHz = 50;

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
  // The clock offset through the router (NTP-style, from the round trip with the smallest
  // time): the namespaces share one clock, so the true offset is 0 and must lie within the
  // estimate's uncertainty, asymmetric queues and TCP repairs notwithstanding.
  const YAML::Node co = in["clock_offset_ms"];
  ASSERT_TRUE(co.IsMap()) << input << ": no round trip measured";
  std::printf("  %-18s clock offset %.4f ms +- %.4f ms (shared clock: %s)\n", input, co["estimate"].as<double>(),
              co["uncertainty"].as<double>(), co["shared_clock"].as<bool>() ? "yes" : "no");
  EXPECT_LE(std::abs(co["estimate"].as<double>()), co["uncertainty"].as<double>() + 0.001) << input;
  EXPECT_TRUE(co["shared_clock"].as<bool>()) << input;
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

/// Every node's network.wan.send_rate_hz and uplink_kbit_s.
std::vector<std::string> wan_sets(std::vector<std::string> s, double send_rate_hz, double uplink_kbit_s) {
  for (const char* n : {"operator", "master", "slave"}) {
    const std::string k = std::string("nodes.") + n + ".network.wan.";
    s = test::cat(s, {"--set", k + "send_rate_hz=" + std::to_string(send_rate_hz), "--set",
                      k + "uplink_kbit_s=" + std::to_string(uplink_kbit_s)});
  }
  return s;
}

/// csc-design's budget of the same trial: site -> {kbit/s needed, over its uplink}.
std::map<std::string, std::pair<double, bool>> design_budget(const test::TempDir& dir, const std::vector<std::string>& sets,
                                                             std::string* text = nullptr) {
  const auto y = test::run(test::cat({exe("csc-design"), kTrial, "--format", "yaml"}, sets), 120s, dir / "design.yaml.out");
  EXPECT_EQ(y.exit_code, 0) << y.output;
  std::map<std::string, std::pair<double, bool>> b;
  for (const auto& site : YAML::Load(y.output)["sites"])
    b[site["host"].as<std::string>()] = {site["need_kbit_s"].as<double>(), site["over"].as<bool>()};
  if (text) *text = test::run(test::cat({exe("csc-design"), kTrial}, sets), 120s, dir / "design.out").output;
  return b;
}

/// Router-measured kbit/s of one direction over the trial's duration (all packets: the
/// streams, statuses, discovery and the other direction's TCP acknowledgements).
double measured_kbit_s(const test::WanTestbed& bed, char from) {
  return 8e-3 * static_cast<double>(bed.counts(from).forwarded_bytes) / kDuration_s;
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

  // The bandwidth: csc-design's budget per site against what the router counted and what the
  // receivers' summaries report (link.kbit_s), and nothing missing on a loss-free TCP link.
  const auto budget = design_budget(dir, sets);
  const YAML::Node at_a = YAML::LoadFile(dir / "a/master.summary.yaml")["inputs"]["slave_composite"]["link"];
  const YAML::Node at_b = YAML::LoadFile(dir / "b/slave.summary.yaml")["inputs"];
  const double summary_b = at_a["kbit_s"].as<double>();
  const double summary_a = at_b["master_composite"]["link"]["kbit_s"].as<double>() + at_b["master_force"]["link"]["kbit_s"].as<double>();
  for (char site : {'a', 'b'}) {
    const double need = budget.at(std::string(1, site)).first, router = measured_kbit_s(bed, site);
    const double summary = site == 'a' ? summary_a : summary_b;
    std::printf("  site %c: csc-design %.0f kbit/s, receivers' summaries %.0f kbit/s, router %.0f kbit/s\n", site, need, summary,
                router);
    EXPECT_NEAR(summary, need, 0.05 * need) << site;
    EXPECT_GT(router, 0.9 * need) << site << ": csc-design's wire size is too large";
    EXPECT_LT(router, 1.5 * need) << site << ": csc-design's wire size is too small";
    EXPECT_FALSE(budget.at(std::string(1, site)).second) << site;
  }
  EXPECT_LE(at_a["missing_fraction"].as<double>(), 0.005);

  const auto sim = test::run(test::cat({exe("csc-sim"), kTrial, "--output", dir / "sim", "--no-plot"}, sets), 60s, dir / "sim.out");
  ASSERT_EQ(sim.exit_code, 0) << sim.output;
  test::expect_slave_follows_sim(dir / "b/slave.csv", dir / "sim/slave.csv", kDuration_s, "two sites through NAT");
}

// The same two sites with 5 % of the packets lost each way and a 1 Mbit/s uplink at each site,
// each stream sending 50 samples per second (network.wan.send_rate_hz; csc-design: within the
// uplink): the trial runs to its end (both launchers exit 0), the slave stays stable and close
// to csc-sim (TCP repairs a loss, the newest state wins, the 500 ms design delay hides the
// repair; a repair that backs off past the 0.4 s peer timeout is ridden out: ramp down,
// re-engage), and the summaries count what the link cost.
TEST(WanTrial, FivePercentLossAndAOneMegabitUplinkStayStable) {
  test::Leftovers guard;
  test::TempDir dir("wan-trial-lossy");
  test::WanTestbed bed(dir.path(), {});
  ASSERT_TRUE(bed.ok()) << "cannot build the WAN test bed (needs root, veth, nftables): " << bed.error();
  ASSERT_TRUE(bed.set_loss(5, 5)) << bed.error();
  ASSERT_TRUE(bed.set_uplink('a', 1000)) << bed.error();
  ASSERT_TRUE(bed.set_uplink('b', 1000)) << bed.error();
  // Each site's host as README "Trials between two sites" says to set it: a thin stream's lost
  // segment is sent again after a linear, not doubling, timeout.
  for (char site : {'a', 'b'}) ASSERT_TRUE(bed.set_sysctl(site, "net.ipv4.tcp_thin_linear_timeouts=1")) << bed.error();
  const test::Isolation iso(17);
  const auto sets = wan_sets(site_sets(bed, iso), kLossySendRateHz, 1000);
  for (const auto& [site, need] : design_budget(dir, sets)) EXPECT_FALSE(need.second) << site << " " << need.first;
  const SiteRun r = run_sites(bed, dir, sets);
  for (int h = 0; h < 2; ++h) {
    std::printf("--- launcher at site %c:\n%s\n", h ? 'b' : 'a', r.out[h].c_str());
    // 0, or 5 when a TCP repair backed off past the peer timeout (RTO 200 ms, doubled when the
    // repair is lost too) near the end: the node rode it out (ramped down, re-engaged) but had
    // not finished re-engaging. Anything else (a fingerprint, a timeout, a crash) fails.
    const bool rode_out = r.code[h] == 5 && r.out[h].find("peer lost") != std::string::npos;
    EXPECT_TRUE(r.code[h] == 0 || rode_out) << "launcher at site " << (h ? 'b' : 'a') << " exit " << r.code[h];
  }
  guard.expect_none();
  print_link(bed);
  // The router did drop packets both ways (the loss is real), about 5 % of them.
  for (char from : {'a', 'b'}) {
    const auto c = bed.counts(from);
    const double share = static_cast<double>(c.lost) / static_cast<double>(std::max<std::uint64_t>(1, c.lost + c.forwarded));
    EXPECT_GT(c.lost, 40u) << from;  // ~1,900 packets each way at 50 samples/s: ~95 lost
    EXPECT_NEAR(share, 0.05, 0.02) << from;
  }
  ASSERT_TRUE(std::filesystem::exists(dir / "b/slave.summary.yaml"));
  print_input(dir / "b/slave.summary.yaml", "master_composite");
  print_input(dir / "a/master.summary.yaml", "slave_composite");
  // 50 of every 1000 sequence numbers sent: about 95 % missing by design, counted.
  const YAML::Node link = YAML::LoadFile(dir / "a/master.summary.yaml")["inputs"]["slave_composite"]["link"];
  std::printf("  slave_composite at site a: %s\n", YAML::Dump(link).c_str());
  EXPECT_NEAR(link["received_per_s"].as<double>(), kLossySendRateHz, 10);
  EXPECT_NEAR(link["missing_fraction"].as<double>(), 1 - kLossySendRateHz / 1000, 0.02);
  EXPECT_GT(YAML::LoadFile(dir / "b/slave.summary.yaml")["publish_skipped"].as<double>(), 0.9 * 1000 * kDuration_s);

  const auto sim = test::run(test::cat({exe("csc-sim"), kTrial, "--output", dir / "sim", "--no-plot"}, sets), 60s, dir / "sim.out");
  ASSERT_EQ(sim.exit_code, 0) << sim.output;
  // Stable: bounded, and the end state is csc-sim's (x_s1 → its steady state).
  const auto dds = runtime::read_recording(dir / "b/slave.csv");
  const auto off = runtime::read_recording(dir / "sim/slave.csv");
  double peak = 0, sim_peak = 0;
  for (double t = 0.0; t <= kDuration_s - 0.1; t += 0.005) {
    peak = std::max(peak, std::abs(dds.at("x_s1", t)));
    sim_peak = std::max(sim_peak, std::abs(off.at("x_s1", t)));
  }
  const double end = dds.at("x_s1", kDuration_s - 0.1), sim_end = off.at("x_s1", kDuration_s - 0.1);
  std::printf("lossy: |x_s1| peak %.4g (csc-sim %.4g), at %.1f s %.4g (csc-sim %.4g)\n", peak, sim_peak, kDuration_s - 0.1, end,
              sim_end);
  EXPECT_TRUE(std::isfinite(peak));
  EXPECT_LE(peak, 1.5 * sim_peak);
  EXPECT_NEAR(end, sim_end, 0.1 * sim_peak);
  test::expect_slave_follows_sim(dir / "b/slave.csv", dir / "sim/slave.csv", kDuration_s, "two sites, 5 % loss, 1 Mbit/s uplinks",
                                 0.10);
}

// Below the budget: every period's sample (1 kHz) through a 1 Mbit/s uplink, which the budget
// says needs about 5 Mbit/s from site a. csc-design warns; on the test bed the samples queue
// behind the uplink, arrive later than a link may (rejected_stale) or not within the peer
// timeout (peer_losses), the nodes go to their safe state and the launchers exit 5: counted by
// the router (the uplink's queue drops) and reported in the summaries. Nothing goes unstable.
TEST(WanTrial, AnUplinkBelowTheBudgetIsWarnedCountedAndEndsSafe) {
  test::Leftovers guard;
  test::TempDir dir("wan-trial-thin");
  test::WanTestbed bed(dir.path(), {});
  ASSERT_TRUE(bed.ok()) << "cannot build the WAN test bed (needs root, veth, nftables): " << bed.error();
  ASSERT_TRUE(bed.set_uplink('a', 1000)) << bed.error();
  ASSERT_TRUE(bed.set_uplink('b', 1000)) << bed.error();
  const test::Isolation iso(19);
  const auto sets = wan_sets(site_sets(bed, iso), 0, 1000);
  std::string text;
  const auto budget = design_budget(dir, sets, &text);
  std::printf("%s\n", text.c_str());
  EXPECT_TRUE(budget.at("a").second) << budget.at("a").first;
  EXPECT_GT(budget.at("a").first, 1000.0);
  EXPECT_NE(text.find("warning: site a sends"), std::string::npos) << text;
  const SiteRun r = run_sites(bed, dir, sets);
  for (int h = 0; h < 2; ++h) {
    std::printf("--- launcher at site %c:\n%s\n", h ? 'b' : 'a', r.out[h].c_str());
    EXPECT_EQ(r.code[h], 5) << "launcher at site " << (h ? 'b' : 'a');
  }
  guard.expect_none();
  print_link(bed);
  EXPECT_GT(bed.counts('a').queue_dropped, 0u) << "the uplink's queue never overflowed";
  const YAML::Node slave = YAML::LoadFile(dir / "b/slave.summary.yaml");
  const YAML::Node in = slave["inputs"]["master_composite"];
  std::printf("  master_composite at site b: received %llu, stale %llu, peer_losses %llu, link %s\n",
              in["received"].as<unsigned long long>(), in["rejected_stale"].as<unsigned long long>(),
              in["peer_losses"].as<unsigned long long>(), YAML::Dump(in["link"]).c_str());
  EXPECT_GT(in["rejected_stale"].as<std::uint64_t>() + in["peer_losses"].as<std::uint64_t>(), 0u);
  EXPECT_EQ(slave["exit_code"].as<int>(), 5);
  const auto dds = runtime::read_recording(dir / "b/slave.csv");
  double peak = 0;
  for (double t = 0.0; t <= kDuration_s - 0.1; t += 0.005) peak = std::max(peak, std::abs(dds.at("x_s1", t)));
  std::printf("thin: |x_s1| peak %.4g\n", peak);
  EXPECT_TRUE(std::isfinite(peak));
  EXPECT_LE(peak, 0.1);  // csc-sim's steady state is 0.0204 for 1 N
}

// The router goes away for 1.5 s in the middle of a trial (its ruleset reloaded to drop every
// forwarded packet, then reloaded again as before, its counters starting from 0): the TCP
// connections survive (their segments are sent again), each side sees its peer silent for
// longer than the 0.4 s peer timeout, ramps its command to zero, and re-engages without a jump
// once the samples come back; both launchers exit 0 and the summaries report the gap (a peer
// loss and a re-engagement on each side). The NAT's mappings themselves survive a ruleset
// reload (connection tracking keeps them): a router that loses them resets the connections,
// which this test does not make.
TEST(WanTrial, ARouterOutageIsRiddenOutAndReported) {
  test::Leftovers guard;
  test::TempDir dir("wan-trial-outage");
  test::WanTestbed bed(dir.path(), {});
  ASSERT_TRUE(bed.ok()) << "cannot build the WAN test bed (needs root, veth, nftables): " << bed.error();
  for (char site : {'a', 'b'}) ASSERT_TRUE(bed.set_sysctl(site, "net.ipv4.tcp_thin_linear_timeouts=1")) << bed.error();
  const test::Isolation iso(23);
  auto sets = site_sets(bed, iso);
  sets = test::cat(sets, {"--set", "trial.duration_s=14"});
  pid_t pid[2];
  for (int h : {1, 0}) {
    const std::string site = h ? "b" : "a";
    pid[h] = test::spawn_tagged(
        bed.in(site[0], test::cat({exe("csc-launch"), kTrial, "--host", site, "--output", dir / site, "--no-live"}, sets)),
        dir / (site + ".out"));
    std::this_thread::sleep_for(500ms);
  }
  std::this_thread::sleep_for(7s);  // discovery and the start take ~3 s: the trial runs by now
  const auto down = std::chrono::steady_clock::now();
  ASSERT_TRUE(bed.set_loss(100, 100)) << bed.error();
  std::this_thread::sleep_for(1500ms);
  ASSERT_TRUE(bed.set_loss(0, 0)) << bed.error();
  std::printf("router down for %.2f s\n",
              std::chrono::duration<double>(std::chrono::steady_clock::now() - down).count());
  int code[2];
  for (int h = 0; h < 2; ++h) {
    code[h] = test::wait_or_kill(pid[h], 150s);
    std::printf("--- launcher at site %c (exit %d):\n%s\n", h ? 'b' : 'a', code[h],
                test::text_of(dir / (h ? "b.out" : "a.out")).c_str());
    EXPECT_EQ(code[h], 0) << "launcher at site " << (h ? 'b' : 'a');
  }
  guard.expect_none();
  print_link(bed);
  for (const auto& [file, input] : {std::pair{"b/slave.summary.yaml", "master_composite"}, {"a/master.summary.yaml", "slave_composite"}}) {
    const YAML::Node s = YAML::LoadFile(dir / file);
    std::printf("  %s: engagement %s, %s peer_losses %llu\n", file, YAML::Dump(s["engagement"]).c_str(), input,
                s["inputs"][input]["peer_losses"].as<unsigned long long>());
    EXPECT_GE(s["engagement"]["peer_losses"].as<int>(), 1) << file << ": the outage was not seen";
    EXPECT_EQ(s["engagement"]["reengagements"].as<int>(), s["engagement"]["peer_losses"].as<int>()) << file;
    EXPECT_EQ(s["exit_code"].as<int>(), 0) << file;
  }
  // Re-engaged without a jump: the slave's x_s1 never exceeds csc-sim's steady state by much
  // and is on its way back to it by the end (the ramp takes 1 s, the delayed loop seconds
  // more: measured 0.0175 of 0.0204 four seconds after the outage).
  const auto dds = runtime::read_recording(dir / "b/slave.csv");
  double peak = 0;
  for (double t = 0.0; t <= 13.9; t += 0.005) peak = std::max(peak, std::abs(dds.at("x_s1", t)));
  const double end = dds.at("x_s1", 13.9);
  std::printf("outage: |x_s1| peak %.4g, at 13.9 s %.4g (csc-sim's steady state 0.0204)\n", peak, end);
  EXPECT_LE(peak, 1.2 * 0.0204496);
  EXPECT_NEAR(end, 0.0204496, 0.25 * 0.0204496);
}
