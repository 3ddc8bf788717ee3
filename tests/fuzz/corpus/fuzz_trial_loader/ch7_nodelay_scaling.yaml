# Thesis Ch 7, Sec 7.3, Fig 7.4: motion scaling without delay (Theorem 7.2), λ_s = 2.
# Same plants, poles and gains (Eq 7.30) as ch7_nodelay.yaml; the slave composite is
# s_s = x_s2 + 2 x_s1, so at rest x_s1 = 0.5 x_m1 = 0.05 rad while x_m1 -> 0.1 rad.
#   csc-design config/ch7_nodelay_scaling.yaml     csc-sim config/ch7_nodelay_scaling.yaml
trial:
  id: ch7_nodelay_scaling
  architecture: csc_nonlinear
  duration_s: 20
  rate_hz: 1000

design:
  master: {J_kgm2: 0.0132, b_Nms: 10, m_kg: 1, l_m: 0.2, g_m_s2: 9.81}   # Eq (7.29): J = 0.33·1·0.2²
  slave: {J_kgm2: 3.3, b_Nms: 15, m_kg: 10, l_m: 1, g_m_s2: 9.81}       # J = 0.33·10·1²
  environment: {k_e: 10, b_e: 0.1, compensation: nominal}
  k_f: 1
  lambda_m: 1
  lambda_s: 2                 # slave moves half as far: x_s1 = (λ_m/λ_s) x_m1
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
