// csc-teleop — checks of a trial's `network:` settings and participant slots, the same for
// every DDS backend: a participant is confined to the listed interface addresses, discovers
// its peers by unicast only, and takes the lowest participant id whose well-known ports are
// free (the ids 0..kParticipantRange-1 every participant lists as discovery peers).
#pragma once

#include <cstdint>
#include <functional>
#include <string>
#include <vector>

#include "transport/transport.hpp"

namespace csc::transport::dds {

/// Throws std::invalid_argument with a message naming the key when `s` cannot be used by the
/// backend `vendor` ("fastdds", "cyclonedds"): another backend named, domain outside
/// 0..kMaxDomain, a partition with DDS wildcard characters (it would match other trials'),
/// no interface, an interface or peer that is not a dotted IPv4 unicast address, an interface
/// address no local interface has, an unreadable security file.
void validate_network(const NetworkSettings& s, const std::string& vendor);

/// Parses a dotted IPv4 literal (host byte order). False for anything else (names, IPv6, ...).
bool parse_ipv4(const std::string& text, std::uint32_t& out);

/// True when a UDP socket can be bound to `address_host_order`:`port` now (nothing is sent).
bool udp_port_free(std::uint32_t address_host_order, std::uint32_t port);

/// The lowest participant id from `first` to kParticipantRange-1 that no other participant of
/// this process holds in `domain` and for which `ports_free(id)` says the vendor's ports are
/// free; it is held until release_participant_slot. -1 when none is.
int acquire_participant_slot(int domain, int first, const std::function<bool(int id)>& ports_free);
void release_participant_slot(int domain, int id) noexcept;

/// (interfaces ∪ peers): the addresses discovery announcements go to.
std::vector<std::string> discovery_addresses(const NetworkSettings& s);

/// "a,b,c" of a list, for messages and descriptions.
std::string join(const std::vector<std::string>& v);

}  // namespace csc::transport::dds
