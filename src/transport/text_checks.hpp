// csc-teleop — the one check of text that arrives from the network.
//
// A peer (any participant on the trial's domain and partition; with DDS-Security, any holder
// of a credential) chooses the node names, roles, messages and reasons of the statuses and
// commands it sends. They end up in logs, node summaries, csc-launch's live status lines and
// its summary table. Each backend passes every received status and command through
// sanitize() before a handler sees it, so what is shown or written is bounded and cannot drive
// a terminal: control characters, ESC and other invisible controls become visible `\xHH` /
// `\uHHHH` escapes, bytes that are not UTF-8 become U+FFFD.
#pragma once

#include <cstddef>
#include <string>
#include <string_view>

#include "transport/transport.hpp"

namespace csc::transport {

/// Longest text kept per field, bytes: the bounds of the wire types (idl/csc_msgs.idl).
inline constexpr std::size_t kMaxNodeNameBytes = 64;  ///< NodeStatus.node, TrialCommand.from
inline constexpr std::size_t kMaxRoleBytes = 16;      ///< NodeStatus.role
inline constexpr std::size_t kMaxTextBytes = 256;     ///< NodeStatus.message, TrialCommand.reason

/// `in` as printable UTF-8 of at most `max_bytes` bytes: C0 controls, DEL, C1 controls, the
/// line/paragraph separators and the bidirectional overrides written as `\xHH` or `\uHHHH`;
/// each byte of an invalid or truncated UTF-8 sequence as U+FFFD; cut at a character boundary
/// and ended with "…" when longer. Idempotent: sanitizing its result changes nothing.
std::string sanitize_text(std::string_view in, std::size_t max_bytes);

/// Every text field of a received status bounded and cleaned (see sanitize_text); a state
/// outside NodeState reads as Starting (not ready, not running).
void sanitize(NodeStatus& s);

/// Every text field of a received command bounded and cleaned (see sanitize_text).
void sanitize(TrialCommand& c);

}  // namespace csc::transport
