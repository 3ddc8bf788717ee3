// csc-teleop — Fast DDS backend, private part: settings validation, confined participant QoS,
// endpoint QoS and participant-id allocation. Shared by the transport and by bench/latency.cpp
// (the raw Fast DDS baseline must use exactly the same participant and endpoint QoS).
//
// Not a public header: it pulls in Fast DDS.
#pragma once

#include <cstddef>
#include <cstdint>
#include <string>
#include <vector>

#include <fastdds/dds/domain/qos/DomainParticipantQos.hpp>
#include <fastdds/dds/publisher/qos/DataWriterQos.hpp>
#include <fastdds/dds/publisher/qos/PublisherQos.hpp>
#include <fastdds/dds/subscriber/qos/DataReaderQos.hpp>
#include <fastdds/dds/subscriber/qos/SubscriberQos.hpp>

#include "transport/transport.hpp"

namespace csc::transport::fastdds_detail {

/// Participant ids 0..kParticipantIdRange-1 are probed for a free port pair and listed as
/// initial peers (Fast DDS's own automatic id is a process-wide counter that never goes back,
/// so a long-lived process would drift out of any finite peer list).
/// 32: a 4 × 4 trial has 12 nodes and the launcher on one host (ports stay inside the domain's
/// block: 7400 + 250 d + 10 + 2 id < 7400 + 250 (d + 1) for id < 120).
inline constexpr int kParticipantIdRange = 32;
inline constexpr int kMaxDomain = 232;

/// IDL bounds (idl/csc_msgs.idl).
inline constexpr std::size_t kMaxPrimary = 16;   ///< CompositeSample.s, ForceSample.f
inline constexpr std::size_t kMaxState = 32;     ///< CompositeSample.state
inline constexpr std::size_t kMaxPosition = 16;  ///< NodeStatus.position

inline constexpr std::int32_t kStreamDepth = 8;
/// Instances (writer nodes) a stream reader holds: a topic has at most as many writers as the
/// trial has nodes (12 in the scale trials); sized well above for larger trials.
inline constexpr std::int32_t kStreamInstances = 64;
inline constexpr std::int32_t kStatusDepth = 1;
inline constexpr std::int32_t kCommandDepth = 16;

/// SPDP timing. Fast DDS 2.9 does not answer a newly discovered participant with its own
/// DATA(p) (StatelessWriter::matched_reader_add resends nothing): a participant that starts
/// after the peer's initial announcements (5 × 100 ms) waits for the peer's next periodic one,
/// 3 s by default. 500 ms bounds that wait; the lease stays well above it.
inline constexpr std::int32_t kAnnouncementPeriodMs = 500;
inline constexpr std::int32_t kLeaseDurationS = 10;

inline constexpr const char* kStatusTopic = "csc_status";
inline constexpr const char* kCommandTopic = "csc_command";

/// RTPS well-known ports (PB 7400, DG 250, PG 2, d1 10, d3 11).
inline std::uint32_t metatraffic_unicast_port(int domain, int participant_id) {
  return static_cast<std::uint32_t>(7400 + 250 * domain + 10 + 2 * participant_id);
}
inline std::uint32_t user_unicast_port(int domain, int participant_id) {
  return static_cast<std::uint32_t>(7400 + 250 * domain + 11 + 2 * participant_id);
}

/// Throws std::invalid_argument with a clear message when `s` cannot be used: backend not
/// "fastdds", domain outside 0..232, no interface, an interface or peer that is not a dotted
/// IPv4 unicast address, an interface address that no local interface has, a partition with
/// DDS wildcard characters.
void validate(const NetworkSettings& s);

/// Confined participant QoS: no builtin transports, one UDPv4 transport whitelisted to
/// `s.interfaces` (plus SHM if `s.shared_memory`), unicast metatraffic and user locators on
/// those addresses only, no multicast locator, discovery through unicast initial peers
/// (interfaces ∪ peers) × participant ids 0..kParticipantIdRange-1.
eprosima::fastdds::dds::DomainParticipantQos participant_qos(const NetworkSettings& s,
                                                              const std::string& name,
                                                              int participant_id);

/// Streams: BEST_EFFORT, KEEP_LAST kStreamDepth per instance, VOLATILE, data sharing off;
/// writers hold one instance (their node), readers kStreamInstances.
eprosima::fastdds::dds::DataWriterQos stream_writer_qos();
eprosima::fastdds::dds::DataReaderQos stream_reader_qos();
/// Control: RELIABLE, KEEP_LAST (status 1 per instance, command 16), VOLATILE, data sharing off.
eprosima::fastdds::dds::DataWriterQos control_writer_qos(std::int32_t depth, std::int32_t max_instances);
eprosima::fastdds::dds::DataReaderQos control_reader_qos(std::int32_t depth, std::int32_t max_instances);

eprosima::fastdds::dds::PublisherQos publisher_qos(const std::string& partition);
eprosima::fastdds::dds::SubscriberQos subscriber_qos(const std::string& partition);

/// Picks the lowest participant id not used in this process for `domain` whose metatraffic and
/// user unicast ports are free on every interface (probed with bind(), nothing is sent).
/// Throws std::runtime_error when none of 0..kParticipantIdRange-1 is free.
int acquire_participant_id(int domain, const std::vector<std::string>& interfaces);
void release_participant_id(int domain, int participant_id) noexcept;

/// After Fast DDS refused `s` (it logs no reason): repeats the builtin plugins' checks
/// (certificate chain and dates, key/certificate pair, S/MIME signatures of governance and
/// permissions against permissions_ca, the permissions' validity) and returns the first
/// problem, naming its file; "" when every check passes (security_diagnosis.cpp).
std::string diagnose_security(const SecuritySettings& s);

/// "a, b, c" of a list, for messages.
std::string join(const std::vector<std::string>& v);

}  // namespace csc::transport::fastdds_detail
