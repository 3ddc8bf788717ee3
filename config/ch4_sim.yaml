# Thesis Ch 4, Sec 4.4: the disturbance-observer TS-fuzzy state convergence scheme in simulation
# (Figs 4.3-4.6). Two single links J θ'' + B θ' + m g l sin θ = u (Eq 4.13): the controllers use
# the NOMINAL parameters of Table 4.1, the simulated links the ACTUAL ones. Constant 1 N operator
# force, k_e = 5 N·m/rad, k_f = 0.1, desired slave and error polynomials s² + 20 s + 100
# (poles −10, −10), NDOBs with λ_m = λ_s = −50. Gains: Eq (4.29), PDC gains Eq (4.30).
#
# What reproduces the print (tests/reference/gains.yaml, eq4.29/eq4.30): J = m l²/3 unrounded
# (Table 4.1 prints J_sn = 2.6 for 8/3 and m_sn = "80." for 8.0), g = 9.81 in the nominal models
# (Table 4.1 says 9.8, which the simulated links use), design delay T = 0.1 s and r_m2 = k_f b_e = 0,
# i.e. b_e = 0 in the design (Table 4.3 lists b_e = 0.1 — the simulated environment has it; the
# NDOB absorbs the difference). Table 4.3 gives the channel delay as 0.2 s: the links inject 0.2 s
# both ways, so the Eq (4.29) gains (designed for 0.1 s) run at 0.2 s, as the thesis' Table 4.3 and
# Eq (4.29) together say; csc-design reports the true delayed loop at 0.2 s (stable, abscissa
# -7.1 1/s) and warns that the injected delays differ from the design delay: intended here.
# Expect: x_m1 = x_s1 → 0.06 rad (= F_m / (p1 J_mn)) despite the parameter errors, F_r → k_f F_e,
# d_m_hat, d_s_hat follow d_m_raw_hat, d_s_raw_hat (the unfiltered lumped disturbances; Figs
# 4.5/4.6). `--set design.ndob.enabled=false` gives Fig 4.2.
trial:
  id: ch4_sim
  architecture: sc_fuzzy_ndob
  duration_s: 5
  rate_hz: 1000

design:
  master: {m_kg: 2.0, l_m: 0.5, B_Nms: 5.0}      # nominal (Table 4.1); J_kgm2 = m l²/3 = 1/6
  slave: {m_kg: 8.0, l_m: 1.0, B_Nms: 10.0}      # nominal; J_kgm2 = 8/3
  g_m_s2: 9.81
  scheduling: {z_min: 0.827, z_max: 1.0}         # z = sin(x1)/x1 on |x1| <= π/3 (Eq 4.16)
  environment: {k_e: 5, b_e: 0}                  # R_m = k_f [k_e, b_e] = [0.5, 0]
  k_f: 0.1
  T_s: 0.1
  slave_poly: [20, 100]                          # s² + 20 s + 100
  error_poly: [20, 100]
  ndob: {enabled: true, lambda_m: -50, lambda_s: -50}

nodes:
  operator:
    device: {type: constant_force, force_N: 1.0}
    force: {from: sensor}
  master:
    device: {type: pendulum_sim, J_kgm2: 0.0898, b_Nms: 5.2, m_kg: 2.2, l_m: 0.35, g_m_s2: 9.8}   # actual (Table 4.1)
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
  master_to_slave: {delay: {type: constant, T_s: 0.2}}   # Table 4.3
  slave_to_master: {delay: {type: constant, T_s: 0.2}}

output:
  dir: runs/ch4_sim
