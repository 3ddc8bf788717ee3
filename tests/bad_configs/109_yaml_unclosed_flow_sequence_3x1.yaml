# Malformed trial file for tests/unit/test_bad_config_corpus.cpp: a flow sequence whose closing bracket is missing: yaml-cpp notices at the next line, the error also names where the '[' began.
# Made from config/ch10_3x1.yaml by that one change; the loader must refuse it as declared below.
# expect: key=none line=30 message="while parsing a flow sequence started at line 29, column 10"
# Thesis Ch 10, Sec 10.3: multi-master / single-slave composite state convergence, three
# masters and one slave (3MSS). Plants and delays of Eq (10.13): identical masters
# x'' = -7.1429 x' + 0.2656 u, slave x'' = -6.25 x' + 0.2729 u, soft environment k_e = 10,
# authorities alpha = (0.1, 0.5, 0.4), g_mk = 1, T_m1 = T_s1 = 0.1 s, T_m2 = T_s2 = 0.15 s,
# T_m3 = T_s3 = 0.2 s, constant operator forces F_m^k = 0.25 N. The gains of Eq (10.14) are
# withheld in our copy: computed here from the design conditions (derived from Eq 10.3-10.7).
# q is not stated in Ch 10: q = 6 as in the Ch 6 simulations of the same plants; lambda = 1.
# The masters have no k_m term: two composite modes are marginal and the design report says
# so; with equal forces the loop comes to rest: x_s1 = sum_j alpha_j x_m1^j, F_r^j = F_e.
# Reproduces Figs 10.2-10.5 (positions, velocities, inputs, force reflection).
#   csc-design config/ch10_3x1.yaml     csc-sim config/ch10_3x1.yaml
trial:
  id: ch10_3x1
  architecture: csc_mmss
  duration_s: 20
  rate_hz: 1000

design:
  masters:                                  # Eq (10.13), identical masters
    - {a1: 0, a2: -7.1429, b: 0.2656}
    - {a1: 0, a2: -7.1429, b: 0.2656}
    - {a1: 0, a2: -7.1429, b: 0.2656}
  slave: {a1: 0, a2: -6.25, b: 0.2729}      # Eq (10.13) prints "b_m^k = 0.2729": the slave's b_s
  environment: {k_e: 10, b_e: 0}            # r_mk = k_e
  g_m: 1                                    # g_mk^1 = 1
  alpha: [0.1, 0.5, 0.4
  lambda_m: 1
  lambda_s: 1
  T_m: [0.1, 0.15, 0.2]                     # slave -> master k
  T_s: [0.1, 0.15, 0.2]                     # master k -> slave
  q: 6

nodes:
  operator1: {device: {type: constant_force, force_N: 0.25}, force: {from: sensor}}
  operator2: {device: {type: constant_force, force_N: 0.25}, force: {from: sensor}}
  operator3: {device: {type: constant_force, force_N: 0.25}, force: {from: sensor}}
  master1: {device: {type: linear_joint_sim, plant: nominal}}
  master2: {device: {type: linear_joint_sim, plant: nominal}}
  master3: {device: {type: linear_joint_sim, plant: nominal}}
  slave:
    device:
      type: linear_joint_sim
      plant: nominal
      environment: {type: spring_damper, k_e: 10, b_e: 0}

output: {dir: runs/ch10_3x1}
