// csc-teleop — the fixed-layout UDP packets of the device bridge (device type `udp_bridge`):
// arrays of IEEE-754 doubles, as QUARC's stream-server blocks and Simulink's UDP blocks send
// them (Sec 12.3 runs the Qube-Servo through such blocks). One datagram = one packet.
//
//   node → device peer (command):  [version, seq, t_s, n, u_1 … u_n]             4 + n doubles
//   device peer → node (state):    [version, seq, t_s, n, flags,
//                                   x_1 … x_n, ẋ_1 … ẋ_n, f_1 … f_n]             5 + 3n doubles
//
// version = kUdpPacketVersion; seq counts packets of one sender from 0 (a packet whose seq is
// not above the newest one seen is stale and dropped); t_s is the sender's clock (s, for the
// record only); n = joints; flags = ok (1) + button (2) + clutch (4) as an integer value. Units
// are the device's (DeviceInfo). Byte order: little or big endian, the same both ways,
// configured on both sides (QUARC's stream blocks have the same option).
#pragma once

#include <bit>
#include <cstddef>
#include <cstdint>
#include <cstring>

namespace csc::device {

inline constexpr double kUdpPacketVersion = 1.0;
/// Most doubles in a packet (a state of kMaxJoints joints fits).
inline constexpr std::size_t kUdpMaxDoubles = 64;

enum class UdpByteOrder : std::uint8_t { Little, Big };

/// Doubles in a command / state packet of `n` joints.
constexpr std::size_t udp_command_doubles(int n) noexcept { return 4 + static_cast<std::size_t>(n); }
constexpr std::size_t udp_state_doubles(int n) noexcept { return 5 + 3 * static_cast<std::size_t>(n); }

/// Bits of the state packet's flags value.
inline constexpr unsigned kUdpFlagOk = 1, kUdpFlagButton = 2, kUdpFlagClutch = 4;

/// Writes `count` doubles to `out` (8·count bytes) in `order`. Real-time safe.
inline void udp_encode(const double* v, std::size_t count, UdpByteOrder order, std::uint8_t* out) noexcept {
  const bool swap = (order == UdpByteOrder::Little) != (std::endian::native == std::endian::little);
  for (std::size_t i = 0; i < count; ++i) {
    std::uint64_t bits;
    std::memcpy(&bits, &v[i], 8);
    if (swap) bits = __builtin_bswap64(bits);
    std::memcpy(out + 8 * i, &bits, 8);
  }
}

/// Reads `bytes / 8` doubles from `in` into `v` (at most `max`); false when `bytes` is not a
/// multiple of 8 or too large. Real-time safe.
inline bool udp_decode(const std::uint8_t* in, std::size_t bytes, UdpByteOrder order, double* v, std::size_t max,
                       std::size_t& count) noexcept {
  if (bytes % 8 != 0 || bytes / 8 > max) return false;
  count = bytes / 8;
  const bool swap = (order == UdpByteOrder::Little) != (std::endian::native == std::endian::little);
  for (std::size_t i = 0; i < count; ++i) {
    std::uint64_t bits;
    std::memcpy(&bits, in + 8 * i, 8);
    if (swap) bits = __builtin_bswap64(bits);
    std::memcpy(&v[i], &bits, 8);
  }
  return true;
}

}  // namespace csc::device
