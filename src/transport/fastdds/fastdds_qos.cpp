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

#include <fastdds/rtps/attributes/ServerAttributes.h>
#include <fastdds/rtps/transport/TCPv4TransportDescriptor.h>
#include <fastdds/rtps/transport/UDPv4TransportDescriptor.h>
#include <fastdds/rtps/transport/shared_mem/SharedMemTransportDescriptor.h>
#include <fastrtps/utils/IPFinder.h>
#include <fastrtps/utils/IPLocator.h>
#include <fastrtps/utils/md5.h>

#include "transport/dds/network_checks.hpp"
#include "transport/dds/wan_profile.hpp"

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

// DDS-Security: the builtin plugins of the DDS-Security spec, set through participant
// properties (Fast DDS reads "file://PATH" URIs). Every RTPS message is then encoded before it
// reaches a transport (rtps_protection in the governance), the SHM transport included; data
// sharing, which would hand samples over outside the crypto plugin, is off on every endpoint.
void add_security_properties(const SecuritySettings& sec, fdds::DomainParticipantQos& q) {
  auto& props = q.properties().properties();
  auto set = [&](const char* key, const std::string& value) { props.emplace_back(key, value); };
  set("dds.sec.auth.plugin", "builtin.PKI-DH");
  set("dds.sec.auth.builtin.PKI-DH.identity_ca", "file://" + sec.identity_ca);
  set("dds.sec.auth.builtin.PKI-DH.identity_certificate", "file://" + sec.certificate);
  set("dds.sec.auth.builtin.PKI-DH.private_key", "file://" + sec.private_key);
  set("dds.sec.access.plugin", "builtin.Access-Permissions");
  set("dds.sec.access.builtin.Access-Permissions.permissions_ca", "file://" + sec.permissions_ca);
  set("dds.sec.access.builtin.Access-Permissions.governance", "file://" + sec.governance);
  set("dds.sec.access.builtin.Access-Permissions.permissions", "file://" + sec.permissions);
  set("dds.sec.crypto.plugin", "builtin.AES-GCM-GMAC");
}

/// A TCPv4 locator: `address` (the LAN part), physical port `port`, logical port `logical`.
rtps::Locator_t tcp_locator(const std::string& address, std::uint32_t port, std::uint32_t logical) {
  rtps::Locator_t l;
  l.kind = LOCATOR_KIND_TCPv4;
  rtps::IPLocator::setIPv4(l, address);
  rtps::IPLocator::setPhysicalPort(l, static_cast<std::uint16_t>(port));
  rtps::IPLocator::setLogicalPort(l, static_cast<std::uint16_t>(logical));
  return l;
}

/// Profile wan (transport/dds/wan_profile.hpp): TCPv4 only, listening on the forwarded port
/// with the site's public address as Fast DDS's WAN address (announced in every locator, so
/// the other site connects to the NAT, and participants of one site, whose WAN address is
/// the same, to each other's LAN address); discovery through the discovery server.
void wan_transport_and_discovery(const NetworkSettings& s, fdds::DomainParticipantQos& q) {
  auto& tr = q.transport();
  auto tcp = std::make_shared<eprosima::fastdds::rtps::TCPv4TransportDescriptor>();
  tcp->interfaceWhiteList = s.interfaces;
  tcp->add_listener_port(static_cast<std::uint16_t>(s.wan.listen_port));
  tcp->set_WAN_address(s.wan.public_address);
  // One sample per segment: Nagle's algorithm would hold a 1 kHz stream's sample until the
  // previous one is acknowledged, a round trip of added delay on every sample.
  tcp->enable_tcp_nodelay = true;
  // A small send buffer: on a thin uplink a stream queues there at most kWanSendBufferBytes
  // (the newest sample is what counts; the sender thread's ring drops older ones).
  // Fast DDS requires the buffer to hold its largest message: 8 KiB, larger ones fragmented.
  tcp->sendBufferSize = kWanSendBufferBytes;
  tcp->maxMessageSize = kWanSendBufferBytes / 2;
  tr.user_transports.push_back(tcp);

  auto& b = q.wire_protocol().builtin;
  b.initialPeersList.clear();
  b.metatrafficUnicastLocatorList.clear();
  q.wire_protocol().default_unicast_locator_list.clear();
  // Explicit locators on the listening port: one logical port for discovery (the server's is
  // its listening port, which its clients name) and one for data, on each interface.
  const int id = q.wire_protocol().participant_id;
  for (const auto& i : s.interfaces) {
    rtps::Locator_t meta = tcp_locator(i, s.wan.listen_port,
                                       s.wan.serve_discovery ? s.wan.listen_port : metatraffic_unicast_port(s.domain, id));
    rtps::Locator_t data = tcp_locator(i, s.wan.listen_port, user_unicast_port(s.domain, id));
    rtps::IPLocator::setWan(meta, s.wan.public_address);
    rtps::IPLocator::setWan(data, s.wan.public_address);
    b.metatrafficUnicastLocatorList.push_back(meta);
    q.wire_protocol().default_unicast_locator_list.push_back(data);
  }
  if (s.wan.serve_discovery) {
    b.discovery_config.discoveryProtocol = rtps::DiscoveryProtocol_t::SERVER;
    q.wire_protocol().prefix = wan_server_prefix(s);
  } else {
    b.discovery_config.discoveryProtocol = rtps::DiscoveryProtocol_t::CLIENT;
    eprosima::fastdds::rtps::RemoteServerAttributes server;
    server.guidPrefix = wan_server_prefix(s);
    // The server's locator as the server announces it (LAN part and WAN address) when the trial
    // file names the serving node (WanSettings::server_lan_address); else the address this site
    // reaches it at.
    const bool announced = !s.wan.server_lan_address.empty() && !s.wan.server_wan_address.empty();
    rtps::Locator_t at = tcp_locator(announced ? s.wan.server_lan_address : s.wan.server_address, s.wan.server_port,
                                     s.wan.server_port);
    if (announced) rtps::IPLocator::setWan(at, s.wan.server_wan_address);
    server.metatrafficUnicastLocatorList.push_back(at);
    b.discovery_config.m_DiscoveryServers.push_back(server);
    b.discovery_config.discoveryServer_client_syncperiod = eprosima::fastrtps::Duration_t(0, 250'000'000u);
  }
}

}  // namespace

rtps::GuidPrefix_t wan_server_prefix(const NetworkSettings& s) {
  // Every participant of the trial derives the server's prefix from the domain and partition:
  // one trial's clients never take another trial's server for theirs.
  MD5 md5;
  const std::string key = "csc-discovery-server/" + std::to_string(s.domain) + "/" + s.partition;
  md5.update(reinterpret_cast<const unsigned char*>(key.data()), static_cast<unsigned int>(key.size()));
  md5.finalize();
  rtps::GuidPrefix_t p;
  for (std::size_t i = 0; i < p.size; ++i) p.value[i] = md5.digest[i];
  p.value[0] = 0x01;  // vendor id of eProsima (0x01 0x0f), as Fast DDS's own prefixes
  p.value[1] = 0x0f;
  return p;
}

void validate(const NetworkSettings& s) {
  csc::transport::dds::validate_network(s, "fastdds");
  if (const auto problem = csc::transport::dds::check_wan(s))
    throw std::invalid_argument("network." + std::string(problem->in_wan ? "wan." : "") + problem->key + ": " +
                                problem->message);
}

fdds::DomainParticipantQos participant_qos(const NetworkSettings& s, const std::string& name,
                                          int participant_id) {
  fdds::DomainParticipantQos q;  // library defaults, not the (XML-overridable) factory default
  q.name(name.c_str());

  auto& tr = q.transport();
  tr.use_builtin_transports = false;
  tr.user_transports.clear();
  if (s.profile == NetworkProfile::Wan) {
    auto& wp = q.wire_protocol();
    wp.participant_id = participant_id;
    auto& b = wp.builtin;
    b.discovery_config.use_SIMPLE_EndpointDiscoveryProtocol = true;
    b.avoid_builtin_multicast = true;
    b.discovery_config.leaseDuration = eprosima::fastrtps::Duration_t(kLeaseDurationS, 0);
    b.discovery_config.leaseDuration_announcementperiod = eprosima::fastrtps::Duration_t(
        0, static_cast<std::uint32_t>(kAnnouncementPeriodMs) * 1'000'000u);
    b.metatrafficMulticastLocatorList.clear();
    wp.default_multicast_locator_list.clear();
    wan_transport_and_discovery(s, q);
    if (s.security.enabled()) add_security_properties(s.security, q);
    return q;
  }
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

  if (s.security.enabled()) add_security_properties(s.security, q);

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
