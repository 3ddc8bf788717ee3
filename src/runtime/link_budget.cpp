// csc-teleop — the bandwidth budget of a trial (link_budget.hpp).
#include "runtime/link_budget.hpp"

#include <algorithm>
#include <map>
#include <set>

namespace csc::runtime {

namespace {

std::size_t align(std::size_t o, std::size_t a) { return (o + a - 1) / a * a; }
std::size_t cdr_string(std::size_t o, std::size_t len) { return align(o, 4) + 4 + len + 1; }
std::size_t cdr_doubles(std::size_t o, int n) {
  o = align(o, 4) + 4;
  return n > 0 ? align(o, 8) + 8 * static_cast<std::size_t>(n) : o;
}
// Header: an unsigned long, then six 64-bit members (idl/csc_msgs.idl).
std::size_t cdr_header(std::size_t o) { return align(align(o, 4) + 4, 8) + 6 * 8; }

// RTPS (Fast DDS 2.9, one sample per message): header 20, INFO_DST 16, INFO_TS 12, DATA's
// submessage header and fixed part 24 (no inline QoS: the key travels in the payload).
constexpr std::size_t kRtps = 20 + 16 + 12 + 24;
// Fast DDS built with statistics (Debian's 2.9) adds a vendor submessage (id 0x80: the
// destination locator, a timestamp and a sequence) to every message it sends: 4 + 56 bytes,
// counted in the WAN test bed's capture of each sample's message.
constexpr std::size_t kFastDdsStatistics = 4 + 56;
// DDS-Security with rtps_protection (the governance of scripts/security): SRTPS_PREFIX 24,
// SRTPS_POSTFIX 24 (common MAC, no receiver-specific MACs), the body's length and padding 8.
constexpr std::size_t kSecurity = 24 + 24 + 8;
constexpr std::size_t kTcp = 14 + 32 + 20;  // RTCP header, TCP with timestamps, IPv4
constexpr std::size_t kUdp = 8 + 20;

}  // namespace

WireSize wire_size(transport::StreamKind kind, const std::string& node, int n, int n_extra,
                   const transport::NetworkSettings& network) {
  std::size_t o = cdr_header(cdr_string(0, node.size()));
  o = cdr_doubles(o, n);
  if (kind == transport::StreamKind::Composite) o = cdr_doubles(o, n_extra);
  WireSize w;
  w.payload = 4 + align(o, 4);  // encapsulation, the payload padded to 4
  w.rtps = kRtps + (network.backend == "fastdds" ? kFastDdsStatistics : 0);
  w.security = network.security.enabled() ? kSecurity : 0;
  w.transport = network.profile == transport::NetworkProfile::Wan ? kTcp : kUdp;
  return w;
}

namespace {

// Each node's law stepped once from rest with no input: the number of values of its outputs.
std::vector<std::vector<std::pair<int, int>>> output_counts(Trial& trial) {
  std::vector<std::vector<std::pair<int, int>>> counts;
  for (auto& n : trial.nodes) {
    seam::DeviceState state;
    control::LawStep io;
    io.device = &state;
    n.law->step(io);
    std::vector<std::pair<int, int>> c;
    for (std::size_t o = 0; o < n.spec.outputs.size(); ++o) c.emplace_back(io.out[o].n, io.out[o].n_extra);
    counts.push_back(std::move(c));
  }
  return counts;
}

}  // namespace

LinkBudget link_budget(Trial& trial) {
  const auto counts = output_counts(trial);
  const double rate_hz = 1e9 / static_cast<double>(trial.period_ns);
  LinkBudget b;
  std::map<std::string, SiteUplink> sites;
  for (std::size_t w = 0; w < trial.nodes.size(); ++w) {
    const TrialNode& from = trial.nodes[w];
    for (std::size_t o = 0; o < from.spec.outputs.size(); ++o) {
      const auto& out = from.spec.outputs[o];
      std::set<std::string> processes;  // a sample crosses once to each reading process
      for (const auto& to : trial.nodes) {
        if (to.process == from.process) continue;  // one participant: no wire
        for (const auto& in : to.spec.inputs) {
          if (in.peer != from.name || in.topic != out.topic || !processes.insert(to.process).second) continue;
          LinkRate l{from.name, to.name, from.host, to.host, in.name, rate_hz, {}};
          const auto& net = from.network;
          if (net.profile == transport::NetworkProfile::Wan && net.wan.send_rate_hz > 0)
            l.rate_hz = std::min(rate_hz, net.wan.send_rate_hz);
          l.size = wire_size(out.kind, from.name, counts[w][o].first, counts[w][o].second, net);
          if (from.host != to.host) {
            SiteUplink& s = sites[from.host];
            s.host = from.host;
            s.need_kbit_s += l.kbit_s();
            s.uplink_kbit_s = std::max(s.uplink_kbit_s, net.wan.uplink_kbit_s);
          }
          b.links.push_back(std::move(l));
        }
      }
    }
  }
  for (auto& [h, s] : sites) b.sites.push_back(s);
  return b;
}

}  // namespace csc::runtime
