# Thesis Ch 9, Sec 9.3: disturbance-observer three-channel composite state convergence
# (architecture csc_dob). Extended state observers (s + 30)^3 on both sides estimate
# position, velocity and the lumped uncertainty from the position alone; composites are
# formed from the estimates (Eq 9.9/9.10). Plants of Eq (9.25)/(9.26):
#   x_z2' = f_z + b_z u_z,  f_z = −a_z1 x_z1 sin x_z1 − a_z2 x_z2,
#   a_m2 = 7.1429, a_s2 = 6.25, b_m = 0.2656, b_s = 0.2729 (so a2 = −a_z2 below),
# k_e = 50 N·m/rad (b_e = 0.1, Table 9.1), λ_m = λ_s = 1, k_f = 1, T = 0.1 s, p = 5, q = 10,
# r = w = (90, 2700, 27000); constant operator force 0.5 N. Gains: the withheld Eq (9.27),
# computed by csc-design. Like Figs 9.3/9.4 (states, estimates, control torques).
# Eq (9.26) does not print a_z1; we take a_m1 = a_s1 = 20 1/s² (device nonlinear.c_xsin =
# −a_z1), so the x sin x term is there for the observers to estimate (its slope at rest is 0:
# the stability report, on the linear part, is unaffected).
trial:
  id: ch9_dob_sim
  architecture: csc_dob
  duration_s: 10
  rate_hz: 1000

design:
  master: {a1: 0, a2: -7.1429, b: 0.2656}   # a2 = −a_m2 (Eq 9.25); b: the observer's b_m
  slave: {a1: 0, a2: -6.25, b: 0.2729}
  environment: {k_e: 50, b_e: 0.1}
  k_f: 1
  lambda_m: 1
  lambda_s: 1
  T_s: 0.1
  p: 5              # or full_reflection: p = b_m r_m / (1 + T b_m r_m) (Eq 9.24)
  q: 10
  observer:
    master_poly: [90, 2700, 27000]   # w2, w1, w0
    slave_poly: [90, 2700, 27000]    # r2, r1, r0

nodes:
  operator:
    device: {type: constant_force, force_N: 0.5}
    force: {from: sensor}
  master:
    device:
      type: linear_joint_sim
      plant: nominal
      nonlinear: {c_xsin: -20}      # −a_m1 x sin x
  slave:
    device:
      type: linear_joint_sim
      plant: nominal
      nonlinear: {c_xsin: -20}      # −a_s1 x sin x
      environment: {type: spring_damper, k_e: 50, b_e: 0.1}
