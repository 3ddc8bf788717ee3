#include "device/registry.hpp"

#include <cmath>

#include "device/simulated.hpp"

// Simulated devices beyond the built-in ones live in device/sims/<name>.{hpp,cpp} and
// declare register_<name>(DeviceRegistry&); each adds its header and its call below.
#include "device/sims/constant_force_nd.hpp"
#include "device/sims/two_link_arm_sim.hpp"

#include <stdexcept>

#include "device/plugin_device.hpp"
#include "device/sim_devices.hpp"
#include "device/udp_bridge.hpp"

namespace csc::device {

DeviceRegistry& DeviceRegistry::global() {
  static DeviceRegistry& r = []() -> DeviceRegistry& {
    static DeviceRegistry instance;
    register_builtin_devices(instance);
    return instance;
  }();
  return r;
}

void DeviceRegistry::add(const std::string& type, DeviceFactory f, std::string summary) {
  if (type.empty()) throw std::invalid_argument("DeviceRegistry::add: empty type name");
  if (!f) throw std::invalid_argument("DeviceRegistry::add: empty factory for '" + type + "'");
  std::lock_guard<std::mutex> lock(mutex_);
  if (entries_.count(type)) throw std::invalid_argument("DeviceRegistry::add: '" + type + "' is already registered");
  entries_.emplace(type, Entry{std::move(f), std::move(summary)});
}

bool DeviceRegistry::has(const std::string& type) const {
  std::lock_guard<std::mutex> lock(mutex_);
  return entries_.count(type) != 0;
}

std::vector<std::pair<std::string, std::string>> DeviceRegistry::types() const {
  std::lock_guard<std::mutex> lock(mutex_);
  std::vector<std::pair<std::string, std::string>> out;
  out.reserve(entries_.size());
  for (const auto& [k, e] : entries_) out.emplace_back(k, e.summary);
  return out;
}

std::unique_ptr<Device> DeviceRegistry::create(const config::Section& cfg, const DeviceContext& ctx) const {
  const std::string type = cfg.text("type", {"device type, a name in the device registry (see csc-* --list-devices)"});
  DeviceFactory factory;
  std::string known;
  {
    std::lock_guard<std::mutex> lock(mutex_);
    auto it = entries_.find(type);
    if (it != entries_.end()) {
      factory = it->second.factory;  // call it without holding the lock
    } else {
      for (const auto& [k, e] : entries_) known += (known.empty() ? "" : ", ") + k;
    }
  }
  if (!factory)
    cfg.fail("type", "unknown device type '" + type + "'; known types: " + (known.empty() ? "(none)" : known));
  std::unique_ptr<Device> dev = factory(cfg, ctx);
  if (!dev) cfg.fail("type", "the factory of device type '" + type + "' returned no device");
  if (auto* sim = dynamic_cast<SimulatedDevice*>(dev.get())) {
    // Every simulated device has the watchdog a real amplifier has (DeviceInfo::command_timeout_ns).
    const double timeout_s = cfg.number_or(
        "command_timeout_s", 0.1,
        {"s", 0, 60, false,
         "watchdog: with no command for this long the device zeroes its output by itself (a dead node cannot); 0: none"});
    sim->set_command_timeout_ns(static_cast<std::int64_t>(std::llround(timeout_s * 1e9)));
  }
  const int dof = dev->info().dof;
  if (dof < 1 || dof > kMaxJoints)
    cfg.fail("type", "device type '" + type + "' reports " + std::to_string(dof) + " joints; expected 1 to " +
                         std::to_string(kMaxJoints));
  return dev;
}

void register_builtin_devices(DeviceRegistry& r) {
  r.add("linear_joint_sim", make_linear_joint_sim,
        "virtual plant x1' = x2, x2' = a1 x1 + a2 x2 + b (u - F_e) (Eq 6.1/6.2), optional environment");
  r.add("qube_servo2_sim", make_qube_servo2_sim,
        "simulated Quanser Qube-Servo 2: voltage saturation, 2048-count encoder, derivative-filter velocity");
  r.add("omni_sim", make_omni_sim,
        "simulated Geomagic Touch / Phantom Omni held by a hand impedance following an intent trajectory");
  r.add("constant_force", make_constant_force,
        "operator pushing with a force profile (force-sensor channel); records the commands it receives");
  r.add("pendulum_sim", make_pendulum_sim,
        "single link / pendulum J θ'' + b θ' + m g l sin θ = u − F_e (Eq 7.1, 4.13-4.15), optional disturbance");
  // Devices in device/sims/<type>.{hpp,cpp} declare `void register_<type>(DeviceRegistry&)`.
  register_two_link_arm_sim(r);
  register_constant_force_nd(r);
  r.add("udp_bridge", make_udp_bridge,
        "a device behind UDP packets of doubles (QUARC/Simulink stream blocks, a script, csc-udp-peer); timeouts and "
        "sequence checks");
  r.add("plugin", make_plugin_device,
        "a driver loaded at run time from a shared library (C ABI csc_teleop/device_plugin.h): `plugin: NAME` or a "
        "path");
}

}  // namespace csc::device
