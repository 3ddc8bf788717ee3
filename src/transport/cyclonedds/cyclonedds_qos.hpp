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

#include "transport/transport.hpp"

namespace csc::transport::cyclonedds_detail {

/// Participant indices 0..kParticipantIndexRange-1 are probed for a free port pair and listed
/// as discovery peers: the same range as the Fast DDS backend's participant ids, so that either
/// stack finds the other by unicast on loopback (no multicast there).
/// 32, as the Fast DDS backend (kParticipantIdRange): both list the same peers.
inline constexpr int kParticipantIndexRange = 32;
inline constexpr int kMaxDomain = 232;

/// IDL bounds (idl/csc_msgs.idl).
inline constexpr std::size_t kMaxPrimary = 16;   ///< CompositeSample.s, ForceSample.f
inline constexpr std::size_t kMaxState = 32;     ///< CompositeSample.state
inline constexpr std::size_t kMaxPosition = 16;  ///< NodeStatus.position
inline constexpr std::size_t kNodeNameMax = 64;  ///< sample node (key), NodeStatus.node, TrialCommand.from
inline constexpr std::size_t kRoleMax = 16;
inline constexpr std::size_t kTextMax = 256;     ///< NodeStatus.message, TrialCommand.reason

/// Same depths as the Fast DDS backend.
inline constexpr std::int32_t kStreamDepth = 8;
/// Instances (writer nodes) a stream endpoint holds: a topic has at most as many writers as
/// the trial has nodes (12 in the scale trials); sized well above for larger trials.
inline constexpr std::int32_t kStreamInstances = 64;
inline constexpr std::int32_t kStatusDepth = 1;
inline constexpr std::int32_t kStatusInstances = 64;  ///< nodes (keyed by NodeStatus.node)
inline constexpr std::int32_t kCommandDepth = 16;
/// Status *reader* depth per instance. The Fast DDS backend hands each status to the handler
/// from the listener as it arrives, so its depth-1 reader never coalesces two statuses of one
/// node; here the channel thread takes them a moment later, and a depth of 1 would keep only
/// the newest of a burst (history depth is not a matched QoS: writers still keep 1).
inline constexpr std::int32_t kStatusReaderDepth = 16;

/// SPDP timing, as the Fast DDS backend's: announcements every 500 ms, 10 s lease.
inline constexpr std::int32_t kAnnouncementPeriodMs = 500;
inline constexpr std::int32_t kLeaseDurationS = 10;

inline constexpr const char* kStatusTopic = "csc_status";
inline constexpr const char* kCommandTopic = "csc_command";

/// RTPS well-known ports (PB 7400, DG 250, PG 2, d1 10, d3 11): Cyclone's defaults too.
inline std::uint32_t discovery_unicast_port(int domain, int participant_index) {
  return static_cast<std::uint32_t>(7400 + 250 * domain + 10 + 2 * participant_index);
}
inline std::uint32_t data_unicast_port(int domain, int participant_index) {
  return static_cast<std::uint32_t>(7400 + 250 * domain + 11 + 2 * participant_index);
}

/// Throws std::invalid_argument with a clear message when `s` cannot be used: backend not
/// "cyclonedds" (empty is accepted), domain outside 0..232, no interface, an interface or peer
/// that is not a dotted IPv4 unicast address, an interface address that no local interface
/// has, a partition with DDS wildcard characters, shared memory requested.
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

/// "a, b, c" of a list, for messages.
std::string join(const std::vector<std::string>& v);

/// GUID as Fast DDS prints one: "xx.xx.….xx|e.e.e.e" (12 prefix bytes, 4 entity bytes, hex).
std::string guid_text(const dds_guid_t& g);

}  // namespace csc::transport::cyclonedds_detail
