# Thesis Ch 7, Sec 7.3: nonlinear composite state convergence without delay, Theorem 7.2.
# Pendulum master and slave of Eq (7.29) (b = viscous friction; J = 0.33 m l²), feedback-
# linearized by Eq (7.7); soft environment k_e = 10 N·m/rad, b_e = 0.1 (Table 7.1), k_f = 1
# (r_m = k_f k_e = 10: the linearized plants have unit input gain), poles p = 2, q = 20,
# unit motion scaling, a constant 0.2 N operator force, zero initial state.
# Gains: Eq (7.30), G2 = 1, k_m = -12, k_s = -10, r_s = 8. Like Figs 7.2/7.3: x_m1 = x_s1
# -> F_m/p = 0.1 rad, velocities converge to 0.
#   csc-design config/ch7_nodelay.yaml     csc-sim config/ch7_nodelay.yaml
trial:
  id: ch7_nodelay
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
  T_s: 0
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
