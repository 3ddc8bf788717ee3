// csc-teleop — the fixed-size sample that crosses every hand-off buffer, and what a stream
// carries.
//
// A DDS backend turns its wire types (idl/csc_msgs.idl) into this plain struct on its own
// thread; the control loop only ever sees `Sample`s, so it never touches DDS, strings or the
// heap. The in-process backend (csc-sim) carries the very same struct. A layer below
// transport/ and control/: a law reads and writes samples (control/node_law.hpp) without
// depending on the transport; transport:: re-exports these names (transport/sample.hpp).
#pragma once

#include <cstddef>
#include <cstdint>

namespace csc::seam {

/// Largest number of doubles one sample carries (composites per joint plus, for the
/// full-state architectures, the states themselves).
inline constexpr std::size_t kMaxValues = 32;

/// What a stream carries; selects the wire type.
enum class StreamKind : std::uint8_t {
  Composite,  ///< composites s = x2 + λ x1 per joint, optionally followed by full states
  Force,      ///< forces or torques per joint (operator force, reflected force)
};

/// Header every stream sample carries. Times are nanoseconds on the *sender's* clock
/// (CLOCK_MONOTONIC on a real node, the virtual clock in csc-sim).
struct SampleHeader {
  std::uint64_t fingerprint = 0;   ///< trial fingerprint of the sender (control params + gains)
  std::uint64_t incarnation = 0;   ///< random id drawn when the sending process starts
  std::uint64_t seq = 0;           ///< per-writer sequence number, from 0
  std::int64_t stamp_ns = 0;       ///< sender clock when the sample was produced
  std::int64_t echo_stamp_ns = 0;  ///< stamp of the newest sample the sender received back from us (0: none)
  std::int64_t echo_hold_ns = 0;   ///< time that echoed sample spent at the sender before this one left
  std::uint32_t source = 0;        ///< index of the sending node in the trial (see runtime::NodeId)
};

/// One received or to-be-sent stream sample.
struct Sample {
  SampleHeader h;
  std::int64_t arrival_ns = 0;  ///< receiver clock when the backend handed it over (set on receive)
  std::uint16_t n = 0;          ///< number of primary values (composites or forces, one per joint)
  std::uint16_t n_extra = 0;    ///< number of extra values after the primary ones (full states)
  double v[kMaxValues] = {};    ///< primary values then extra values
};

}  // namespace csc::seam
