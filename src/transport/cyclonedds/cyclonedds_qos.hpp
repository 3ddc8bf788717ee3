// csc-teleop — Cyclone DDS backend, private part: settings validation, the confined domain
// configuration, endpoint QoS and participant-index allocation. Shared by the transport and by
// bench/latency_cyclone.cpp.
//
// Not a public header: it pulls in Cyclone DDS.
#pragma once

#include <cstddef>
#include <cstdint>
#include <memory>
#include <string>
#include <vector>

#include <dds/dds.h>

#include "transport/dds/dds_limits.hpp"
#include "transport/transport.hpp"

namespace csc::transport::cyclonedds_detail {

// The shared bounds, depths, timing, topic names and ports: transport/dds/dds_limits.hpp.
using dds::data_unicast_port;
using dds::discovery_unicast_port;
using dds::kAnnouncementPeriodMs;
using dds::kCommandDepth;
using dds::kLeaseDurationS;
using dds::kMaxPosition;
using dds::kMaxPrimary;
using dds::kMaxState;
using dds::kNodeNameMax;
using dds::kRoleMax;
using dds::kStatusDepth;
using dds::kStatusInstances;
using dds::kStreamDepth;
using dds::kStreamInstances;
using dds::kTextMax;
inline constexpr int kParticipantIndexRange = dds::kParticipantRange;

/// Throws std::invalid_argument with a clear message when `s` cannot be used by Cyclone DDS:
/// dds::validate_network with vendor "cyclonedds", then shared memory requested, security paths
/// the configuration XML cannot carry, security plugins not found at build time.
void validate(const NetworkSettings& s);

/// "address:port" of every discovery peer: (interfaces ∪ peers) × discovery ports of
/// participant indices 0..kParticipantIndexRange-1.
std::vector<std::string> discovery_peers(const NetworkSettings& s);

/// The confined domain configuration (settings must be valid): General/Interfaces = the
/// interface addresses, AllowMulticast false, Discovery/ExternalDomainId = s.domain,
/// ParticipantIndex = participant_index, MaxAutoParticipantIndex 9, Peers = discovery_peers(),
/// SPDP interval and lease as above, SharedMemory off.
std::string config_xml(const NetworkSettings& s, int participant_index);

struct QosDeleter {
  void operator()(dds_qos_t* q) const noexcept { dds_delete_qos(q); }
};
using Qos = std::unique_ptr<dds_qos_t, QosDeleter>;

/// Streams: BEST_EFFORT, KEEP_LAST kStreamDepth per instance (kStreamInstances instances),
/// VOLATILE, XCDR1 (what Fast DDS 2.9 speaks).
Qos stream_qos();
/// Monitoring: BEST_EFFORT, KEEP_LAST 1 per node, kMonitorInstances nodes, VOLATILE, XCDR1.
Qos monitor_qos();
/// Control: RELIABLE (max blocking 100 ms), KEEP_LAST depth per instance, VOLATILE, XCDR1.
Qos control_qos(std::int32_t depth, std::int32_t max_instances);
/// Publisher/subscriber QoS carrying the partition (none when empty).
Qos partition_qos(const std::string& partition);

/// Picks the lowest participant index not used by this backend in this process for `domain`
/// whose discovery and data unicast ports are free (probed with bind() on INADDR_ANY, which
/// is where Cyclone binds them; nothing is sent). -1 when none of `first`..9 is free.
int acquire_participant_index(int domain, int first);
void release_participant_index(int domain, int participant_index) noexcept;

/// A process-unique local Cyclone domain id (never on the wire).
dds_domainid_t next_local_domain_id();

/// GUID as Fast DDS prints one: "xx.xx.….xx|e.e.e.e" (12 prefix bytes, 4 entity bytes, hex).
std::string guid_text(const dds_guid_t& g);

}  // namespace csc::transport::cyclonedds_detail
