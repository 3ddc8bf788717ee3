# Malformed trial file for tests/unit/test_bad_config_corpus.cpp: an escape sequence inside a device plugin path.
# Made from config/ch6_qube_plugins.yaml by that change; the loader must refuse it as declared below.
# expect: key=nodes.master.device.plugin line=32 message="expected a path without control characters, got byte 0x1b"
trial:
  id: ch6_qube_plugins
  architecture: csc_bilateral
  duration_s: 20
  rate_hz: 1000

design:
  master: {a1: 0, a2: -6.67, b: 149.34}   # nominal Qube-Servo 2 (Eq 12.32)
  slave: {a1: 0, a2: -6.67, b: 149.34}
  environment: {k_e: 1, b_e: 0}
  k_f: 0.1
  lambda_m: 1
  lambda_s: 1
  T_s: 0.1
  p: 4
  q: 10

nodes:
  operator:
    device:
      type: plugin
      plugin: omni_sim              # build/lib/csc_teleop/devices/libcsc_device_omni_sim.so
      range: [0.1, 0.2]
      intent: {type: sine, center_m: 0.15, amplitude_m: 0.045, frequency_Hz: 0.1, phase_rad: -1.5708}
    force: {from: position, k_op_N_per_m: 0.5, x0_m: 0}
  master:
    device:
      type: plugin
      plugin: "qube\e[2Jservo2_sim"
      command_timeout_s: 0.05       # the device's own watchdog (the driver's default: 0.1 s)
      actual: {a2: -7.3, b: 138.0}       # this unit is slower and weaker than nominal
  slave:
    device:
      type: plugin
      plugin: qube_servo2_sim
      actual: {a2: -6.1, b: 161.0}       # this one faster and stronger
      environment: {type: spring_damper, k_e: 1, b_e: 0}
