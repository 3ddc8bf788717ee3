# Malformed trial file for tests/unit/test_bad_config_corpus.cpp: the delay guard's redesign action on an architecture that cannot re-design (sc_standard).
# Made from config/ch3_sc_standard.yaml by that change; the loader must refuse it as declared below.
# expect: key=safety.delay_guard.action line=43 message="cannot re-design its gains for a measured delay"
# Thesis Sec 2.3 / Sec 3.1: the standard state convergence architecture (Eq 2.3, delayed
# entries Eq 2.5/2.6) that Ch 3 enhances — on the LINEAR part of the Eq 3.22 plants
# (x_z2' = −a_z1 x_z1 − a_z2 x_z2 + b_z u_z, no sin term, no observers), with the Table 3.1
# set-up: T = 0.2 s both ways, k_e = 20 N·m/rad, b_e = 0.1 N·m·s/rad, k_f = 1, constant
# 0.5 N operator force, and the Eq 3.23 polynomials (p = s² + 15 s + 20, q = s² + 16 s + 64).
# The gains hold the environment terms (K_s) and R_m = k_f [k_e, b_e] (Sec 3.1). Here the
# design model IS the plant, so the slave converges to the master exactly: the baseline the
# observers of config/ch3_sim.yaml have to restore on the nonlinear, mismatched plants.
trial:
  id: ch3_sc_standard
  architecture: sc_standard
  duration_s: 10
  rate_hz: 1000

design:
  master: {a: [-1.0, -7.1429], b: 0.2656}   # x2' = a[0] x1 + a[1] x2 + b u  (Eq 3.22: a_m1 = 1, a_m2 = 7.1429)
  slave:  {a: [-0.5, -6.25],   b: 0.2729}   # (a_s1 = 0.5, a_s2 = 6.25)
  environment: {k_e: 20, b_e: 0.1}
  k_f: 1
  T_s: 0.2
  slave_poly: [1, 15, 20]                   # s² + 15 s + 20 (Eq 3.23 as gains.yaml reads it)
  error_poly: [1, 16, 64]                   # s² + 16 s + 64

nodes:
  operator:
    device: {type: constant_force, force_N: 0.5}
    force: {from: sensor}
  master:
    device: {type: linear_joint_sim, plant: nominal}
  slave:
    device:
      type: linear_joint_sim
      plant: nominal
      environment: {type: spring_damper, k_e: 20, b_e: 0.1}

safety:
  peer_timeout_s: 0.1
  ramp_down_s: 0.2
  delay_guard: {band_s: 0.05, hold_s: 0.1,
                action: redesign}   # sc_standard has no delay-dependent re-design
