// csc-teleop — the WAN profile (`network.profile: wan`): which settings a site behind NAT needs,
// what each DDS backend can run of it, and the settings of the participants that only connect
// out (csc-launch, csc-estop).
//
// Fast DDS runs it: TCPv4 with the site's public address in its locators (the WAN address of
// Fast DDS's TCP transport) and one listening port, discovery through a discovery server.
// Cyclone DDS 0.10 is refused: it has a TCP transport (General/Transport tcp, TCP/Port) and an
// ExternalNetworkAddress, but it finds the connection to a peer by the address and port that
// peer advertises, so a reply to a participant that connected from behind NAT opens a new
// connection to its advertised port instead of using the one it came in on: every participant
// of a site (its nodes' process, csc-launch, csc-estop) would need a port of its own forwarded,
// and it has no discovery server to find peers that move.
#pragma once

#include <optional>
#include <string>

#include "transport/transport.hpp"

namespace csc::transport::dds {

/// What cannot run: `key` under `network.wan` (in_wan) or under `network` itself.
struct WanProblem {
  bool in_wan = true;
  std::string key;
  std::string message;
};

/// The first problem of a `profile: wan` participant's settings, none for profile lan.
std::optional<WanProblem> check_wan(const NetworkSettings& s);

/// The settings of a participant of this site that only connects out (csc-launch, csc-estop):
/// a client of the discovery server (on the serving site: the node process's listening port on
/// its first interface address), listening on `own_port` (not forwarded; 0: a free TCP port of
/// the first interface, chosen now). Settings of profile lan are returned unchanged.
NetworkSettings wan_client_settings(const NetworkSettings& node_settings, std::uint32_t own_port = 0);

/// True when a TCP socket can be bound to `address_host_order`:`port` now.
bool tcp_port_free(std::uint32_t address_host_order, std::uint32_t port);

/// A TCP port the kernel picks as free on `address_host_order` (0 when none).
std::uint32_t free_tcp_port(std::uint32_t address_host_order);

}  // namespace csc::transport::dds
