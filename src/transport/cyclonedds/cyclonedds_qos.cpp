// csc-teleop — Cyclone DDS backend: settings validation, confined configuration, QoS, indices.
#include "transport/cyclonedds/cyclonedds_qos.hpp"

#include <arpa/inet.h>
#include <ifaddrs.h>
#include <netinet/in.h>
#include <sys/socket.h>
#include <unistd.h>

#include <algorithm>
#include <atomic>
#include <cstdio>
#include <mutex>
#include <set>
#include <stdexcept>
#include <utility>

namespace csc::transport::cyclonedds_detail {

namespace {

/// Parses a dotted IPv4 literal (host byte order). False for anything else (names, IPv6, ...).
bool parse_ipv4(const std::string& text, std::uint32_t& out) {
  in_addr a{};
  if (text.empty() || inet_pton(AF_INET, text.c_str(), &a) != 1) return false;
  out = ntohl(a.s_addr);
  return true;
}

bool is_multicast(std::uint32_t a) { return (a >> 28) == 0xE; }

/// IPv4 addresses of the local interfaces (host byte order).
std::set<std::uint32_t> local_ipv4_addresses() {
  std::set<std::uint32_t> out;
  ifaddrs* list = nullptr;
  if (getifaddrs(&list) != 0) return out;
  for (ifaddrs* i = list; i != nullptr; i = i->ifa_next) {
    if (i->ifa_addr == nullptr || i->ifa_addr->sa_family != AF_INET) continue;
    sockaddr_in sin{};
    std::copy_n(reinterpret_cast<const unsigned char*>(i->ifa_addr), sizeof(sin),
                reinterpret_cast<unsigned char*>(&sin));
    out.insert(ntohl(sin.sin_addr.s_addr));
  }
  freeifaddrs(list);
  return out;
}

/// True if a UDP socket can be bound to INADDR_ANY:`port` (nothing else holds the port on any
/// address). Cyclone 0.10 binds its unicast receive sockets exactly like this.
bool port_free(std::uint32_t port) {
  const int fd = ::socket(AF_INET, SOCK_DGRAM | SOCK_CLOEXEC, 0);
  if (fd < 0) return false;
  sockaddr_in sin{};
  sin.sin_family = AF_INET;
  sin.sin_port = htons(static_cast<std::uint16_t>(port));
  sin.sin_addr.s_addr = htonl(INADDR_ANY);
  const bool ok = ::bind(fd, reinterpret_cast<const sockaddr*>(&sin), sizeof(sin)) == 0;
  ::close(fd);
  return ok;
}

std::mutex g_ids_mutex;
std::set<std::pair<int, int>> g_ids;  // (domain, participant index) used in this process

std::atomic<dds_domainid_t> g_next_local_domain{0x43530000u};  // "CS\0\0": far from real ids

Qos new_qos() {
  Qos q(dds_create_qos());
  if (!q) throw std::runtime_error("cyclonedds: cannot allocate a QoS object");
  return q;
}

void base_endpoint(dds_qos_t* q, dds_reliability_kind_t reliability, std::int32_t depth,
                   std::int32_t max_instances) {
  dds_qset_reliability(q, reliability, DDS_MSECS(100));
  dds_qset_durability(q, DDS_DURABILITY_VOLATILE);
  dds_qset_history(q, DDS_HISTORY_KEEP_LAST, depth);
  dds_qset_resource_limits(q, depth * max_instances, max_instances, depth);
  // Plain CDR: the only representation Fast DDS 2.9 reads and writes (Cyclone's default for
  // final types too; explicit so that a future default cannot break interop).
  const dds_data_representation_id_t xcdr1[] = {DDS_DATA_REPRESENTATION_XCDR1};
  dds_qset_data_representation(q, 1, xcdr1);
}

}  // namespace

std::string join(const std::vector<std::string>& v) {
  std::string out;
  for (std::size_t i = 0; i < v.size(); ++i) {
    if (i) out += ",";
    out += v[i];
  }
  return out;
}

void validate(const NetworkSettings& s) {
  if (!s.backend.empty() && s.backend != "cyclonedds")
    throw std::invalid_argument("network.backend is '" + s.backend +
                                "' but a Cyclone DDS transport was requested");
  if (s.domain < 0 || s.domain > kMaxDomain)
    throw std::invalid_argument("network.domain " + std::to_string(s.domain) +
                                " is outside 0.." + std::to_string(kMaxDomain));
  if (s.partition.find_first_of("*?[]\\") != std::string::npos)
    throw std::invalid_argument("network.partition '" + s.partition +
                                "' contains DDS wildcard characters (*?[]\\): it would match "
                                "other trials' partitions");
  if (s.shared_memory)
    throw std::invalid_argument(
        "network.shared_memory is the Fast DDS shared-memory transport: the cyclonedds backend "
        "runs without shared memory (iceoryx off); set it to false for Cyclone DDS nodes");
  if (s.interfaces.empty())
    throw std::invalid_argument(
        "network.interfaces is empty: at least one interface address is required "
        "(an empty list would make Cyclone DDS pick an interface itself)");
  const std::set<std::uint32_t> local = local_ipv4_addresses();
  for (const auto& i : s.interfaces) {
    std::uint32_t a = 0;
    if (!parse_ipv4(i, a))
      throw std::invalid_argument("network.interfaces: '" + i +
                                  "' is not a dotted IPv4 address (e.g. 127.0.0.1); "
                                  "interface names are not accepted");
    if (a == INADDR_ANY || a == INADDR_BROADCAST || is_multicast(a))
      throw std::invalid_argument("network.interfaces: '" + i +
                                  "' is not a unicast interface address");
    if (local.count(a) == 0)
      throw std::invalid_argument("network.interfaces: '" + i +
                                  "' is not an address of any interface of this host");
  }
  if (s.security.enabled()) {
    check_security_files(s.security);
    for (const std::string* path : {&s.security.identity_ca, &s.security.permissions_ca, &s.security.governance,
                                    &s.security.certificate, &s.security.private_key, &s.security.permissions})
      if (path->find_first_of("<>&\"'$") != std::string::npos)
        throw std::invalid_argument("network.security: the path '" + *path +
                                    "' contains one of <>&\"'$, which the Cyclone DDS configuration cannot carry");
    if (std::string(CSC_CYCLONE_SECURITY_DIR).empty())
      throw std::invalid_argument(
          "network.security: the Cyclone DDS security plugins (libdds_security_auth.so, ...) were not found when "
          "csc-teleop was built (Debian: package libddsc0debian); use the fastdds backend for secured nodes");
  }
  for (const auto& p : s.peers) {
    std::uint32_t a = 0;
    if (!parse_ipv4(p, a))
      throw std::invalid_argument("network.peers: '" + p +
                                  "' is not a dotted IPv4 address (e.g. 192.168.1.12)");
    if (a == INADDR_ANY || a == INADDR_BROADCAST || is_multicast(a))
      throw std::invalid_argument("network.peers: '" + p + "' is not a unicast address");
  }
}

std::vector<std::string> discovery_peers(const NetworkSettings& s) {
  std::vector<std::string> addresses = s.interfaces;
  for (const auto& p : s.peers)
    if (std::find(addresses.begin(), addresses.end(), p) == addresses.end())
      addresses.push_back(p);
  std::vector<std::string> out;
  for (const auto& a : addresses)
    for (int i = 0; i < kParticipantIndexRange; ++i)
      out.push_back(a + ":" + std::to_string(discovery_unicast_port(s.domain, i)));
  return out;
}

std::string config_xml(const NetworkSettings& s, int participant_index) {
  // Every value here is a validated dotted address or a number: nothing needs XML escaping,
  // and nothing contains "$" (Cyclone expands ${VAR} in configuration values).
  std::string x;
  x += "<CycloneDDS><Domain id=\"any\">";
  x += "<General><Interfaces>";
  for (const auto& i : s.interfaces) x += "<NetworkInterface address=\"" + i + "\"/>";
  x += "</Interfaces>";
  x += "<AllowMulticast>false</AllowMulticast>";
  x += "<EnableMulticastLoopback>false</EnableMulticastLoopback>";
  x += "</General>";
  x += "<Discovery>";
  x += "<ExternalDomainId>" + std::to_string(s.domain) + "</ExternalDomainId>";
  x += "<ParticipantIndex>" + std::to_string(participant_index) + "</ParticipantIndex>";
  x += "<MaxAutoParticipantIndex>" + std::to_string(kParticipantIndexRange - 1) +
       "</MaxAutoParticipantIndex>";
  x += "<Peers>";
  for (const auto& p : discovery_peers(s)) x += "<Peer address=\"" + p + "\"/>";
  x += "</Peers>";
  x += "<SPDPInterval>" + std::to_string(kAnnouncementPeriodMs) + "ms</SPDPInterval>";
  x += "<LeaseDuration>" + std::to_string(kLeaseDurationS) + "s</LeaseDuration>";
  x += "</Discovery>";
  x += "<SharedMemory><Enable>false</Enable></SharedMemory>";
  if (s.security.enabled()) {
    // DDS-Security: the builtin plugins, by full path (not on the loader's search path in
    // Debian, see CMakeLists.txt); validate() rejected paths with XML or "$" characters.
    const std::string dir = CSC_CYCLONE_SECURITY_DIR;
    auto lib = [&](const char* file, const char* what) {
      return "<Library path=\"" + dir + "/" + file + "\" initFunction=\"init_" + what +
             "\" finalizeFunction=\"finalize_" + what + "\"/>";
    };
    const auto& c = s.security;
    x += "<Security>";
    x += "<Authentication>" + lib("libdds_security_auth.so", "authentication");
    x += "<IdentityCertificate>file:" + c.certificate + "</IdentityCertificate>";
    x += "<IdentityCA>file:" + c.identity_ca + "</IdentityCA>";
    x += "<PrivateKey>file:" + c.private_key + "</PrivateKey>";
    x += "</Authentication>";
    x += "<AccessControl>" + lib("libdds_security_ac.so", "access_control");
    x += "<PermissionsCA>file:" + c.permissions_ca + "</PermissionsCA>";
    x += "<Governance>file:" + c.governance + "</Governance>";
    x += "<Permissions>file:" + c.permissions + "</Permissions>";
    x += "</AccessControl>";
    x += "<Cryptographic>" + lib("libdds_security_crypto.so", "crypto") + "</Cryptographic>";
    x += "</Security>";
  }
  x += "</Domain></CycloneDDS>";
  return x;
}

Qos stream_qos() {
  Qos q = new_qos();
  base_endpoint(q.get(), DDS_RELIABILITY_BEST_EFFORT, kStreamDepth, kStreamInstances);
  return q;
}

Qos control_qos(std::int32_t depth, std::int32_t max_instances) {
  Qos q = new_qos();
  base_endpoint(q.get(), DDS_RELIABILITY_RELIABLE, depth, max_instances);
  return q;
}

Qos partition_qos(const std::string& partition) {
  Qos q = new_qos();
  if (!partition.empty()) dds_qset_partition1(q.get(), partition.c_str());
  return q;
}

int acquire_participant_index(int domain, int first) {
  std::lock_guard<std::mutex> lock(g_ids_mutex);
  for (int i = std::max(first, 0); i < kParticipantIndexRange; ++i) {
    if (g_ids.count({domain, i})) continue;
    if (!port_free(discovery_unicast_port(domain, i)) || !port_free(data_unicast_port(domain, i)))
      continue;
    g_ids.insert({domain, i});
    return i;
  }
  return -1;
}

void release_participant_index(int domain, int participant_index) noexcept {
  std::lock_guard<std::mutex> lock(g_ids_mutex);
  g_ids.erase({domain, participant_index});
}

dds_domainid_t next_local_domain_id() { return g_next_local_domain.fetch_add(1); }

std::string guid_text(const dds_guid_t& g) {
  char buf[64];
  int n = 0;
  for (int i = 0; i < 12; ++i)
    n += std::snprintf(buf + n, sizeof(buf) - static_cast<std::size_t>(n), i < 11 ? "%02x." : "%02x",
                       static_cast<unsigned>(g.v[i]));
  std::snprintf(buf + n, sizeof(buf) - static_cast<std::size_t>(n), "|%x.%x.%x.%x",
                static_cast<unsigned>(g.v[12]), static_cast<unsigned>(g.v[13]),
                static_cast<unsigned>(g.v[14]), static_cast<unsigned>(g.v[15]));
  return buf;
}

}  // namespace csc::transport::cyclonedds_detail
