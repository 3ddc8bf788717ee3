# Malformed trial file for tests/unit/test_bad_config_corpus.cpp: an operator range upside down.
# Made from config/ch6_omni.yaml by that one change; the loader must refuse it as declared below.
# expect: key=nodes.operator.device.range line=30 message="high > low"
# Thesis Ch 6, Sec 6.3: the semi-real-time experiment. A (simulated) Geomagic Touch held by
# a human hand produces the operator force F_m = k_op x_op (k_op = 5 N/m, x_op in
# [0.1, 0.2] m) on the virtual master of Eq (6.44); the reflected force is rendered back on
# the device. k_e = 10 N·m/rad, b_e = 0.1 (Table 6.1), T = 0.5 s both ways, p = 1.15,
# q = 6 (gains: the withheld Eq 6.53). Like Figs 6.16-6.18. This is the demo trial.
trial:
  id: ch6_omni
  architecture: csc_bilateral
  duration_s: 20
  rate_hz: 1000

design:
  master: {a1: 0, a2: -7.1429, b: 0.2656}
  slave: {a1: 0, a2: -6.25, b: 0.2729}
  environment: {k_e: 10, b_e: 0.1}
  k_f: 1
  lambda_m: 1
  lambda_s: 1
  T_s: 0.5
  p: 1.15
  q: 6

nodes:
  operator:
    device:
      type: omni_sim
      range: [0.2, 0.1]           # the cardboard marks '2' to '8' (Sec 3.4)
      intent:                     # the operator sweeps the stylus slowly back and forth
        type: sine
        center_m: 0.15
        amplitude_m: 0.045
        frequency_Hz: 0.1
        phase_rad: -1.5708        # start at the low end
    force: {from: position, k_op_N_per_m: 5, x0_m: 0}
  master:
    device: {type: linear_joint_sim, plant: nominal, initial: [0.05, 0]}   # x_m1(0) = 0.05 rad
  slave:
    device:
      type: linear_joint_sim
      plant: nominal
      environment: {type: spring_damper, k_e: 10, b_e: 0.1}

links:                            # injected at the receivers (the defaults, written out)
  master_to_slave: {delay: {type: constant, T_s: 0.5}}
  slave_to_master: {delay: {type: constant, T_s: 0.5}}

safety:
  peer_timeout_s: 0.1
  ramp_down_s: 0.2
