# Thesis Ch 7, Sec 7.4: the semi-real-time experiment. A (simulated) Geomagic Touch held by
# a human hand, moved along one axis, produces a time-varying operator force F_m = k_op x_op
# (k_op = 5 N/m, x_op in [0.1, 0.2] m) on the pendulum master of Eq (7.29); the reflected
# force F_r = r_m s_s(t − T) is rendered back on the device. Table 7.1: k_e = 10 N·m/rad,
# b_e = 0.1, k_f = 1, λ_m/λ_s = 1, T = 0.2 s both ways; gains Eq (7.31) (Theorem 7.3
# corrected). Like Figs 7.8/7.9: the slave's position and velocity follow the master's.
#   csc-design config/ch7_omni.yaml     csc-sim config/ch7_omni.yaml
trial:
  id: ch7_omni
  architecture: csc_nonlinear
  duration_s: 20
  rate_hz: 1000

design:
  master: {J_kgm2: 0.0132, b_Nms: 10, m_kg: 1, l_m: 0.2, g_m_s2: 9.81}   # Eq (7.29): J = 0.33·1·0.2²
  slave: {J_kgm2: 3.3, b_Nms: 15, m_kg: 10, l_m: 1, g_m_s2: 9.81}       # J = 0.33·10·1²
  environment: {k_e: 10, b_e: 0.1, compensation: measured}            # the slave's force channel
  k_f: 1
  lambda_m: 1
  lambda_s: 1
  T_s: 0.2
  p: 2
  q: 20

nodes:
  operator:
    device:
      type: omni_sim
      range: [0.1, 0.2]           # the cardboard marks '2' to '8' (Sec 3.4)
      intent:                     # the operator sweeps the stylus slowly back and forth
        type: sine
        center_m: 0.15
        amplitude_m: 0.045
        frequency_Hz: 0.1
        phase_rad: -1.5708        # start at the low end
    force: {from: position, k_op_N_per_m: 5, x0_m: 0}
  master:
    device: {type: pendulum_sim, J_kgm2: 0.0132, b_Nms: 10, m_kg: 1, l_m: 0.2, g_m_s2: 9.81}
  slave:
    device:
      type: pendulum_sim
      J_kgm2: 3.3
      b_Nms: 15
      m_kg: 10
      l_m: 1
      g_m_s2: 9.81
      environment: {type: spring_damper, k_e: 10, b_e: 0.1}

links:                            # injected at the receivers (the defaults, written out)
  master_to_slave: {delay: {type: constant, T_s: 0.2}}
  slave_to_master: {delay: {type: constant, T_s: 0.2}}

safety:
  peer_timeout_s: 0.1
  ramp_down_s: 0.2
