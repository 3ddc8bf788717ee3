# Thesis Ch 7, Sec 7.3: nonlinear composite state convergence with a 0.2 s delay each way,
# Theorem 7.3 — its printed Eq (7.20)/(7.21) are wrong (see design/csc_nonlinear.hpp); the
# conditions are re-derived from the laws and the Taylor model. Plants, environment and
# poles as in ch7_nodelay.yaml (p = 2, q = 20), unit scaling, constant 0.2 N operator force.
# Gains (the withheld Eq 7.31): G2 = 0.35211, k_m = -16, k_s = -2.39437, r_s = 0.28169.
# Like Figs 7.5/7.6: x_m1 = x_s1 -> F_m / (p (1 + T r_m)) = 0.0333 rad.
#   csc-design config/ch7_delay.yaml     csc-sim config/ch7_delay.yaml
trial:
  id: ch7_delay
  architecture: csc_nonlinear
  duration_s: 20
  rate_hz: 1000

design:
  master: {J_kgm2: 0.0132, b_Nms: 10, m_kg: 1, l_m: 0.2, g_m_s2: 9.81}   # Eq (7.29): J = 0.33·1·0.2²
  slave: {J_kgm2: 3.3, b_Nms: 15, m_kg: 10, l_m: 1, g_m_s2: 9.81}       # J = 0.33·10·1²
  environment: {k_e: 10, b_e: 0.1, compensation: nominal}
  k_f: 1
  lambda_m: 1
  lambda_s: 1
  T_s: 0.2
  p: 2
  q: 20

nodes:
  operator:
    device: {type: constant_force, force_N: 0.2}
    force: {from: sensor}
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
