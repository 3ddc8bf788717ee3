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

#include "transport/dds/network_checks.hpp"

namespace csc::transport::cyclonedds_detail {

namespace {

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

void validate(const NetworkSettings& s) {
  dds::validate_network(s, "cyclonedds");
  if (s.shared_memory)
    throw std::invalid_argument(
        "network.shared_memory is the Fast DDS shared-memory transport: the cyclonedds backend "
        "runs without shared memory (iceoryx off); set it to false for Cyclone DDS nodes");
  if (s.security.enabled()) {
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
}

std::vector<std::string> discovery_peers(const NetworkSettings& s) {
  std::vector<std::string> out;
  for (const auto& a : dds::discovery_addresses(s))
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

Qos monitor_qos() {
  Qos q = new_qos();
  base_endpoint(q.get(), DDS_RELIABILITY_BEST_EFFORT, 1, dds::kMonitorInstances);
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
  // Cyclone 0.10 binds its unicast receive sockets to INADDR_ANY at the well-known ports.
  return dds::acquire_participant_slot(domain, first, [&](int i) {
    return dds::udp_port_free(INADDR_ANY, discovery_unicast_port(domain, i)) &&
           dds::udp_port_free(INADDR_ANY, data_unicast_port(domain, i));
  });
}

void release_participant_index(int domain, int participant_index) noexcept {
  dds::release_participant_slot(domain, participant_index);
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
