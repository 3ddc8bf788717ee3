# Thesis Ch 9, Sec 9.4: the semi-real-time experiment of the disturbance-observer CSC
# (csc_dob) with a (simulated) Geomagic Touch: the operator moves the stylus along x in
# [0.1, 0.2] m, F_m = k_op (x_op − x0), k_op = 10 N/m (x0 = 0.1 m: not printed), and the
# reflected force F_r = r_m s_s(t − T) is rendered back on the device. Table 9.1: k_e = 10,
# b_e = 0.1, k_f = 1, λ_m = λ_s = 1, T = 0.1 s. The poles of the experiment are not printed:
# p = full_reflection (p = b_m r_m / (1 + T b_m r_m), Eq 9.24, "proper force reflection"),
# q = 10, observers (s + 30)^3 as in Eq (9.26). Virtual plants of Eq (9.25) (a_z1 = 20 as in
# ch9_dob_sim.yaml). Like Figs 9.5-9.7: disturbance estimates, states, control torques.
trial:
  id: ch9_dob_omni
  architecture: csc_dob
  duration_s: 20
  rate_hz: 1000

design:
  master: {a1: 0, a2: -7.1429, b: 0.2656}
  slave: {a1: 0, a2: -6.25, b: 0.2729}
  environment: {k_e: 10, b_e: 0.1}
  k_f: 1
  lambda_m: 1
  lambda_s: 1
  T_s: 0.1
  p: full_reflection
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
      intent: {type: sine, center_m: 0.15, amplitude_m: 0.045, frequency_Hz: 0.1, phase_rad: -1.5708}
    force: {from: position, k_op_N_per_m: 10, x0_m: 0.1}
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
      environment: {type: spring_damper, k_e: 10, b_e: 0.1}

links:
  master_to_slave: {delay: {type: constant, T_s: 0.1}}
  slave_to_master: {delay: {type: constant, T_s: 0.1}}

safety:
  peer_timeout_s: 0.1
  ramp_down_s: 0.2
