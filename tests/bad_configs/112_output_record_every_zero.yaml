# Malformed trial file for tests/unit/test_bad_config_corpus.cpp: output.record_every 0 (a row every 0 periods).
# Made from config/ch6_nodelay.yaml by that change; the loader must refuse it as declared below.
# expect: key=output.record_every line=34 message="expected a number in [1, 1000000] periods, got 0"
trial:
  id: ch6_nodelay
  architecture: csc_bilateral
  duration_s: 20
  rate_hz: 1000

design:
  master: {a1: 0, a2: -7.1429, b: 0.2656}   # Eq (6.44)
  slave: {a1: 0, a2: -6.25, b: 0.2729}
  environment: {k_e: 10, b_e: 0}            # F_e = k_e x_s1 (the thesis' simulation)
  k_f: 1
  lambda_m: 1
  lambda_s: 1
  T_s: 0
  p: 2
  q: 6

nodes:
  operator:
    device: {type: constant_force, force_N: 1.0}
    force: {from: sensor}
  master:
    device: {type: linear_joint_sim, plant: nominal}
  slave:
    device:
      type: linear_joint_sim
      plant: nominal
      environment: {type: spring_damper, k_e: 10, b_e: 0}
output:
  dir: runs/ch6_nodelay
  record_every: 0
