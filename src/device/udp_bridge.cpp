#include "device/udp_bridge.hpp"

#include <arpa/inet.h>
#include <poll.h>
#include <sys/socket.h>
#include <unistd.h>

#include <algorithm>
#include <cerrno>
#include <cmath>
#include <cstring>
#include <stdexcept>

#include "transport/clock.hpp"

namespace csc::device {

bool parse_udp_endpoint(const std::string& text, UdpEndpoint& out) {
  const auto colon = text.rfind(':');
  if (colon == std::string::npos || colon == 0) return false;
  const std::string host = text.substr(0, colon), port = text.substr(colon + 1);
  in_addr a{};
  if (inet_pton(AF_INET, host.c_str(), &a) != 1) return false;
  if (port.empty() || port.size() > 5 || port.find_first_not_of("0123456789") != std::string::npos) return false;
  const int p = std::stoi(port);
  if (p < 1 || p > 65535) return false;
  out.host = host;
  out.port = p;
  return true;
}

sockaddr_in to_sockaddr(const UdpEndpoint& e) {
  sockaddr_in s{};
  s.sin_family = AF_INET;
  s.sin_port = htons(static_cast<std::uint16_t>(e.port));
  inet_pton(AF_INET, e.host.c_str(), &s.sin_addr);
  return s;
}

UdpBridgeDevice::UdpBridgeDevice(Params p) : p_(std::move(p)), remote_(to_sockaddr(p_.remote)) {}

UdpBridgeDevice::~UdpBridgeDevice() {
  if (fd_ >= 0) {
    zero_output();  // the peer's own watchdog would too; say it explicitly when we can
    ::close(fd_);
  }
}

void UdpBridgeDevice::connect() {
  if (fd_ < 0) {
    fd_ = ::socket(AF_INET, SOCK_DGRAM | SOCK_CLOEXEC, 0);
    if (fd_ < 0) throw std::runtime_error(std::string("udp_bridge: socket: ") + std::strerror(errno));
    const sockaddr_in local = to_sockaddr(p_.local);
    if (::bind(fd_, reinterpret_cast<const sockaddr*>(&local), sizeof local) != 0) {
      const int e = errno;
      ::close(fd_);
      fd_ = -1;
      throw DeviceOpenError("udp_bridge: cannot bind " + p_.local.text() + ": " + std::strerror(e));
    }
  }
  if (have_state_) return;
  // The peer streams its state on its own clock: wait (bounded) for the first valid packet, so
  // the loop starts on a measured state and not on zeros.
  const std::int64_t end = transport::monotonic_ns() + p_.connect_timeout_ns;
  for (int polls = 0; polls < 100000 && !have_state_; ++polls) {
    const std::int64_t left = end - transport::monotonic_ns();
    if (left <= 0) break;
    pollfd pf{fd_, POLLIN, 0};
    const int r = ::poll(&pf, 1, static_cast<int>(std::min<std::int64_t>(left / 1'000'000 + 1, 100)));
    if (r > 0) drain(transport::monotonic_ns());
  }
  if (!have_state_)
    throw DeviceOpenError("udp_bridge: no valid state packet on " + p_.local.text() + " (peer " + p_.remote.text() +
                             ") within " + std::to_string(p_.connect_timeout_ns / 1'000'000) +
                             " ms; is the device peer running, with the same byte order, " + std::to_string(p_.info.dof) +
                             " joint(s) and packet version " + std::to_string(static_cast<int>(kUdpPacketVersion)) + "?");
}

void UdpBridgeDevice::start(std::int64_t t0_ns) {
  connect();
  t0_ns_ = t0_ns;
  last_now_ns_ = t0_ns;
  // The peer streams continuously: the state taken while connecting is current, and the
  // silence timeout counts from the start.
  last_rx_ns_ = t0_ns;
  timed_out_ = false;
}

bool UdpBridgeDevice::drain(std::int64_t now_ns) noexcept {
  if (fd_ < 0) return false;
  const int n = p_.info.dof;
  const std::size_t want = udp_state_doubles(n);
  std::uint8_t buf[8 * kUdpMaxDoubles + 8];
  double v[kUdpMaxDoubles];
  bool taken = false;
  for (int k = 0; k < 256; ++k) {  // bounded: a flood cannot hold the loop
    const ssize_t got = ::recv(fd_, buf, sizeof buf, MSG_DONTWAIT);
    if (got < 0) break;
    std::size_t count = 0;
    if (!udp_decode(buf, static_cast<std::size_t>(got), p_.order, v, kUdpMaxDoubles, count) || count != want ||
        v[0] != kUdpPacketVersion || v[3] != static_cast<double>(n)) {
      malformed_.fetch_add(1, std::memory_order_relaxed);
      continue;
    }
    bool finite = true;
    for (std::size_t i = 0; i < count; ++i) finite = finite && std::isfinite(v[i]);
    if (!finite) {
      nonfinite_.fetch_add(1, std::memory_order_relaxed);
      continue;
    }
    if (!(v[1] > last_seq_)) {
      stale_.fetch_add(1, std::memory_order_relaxed);
      continue;
    }
    last_seq_ = v[1];
    const auto flags = static_cast<unsigned>(v[4]);
    latest_ = {};
    for (int j = 0; j < n; ++j) {
      const auto J = static_cast<std::size_t>(j);
      latest_.position[J] = v[5 + J];
      latest_.velocity[J] = v[5 + static_cast<std::size_t>(n) + J];
      latest_.force[J] = v[5 + 2 * static_cast<std::size_t>(n) + J];
    }
    latest_.button = (flags & kUdpFlagButton) != 0;
    latest_.clutch = (flags & kUdpFlagClutch) != 0;
    latest_.ok = (flags & kUdpFlagOk) != 0;
    have_state_ = true;
    last_rx_ns_ = now_ns;
    received_.fetch_add(1, std::memory_order_relaxed);
    taken = true;
  }
  return taken;
}

void UdpBridgeDevice::read(std::int64_t now_ns, DeviceState& out) noexcept {
  last_now_ns_ = now_ns;
  if (drain(now_ns)) timed_out_ = false;
  out = latest_;
  out.t_ns = now_ns;
  if (!have_state_ || now_ns - last_rx_ns_ > p_.timeout_ns) {
    // A silent peer is a device fault: the node's safety layer ramps down and latches.
    if (!timed_out_) timeouts_.fetch_add(1, std::memory_order_relaxed);
    timed_out_ = true;
    out.ok = false;
  }
}

void UdpBridgeDevice::send(std::int64_t now_ns, const double* command) noexcept {
  if (fd_ < 0) return;
  const int n = p_.info.dof;
  double v[kUdpMaxDoubles];
  v[0] = kUdpPacketVersion;
  v[1] = static_cast<double>(seq_++);
  v[2] = static_cast<double>(now_ns - t0_ns_) * 1e-9;
  v[3] = static_cast<double>(n);
  for (int j = 0; j < n; ++j) {
    const auto J = static_cast<std::size_t>(j);
    const double L = p_.info.command_limit[J];
    double u = std::isfinite(command[j]) ? command[j] : 0.0;  // never a NaN to an actuator
    if (L > 0) u = std::clamp(u, -L, L);
    v[4 + J] = u;
  }
  const std::size_t count = udp_command_doubles(n);
  std::uint8_t buf[8 * kUdpMaxDoubles];
  udp_encode(v, count, p_.order, buf);
  const ssize_t r = ::sendto(fd_, buf, 8 * count, MSG_DONTWAIT, reinterpret_cast<const sockaddr*>(&remote_), sizeof remote_);
  if (r == static_cast<ssize_t>(8 * count)) sent_.fetch_add(1, std::memory_order_relaxed);
  else send_errors_.fetch_add(1, std::memory_order_relaxed);
}

void UdpBridgeDevice::write(std::int64_t now_ns, const double* command) noexcept {
  last_now_ns_ = now_ns;
  send(now_ns, command);
}

void UdpBridgeDevice::zero_output() noexcept {
  const double zeros[kMaxJoints] = {};
  send(last_now_ns_, zeros);
}

UdpBridgeCounters UdpBridgeDevice::counters() const noexcept {
  UdpBridgeCounters c;
  c.received = received_.load(std::memory_order_relaxed);
  c.stale = stale_.load(std::memory_order_relaxed);
  c.malformed = malformed_.load(std::memory_order_relaxed);
  c.nonfinite = nonfinite_.load(std::memory_order_relaxed);
  c.timeouts = timeouts_.load(std::memory_order_relaxed);
  c.sent = sent_.load(std::memory_order_relaxed);
  c.send_errors = send_errors_.load(std::memory_order_relaxed);
  return c;
}

std::unique_ptr<Device> make_udp_bridge(const config::Section& cfg, const DeviceContext&) {
  UdpBridgeDevice::Params p;
  auto endpoint = [&](const char* key, const char* doc) {
    const std::string text = cfg.text(key, {doc});
    UdpEndpoint e;
    if (!parse_udp_endpoint(text, e)) cfg.fail(key, "expected an IPv4 address and port, e.g. 127.0.0.1:25000; got '" + text + "'");
    return e;
  };
  p.local = endpoint("local", "address:port the node binds; the peer sends its state packets here");
  p.remote = endpoint("remote", "address:port of the device peer; the node sends its command packets there");
  DeviceInfo& i = p.info;
  i.type = "udp_bridge";
  i.dof = static_cast<int>(cfg.integer_or("dof", 1, {"", 1, kMaxJoints, false, "joints exchanged"}));
  const std::string unit = cfg.choice_or("unit", "torque_Nm", {"torque_Nm", "force_N", "voltage_V"},
                                         {"unit of the commands (and of the force values)"});
  i.unit = unit == "force_N" ? CommandUnit::Force_N : unit == "voltage_V" ? CommandUnit::Voltage_V : CommandUnit::Torque_Nm;
  const auto lim = cfg.numbers("command_limit", {"command unit", 0, 1e9, true, "|command| limit, one value or one per joint"}, 1,
                               static_cast<std::size_t>(i.dof), true);
  if (lim.size() != 1 && lim.size() != static_cast<std::size_t>(i.dof))
    cfg.fail("command_limit", "expected one value or " + std::to_string(i.dof) + " (one per joint)");
  i.command_limit.fill(0.0);
  for (int j = 0; j < i.dof; ++j) i.command_limit[static_cast<std::size_t>(j)] = lim.size() == 1 ? lim[0] : lim[static_cast<std::size_t>(j)];
  i.position_unit = cfg.choice_or("position_unit", "rad", {"rad", "m"}, {"unit of the positions the peer sends"});
  i.has_force_sensor = cfg.boolean_or("force_sensor", false, {"the peer's force values are measurements"});
  i.has_button = cfg.boolean_or("button", false, {"the peer's button flag is meaningful (deadman)"});
  i.has_clutch = cfg.boolean_or("clutch", false, {"the peer's clutch flag is meaningful"});
  p.order = cfg.choice_or("byte_order", "little", {"little", "big"}, {"byte order of the doubles, both directions"}) == "big"
                ? UdpByteOrder::Big
                : UdpByteOrder::Little;
  p.timeout_ns = static_cast<std::int64_t>(std::llround(
      cfg.number_or("timeout_s", 0.1, {"s", 0, 60, true, "no valid state for this long: device fault (the node's safe state)"}) * 1e9));
  p.connect_timeout_ns = static_cast<std::int64_t>(std::llround(
      cfg.number_or("connect_timeout_s", 5.0, {"s", 0, 600, true, "the node's start waits this long for the first state"}) * 1e9));
  return std::make_unique<UdpBridgeDevice>(std::move(p));
}

}  // namespace csc::device
