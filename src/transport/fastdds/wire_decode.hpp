// csc-teleop — Fast DDS: a received wire sample (fastddsgen type) to the loop's `Sample`.
//
// Used by the subscriber's listener (fastdds_transport.cpp) and by the received-sample fuzz
// target (fuzz/fuzz_sample_fastdds.cpp), so the fuzzer runs the code a node runs. Includes the
// generated csc_msgs.h: only for those two, never for the backend's users.
#pragma once

#include <algorithm>
#include <cstdint>
#include <string>

#include "csc_msgs.h"
#include "transport/fastdds/fastdds_qos.hpp"
#include "transport/sample.hpp"

namespace csc::transport::fastdds_detail {

/// Outcome of decoding one received sample.
enum class Decoded : std::uint8_t {
  Ok,        ///< `out` holds the sample (arrival_ns left to the caller)
  Foreign,   ///< another writer's instance than the subscriber's (counted, not handed over)
  Rejected,  ///< more values than the bounds of the IDL (a peer not built from our IDL)
};

/// Header fields, wire → loop.
inline void header_from_wire(const csc::msg::Header& h, Sample& s) noexcept {
  s.h.source = h.source();
  s.h.fingerprint = h.fingerprint();
  s.h.incarnation = h.incarnation();
  s.h.seq = h.seq();
  s.h.stamp_ns = h.stamp_ns();
  s.h.echo_stamp_ns = h.echo_stamp_ns();
  s.h.echo_hold_ns = h.echo_hold_ns();
}

/// True if the writer node `key` (the sample's instance key) is the one `instance` names
/// (empty: every writer). No allocation: compares the characters in place.
inline bool instance_matches(const std::string& instance, const char* key) noexcept {
  return instance.empty() || instance == key;
}

/// Decodes a composite sample for a subscriber of `instance`. noexcept, no allocation.
inline Decoded decode(const csc::msg::CompositeSample& m, const std::string& instance, Sample& out) noexcept {
  if (!instance_matches(instance, m.node().c_str())) return Decoded::Foreign;
  const std::size_t ns = m.s().size();
  const std::size_t ne = m.state().size();
  if (ns > kMaxPrimary || ne > kMaxState || ns + ne > kMaxValues) return Decoded::Rejected;
  out = Sample{};
  header_from_wire(m.h(), out);
  out.n = static_cast<std::uint16_t>(ns);
  out.n_extra = static_cast<std::uint16_t>(ne);
  std::copy_n(m.s().data(), ns, out.v);
  std::copy_n(m.state().data(), ne, out.v + ns);
  return Decoded::Ok;
}

/// Decodes a force sample for a subscriber of `instance`. noexcept, no allocation.
inline Decoded decode(const csc::msg::ForceSample& m, const std::string& instance, Sample& out) noexcept {
  if (!instance_matches(instance, m.node().c_str())) return Decoded::Foreign;
  const std::size_t nf = m.f().size();
  if (nf > kMaxPrimary) return Decoded::Rejected;
  out = Sample{};
  header_from_wire(m.h(), out);
  out.n = static_cast<std::uint16_t>(nf);
  std::copy_n(m.f().data(), nf, out.v);
  return Decoded::Ok;
}

}  // namespace csc::transport::fastdds_detail
