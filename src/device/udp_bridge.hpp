// csc-teleop — a device on the other side of a UDP socket (registry type `udp_bridge`): the
// node exchanges fixed-layout packets of doubles (device/udp_packet.hpp) with an external
// process that owns the hardware or the model — a QUARC/Simulink model with stream blocks, a
// script, or csc-udp-peer. Like a real amplifier, the device survives the node: the peer, not
// the node, holds the hardware's watchdog (csc-udp-peer zeroes its output when commands stop).
//
//   device:
//     type: udp_bridge
//     local: 127.0.0.1:25001     # state packets arrive here (bound by the node)
//     remote: 127.0.0.1:25000    # command packets go there
//     dof: 1                     # joints
//     unit: torque_Nm            # torque_Nm | force_N | voltage_V
//     command_limit: [5]         # |command| per joint (one value: every joint)
//     position_unit: rad         # rad | m
//     force_sensor: false        # the peer's force values are meaningful
//     button: false              # … its button / clutch flags
//     clutch: false
//     byte_order: little         # little | big (both sides alike)
//     timeout_s: 0.1             # no valid state for this long: DeviceState::ok = false
//     connect_timeout_s: 5       # start() waits this long for the first state
//
// Real-time: read() drains the socket without blocking and keeps the newest valid state
// (stale sequence numbers, wrong sizes, versions or joint counts and non-finite values are
// dropped and counted); write() sends one packet. Not for csc-sim: a peer runs on the wall
// clock.
#pragma once

#include <netinet/in.h>

#include <atomic>
#include <cstdint>
#include <memory>
#include <string>

#include "config/section.hpp"
#include "device/device.hpp"
#include "device/registry.hpp"
#include "device/udp_packet.hpp"

namespace csc::device {

/// An IPv4 address and port, from "a.b.c.d:port".
struct UdpEndpoint {
  std::string host;
  int port = 0;
  std::string text() const { return host + ":" + std::to_string(port); }
};
/// Parses "a.b.c.d:port" (port 1..65535); false when malformed.
bool parse_udp_endpoint(const std::string& text, UdpEndpoint& out);
/// The socket address of a parsed endpoint.
sockaddr_in to_sockaddr(const UdpEndpoint& e);

/// What the bridge saw (readable after, or racily during, a run).
struct UdpBridgeCounters {
  std::uint64_t received = 0;   ///< valid state packets taken
  std::uint64_t stale = 0;      ///< sequence not above the newest: late, duplicated or reordered
  std::uint64_t malformed = 0;  ///< wrong size, version or joint count
  std::uint64_t nonfinite = 0;  ///< a non-finite value in the state
  std::uint64_t timeouts = 0;   ///< times no valid state came for timeout_s
  std::uint64_t sent = 0, send_errors = 0;
};

class UdpBridgeDevice final : public Device {
 public:
  struct Params {
    DeviceInfo info;
    UdpEndpoint local, remote;
    UdpByteOrder order = UdpByteOrder::Little;
    std::int64_t timeout_ns = 100'000'000;
    std::int64_t connect_timeout_ns = 5'000'000'000;
  };
  explicit UdpBridgeDevice(Params p);
  ~UdpBridgeDevice() override;
  UdpBridgeDevice(const UdpBridgeDevice&) = delete;
  UdpBridgeDevice& operator=(const UdpBridgeDevice&) = delete;

  const DeviceInfo& info() const noexcept override { return p_.info; }
  /// Binds `local` and waits up to connect_timeout for the first valid state packet; throws
  /// DeviceOpenError naming both addresses otherwise.
  void connect() override;
  /// Connects if not yet connected; the silence timeout counts from `t0_ns`.
  void start(std::int64_t t0_ns) override;
  void read(std::int64_t now_ns, DeviceState& out) noexcept override;
  void write(std::int64_t now_ns, const double* command) noexcept override;
  void zero_output() noexcept override;

  UdpBridgeCounters counters() const noexcept;
  const Params& params() const noexcept { return p_; }

 private:
  /// Takes every datagram waiting; true when a new valid state was taken.
  bool drain(std::int64_t now_ns) noexcept;
  void send(std::int64_t now_ns, const double* command) noexcept;

  Params p_;
  int fd_ = -1;
  sockaddr_in remote_{};
  DeviceState latest_{};
  bool have_state_ = false, timed_out_ = false;
  double last_seq_ = -1.0;
  std::int64_t last_rx_ns_ = 0, last_now_ns_ = 0, t0_ns_ = 0;
  std::uint64_t seq_ = 0;
  std::atomic<std::uint64_t> received_{0}, stale_{0}, malformed_{0}, nonfinite_{0}, timeouts_{0}, sent_{0},
      send_errors_{0};
};

/// Reads the `udp_bridge` keys (see the top of this file).
std::unique_ptr<Device> make_udp_bridge(const config::Section& cfg, const DeviceContext& ctx);

}  // namespace csc::device
