# Malformed trial file for tests/unit/test_bad_config_corpus.cpp: an unstable design (k_f = 1, q = 1: the true delayed loop has a root at +0.39 1/s).
# Made from config/ch8_two_link.yaml by those changes and lmi: report; the loader must refuse it as declared below.
# expect: key=design line=23 message="the true delayed loop is unstable"
# Thesis Ch 8, Sec 8.2: multi-DOF composite state convergence on two-link arms (Eq 8.1-8.4,
# m1 = m2 = 2 kg, l = 1 m, gravity), Coriolis/gravity cancellation in the laws (Eq 8.21/8.22,
# the slave cancelling its MEASURED contact torque), T = 0.5 s both ways, a constant 1 N·m
# operator torque on each joint. Gains per joint (Eq 8.19): K_m = -2.2, K_s = -5.8, R_s = 3.8,
# G2 = 0.2; Theorem 8.3's LMI (Eq 8.24) is feasible, so the loop is stable for every delay.
# Reproduces Figs 8.1-8.3 (composites, positions and velocities per joint): at rest
# q_m = q_s = B_m F_m / (p λ) = 0.1 rad on both joints.
# The chapter prints only the gains; B_m = 0.2, B_s = 1, R_m = 1 (k_e = 10 N·m/rad, k_f = 0.1),
# p = 2, q = 6 is the round-number member of the family that gives them. The environment is
# not stated either; it does not move the arms (its measured torque is cancelled) but shows
# on the force channel F_e.
#   csc-design config/ch8_two_link.yaml     csc-sim config/ch8_two_link.yaml
trial:
  id: ch8_two_link
  architecture: csc_mdof
  duration_s: 20
  rate_hz: 1000

design:
  master_arm: &arm {m1_kg: 2, m2_kg: 2, l1_m: 1, l2_m: 1, g_m_s2: 9.81}   # Sec 8.2 (nominal)
  slave_arm: *arm
  B_m: 0.2              # per joint (one value: both joints)
  B_s: 1
  environment: {k_e: 10}
  k_f: 1                # R_m = 10 I: too much force feedback for this q
  lambda_m: 1
  lambda_s: 1
  T_s: 0.5
  p: 2                  # P = 2 I
  q: 1
  lmi: report           # the LMI alone would only warn

nodes:
  operator:
    device: {type: constant_force_nd, force_N: [1.0, 1.0]}
    force: {from: sensor}
  master:
    device: {type: two_link_arm_sim, arm: *arm}
  slave:
    device:
      type: two_link_arm_sim
      arm: *arm
      environment: {type: spring_damper, k_e: 10, b_e: 0}
