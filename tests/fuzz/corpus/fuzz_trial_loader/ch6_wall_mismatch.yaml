# MODEL-MISMATCH scenario (not a thesis experiment). The slave law of Eq (6.26) cancels the
# environment as a spring k_e x_s1 acting everywhere; here the real environment is a WALL at
# x_wall = 0.05 rad that pushes only beyond it. Before contact the law still "compensates" a
# spring that is not there, so the slave runs ahead; after contact the spring acts from
# x_wall instead of 0. Compare with config/ch6_nodelay.yaml to see what the design's
# cancellation assumption buys: steady state and force reflection no longer follow Eq 6.23/6.27.
trial:
  id: ch6_wall_mismatch
  architecture: csc_bilateral
  duration_s: 20
  rate_hz: 1000

design:
  master: {a1: 0, a2: -7.1429, b: 0.2656}
  slave: {a1: 0, a2: -6.25, b: 0.2729}
  environment: {k_e: 10, b_e: 0}      # what the design and the slave law assume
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
      environment: {type: wall, k_e: 10, b_e: 0, x_wall: 0.05}   # what is really there
