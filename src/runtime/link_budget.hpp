// csc-teleop — the bandwidth budget of a trial: for each stream that leaves its node's process,
// the bytes one sample takes on the wire with the trial's transport (CDR payload of
// idl/csc_msgs.idl, the RTPS submessages, RTCP/TCP/IP for profile wan or UDP/IP for lan, the
// DDS-Security overhead when it is on) and the rate it is sent at; summed per site (host)
// towards the other sites and compared with that site's uplink (network.wan.uplink_kbit_s).
// csc-design prints it; the nodes' summaries use the per-sample size for each input's
// bandwidth. The sizes are a model (Fast DDS 2.9's message layout, Linux TCP with
// timestamps), checked against packets counted on the WAN test bed (test_wan_trial).
#pragma once

#include <cstddef>
#include <string>
#include <vector>

#include "runtime/trial.hpp"

namespace csc::runtime {

/// Bytes of one RTPS message carrying one sample of `kind` from `node` with `n` primary and
/// `n_extra` extra values, as IP packets of `network` (one sample per message: TCP_NODELAY, a
/// write per sample).
struct WireSize {
  std::size_t payload = 0;     ///< CDR of the sample (encapsulation included)
  std::size_t rtps = 0;        ///< RTPS header and submessages around it
  std::size_t security = 0;    ///< DDS-Security protection (estimate; 0 when off)
  std::size_t transport = 0;   ///< RTCP + TCP + IP, or UDP + IP
  std::size_t total() const noexcept { return payload + rtps + security + transport; }
};
WireSize wire_size(transport::StreamKind kind, const std::string& node, int n, int n_extra,
                   const transport::NetworkSettings& network);

/// One stream from a node to a reader in another process.
struct LinkRate {
  std::string from, to;            ///< nodes
  std::string from_host, to_host;  ///< their hosts ("" = any)
  std::string stream;              ///< the reader's input name
  double rate_hz = 0;              ///< samples per second sent (trial rate or network.wan.send_rate_hz)
  WireSize size;
  double kbit_s() const noexcept { return rate_hz * static_cast<double>(size.total()) * 8e-3; }
};

/// One site's traffic towards the other sites.
struct SiteUplink {
  std::string host;
  double need_kbit_s = 0;    ///< sum of its streams that go to another host
  double uplink_kbit_s = 0;  ///< network.wan.uplink_kbit_s of its nodes (0: not said)
  bool over() const noexcept { return uplink_kbit_s > 0 && need_kbit_s > uplink_kbit_s; }
};

struct LinkBudget {
  std::vector<LinkRate> links;
  std::vector<SiteUplink> sites;  ///< hosts that send to another host
};

/// The budget of `trial`. Steps each node's law once (on a fresh trial: it changes the law's
/// state) to learn how many values each output carries.
LinkBudget link_budget(Trial& trial);

}  // namespace csc::runtime
