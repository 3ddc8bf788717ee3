// csc-teleop — the WAN profile's checks and client settings.
#include "transport/dds/wan_profile.hpp"

#include <arpa/inet.h>
#include <netinet/in.h>
#include <sys/socket.h>
#include <unistd.h>

#include "transport/dds/network_checks.hpp"

namespace csc::transport::dds {

std::optional<WanProblem> check_wan(const NetworkSettings& s) {
  if (s.profile != NetworkProfile::Wan) return std::nullopt;
  const WanSettings& w = s.wan;
  if (s.backend == "cyclonedds")
    return WanProblem{false, "backend",
                      "profile wan runs on fastdds only: Cyclone DDS 0.10 finds a TCP connection by the port a peer "
                      "advertises, so behind NAT every participant of a site (nodes, csc-launch, csc-estop) would need a "
                      "port of its own forwarded, and it has no discovery server (use backend: fastdds, or profile lan "
                      "over a VPN)"};
  if (!s.peers.empty())
    return WanProblem{false, "peers",
                      "expected no peers with profile wan (discovery goes through network.wan.discovery_server)"};
  std::uint32_t a = 0;
  if (w.public_address.empty())
    return WanProblem{true, "public_address",
                      "expected this site's public address (dotted IPv4, the NAT's outside address) with profile wan"};
  if (!parse_ipv4(w.public_address, a))
    return WanProblem{true, "public_address", "expected a dotted IPv4 address, got \"" + w.public_address + "\""};
  if (w.listen_port == 0)
    return WanProblem{true, "listen_port",
                      "expected the TCP port (1..65535) this site's NAT forwards to its node process, with profile wan"};
  if (w.serve_discovery && !w.server_address.empty())
    return WanProblem{true, "discovery_server",
                      "expected no discovery_server on the site that serves discovery (serve_discovery: true): its "
                      "participants reach the server on listen_port"};
  if (!w.serve_discovery && w.server_address.empty())
    return WanProblem{true, "discovery_server",
                      "expected {address, port} of the discovery server as this site reaches it (or serve_discovery: "
                      "true on the site that runs it)"};
  return std::nullopt;
}

bool tcp_port_free(std::uint32_t address_host_order, std::uint32_t port) {
  const int fd = ::socket(AF_INET, SOCK_STREAM | SOCK_CLOEXEC, 0);
  if (fd < 0) return false;
  const int one = 1;
  ::setsockopt(fd, SOL_SOCKET, SO_REUSEADDR, &one, sizeof one);
  sockaddr_in sin{};
  sin.sin_family = AF_INET;
  sin.sin_port = htons(static_cast<std::uint16_t>(port));
  sin.sin_addr.s_addr = htonl(address_host_order);
  const bool ok = ::bind(fd, reinterpret_cast<const sockaddr*>(&sin), sizeof(sin)) == 0;
  ::close(fd);
  return ok;
}

std::uint32_t free_tcp_port(std::uint32_t address_host_order) {
  const int fd = ::socket(AF_INET, SOCK_STREAM | SOCK_CLOEXEC, 0);
  if (fd < 0) return 0;
  sockaddr_in sin{};
  sin.sin_family = AF_INET;
  sin.sin_port = 0;
  sin.sin_addr.s_addr = htonl(address_host_order);
  std::uint32_t port = 0;
  socklen_t len = sizeof(sin);
  if (::bind(fd, reinterpret_cast<const sockaddr*>(&sin), sizeof(sin)) == 0 &&
      ::getsockname(fd, reinterpret_cast<sockaddr*>(&sin), &len) == 0)
    port = ntohs(sin.sin_port);
  ::close(fd);
  return port;
}

NetworkSettings wan_client_settings(const NetworkSettings& node_settings, std::uint32_t own_port) {
  NetworkSettings s = node_settings;
  if (s.profile != NetworkProfile::Wan) return s;
  std::uint32_t first = 0;
  if (!s.interfaces.empty()) parse_ipv4(s.interfaces.front(), first);
  if (s.wan.serve_discovery) {
    s.wan.serve_discovery = false;
    s.wan.server_address = s.interfaces.empty() ? std::string() : s.interfaces.front();
    s.wan.server_port = s.wan.listen_port;
    s.wan.server_lan_address = s.wan.server_address;
    s.wan.server_wan_address = s.wan.public_address;
  }
  s.wan.listen_port = own_port != 0 ? own_port : free_tcp_port(first);
  return s;
}

}  // namespace csc::transport::dds
