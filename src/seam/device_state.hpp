// csc-teleop — what a device is and what it measured: the plain values the device seam
// (device/device.hpp) hands to the loop and the loop hands to a law (control/node_law.hpp).
//
// A layer below device/, transport/ and control/: fixed-size, trivially copyable values with
// no behaviour, so a law reads the device state without depending on how devices are made.
// device:: re-exports these names (device/device.hpp).
#pragma once

#include <array>
#include <cstdint>
#include <string>

namespace csc::seam {

/// Largest number of joints one device exposes.
inline constexpr int kMaxJoints = 8;

/// Physical meaning of the command a device accepts.
enum class CommandUnit : std::uint8_t {
  Force_N,     ///< linear force, N (haptic device tip)
  Torque_Nm,   ///< joint torque, N·m (or the normalized input of a virtual plant)
  Voltage_V,   ///< motor voltage, V (Qube-Servo)
};

/// Static description of a device, fixed once it is open.
struct DeviceInfo {
  std::string type;                 ///< registry name, e.g. "omni_sim"
  int dof = 1;                      ///< joints used
  CommandUnit unit = CommandUnit::Torque_Nm;
  std::array<double, kMaxJoints> command_limit{};   ///< |command| ≤ limit per joint (same unit)
  bool has_force_sensor = false;    ///< `DeviceState::force` is meaningful
  bool has_button = false;          ///< `DeviceState::button` is meaningful (deadman)
  bool has_clutch = false;          ///< `DeviceState::clutch` is meaningful (a second button)
  std::string position_unit = "rad";  ///< "rad" or "m"
  /// Command watchdog, as real amplifiers and Quanser HIL boards have: with no `write` for this
  /// long the device zeroes its output by itself (a node that died cannot command zero). 0: none.
  std::int64_t command_timeout_ns = 0;
};

/// What the device measured at one instant.
struct DeviceState {
  std::int64_t t_ns = 0;                          ///< clock time the state refers to
  std::array<double, kMaxJoints> position{};      ///< rad or m
  std::array<double, kMaxJoints> velocity{};      ///< rad/s or m/s (as the device provides it)
  std::array<double, kMaxJoints> force{};         ///< force sensor: N or N·m (if present)
  bool button = false;                            ///< deadman / stylus button (if present)
  /// Clutch button (if present): held, the hand repositions without moving the remote side.
  bool clutch = false;
  bool ok = true;                                 ///< false: the device reports a fault
};

}  // namespace csc::seam
