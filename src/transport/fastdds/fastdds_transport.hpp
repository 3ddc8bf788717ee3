// csc-teleop — Fast DDS backend: a dds::Participant on Fast DDS 2.9, and the transport over it.
//
// One DomainParticipant per FastDdsTransport, confined to the interfaces of NetworkSettings:
// no builtin transports, one UDPv4 transport whitelisted to `interfaces` (plus SHM only when
// `shared_memory`), unicast locators only, no multicast, discovery through unicast initial peers
// (interfaces ∪ peers) × participant ids 0..31, data sharing off on every endpoint. The rings,
// the sender thread and the control dispatch are the DDS core's (transport/dds/dds_transport.hpp);
// this backend writes, takes and converts.
//
// Fast DDS intraprocess delivery (a process-wide library setting, on by default in Fast DDS)
// is switched OFF when the first transport is created, unless set_intraprocess_delivery() was
// called before: participants of one process then talk over UDP loopback like two processes.
// On, a reader of the same process is called inside the writer's write() on the sender thread;
// control handlers still run on the core's dispatch thread, so they may publish.
//
// Fast DDS headers stay out of this file.
#pragma once

#include <cstdint>
#include <memory>
#include <string>
#include <vector>

#include "transport/dds/dds_transport.hpp"
#include "transport/transport.hpp"

namespace csc::transport {

/// One locator as configured or as announced by a participant.
struct FastDdsLocator {
  std::string kind;     ///< "UDPv4", "UDPv6", "SHM", "TCPv4", ...
  std::string address;  ///< dotted address for UDPv4/TCPv4, empty otherwise
  std::uint32_t port = 0;
  bool multicast = false;
};

/// A remote participant seen by discovery (what it announced).
struct FastDdsPeer {
  std::string name;
  std::string guid;
  std::int64_t discovered_ns = 0;  ///< CLOCK_MONOTONIC when first discovered
  bool alive = true;               ///< false once removed or dropped
  std::vector<FastDdsLocator> metatraffic_unicast, metatraffic_multicast;
  std::vector<FastDdsLocator> default_unicast, default_multicast;
};

/// The local participant's configuration as Fast DDS holds it (DomainParticipant::get_qos()).
struct FastDdsParticipantInfo {
  int domain = 0;
  int participant_id = 0;
  std::string guid;
  bool builtin_transports = true;
  std::vector<std::string> udp_whitelist;  ///< whitelist of the UDPv4 transport
  std::size_t user_transports = 0;
  bool shm_transport = false;
  std::uint32_t receive_buffer_bytes = 0;  ///< UDPv4 socket receive buffer requested
  std::vector<FastDdsLocator> metatraffic_unicast, metatraffic_multicast;
  std::vector<FastDdsLocator> default_unicast, default_multicast;
  std::vector<FastDdsLocator> initial_peers;
  std::int64_t created_ns = 0;  ///< CLOCK_MONOTONIC when the participant was enabled
};

namespace fastdds_detail {
class FastDdsParticipant;
}

class FastDdsTransport final : public dds::DdsTransport {
 public:
  /// Validates `settings` (std::invalid_argument: see dds::validate_network), then creates and
  /// enables the confined participant (std::runtime_error if Fast DDS refuses; SecurityRefused
  /// naming the files and what the security plugins logged or what our own checks found).
  FastDdsTransport(const NetworkSettings& settings, const std::string& participant_name);
  ~FastDdsTransport() override;

  FastDdsParticipantInfo participant_info() const;
  /// Participants discovered so far (with what they announced), in discovery order.
  std::vector<FastDdsPeer> discovered() const;

  /// Throws std::invalid_argument exactly as the constructor would; creates nothing.
  static void validate(const NetworkSettings& settings);
  /// Fast DDS intraprocess delivery (process-wide; off once a transport exists unless chosen
  /// here). Takes effect for endpoints matched afterwards.
  static void set_intraprocess_delivery(bool enabled);

 private:
  FastDdsTransport(std::shared_ptr<fastdds_detail::FastDdsParticipant> p);
  std::shared_ptr<fastdds_detail::FastDdsParticipant> fastdds_;
};

}  // namespace csc::transport
