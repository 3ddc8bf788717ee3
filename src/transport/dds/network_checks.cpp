// csc-teleop — network settings checks and participant slots shared by the DDS backends.
#include "transport/dds/network_checks.hpp"

#include <arpa/inet.h>
#include <ifaddrs.h>
#include <netinet/in.h>
#include <sys/socket.h>
#include <unistd.h>

#include <algorithm>
#include <mutex>
#include <set>
#include <stdexcept>
#include <utility>

#include "transport/dds/dds_limits.hpp"

namespace csc::transport::dds {

namespace {

bool is_multicast(std::uint32_t a) { return (a >> 28) == 0xE; }
bool is_unicast(std::uint32_t a) { return a != INADDR_ANY && a != INADDR_BROADCAST && !is_multicast(a); }

/// IPv4 addresses of the local interfaces (host byte order).
std::set<std::uint32_t> local_ipv4_addresses() {
  std::set<std::uint32_t> out;
  ifaddrs* list = nullptr;
  if (getifaddrs(&list) != 0) return out;
  for (ifaddrs* i = list; i != nullptr; i = i->ifa_next) {
    if (i->ifa_addr == nullptr || i->ifa_addr->sa_family != AF_INET) continue;
    sockaddr_in sin{};
    std::copy_n(reinterpret_cast<const unsigned char*>(i->ifa_addr), sizeof(sin), reinterpret_cast<unsigned char*>(&sin));
    out.insert(ntohl(sin.sin_addr.s_addr));
  }
  freeifaddrs(list);
  return out;
}

std::mutex g_slots_mu;
std::set<std::pair<int, int>> g_slots;  // (domain, id) held in this process

}  // namespace

bool parse_ipv4(const std::string& text, std::uint32_t& out) {
  in_addr a{};
  if (text.empty() || inet_pton(AF_INET, text.c_str(), &a) != 1) return false;
  out = ntohl(a.s_addr);
  return true;
}

void validate_network(const NetworkSettings& s, const std::string& vendor) {
  if (!s.backend.empty() && s.backend != vendor)
    throw std::invalid_argument("network.backend is '" + s.backend + "' but a " + vendor + " transport was requested");
  if (s.domain < 0 || s.domain > kMaxDomain)
    throw std::invalid_argument("network.domain " + std::to_string(s.domain) + " is outside 0.." +
                                std::to_string(kMaxDomain));
  if (s.partition.find_first_of("*?[]\\") != std::string::npos)
    throw std::invalid_argument("network.partition '" + s.partition +
                                "' contains DDS wildcard characters (*?[]\\): it would match other trials' partitions");
  if (s.interfaces.empty())
    throw std::invalid_argument(
        "network.interfaces is empty: at least one interface address is required (an empty list would let the "
        "middleware use every interface)");
  const std::set<std::uint32_t> local = local_ipv4_addresses();
  for (const auto& i : s.interfaces) {
    std::uint32_t a = 0;
    if (!parse_ipv4(i, a))
      throw std::invalid_argument("network.interfaces: '" + i +
                                  "' is not a dotted IPv4 address (e.g. 127.0.0.1); interface names are not accepted");
    if (!is_unicast(a)) throw std::invalid_argument("network.interfaces: '" + i + "' is not a unicast interface address");
    if (local.count(a) == 0)
      throw std::invalid_argument("network.interfaces: '" + i + "' is not an address of any interface of this host");
  }
  for (const auto& p : s.peers) {
    std::uint32_t a = 0;
    if (!parse_ipv4(p, a))
      throw std::invalid_argument("network.peers: '" + p + "' is not a dotted IPv4 address (e.g. 192.168.1.12)");
    if (!is_unicast(a)) throw std::invalid_argument("network.peers: '" + p + "' is not a unicast address");
  }
  if (s.security.enabled()) check_security_files(s.security);
}

bool udp_port_free(std::uint32_t address_host_order, std::uint32_t port) {
  const int fd = ::socket(AF_INET, SOCK_DGRAM | SOCK_CLOEXEC, 0);
  if (fd < 0) return false;
  sockaddr_in sin{};
  sin.sin_family = AF_INET;
  sin.sin_port = htons(static_cast<std::uint16_t>(port));
  sin.sin_addr.s_addr = htonl(address_host_order);
  const bool ok = ::bind(fd, reinterpret_cast<const sockaddr*>(&sin), sizeof(sin)) == 0;
  ::close(fd);
  return ok;
}

int acquire_participant_slot(int domain, int first, const std::function<bool(int id)>& ports_free) {
  std::lock_guard<std::mutex> lock(g_slots_mu);
  for (int id = std::max(first, 0); id < kParticipantRange; ++id) {
    if (g_slots.count({domain, id}) || !ports_free(id)) continue;
    g_slots.insert({domain, id});
    return id;
  }
  return -1;
}

void release_participant_slot(int domain, int id) noexcept {
  std::lock_guard<std::mutex> lock(g_slots_mu);
  g_slots.erase({domain, id});
}

std::vector<std::string> discovery_addresses(const NetworkSettings& s) {
  std::vector<std::string> out = s.interfaces;
  for (const auto& p : s.peers)
    if (std::find(out.begin(), out.end(), p) == out.end()) out.push_back(p);
  return out;
}

std::string join(const std::vector<std::string>& v) {
  std::string out;
  for (std::size_t i = 0; i < v.size(); ++i) out += (i ? "," : "") + v[i];
  return out;
}

}  // namespace csc::transport::dds
