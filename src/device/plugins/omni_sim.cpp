// libcsc_device_omni_sim.so: the simulated Geomagic Touch / Phantom Omni as a driver plugin
// (`device: {type: plugin, plugin: omni_sim, ...}`), with exactly the keys of the builtin
// type omni_sim (device/sim_params.hpp).
#include "device/plugins/sim_driver.hpp"
#include "device/sim_devices.hpp"

namespace {

csc::plugin::Driver* create_omni_sim(const csc::plugin::Config& cfg, csc_device_info& info) {
  namespace keys = csc::device::keys;
  keys::OmniKeys k = keys::read_omni(cfg);
  const std::int64_t step = keys::read_step_ns(cfg, cfg.host().period_ns);
  return csc::device::make_sim_driver(std::make_unique<csc::device::OmniSim>(k.params, std::move(k.intent), step),
                                      info);
}

}  // namespace

CSC_DEVICE_PLUGIN("omni_sim", "simulated Geomagic Touch / Phantom Omni held by a hand impedance (plugin build)",
                  create_omni_sim)
