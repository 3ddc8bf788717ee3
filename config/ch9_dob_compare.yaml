# Thesis Ch 9, Sec 9.4, Fig 9.9: the proposed disturbance-observer CSC (csc_dob) on the
# scenario of the EFC-PD comparison (config/ch9_efcpd_compare.yaml): the Sec 9.3 system
# (Eq 9.25/9.26, a_z1 = 20 as in ch9_dob_sim.yaml), k_e = 50, b_e = 0.1, T = 0.1 s, p = 5,
# q = 10, observers (s + 30)^3, under the same time-varying operator force (simulated Touch,
# F_m = 10 (x_op − 0.1) N, x_op sweeping [0.1, 0.2] m at 0.2 Hz, not rendered back).
#   csc-compare config/ch9_dob_compare.yaml config/ch9_efcpd_compare.yaml
trial:
  id: ch9_dob_compare
  architecture: csc_dob
  duration_s: 20
  rate_hz: 1000

design:
  master: {a1: 0, a2: -7.1429, b: 0.2656}
  slave: {a1: 0, a2: -6.25, b: 0.2729}
  environment: {k_e: 50, b_e: 0.1}
  k_f: 1
  lambda_m: 1
  lambda_s: 1
  T_s: 0.1
  p: 5
  q: 10
  observer:
    master_poly: [90, 2700, 27000]
    slave_poly: [90, 2700, 27000]

nodes:
  operator:
    device:
      type: omni_sim
      range: [0.1, 0.2]
      initial_m: 0.1
      intent: {type: sine, center_m: 0.15, amplitude_m: 0.05, frequency_Hz: 0.2, phase_rad: -1.5708}
    force: {from: position, k_op_N_per_m: 10, x0_m: 0.1, render_gain: 0}
  master:
    device:
      type: linear_joint_sim
      plant: nominal
      nonlinear: {c_xsin: -20}
  slave:
    device:
      type: linear_joint_sim
      plant: nominal
      nonlinear: {c_xsin: -20}
      environment: {type: spring_damper, k_e: 50, b_e: 0.1}
