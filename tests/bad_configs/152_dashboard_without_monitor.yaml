# Malformed trial file for tests/unit/test_bad_config_corpus.cpp: a dashboard enabled while the nodes publish no monitoring stream.
# Made from config/ch6_nodelay.yaml by that one change; the loader must refuse it as declared below.
# expect: key=dashboard.enabled line=38 message="needs the monitoring stream"
# Thesis Ch 6, Sec 6.2: bilateral composite state convergence without delay, Theorem 6.1.
# Virtual master and slave plants of Eq (6.44), soft environment k_e = 10 N·m/rad, poles
# p = 2, q = 6, unit motion scaling and force feedback, a constant 1 N operator force.
# Gains: Eq (6.45). Reproduces Figs 6.2/6.3 (states, composites, inputs, forces).
#   csc-design config/ch6_nodelay.yaml     csc-sim config/ch6_nodelay.yaml --plot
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
monitor: {rate_hz: 0}
dashboard: {enabled: true}
