# Malformed trial file for tests/unit/test_bad_config_corpus.cpp: loop_clock device on a device without a servo loop (omni_sim).
# Made from config/ch6_qube.yaml by that change; the loader must refuse it as declared below.
# expect: key=nodes.operator.loop_clock line=31 message="has no servo loop of its own to pace the node"
# The bilateral CSC architecture of Ch 6 on two simulated Quanser Qube-Servo 2 plants, as in
# the thesis' Qube experiments (Sec 5.4, 12.3): gains designed from the NOMINAL model
# θ'' = −6.67 θ' + 149.34 V (Eq 5.25/12.32), while the simulated plants have other ACTUAL
# parameters (about ±10 %), ±10 V amplifier saturation, a 2048 count/rev encoder and velocity
# from a 30 rad/s derivative filter (Sec 5.4). Virtual environment k_e = 1 V/rad on the slave
# disk (Ch 12: "a soft environment having a stiffness of 1"), force feedback k_f = 0.1,
# T = 0.1 s both ways. The operator drives the master through a simulated Touch with
# k_op = 0.5 V/m (the Qube's input is a voltage, so "forces" here are input-equivalent volts).
trial:
  id: ch6_qube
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
    loop_clock: device   # omni_sim has no servo loop of its own
    device:
      type: omni_sim
      range: [0.1, 0.2]
      intent: {type: sine, center_m: 0.15, amplitude_m: 0.045, frequency_Hz: 0.1, phase_rad: -1.5708}
    force: {from: position, k_op_N_per_m: 0.5, x0_m: 0}
  master:
    device:
      type: qube_servo2_sim
      actual: {a2: -7.3, b: 138.0}       # this unit is slower and weaker than nominal
  slave:
    device:
      type: qube_servo2_sim
      actual: {a2: -6.1, b: 161.0}       # this one faster and stronger
      environment: {type: spring_damper, k_e: 1, b_e: 0}
