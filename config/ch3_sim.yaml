# Thesis Ch 3, Sec 3.3: state convergence with extended state observers (Fig 3.2), the
# simulation of Figs 3.3-3.5. Table 3.1: T = 0.2 s both ways, k_e = 20 N·m/rad,
# b_e = 0.1 N·m·s/rad, k_f = 1, constant 0.5 N operator force.
#  - Plants, Eq (3.20)/(3.22): x_z2' = f_z + u_z, f_z = −a_z1 sin x_z1 − a_z2 x_z2 + (b_z − 1) u_z,
#    i.e. x_z2' = −a_z1 sin x_z1 − a_z2 x_z2 + b_z u_z: in linear_joint_sim terms a2 = −a_z2,
#    c_sin = −a_z1, b = b_z (a_m1 = 1, a_m2 = 7.1429, b_m = 0.2656; a_s1 = 0.5, a_s2 = 6.25,
#    b_s = 0.2729). The environment acts as b_s (u_s − F_e).
#  - Design model, Eq (3.21): double integrators with unit input gain — everything else is
#    the lumped disturbance the observers estimate (nominal ≠ actual on purpose).
#  - Polynomials, Eq (3.23): p = s² + 15 s + 20 (the text's p0 = 2 is a misprint, see
#    tests/reference/gains.yaml eq3.24), q = s² + 16 s + 64, observers (s + 30)³.
# Gains: Eq (3.24). Expect x_s1 → x_m1 (≈ 0.0245 rad), F_r ≈ F_e ≈ 0.49 N·m, d̂ tracking the
# lumped disturbances (d_m_hat, d_s_hat against u_s_observer & the plant terms).
trial:
  id: ch3_sim
  architecture: sc_eso
  duration_s: 10
  rate_hz: 1000

design:
  master: {a: [0, 0], b: 1}            # design model, Eq (3.21): x2' = d + u
  slave:  {a: [0, 0], b: 1}
  environment: {k_e: 20, b_e: 0.1}     # K_s and R_m hold [k_e, b_e] (Sec 3.1)
  k_f: 1
  T_s: 0.2
  slave_poly: [1, 15, 20]
  error_poly: [1, 16, 64]
  observer:
    master_poly: [1, 90, 2700, 27000]  # (s + 30)^3: L_me = [90, 2700, 27000]
    slave_poly: [1, 90, 2700, 27000]
    slave_input: sensor                # the slave observer sees u_s − F_e (F_e measured)
  analysis_plants:                     # Eq (3.20) linearized at x = 0 (sin x ≈ x), for the report
    master: {a: [-1.0, -7.1429], b: 0.2656}
    slave:  {a: [-0.5, -6.25],   b: 0.2729}

nodes:
  operator:
    device: {type: constant_force, force_N: 0.5}
    force: {from: sensor}
  master:
    device:
      type: linear_joint_sim
      plant: {a1: 0, a2: -7.1429, b: 0.2656}
      nonlinear: {c_sin: -1.0}
  slave:
    device:
      type: linear_joint_sim
      plant: {a1: 0, a2: -6.25, b: 0.2729}
      nonlinear: {c_sin: -0.5}
      environment: {type: spring_damper, k_e: 20, b_e: 0.1}

safety:
  peer_timeout_s: 0.1
  ramp_down_s: 0.2
