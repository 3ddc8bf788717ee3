// Test support: two sites behind NAT, joined by a router that loses packets and limits the
// uplink, with real packets (network namespaces, veth pairs, nftables, tc).
//
//   site A  <base>a  10.<k>.<n>.2 ──veth── 10.<k>.<n>.1  <base>r  10.<k+1>.<n>.1 ──veth── 10.<k+1>.<n>.2  <base>b  site B
//
// The router masquerades what it forwards, so each site sees the other at one address: site
// B's public address is the router's address on site A's side (10.<k>.<n>.1) and site A's the
// one on site B's side (10.<k+1>.<n>.1). Only one TCP port reaches each site (dnat of its
// public address and port to the site's host); every other connection from outside is
// dropped (only replies and forwarded connections pass). The router drops a configurable
// share of the forwarded packets (nftables `numgen random mod 100 < N drop`, per direction)
// and limits each site's uplink (tc tbf on the router's port towards the other site). The
// kernel has no netem: no added delay, the trial's links inject it.
//
// No namespace has a link to the host's namespace or a route out of its two subnets, so no
// packet leaves them. Everything lives in the three namespaces (unique names with the pid):
// deleting them on destruction removes the veths, the rules and the queues, even when the test
// fails.
#pragma once

#include <unistd.h>

#include <chrono>
#include <cstdint>
#include <cstdio>
#include <regex>
#include <string>
#include <vector>

#include "support/process.hpp"

namespace csc::test {

class WanTestbed {
 public:
  struct Options {
    std::uint32_t port_a = 7410;      ///< the TCP port forwarded to site A's host
    std::uint32_t port_b = 7420;      ///< ... to site B's host
  };

  /// Builds the namespaces; ok() says whether it worked (error() why). `log_dir` gets the
  /// commands' output.
  WanTestbed(const std::string& log_dir, Options o) : log_(log_dir + "/wan_testbed.log"), opt_(o) {
    const int n = static_cast<int>(getpid() % 200) + 20;
    base_ = "cscw" + std::to_string(getpid() % 100000);
    lan_[0] = "10.81." + std::to_string(n);
    lan_[1] = "10.82." + std::to_string(n);
    const std::string ip = "/bin/ip";
    std::vector<std::vector<std::string>> steps = {
        {ip, "netns", "add", ns_a()},
        {ip, "netns", "add", ns_r()},
        {ip, "netns", "add", ns_b()},
        {ip, "link", "add", dev_a(), "netns", ns_a(), "type", "veth", "peer", "name", dev_ra(), "netns", ns_r()},
        {ip, "link", "add", dev_b(), "netns", ns_b(), "type", "veth", "peer", "name", dev_rb(), "netns", ns_r()},
        {ip, "-n", ns_a(), "addr", "add", host_a() + "/24", "dev", dev_a()},
        {ip, "-n", ns_r(), "addr", "add", public_b() + "/24", "dev", dev_ra()},
        {ip, "-n", ns_r(), "addr", "add", public_a() + "/24", "dev", dev_rb()},
        {ip, "-n", ns_b(), "addr", "add", host_b() + "/24", "dev", dev_b()},
    };
    for (const auto& [nsn, dev] : {std::pair{ns_a(), dev_a()}, {ns_r(), dev_ra()}, {ns_r(), dev_rb()}, {ns_b(), dev_b()}})
      steps.push_back({ip, "-n", nsn, "link", "set", dev, "up"});
    for (const auto& nsn : {ns_a(), ns_r(), ns_b()}) steps.push_back({ip, "-n", nsn, "link", "set", "lo", "up"});
    steps.push_back({ip, "netns", "exec", ns_r(), "/sbin/sysctl", "-q", "-w", "net.ipv4.ip_forward=1"});
    for (const auto& s : steps)
      if (!step(s)) return;
    if (!nft(ruleset(0, 0))) return;
    ok_ = true;
  }
  ~WanTestbed() {
    for (const auto& nsn : {ns_a(), ns_r(), ns_b()}) run({"/bin/ip", "netns", "del", nsn}, std::chrono::seconds(20), log_);
  }
  WanTestbed(const WanTestbed&) = delete;
  WanTestbed& operator=(const WanTestbed&) = delete;

  bool ok() const { return ok_; }
  const std::string& error() const { return error_; }

  std::string ns_a() const { return base_ + "a"; }
  std::string ns_b() const { return base_ + "b"; }
  std::string ns_r() const { return base_ + "r"; }
  /// Each site's host address in its own LAN.
  std::string host_a() const { return lan_[0] + ".2"; }
  std::string host_b() const { return lan_[1] + ".2"; }
  /// Each site's public address: where the other site reaches it (the router's far side).
  std::string public_a() const { return lan_[1] + ".1"; }
  std::string public_b() const { return lan_[0] + ".1"; }
  std::uint32_t port_a() const { return opt_.port_a; }
  std::uint32_t port_b() const { return opt_.port_b; }

  /// Drops `a_to_b` % of the packets site A sends to site B and `b_to_a` % of the other way
  /// (0..100; the counters start again from 0).
  bool set_loss(int a_to_b, int b_to_a) { return nft(ruleset(a_to_b, b_to_a)); }

  /// Limits a site's uplink (what the router forwards from it) to `kbit_s` (0: no limit), a
  /// token bucket of `burst_bytes` and at most `latency_ms` of queue (beyond it: dropped).
  bool set_uplink(char site, std::uint32_t kbit_s, std::uint32_t burst_bytes = 4000, std::uint32_t latency_ms = 50) {
    const std::string dev = site == 'a' ? dev_rb() : dev_ra();  // A's uplink leaves towards B
    run({"/sbin/tc", "-n", ns_r(), "qdisc", "del", "dev", dev, "root"}, std::chrono::seconds(20), log_);
    if (kbit_s == 0) return true;
    return step({"/sbin/tc", "-n", ns_r(), "qdisc", "add", "dev", dev, "root", "tbf", "rate", std::to_string(kbit_s) + "kbit",
                 "burst", std::to_string(burst_bytes), "latency", std::to_string(latency_ms) + "ms"});
  }

  struct Counts {
    std::uint64_t forwarded = 0;       ///< packets the router passed on (after loss)
    std::uint64_t forwarded_bytes = 0;
    std::uint64_t lost = 0;            ///< packets its loss rule dropped
    std::uint64_t queue_dropped = 0;   ///< packets the uplink's queue dropped (tbf)
    std::uint64_t refused = 0;         ///< new connections from outside that no forward matched
  };
  /// Counters of one direction: 'a' what site A sent towards B, 'b' the other way.
  Counts counts(char from) const {
    Counts c;
    const std::string d = from == 'a' ? "ab" : "ba";
    counter("fwd_" + d, c.forwarded, c.forwarded_bytes);
    std::uint64_t bytes = 0;
    counter("lost_" + d, c.lost, bytes);
    counter("refused_" + d, c.refused, bytes);
    std::string out;
    const auto r = run({"/sbin/tc", "-n", ns_r(), "-s", "qdisc", "show", "dev", from == 'a' ? dev_rb() : dev_ra()},
                       std::chrono::seconds(20), log_);
    std::smatch m;
    if (std::regex_search(r.output, m, std::regex("tbf[^\\n]*\\n[^\\n]*dropped (\\d+)"))) c.queue_dropped = std::stoull(m[1]);
    return c;
  }

  /// argv run inside a site's namespace ('a', 'b' or 'r'), for spawn_tagged.
  /// Sets a sysctl (`key=value`, e.g. net.ipv4.tcp_thin_linear_timeouts=1) in a site's
  /// namespace only (TCP's settings are per network namespace).
  bool set_sysctl(char site, const std::string& key_value) { return step(in(site, {"/sbin/sysctl", "-q", "-w", key_value})); }

  std::vector<std::string> in(char site, const std::vector<std::string>& argv) const {
    std::vector<std::string> out = {"/bin/ip", "netns", "exec", site == 'a' ? ns_a() : site == 'b' ? ns_b() : ns_r()};
    out.insert(out.end(), argv.begin(), argv.end());
    return out;
  }

 private:
  std::string dev_a() const { return base_ + "a"; }
  std::string dev_b() const { return base_ + "b"; }
  std::string dev_ra() const { return base_ + "ra"; }
  std::string dev_rb() const { return base_ + "rb"; }
  std::string table() const { return "cscwan"; }

  bool step(const std::vector<std::string>& argv) {
    const auto r = run(argv, std::chrono::seconds(20), log_);
    if (r.exit_code == 0) return true;
    std::string cmd;
    for (const auto& a : argv) cmd += (cmd.empty() ? "" : " ") + a;
    error_ = "`" + cmd + "` failed (" + std::to_string(r.exit_code) + "): " + r.output;
    return false;
  }

  /// The router's whole ruleset (replaced atomically by `nft -f`).
  std::string ruleset(int loss_ab, int loss_ba) const {
    const std::string ra = "\"" + dev_ra() + "\"", rb = "\"" + dev_rb() + "\"";
    std::string s;
    s += "table ip " + table() + "\ndelete table ip " + table() + "\n";  // start from nothing
    s += "table ip " + table() + " {\n";
    for (const char* d : {"ab", "ba"})
      for (const char* c : {"fwd_", "lost_", "refused_"}) s += std::string("  counter ") + c + d + " {}\n";
    // One port forwarded to each site: its public address and port to its host.
    s += "  chain port_forward { type nat hook prerouting priority dstnat;\n";
    s += "    iifname " + ra + " ip daddr " + public_b() + " tcp dport " + std::to_string(opt_.port_b) + " dnat to " + host_b() +
         ":" + std::to_string(opt_.port_b) + "\n";
    s += "    iifname " + rb + " ip daddr " + public_a() + " tcp dport " + std::to_string(opt_.port_a) + " dnat to " + host_a() +
         ":" + std::to_string(opt_.port_a) + "\n  }\n";
    // Each site's traffic leaves with the router's address on the far side: its public address.
    s += "  chain masq { type nat hook postrouting priority srcnat;\n";
    s += "    oifname " + ra + " masquerade\n    oifname " + rb + " masquerade\n  }\n";
    s += "  chain forwarding { type filter hook forward priority filter; policy drop;\n";
    const auto dir = [&](const std::string& iif, const char* d, int loss) {
      std::string r;
      if (loss >= 100) r += "    iifname " + iif + " counter name lost_" + d + " drop\n";  // the router is down
      else if (loss > 0)
        r += "    iifname " + iif + " numgen random mod 100 < " + std::to_string(loss) + " counter name lost_" + d + " drop\n";
      r += "    iifname " + iif + " ct state established,related counter name fwd_" + d + " accept\n";
      r += "    iifname " + iif + " ct status dnat counter name fwd_" + d + " accept\n";
      r += "    iifname " + iif + " counter name refused_" + d + " drop\n";
      return r;
    };
    s += dir(ra, "ab", loss_ab) + dir(rb, "ba", loss_ba) + "  }\n}\n";
    return s;
  }

  bool nft(const std::string& rules) {
    const std::string file = log_ + ".nft";
    {
      std::FILE* f = std::fopen(file.c_str(), "w");
      if (!f) return error_ = "cannot write " + file, false;
      std::fputs(rules.c_str(), f);
      std::fclose(f);
    }
    return step({"/bin/ip", "netns", "exec", ns_r(), "/usr/sbin/nft", "-f", file});
  }

  void counter(const std::string& name, std::uint64_t& packets, std::uint64_t& bytes) const {
    const auto r = run({"/bin/ip", "netns", "exec", ns_r(), "/usr/sbin/nft", "list", "counter", "ip", table(), name},
                       std::chrono::seconds(20), log_);
    std::smatch m;
    if (std::regex_search(r.output, m, std::regex("packets (\\d+) bytes (\\d+)"))) {
      packets = std::stoull(m[1]);
      bytes = std::stoull(m[2]);
    }
  }

  std::string log_, base_, lan_[2], error_;
  Options opt_;
  bool ok_ = false;
};

}  // namespace csc::test
