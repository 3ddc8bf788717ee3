# Thesis Ch 9, Sec 9.4, Fig 9.8: EFC-PD on delayed positions (Eq 9.28/9.29) with the gains
# its genetic algorithm found (ITAE, Eq 9.30/9.31): k_pm = 15.8996, k_dm = 2.3574,
# k_ps = 0.0005, k_ds = 7.1134; environment force compensation τ_e = F_e at the slave.
# The teleoperation system of Sec 9.3 (Eq 9.25/9.26: a_m2 = 7.1429, a_s2 = 6.25,
# b_m = 0.2656, b_s = 0.2729, a_z1 = 20 as in ch9_dob_sim.yaml, k_e = 50, b_e = 0.1,
# T = 0.1 s) under a time-varying operator force: the simulated Touch sweeps x_op in
# [0.1, 0.2] m at 0.2 Hz, F_m = k_op (x_op − x0) with k_op = 10 N/m, x0 = 0.1 m (Sec 9.4),
# so 0 ≤ F_m ≤ 1 N. The reflected force is not rendered (render_gain: 0): both runs of the
# comparison then see the same F_m(t), as in a MATLAB simulation.
# The proposed controller of Fig 9.9 on the same scenario is config/ch9_dob_compare.yaml:
#   csc-compare config/ch9_dob_compare.yaml config/ch9_efcpd_compare.yaml
trial:
  id: ch9_efcpd_compare
  architecture: efc_pd
  duration_s: 20
  rate_hz: 1000

design:
  master: {a1: 0, a2: -7.1429, b: 0.2656}
  slave: {a1: 0, a2: -6.25, b: 0.2729}
  environment: {k_e: 50, b_e: 0.1}
  T_s: 0.1
  environment_compensation: true   # τ_e = F_e (Eq 9.29)
  gains: {k_pm: 15.8996, k_dm: 2.3574, k_ps: 0.0005, k_ds: 7.1134}   # Eq (9.31)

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
