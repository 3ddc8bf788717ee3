// csc-teleop — Cyclone DDS: a received wire sample (idlc C type) to the loop's `Sample`.
//
// Used by the subscriber's take loop (cyclonedds_transport.cpp) and by the received-sample
// fuzz target (fuzz/fuzz_sample_cyclonedds.cpp), so the fuzzer runs the code a node runs.
// Includes idlc's csc_msgs.h: only for those two, never for the backend's users.
#pragma once

#include <cstdint>
#include <cstring>
#include <string>

#include "csc_msgs.h"  // idlc output (C)
#include "transport/cyclonedds/cyclonedds_qos.hpp"
#include "transport/sample.hpp"

namespace csc::transport::cyclonedds_detail {

/// Outcome of decoding one received sample.
enum class Decoded : std::uint8_t {
  Ok,        ///< `out` holds the sample (arrival_ns left to the caller)
  Foreign,   ///< another writer's instance than the subscriber's (counted, not handed over)
  Rejected,  ///< more values than the bounds of the IDL, or than the bound storage holds
};

/// Longest node name (IDL string<64>); the C type holds 65 bytes.
inline constexpr std::size_t kWireNodeNameMax = 64;

/// Header fields, wire → loop.
inline void header_from_wire(const csc_msg_Header& h, Sample& s) noexcept {
  s.h.source = h.source;
  s.h.fingerprint = h.fingerprint;
  s.h.incarnation = h.incarnation;
  s.h.seq = h.seq;
  s.h.stamp_ns = h.stamp_ns;
  s.h.echo_stamp_ns = h.echo_stamp_ns;
  s.h.echo_hold_ns = h.echo_hold_ns;
}

/// True if the writer node `key` (the sample's instance key, at most 64 characters and not
/// necessarily terminated within them) is the one `instance` names (empty: every writer).
inline bool instance_matches(const std::string& instance, const char (&key)[kWireNodeNameMax + 1]) noexcept {
  return instance.empty() || instance.compare(0, std::string::npos, key, strnlen(key, kWireNodeNameMax + 1)) == 0;
}

/// True if `seq` holds `_length` readable values (a non-empty sequence has a buffer of at least
/// that many: Cyclone's reader keeps `_length <= _maximum`).
inline bool readable(const dds_sequence_double& seq) noexcept {
  return seq._length == 0 || (seq._buffer != nullptr && seq._length <= seq._maximum);
}

/// Decodes a composite sample read into `m` (by dds_take, into the subscriber's bound
/// sequences) for a subscriber of `instance`. noexcept, no allocation.
inline Decoded decode(const csc_msg_CompositeSample& m, const std::string& instance, Sample& out) noexcept {
  if (!instance_matches(instance, m.node)) return Decoded::Foreign;
  const std::size_t ns = m.s._length;
  const std::size_t ne = m.state._length;
  if (ns > kMaxPrimary || ne > kMaxState || ns + ne > kMaxValues) return Decoded::Rejected;
  if (!readable(m.s) || !readable(m.state)) return Decoded::Rejected;
  out = Sample{};
  header_from_wire(m.h, out);
  out.n = static_cast<std::uint16_t>(ns);
  out.n_extra = static_cast<std::uint16_t>(ne);
  if (ns > 0) std::memcpy(out.v, m.s._buffer, ns * sizeof(double));
  if (ne > 0) std::memcpy(out.v + ns, m.state._buffer, ne * sizeof(double));
  return Decoded::Ok;
}

/// Decodes a force sample read into `m` (by dds_take, into the subscriber's bound sequence)
/// for a subscriber of `instance`. noexcept, no allocation.
inline Decoded decode(const csc_msg_ForceSample& m, const std::string& instance, Sample& out) noexcept {
  if (!instance_matches(instance, m.node)) return Decoded::Foreign;
  const std::size_t nf = m.f._length;
  if (nf > kMaxPrimary || !readable(m.f)) return Decoded::Rejected;
  out = Sample{};
  header_from_wire(m.h, out);
  out.n = static_cast<std::uint16_t>(nf);
  if (nf > 0) std::memcpy(out.v, m.f._buffer, nf * sizeof(double));
  return Decoded::Ok;
}

}  // namespace csc::transport::cyclonedds_detail
