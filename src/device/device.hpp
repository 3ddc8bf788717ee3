// csc-teleop — the device seam: a haptic device, a plant, or a simulation of either.
//
// The control loop reads a `DeviceState` and writes one command per joint each period.
// Both calls are real-time: no blocking, no allocation, no locks, no logging. Simulated
// devices advance their physics inside `read` up to the time they are given, so the same
// device runs against the wall clock (nodes) and a virtual clock (csc-sim).
#pragma once

#include <array>
#include <cstdint>
#include <stdexcept>
#include <string>

#include "seam/device_state.hpp"

namespace csc::device {

// The plain values of the seam (what a device is and measured) live a layer below, in
// seam/device_state.hpp, so a law can read them without depending on devices.
using seam::CommandUnit;
using seam::DeviceInfo;
using seam::DeviceState;
using seam::kMaxJoints;

/// One tick of a device's own servo loop (an OpenHaptics scheduler callback, a HIL task's
/// sample clock), which can pace a node's loop instead of the node's timer.
struct ServoTick {
  std::uint64_t index = 0;  ///< ticks since start; a jump of more than 1: ticks the node missed
  std::int64_t t_ns = 0;    ///< CLOCK_MONOTONIC time of the tick
};

/// Result of Device::wait_servo_tick.
enum class TickWait : std::uint8_t {
  Tick,     ///< a tick came
  Timeout,  ///< none before the timeout
  Fault,    ///< the servo loop failed, or the device has none
};

/// A device that cannot be opened (no link to its peer or hardware, a missing or refused
/// driver library): the node stops before the trial with this message (exit code 7).
class DeviceOpenError : public std::runtime_error {
 public:
  using std::runtime_error::runtime_error;
};

/// A device as the loop sees it. Implementations: simulated devices in device/, real
/// drivers through the registry (device/registry.hpp).
class Device {
 public:
  virtual ~Device() = default;
  /// Description; valid from construction.
  virtual const DeviceInfo& info() const noexcept = 0;
  /// Opens the link to the hardware before the trial (not real-time): a node calls it before
  /// it reports Ready, so a device that cannot be reached stops the node with a clear error
  /// (DeviceOpenError) instead of failing at the first deadline. Default: nothing to open.
  virtual void connect() {}
  /// Prepares the device for a run starting at clock time `t0_ns` (not real-time).
  virtual void start(std::int64_t t0_ns) = 0;
  /// Reads the state at clock time `now_ns` (simulations integrate up to it). Real-time.
  virtual void read(std::int64_t now_ns, DeviceState& out) noexcept = 0;
  /// Applies `command[0..dof)` from `now_ns` on; implementations saturate at
  /// `info().command_limit`. Real-time.
  virtual void write(std::int64_t now_ns, const double* command) noexcept = 0;
  /// Sets every output to zero (safe state). Real-time; must be idempotent.
  virtual void zero_output() noexcept = 0;
  /// Period of the device's own servo loop, ns, when it can pace the node's loop
  /// (`loop_clock: device`); 0: it has none (default).
  virtual std::int64_t servo_period_ns() const noexcept { return 0; }
  /// Blocks until the next servo tick after the last one returned, or until CLOCK_MONOTONIC
  /// time `timeout_at_ns`. Real-time; called from the node's loop thread only, after start.
  virtual TickWait wait_servo_tick(std::int64_t /*timeout_at_ns*/, ServoTick& /*tick*/) noexcept {
    return TickWait::Fault;
  }
};

}  // namespace csc::device
