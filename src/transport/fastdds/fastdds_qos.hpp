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

#include "transport/dds/dds_limits.hpp"
#include "transport/transport.hpp"

namespace csc::transport::fastdds_detail {

// The shared bounds, depths, timing, topic names and ports: transport/dds/dds_limits.hpp.
using dds::kAnnouncementPeriodMs;
using dds::kCommandDepth;
using dds::kLeaseDurationS;
using dds::kMaxPosition;
using dds::kMaxPrimary;
using dds::kMaxState;
using dds::kStatusDepth;
using dds::kStatusInstances;
using dds::kStreamDepth;
using dds::kStreamInstances;
inline constexpr int kParticipantIdRange = dds::kParticipantRange;
inline std::uint32_t metatraffic_unicast_port(int domain, int id) { return dds::discovery_unicast_port(domain, id); }
inline std::uint32_t user_unicast_port(int domain, int id) { return dds::data_unicast_port(domain, id); }

/// Throws std::invalid_argument with a clear message when `s` cannot be used by Fast DDS
/// (dds::validate_network with vendor "fastdds").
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
/// Monitoring: BEST_EFFORT, latest per node (KEEP_LAST 1), readers of every node (kMonitorInstances).
eprosima::fastdds::dds::DataWriterQos monitor_writer_qos();
eprosima::fastdds::dds::DataReaderQos monitor_reader_qos();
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

}  // namespace csc::transport::fastdds_detail
