# Thesis Ch 11, Sec 11.3, Figs 11.4/11.5: generalized composite state convergence, one master
# and three slaves (k = 1, l = 3). Plants of Sec 11.3, environments k_e = 10, 20, 30 N·m/rad,
# force-feedback gains k_f = 0.1, unity authority, poles p = 1.6 and q = 4, 6, 10, designed with
# the delays discarded; the channels delay by T_m1^1 = T_s1^1 = 0.1 s, T_m1^2 = T_s2^1 = 0.15 s,
# T_m1^3 = T_s3^1 = 0.2 s. The gains of Eq (11.21) are withheld in this copy of the thesis: they
# are the one of the 3! = 6 real solutions whose Taylor-delayed Ã reproduces Eq (B.4) (see
# tests/unit/test_csc_multilateral.cpp), selected below by an initial guess.
# The thesis does not state the operator's force: a constant 1 N. Every slave follows the
# master (x_s = x_m), and the master reflects F_r = 0.1 Σ F_e (Fig 11.5).
#   csc-design config/ch11_1x3.yaml     csc-sim config/ch11_1x3.yaml
trial:
  id: ch11_1x3
  architecture: csc_multilateral
  duration_s: 20
  rate_hz: 1000

design:
  masters:                       # k_f and T per slave 1, 2, 3
    - {a1: 0, a2: -7.1429, b: 0.2656, lambda: 1, k_f: 0.1, T_from_slaves_s: [0.1, 0.15, 0.2]}
  slaves:
    - {a1: 0, a2: -6.25, b: 0.2729, lambda: 1, k_e: 10, alpha: 1, T_from_masters_s: 0.1}
    - {a1: 0, a2: -6.25, b: 0.2729, lambda: 1, k_e: 20, alpha: 1, T_from_masters_s: 0.15}
    - {a1: 0, a2: -6.25, b: 0.2729, lambda: 1, k_e: 30, alpha: 1, T_from_masters_s: 0.2}
  p: [1.6]
  q: [4, 6, 10]
  condition: per_block
  delay_model: discarded
  solution:
    initial_guess:               # the Eq (B.4) solution (its Ã has trace -29.984 like Eq B.4)
      {k_m1: -3.1936, k_s1: -5.7444, k_s2: -3.5944, k_s3: -9.0677,
       r_s1_1: 15.186, r_s2_1: 7.3080, r_s3_1: 27.364,
       G_s1_1: 0.97325, G_s2_1: 0.97325, G_s3_1: 0.97325}

nodes:
  operator1:
    device: {type: constant_force, force_N: 1.0}
    force: {from: sensor}
  master1:
    device: {type: linear_joint_sim, plant: nominal}
  slave1:
    device: {type: linear_joint_sim, plant: nominal, environment: {type: spring_damper, k_e: 10}}
  slave2:
    device: {type: linear_joint_sim, plant: nominal, environment: {type: spring_damper, k_e: 20}}
  slave3:
    device: {type: linear_joint_sim, plant: nominal, environment: {type: spring_damper, k_e: 30}}

output: {dir: runs/ch11_1x3}
