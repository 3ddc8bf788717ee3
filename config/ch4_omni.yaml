# Thesis Ch 4, Sec 4.5: the semi-real-time experiment (Figs 4.8-4.12) with a simulated
# Geomagic Touch: the operator's hand moves the stylus, F_m = k_op x_op with k_op = 5 N/m
# (Table 4.3), drives the virtual master link; the virtual slave link pushes into the
# environment k_e = 5 N·m/rad, b_e = 0.1 and the reflected force F_r = R_m x_s(t − T) is
# rendered back on the stylus. Same controllers as config/ch4_sim.yaml: NDOB-based fuzzy PDC
# regulators with the gains of Eq (4.29)/(4.30) (designed for T = 0.1 s, the value that
# reproduces the print) on both sides, nominal parameters in the laws, actual parameters in
# the simulated links (Table 4.1), 0.2 s channel delay both ways (Table 4.3: the thesis runs the
# 0.1 s design at 0.2 s, hence csc-design's warning that injected and design delays differ).
# Expect: x_s1 tracks x_m1 with the 0.2 s delay, d_m_hat / d_s_hat follow the lumped disturbances (d_*_raw_hat)
# of the parameter errors, F_r follows k_f F_e.
trial:
  id: ch4_omni
  architecture: sc_fuzzy_ndob
  duration_s: 20
  rate_hz: 1000

design:
  master: {m_kg: 2.0, l_m: 0.5, B_Nms: 5.0}      # nominal (Table 4.1); J = m l²/3
  slave: {m_kg: 8.0, l_m: 1.0, B_Nms: 10.0}
  g_m_s2: 9.81
  environment: {k_e: 5, b_e: 0}                  # r_m2 = 0 as in Eq (4.29); the real one has b_e = 0.1
  k_f: 0.1
  T_s: 0.1
  slave_poly: [20, 100]
  error_poly: [20, 100]
  ndob: {enabled: true, lambda_m: -50, lambda_s: -50}

nodes:
  operator:
    device:
      type: omni_sim
      range: [0.1, 0.2]           # stylus travel (Sec 3.4's cardboard marks)
      intent:                     # the operator sweeps the stylus back and forth
        type: sine
        center_m: 0.15
        amplitude_m: 0.045
        frequency_Hz: 0.1
        phase_rad: -1.5708        # start at the low end
    force: {from: position, k_op_N_per_m: 5, x0_m: 0}
  master:
    device: {type: pendulum_sim, J_kgm2: 0.0898, b_Nms: 5.2, m_kg: 2.2, l_m: 0.35, g_m_s2: 9.8}
  slave:
    device:
      type: pendulum_sim
      J_kgm2: 1.4625
      b_Nms: 10.5
      m_kg: 7.8
      l_m: 0.75
      g_m_s2: 9.8
      environment: {type: spring_damper, k_e: 5, b_e: 0.1}

links:
  master_to_slave: {delay: {type: constant, T_s: 0.2}}
  slave_to_master: {delay: {type: constant, T_s: 0.2}}

safety:
  peer_timeout_s: 0.1
  ramp_down_s: 0.2

output:
  dir: runs/ch4_omni
