# Thesis Ch 5, Sec 5.3, Figs 5.6-5.9: disturbance-observer-based extended state convergence,
# asymmetric 2 masters x 1 slave (architecture sc_extended_dob). Nominal models Eq (5.23),
# actual plants Eq (5.19) with beta = 0.2 (Fig 5.7; set nonlinear.c_sin = 0 for Fig 5.6).
# Environment k_e = 20 N·m/rad (b_e = 0.1 in the device, Table 5.2), force-feedback gain 0.1:
# R_m11 = R_m21 = [2 0] as printed. p(s) = s^4 + 13 s^3 + 58.25 s^2 + 110 s + 75,
# q(s) = s^2 + 15 s + 54, authority factors (0.6, 0.4), observers (s+30)^3 (gains Eq 5.24).
# The design assumes 1 ms delays on every link (Sec 5.3) and uses the per-link Taylor model
# (delay_model: taylor); the links then delay by 0.1 s (master1 <-> slave1) and 0.2 s
# (master2 <-> slave1). Operator forces 0.2 N (Table 5.2). The slave tracks
# x_s,ref = 0.6 x_m1 + 0.4 x_m2; F_r at each master is the reflected force (Fig 5.8), u_m/u_s
# the control inputs (Fig 5.9).
#   csc-design config/ch5_2x1.yaml     csc-sim config/ch5_2x1.yaml
trial:
  id: ch5_2x1
  architecture: sc_extended_dob
  duration_s: 15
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
    device: {type: constant_force, force_N: 0.2}
    force: {from: sensor}
  operator2:
    device: {type: constant_force, force_N: 0.2}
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

links:                           # the simulation delays (Sec 5.3: {0.1 s, 0.2 s})
  master1_to_slave1: {delay: {type: constant, T_s: 0.1}}
  slave1_to_master1: {delay: {type: constant, T_s: 0.1}}
  master2_to_slave1: {delay: {type: constant, T_s: 0.2}}
  slave1_to_master2: {delay: {type: constant, T_s: 0.2}}

output: {dir: runs/ch5_2x1}
