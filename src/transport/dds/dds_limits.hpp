// csc-teleop — what every DDS backend shares: the IDL bounds (idl/csc_msgs.idl), history
// depths, discovery timing, topic names and well-known ports. One definition, so that the
// vendors cannot drift apart (they talk to each other in mixed trials).
#pragma once

#include <cstddef>
#include <cstdint>
#include <string>

#include "transport/sample.hpp"
#include "transport/transport.hpp"

namespace csc::transport::dds {

/// IDL bounds.
inline constexpr std::size_t kMaxPrimary = 16;   ///< CompositeSample.s, ForceSample.f
inline constexpr std::size_t kMaxState = 32;     ///< CompositeSample.state
inline constexpr std::size_t kMaxPosition = 16;  ///< NodeStatus.position
inline constexpr std::size_t kNodeNameMax = 64;  ///< sample node (key), NodeStatus.node, TrialCommand.from
inline constexpr std::size_t kRoleMax = 16;      ///< NodeStatus.role
inline constexpr std::size_t kTextMax = 256;     ///< NodeStatus.message, TrialCommand.reason

/// Participant ids (Fast DDS) / indices (Cyclone DDS) 0..kParticipantRange-1 are probed for a
/// free port pair and listed as unicast discovery peers, the same range on both stacks so that
/// either finds the other on loopback (no multicast). 32: a 4 × 4 trial has 12 nodes and the
/// launcher on one host (ports stay inside the domain's block: 7400 + 250 d + 10 + 2 id <
/// 7400 + 250 (d + 1) for id < 120).
inline constexpr int kParticipantRange = 32;
inline constexpr int kMaxDomain = 232;

/// Streams: keep-last per instance (a topic has one writer, see stream_topic()).
inline constexpr std::int32_t kStreamDepth = 8;
/// Instances a stream reader holds (one writer per topic; a peer that restarts is the same one).
inline constexpr std::int32_t kStreamInstances = 4;
inline constexpr std::int32_t kStatusDepth = 1;
inline constexpr std::int32_t kStatusInstances = 64;  ///< nodes (keyed by NodeStatus.node)
inline constexpr std::int32_t kCommandDepth = 16;

/// SPDP timing. Fast DDS 2.9 does not answer a newly discovered participant with its own
/// DATA(p): a participant that starts after the peer's initial announcements waits for the
/// peer's next periodic one (3 s by default); 500 ms bounds that wait, the lease stays above.
inline constexpr std::int32_t kAnnouncementPeriodMs = 500;
inline constexpr std::int32_t kLeaseDurationS = 10;

inline constexpr const char* kStatusTopic = "csc_status";
inline constexpr const char* kCommandTopic = "csc_command";
inline constexpr const char* kMonitorTopic = "csc_monitor";
inline constexpr std::int32_t kMonitorInstances = 64;  ///< nodes (keyed by MonitorSample.node)

/// RTPS well-known unicast ports (PB 7400, DG 250, PG 2, d1 10, d3 11): discovery (metatraffic)
/// and user data of participant `id` in `domain`.
inline std::uint32_t discovery_unicast_port(int domain, int id) {
  return static_cast<std::uint32_t>(7400 + 250 * domain + 10 + 2 * id);
}
inline std::uint32_t data_unicast_port(int domain, int id) {
  return static_cast<std::uint32_t>(7400 + 250 * domain + 11 + 2 * id);
}

/// True when `s` fits the wire type of `kind` (IDL bounds, and a force carries no extra values).
inline bool fits_wire(StreamKind kind, const Sample& s) noexcept {
  return kind == StreamKind::Composite
             ? s.n <= kMaxPrimary && s.n_extra <= kMaxState && std::size_t{s.n} + s.n_extra <= kMaxValues
             : s.n <= kMaxPrimary && s.n_extra == 0;
}

/// The DDS topic of a stream: the stream's topic name, then '/', then the writing node
/// (TopicSpec::node for a publisher, TopicSpec::instance for a subscriber). One writer per
/// topic: a sample reaches only the participants that read that writer, so no reader takes
/// (and no datagram carries) another writer's samples to drop them (bench_keyed_topics
/// measures the alternatives). The samples stay keyed by `node` (tools see who wrote them).
/// DDS topic names are letters, digits, '_' and '/' (Cyclone DDS refuses others): any other
/// byte of the node name is written as "_xx" (hex).
inline std::string stream_topic(const std::string& topic, const std::string& writer) {
  static constexpr char kHex[] = "0123456789abcdef";
  std::string t = topic + "/";
  for (const char ch : writer) {
    const auto c = static_cast<unsigned char>(ch);
    if ((c >= 'a' && c <= 'z') || (c >= 'A' && c <= 'Z') || (c >= '0' && c <= '9')) {
      t += ch;
    } else {
      t += '_';
      t += kHex[c >> 4];
      t += kHex[c & 15];
    }
  }
  return t;
}

}  // namespace csc::transport::dds
