// libcsc_device_qube_servo2_sim.so: the simulated Quanser Qube-Servo 2 as a driver plugin
// (`device: {type: plugin, plugin: qube_servo2_sim, ...}`), with exactly the keys of the
// builtin type qube_servo2_sim (device/sim_params.hpp).
#include "device/plugins/sim_driver.hpp"
#include "device/sim_devices.hpp"

namespace {

csc::plugin::Driver* create_qube_servo2_sim(const csc::plugin::Config& cfg, csc_device_info& info) {
  namespace keys = csc::device::keys;
  const csc::model::QubeServo2Params p = keys::read_qube_servo2(cfg);
  const std::int64_t step = keys::read_step_ns(cfg, cfg.host().period_ns);
  return csc::device::make_sim_driver(std::make_unique<csc::device::QubeServo2Sim>(p, step), info);
}

}  // namespace

CSC_DEVICE_PLUGIN("qube_servo2_sim", "simulated Quanser Qube-Servo 2 (plugin build)", create_qube_servo2_sim)
