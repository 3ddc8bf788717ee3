// csc-teleop — device drivers loaded at run time (the host side of
// csc_teleop/device_plugin.h).
//
//   device:
//     type: plugin
//     plugin: omni_sim        # libcsc_device_omni_sim.so in the search path, or a path to a .so
//                             # inside a driver directory (device/library_trust.hpp)
//     ...                     # the driver's own keys, read through the host API
//
// The library is found in the directories of $CSC_DEVICE_PLUGIN_PATH (colon-separated), then
// <directory of the executable>/../lib/csc_teleop/devices (the build tree and an install
// prefix have the same layout), then by the dynamic linker's own search. Loaded libraries
// stay loaded for the life of the process (a driver's code may still run in a vendor
// thread after its device is destroyed).
//
// Errors, each naming the file, line and the `plugin` key: no library found (the directories
// searched and dlopen's reason), not a csc-teleop driver (a missing entry symbol), another ABI
// version, a table from an older ABI, a driver that refuses its configuration; these are
// configuration errors (exit 2, nothing started). A driver whose `open` fails throws
// DeviceOpenError when the node connects it (exit 7).
#pragma once

#include <memory>
#include <string>
#include <vector>

#include "config/section.hpp"
#include "csc_teleop/device_plugin.h"
#include "device/registry.hpp"

namespace csc::device {

/// A loaded driver library.
struct DevicePlugin {
  std::string path;             ///< the file dlopen'ed
  std::uint32_t abi_version = 0;  ///< the ABI version the driver was built for
  /// The driver's table, copied up to its own struct_size; members of later versions than the
  /// driver's are null (a version-1 driver has no wait_servo_tick).
  csc_device_plugin table{};
};

/// Loads driver `name` (a name or a path containing '/'), or returns it if already loaded.
/// Problems throw config::ConfigError at `cfg`'s key `key`.
const DevicePlugin& load_device_plugin(const std::string& name, const config::Section& cfg, const std::string& key);

/// The registry factory of type `plugin` (registered by register_builtin_devices).
std::unique_ptr<Device> make_plugin_device(const config::Section& cfg, const DeviceContext& ctx);

}  // namespace csc::device
