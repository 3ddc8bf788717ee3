# Malformed trial file for tests/unit/test_bad_config_corpus.cpp: one link of the 2x1 trial given twice.
# Made from config/ch5_tvdelay.yaml by that one change; the loader must refuse it as declared below.
# expect: key=links.master1_to_slave1 line=53 message="duplicate key"
# Thesis Ch 5, Sec 5.3, Figs 5.10/5.11: the asymmetric 2 x 1 system of Eq (5.23)/(5.24)
# (config/ch5_2x1.yaml, architecture sc_extended_dob) under time-varying communication delays
# and time-varying operator forces. The thesis does not print the delay profiles; here every
# link's delay varies as a sine (master1 <-> slave1: 0.10 ± 0.05 s at 0.2 Hz; master2 <->
# slave1: 0.20 ± 0.05 s at 0.1 Hz) with ±1 ms uniform jitter (column *_delay_ms shows the delay
# each stream actually had, the Fig 5.10 signal), and the operators ramp their forces
# (0 → 0.2 N over 2 s from t = 0, and 0 → 0.3 N over 3 s from t = 5 s). The design is that of
# ch5_2x1 (1 ms Taylor delays). The slave tracks 0.6 x_m1 + 0.4 x_m2 (Fig 5.11).
#   csc-sim config/ch5_tvdelay.yaml
trial:
  id: ch5_tvdelay
  architecture: sc_extended_dob
  duration_s: 20
  rate_hz: 1000

design:
  masters:
    - {a1: 0, a2: -9.2858, b: 0.3187, k_f: 0.1, T_from_slaves_s: 0.001}
    - {a1: 0, a2: -8.5715, b: 0.3187, k_f: 0.1, T_from_slaves_s: 0.001}
  slaves:
    - {a1: 0, a2: -5.0, b: 0.2183, k_e: 20, alpha: [0.6, 0.4], T_from_masters_s: 0.001}
  master_poly: [13, 58.25, 110, 75]
  error_poly: [15, 54]
  observer: {poly: [90, 2700, 27000]}
  condition: per_block
  delay_model: taylor

nodes:
  operator1:
    device: {type: constant_force, profile: {type: ramp, from_N: 0, to_N: 0.2, start_s: 0, duration_s: 2}}
    force: {from: sensor}
  operator2:
    device: {type: constant_force, profile: {type: ramp, from_N: 0, to_N: 0.3, start_s: 5, duration_s: 3}}
    force: {from: sensor}
  master1:
    device: {type: linear_joint_sim, plant: {a1: 0, a2: -7.1429, b: 0.2656}, nonlinear: {c_sin: -0.2}}
  master2:
    device: {type: linear_joint_sim, plant: {a1: 0, a2: -7.1429, b: 0.2656}, nonlinear: {c_sin: -0.2}}
  slave1:
    device:
      type: linear_joint_sim
      plant: {a1: 0, a2: -6.25, b: 0.2729}
      nonlinear: {c_sin: -0.2}
      environment: {type: spring_damper, k_e: 20, b_e: 0.1}

links:
  master1_to_slave1: {delay: {type: sine, mean_s: 0.1, amplitude_s: 0.05, frequency_hz: 0.2, jitter: {type: uniform, half_width_s: 0.001}}}
  slave1_to_master1: {delay: {type: sine, mean_s: 0.1, amplitude_s: 0.05, frequency_hz: 0.2, jitter: {type: uniform, half_width_s: 0.001}}}
  master2_to_slave1: {delay: {type: sine, mean_s: 0.2, amplitude_s: 0.05, frequency_hz: 0.1, jitter: {type: uniform, half_width_s: 0.001}}}
  master1_to_slave1: {delay: {type: constant, T_s: 0.1}}
  slave1_to_master2: {delay: {type: sine, mean_s: 0.2, amplitude_s: 0.05, frequency_hz: 0.1, jitter: {type: uniform, half_width_s: 0.001}}}

output: {dir: runs/ch5_tvdelay}
