# Thesis Ch 5, Sec 5.3, Figs 5.2-5.5: disturbance-observer-based extended state convergence,
# symmetric 2 masters x 2 slaves (architecture sc_extended_dob). Nominal models Eq (5.20),
# actual plants Eq (5.19) (x2' = -beta sin x1 - 7.1429 x2 + 0.2656 u at the masters,
# -beta sin x1 - 6.25 x2 + 0.2729 u at the slaves) with beta = 0.1 (Figs 5.2/5.3; raise
# nonlinear.c_sin = -beta for Figs 5.4/5.5). Environments k_e = 10 N·m/rad, b_e = 0.1
# (Table 5.2), force-feedback gain 0.1: R_mkl = k_f k_e [1 0] = [1 0], the value the printed
# gains need (the text says [0.1 0]; design b_e = 0 keeps R_m as printed). Authority factors
# alpha_1 = (0.6, 0.4), alpha_2 = (0.7, 0.3); master polynomial (s+6)^2 (s+8)^2, error
# polynomial (s+6)^2 (s+9)(s+10); observers (s+30)^3 (Eq 5.22). Delays are ignored in the
# design (Eq 5.21 = the smallest-norm of the 4 real per-block solutions, chosen by the rule);
# the links delay by 0.1 s (T_m11, T_m22, T_s11, T_s22) and 0.2 s (the cross links).
# Constant operator forces of 1 N (Sec 5.3 text). Each slave tracks
# x_s,ref = alpha_j1 x_m1 + alpha_j2 x_m2 (column x_s1_ref of slave<j>.csv).
#   csc-design config/ch5_2x2.yaml     csc-sim config/ch5_2x2.yaml
trial:
  id: ch5_2x2
  architecture: sc_extended_dob
  duration_s: 10
  rate_hz: 1000

design:
  masters:                       # nominal Eq (5.20); k_f, delays per slave 1, 2
    - {a1: 0, a2: -7.0, b: 0.2, k_f: 0.1, T_from_slaves_s: [0.1, 0.2]}
    - {a1: 0, a2: -5.0, b: 0.1, k_f: 0.1, T_from_slaves_s: [0.2, 0.1]}
  slaves:                        # alpha, delays per master 1, 2
    - {a1: 0, a2: -4.0, b: 0.4, k_e: 10, alpha: [0.6, 0.4], T_from_masters_s: [0.1, 0.2]}
    - {a1: 0, a2: -6.0, b: 0.3, k_e: 10, alpha: [0.7, 0.3], T_from_masters_s: [0.2, 0.1]}
  master_poly: [28, 292, 1344, 2304]
  error_poly: [31, 354, 1764, 3240]
  observer: {poly: [90, 2700, 27000]}
  condition: per_block
  delay_model: discarded

nodes:
  operator1:
    device: {type: constant_force, force_N: 1.0}
    force: {from: sensor}
  operator2:
    device: {type: constant_force, force_N: 1.0}
    force: {from: sensor}
  master1:
    device: {type: linear_joint_sim, plant: {a1: 0, a2: -7.1429, b: 0.2656}, nonlinear: {c_sin: -0.1}}
  master2:
    device: {type: linear_joint_sim, plant: {a1: 0, a2: -7.1429, b: 0.2656}, nonlinear: {c_sin: -0.1}}
  slave1:
    device:
      type: linear_joint_sim
      plant: {a1: 0, a2: -6.25, b: 0.2729}
      nonlinear: {c_sin: -0.1}
      environment: {type: spring_damper, k_e: 10, b_e: 0.1}
  slave2:
    device:
      type: linear_joint_sim
      plant: {a1: 0, a2: -6.25, b: 0.2729}
      nonlinear: {c_sin: -0.1}
      environment: {type: spring_damper, k_e: 10, b_e: 0.1}

output: {dir: runs/ch5_2x2}
