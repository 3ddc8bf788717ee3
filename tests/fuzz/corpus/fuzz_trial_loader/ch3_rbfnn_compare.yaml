# Thesis Ch 3, Sec 3.3 "Comparison of Proposed Scheme with RBFNN" (Fig 3.6): the RBFNN
# tele-controller of Eq (3.25) with the parameters of Eq (3.26) on the same time-delayed
# nonlinear teleoperator as config/ch3_sim.yaml (plants Eq 3.20/3.22, T = 0.2 s both ways,
# k_e = 20 N·m/rad, b_e = 0.1 N·m·s/rad, constant 0.5 N operator force). Compare its position
# error (slave: e_x1 = x_m1(t − T) − x_s1, or x_m1 − x_s1 across the two recordings) with
# ch3_sim's. The chapter prints the laws and numbers only; how the errors, τ_z, τ_f, sat and
# M_r, C_r, G_r are wired is our reading, documented in src/control/architectures/rbfnn.hpp
# (the master follows an admittance M_r x'' + C_r x' + G_r x = F_m, so it settles at
# F_m / G_r = 0.125 rad here; the slave follows the delayed master through the same creator).
trial:
  id: ch3_rbfnn_compare
  architecture: rbfnn
  duration_s: 10
  rate_hz: 1000

design:
  T_s: 0.2
  k_f: 1
  master: {l: 15, k_surface: 15, eta: 0.25, delta: 0.05}    # l_m, k_m, η_m, δ_m (Eq 3.26)
  slave:  {l: 15, k_surface: 15, eta: 0.25, delta: 0.05}
  network: {centres: [-1, -0.5, 0, 0.5, 1], width: 0.5}     # n = 5, C_i = −1:0.5:1, b_j = 0.5
  boundary_layer: 0.05                                      # sat = ±0.05
  force_filter_tau_s: 0.025                                 # τ_f
  trajectory: {M_r: 1, C_r: 4, G_r: 4, force_feedback: 0}
  cancel_environment: true
  analysis_plants:                                          # Eq (3.20) linearized at 0, for the report
    master: {a1: -1.0, a2: -7.1429, b: 0.2656}
    slave:  {a1: -0.5, a2: -6.25,   b: 0.2729}
    environment: {k_e: 20, b_e: 0.1}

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
