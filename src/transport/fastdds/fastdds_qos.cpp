// csc-teleop — Fast DDS backend: settings validation, confined QoS, participant ids.
#include "transport/fastdds/fastdds_qos.hpp"

#include <arpa/inet.h>
#include <ifaddrs.h>
#include <netinet/in.h>
#include <sys/socket.h>
#include <unistd.h>

#include <algorithm>
#include <cerrno>
#include <memory>
#include <mutex>
#include <set>
#include <stdexcept>
#include <utility>

#include <fastdds/rtps/transport/UDPv4TransportDescriptor.h>
#include <fastdds/rtps/transport/shared_mem/SharedMemTransportDescriptor.h>
#include <fastrtps/utils/IPFinder.h>
#include <fastrtps/utils/IPLocator.h>
#include <fastrtps/utils/md5.h>

#include "transport/dds/network_checks.hpp"

namespace csc::transport::fastdds_detail {

namespace fdds = eprosima::fastdds::dds;
namespace rtps = eprosima::fastrtps::rtps;

namespace {

rtps::Locator_t udp_locator(const std::string& address, std::uint32_t port) {
  rtps::Locator_t l;
  l.kind = LOCATOR_KIND_UDPv4;
  rtps::IPLocator::setIPv4(l, address);
  l.port = port;
  return l;
}

/// Fast DDS 2.9 marks SHM locators with a 16-bit host id (src/cpp/utils/Host.hpp, private):
/// MD5 over the addresses IPFinder reports, folded to 16 bits. A locator with another id is
/// ignored as "remote", so an explicit SHM locator must carry the same id.
std::uint16_t fastdds_host_id() {
  rtps::LocatorList_t locs;
  rtps::IPFinder::getIP4Address(&locs);
  std::uint16_t id = 0;
  if (locs.size() > 0) {
    MD5 md5;
    for (auto& l : locs) md5.update(l.address, sizeof(l.address));
    md5.finalize();
    for (std::size_t i = 0; i < sizeof(md5.digest); i += 2) {
      auto tmp = static_cast<std::uint16_t>(md5.digest[i]);
      tmp = static_cast<std::uint16_t>((tmp << 8) | static_cast<std::uint16_t>(md5.digest[i + 1]));
      id ^= tmp;
    }
  } else {
    reinterpret_cast<std::uint8_t*>(&id)[0] = 127;
    reinterpret_cast<std::uint8_t*>(&id)[1] = 1;
  }
  return id;
}

rtps::Locator_t shm_locator() {
  rtps::Locator_t l;
  l.kind = LOCATOR_KIND_SHM;
  l.port = 0;  // filled by Fast DDS from the participant id
  const std::uint16_t host = fastdds_host_id();
  l.address[0] = static_cast<rtps::octet>('U');
  l.address[1] = static_cast<rtps::octet>(host & 0xFF);
  l.address[2] = static_cast<rtps::octet>(host >> 8);
  return l;
}

void base_endpoint(fdds::ReliabilityQosPolicyKind reliability, std::int32_t depth,
                   std::int32_t max_instances, fdds::ReliabilityQosPolicy& rel,
                   fdds::DurabilityQosPolicy& dur, fdds::HistoryQosPolicy& hist,
                   fdds::ResourceLimitsQosPolicy& res, fdds::DataSharingQosPolicy& ds) {
  rel.kind = reliability;
  dur.kind = fdds::VOLATILE_DURABILITY_QOS;
  hist.kind = fdds::KEEP_LAST_HISTORY_QOS;
  hist.depth = depth;
  res.max_instances = max_instances;
  res.max_samples_per_instance = depth;
  res.max_samples = depth * max_instances;
  res.allocated_samples = depth;
  ds.off();
}

}  // namespace

void validate(const NetworkSettings& s) { csc::transport::dds::validate_network(s, "fastdds"); }

fdds::DomainParticipantQos participant_qos(const NetworkSettings& s, const std::string& name,
                                          int participant_id) {
  fdds::DomainParticipantQos q;  // library defaults, not the (XML-overridable) factory default
  q.name(name.c_str());

  auto& tr = q.transport();
  tr.use_builtin_transports = false;
  tr.user_transports.clear();
  auto udp = std::make_shared<eprosima::fastdds::rtps::UDPv4TransportDescriptor>();
  udp->interfaceWhiteList = s.interfaces;
  // Fast DDS requires each buffer to hold its largest message (maxMessageSize, 65500 bytes).
  if (s.receive_buffer_bytes > 0) udp->receiveBufferSize = std::max(s.receive_buffer_bytes, udp->maxMessageSize);
  tr.user_transports.push_back(udp);
  if (s.shared_memory)
    tr.user_transports.push_back(
        std::make_shared<eprosima::fastdds::rtps::SharedMemTransportDescriptor>());

  auto& wp = q.wire_protocol();
  wp.participant_id = participant_id;
  auto& b = wp.builtin;
  b.discovery_config.discoveryProtocol = rtps::DiscoveryProtocol_t::SIMPLE;
  b.discovery_config.use_SIMPLE_EndpointDiscoveryProtocol = true;
  b.avoid_builtin_multicast = true;
  b.discovery_config.leaseDuration = eprosima::fastrtps::Duration_t(kLeaseDurationS, 0);
  b.discovery_config.leaseDuration_announcementperiod = eprosima::fastrtps::Duration_t(
      0, static_cast<std::uint32_t>(kAnnouncementPeriodMs) * 1'000'000u);
  b.mutation_tries = static_cast<std::uint32_t>(kParticipantIdRange);
  b.metatrafficMulticastLocatorList.clear();
  b.metatrafficUnicastLocatorList.clear();
  b.initialPeersList.clear();
  wp.default_multicast_locator_list.clear();
  wp.default_unicast_locator_list.clear();

  // Port 0: Fast DDS fills in the well-known port of `participant_id`.
  for (const auto& i : s.interfaces) {
    b.metatrafficUnicastLocatorList.push_back(udp_locator(i, 0));
    wp.default_unicast_locator_list.push_back(udp_locator(i, 0));
  }
  if (s.shared_memory) {
    b.metatrafficUnicastLocatorList.push_back(shm_locator());
    wp.default_unicast_locator_list.push_back(shm_locator());
  }

  // DDS-Security: the builtin plugins of the DDS-Security spec, set through participant
  // properties (Fast DDS reads "file://PATH" URIs). Every RTPS message is then encoded before it
  // reaches a transport (rtps_protection in the governance), the SHM transport included; data
  // sharing, which would hand samples over outside the crypto plugin, is off on every endpoint.
  if (s.security.enabled()) {
    auto& props = q.properties().properties();
    auto set = [&](const char* key, const std::string& value) { props.emplace_back(key, value); };
    set("dds.sec.auth.plugin", "builtin.PKI-DH");
    set("dds.sec.auth.builtin.PKI-DH.identity_ca", "file://" + s.security.identity_ca);
    set("dds.sec.auth.builtin.PKI-DH.identity_certificate", "file://" + s.security.certificate);
    set("dds.sec.auth.builtin.PKI-DH.private_key", "file://" + s.security.private_key);
    set("dds.sec.access.plugin", "builtin.Access-Permissions");
    set("dds.sec.access.builtin.Access-Permissions.permissions_ca", "file://" + s.security.permissions_ca);
    set("dds.sec.access.builtin.Access-Permissions.governance", "file://" + s.security.governance);
    set("dds.sec.access.builtin.Access-Permissions.permissions", "file://" + s.security.permissions);
    set("dds.sec.crypto.plugin", "builtin.AES-GCM-GMAC");
  }

  std::vector<std::string> peer_addresses = s.interfaces;
  for (const auto& p : s.peers)
    if (std::find(peer_addresses.begin(), peer_addresses.end(), p) == peer_addresses.end())
      peer_addresses.push_back(p);
  for (const auto& p : peer_addresses)
    for (int id = 0; id < kParticipantIdRange; ++id)
      b.initialPeersList.push_back(udp_locator(p, metatraffic_unicast_port(s.domain, id)));
  return q;
}

fdds::DataWriterQos stream_writer_qos() {
  fdds::DataWriterQos q;
  // A stream writer writes one instance: its own node (the key).
  base_endpoint(fdds::BEST_EFFORT_RELIABILITY_QOS, kStreamDepth, 1, q.reliability(),
                q.durability(), q.history(), q.resource_limits(), q.data_sharing());
  q.publish_mode().kind = fdds::SYNCHRONOUS_PUBLISH_MODE;
  return q;
}

fdds::DataReaderQos stream_reader_qos() {
  fdds::DataReaderQos q;
  // Keep-last kStreamDepth per instance, one instance per writer node of the topic.
  base_endpoint(fdds::BEST_EFFORT_RELIABILITY_QOS, kStreamDepth, kStreamInstances, q.reliability(),
                q.durability(), q.history(), q.resource_limits(), q.data_sharing());
  return q;
}

fdds::DataWriterQos monitor_writer_qos() {
  fdds::DataWriterQos q;
  base_endpoint(fdds::BEST_EFFORT_RELIABILITY_QOS, 1, 1, q.reliability(), q.durability(), q.history(),
                q.resource_limits(), q.data_sharing());
  q.publish_mode().kind = fdds::SYNCHRONOUS_PUBLISH_MODE;
  return q;
}

fdds::DataReaderQos monitor_reader_qos() {
  fdds::DataReaderQos q;
  base_endpoint(fdds::BEST_EFFORT_RELIABILITY_QOS, 1, csc::transport::dds::kMonitorInstances, q.reliability(),
                q.durability(), q.history(), q.resource_limits(), q.data_sharing());
  return q;
}

fdds::DataWriterQos control_writer_qos(std::int32_t depth, std::int32_t max_instances) {
  fdds::DataWriterQos q;
  base_endpoint(fdds::RELIABLE_RELIABILITY_QOS, depth, max_instances, q.reliability(),
                q.durability(), q.history(), q.resource_limits(), q.data_sharing());
  q.publish_mode().kind = fdds::SYNCHRONOUS_PUBLISH_MODE;
  // Repair a lost command within ~100 ms instead of the default 3 s heartbeat.
  q.reliable_writer_qos().times.heartbeatPeriod = eprosima::fastrtps::Duration_t(0, 100'000'000u);
  return q;
}

fdds::DataReaderQos control_reader_qos(std::int32_t depth, std::int32_t max_instances) {
  fdds::DataReaderQos q;
  base_endpoint(fdds::RELIABLE_RELIABILITY_QOS, depth, max_instances, q.reliability(),
                q.durability(), q.history(), q.resource_limits(), q.data_sharing());
  return q;
}

fdds::PublisherQos publisher_qos(const std::string& partition) {
  fdds::PublisherQos q;
  if (!partition.empty()) q.partition().push_back(partition.c_str());
  return q;
}

fdds::SubscriberQos subscriber_qos(const std::string& partition) {
  fdds::SubscriberQos q;
  if (!partition.empty()) q.partition().push_back(partition.c_str());
  return q;
}

int acquire_participant_id(int domain, const std::vector<std::string>& interfaces) {
  std::vector<std::uint32_t> addrs;
  for (const auto& i : interfaces) {
    std::uint32_t a = 0;
    if (csc::transport::dds::parse_ipv4(i, a)) addrs.push_back(a);
  }
  // Fast DDS binds its unicast receive sockets to each interface address.
  const int id = csc::transport::dds::acquire_participant_slot(domain, 0, [&](int candidate) {
    for (auto a : addrs)
      if (!csc::transport::dds::udp_port_free(a, metatraffic_unicast_port(domain, candidate)) ||
          !csc::transport::dds::udp_port_free(a, user_unicast_port(domain, candidate)))
        return false;
    return true;
  });
  if (id < 0)
    throw std::runtime_error("fastdds: no free participant id in 0.." + std::to_string(kParticipantIdRange - 1) +
                             " for domain " + std::to_string(domain) + " on [" + csc::transport::dds::join(interfaces) +
                             "] (ports in use by other participants)");
  return id;
}

void release_participant_id(int domain, int participant_id) noexcept {
  csc::transport::dds::release_participant_slot(domain, participant_id);
}

}  // namespace csc::transport::fastdds_detail
