# Malformed trial file for tests/unit/test_bad_config_corpus.cpp: a single quote that is never closed: the string runs to the end of the file, which yaml-cpp accepts; the loader refuses it there, naming where the quote began.
# Made from config/ch12_2x2.yaml by that one change; the loader must refuse it as declared below.
# expect: key=none line=67 message="while scanning a quoted scalar started at line 20, column 7: found the end of the file"
# Thesis Ch 12, Sec 12.2, Figs 12.3-12.6: disturbance-observer composite state convergence,
# two masters and two slaves (k = l = 2). The gains are designed on the NOMINAL models of
# Eq (12.28) (the b are 1.2 / 0.8 / 1.2 times the real ones, as gains.yaml's eq12.29 notes:
# the rounded values printed in Eq 12.28 move the 4th digit of Eq 12.29), soft environments
# k_e = 20 N·m/rad, k_f = 0.1, authority factors α_s1 = (0.7, 0.3), α_s2 = (0.6, 0.4) (Ch 12
# states neither k_f nor α; these reproduce Eq 12.29), poles p = (2, 4), q = (2, 10), delays
# discarded in the design. The printed set Eq (12.29) is one of the 4 real solutions of the
# per-block conditions, selected by it as initial guess. Observers: all poles at −30
# (Eq 12.30). The simulated plants are the REAL ones of Eq (12.31) (up to 30 % off).
# The thesis does not state the channel delays of this simulation: these are those of
# config/ch11_2x2.yaml (Appendix B: T_mi^i = 0.1 s, T_si^i = 0.3 s, T_mi^j = T_si^j = 0.2 s).
# Both operators push 0.5 N from t = 0 (Sec 12.2); slave 1 also receives an external step
# disturbance of 1 rad/s² at t = 10 s, which its observer estimates and the law cancels.
# Each slave tracks s_s,ref = α s_m and x_s → λ_s⁻¹ α λ_m x_m.
#   csc-design config/ch12_2x2.yaml     csc-sim config/ch12_2x2.yaml
trial:
  id: 'ch12_2x2
  architecture: csc_multilateral_dob
  duration_s: 30
  rate_hz: 1000

design:
  observer_poly: [90, 2700, 27000]   # (s + 30)^3, Eq (12.30)
  masters:                           # nominal Eq (12.28); analysis_plant: the real Eq (12.31)
    - {a1: 0, a2: -7.8572, b: 0.31872, lambda: 1, k_f: 0.1, T_from_slaves_s: [0.1, 0.2],
       analysis_plant: {a1: 0, a2: -7.1429, b: 0.2656}}
    - {a1: 0, a2: -6.4286, b: 0.21248, lambda: 1, k_f: 0.1, T_from_slaves_s: [0.2, 0.1],
       analysis_plant: {a1: 0, a2: -7.1429, b: 0.2656}}
  slaves:
    - {a1: 0, a2: -7.5, b: 0.32748, lambda: 1, k_e: 20, alpha: [0.7, 0.3], T_from_masters_s: [0.3, 0.2],
       analysis_plant: {a1: 0, a2: -6.25, b: 0.2729}}
    - {a1: 0, a2: -8.125, b: 0.32748, lambda: 1, k_e: 20, alpha: [0.6, 0.4], T_from_masters_s: [0.2, 0.3],
       analysis_plant: {a1: 0, a2: -6.25, b: 0.2729}}
  p: [2, 4]
  q: [2, 10]
  condition: per_block
  delay_model: discarded
  solution:
    initial_guess:                   # Eq (12.29), refined to the exact root
      {k_m1: -4.6967, k_m2: -2.4294, k_s1: -1.4661, k_s2: -9.4077,
       r_s1_1: -4.6281, r_s1_2: 0.3438, r_s2_1: 10.8245, r_s2_2: 9.7045,
       G_s1_1: 0.6813, G_s1_2: 0.1947, G_s2_1: 0.5840, G_s2_2: 0.2595}

nodes:
  operator1:
    device: {type: constant_force, force_N: 0.5}
    force: {from: sensor}
  operator2:
    device: {type: constant_force, force_N: 0.5}
    force: {from: sensor}
  master1:
    device: {type: linear_joint_sim, plant: {a1: 0, a2: -7.1429, b: 0.2656}}
  master2:
    device: {type: linear_joint_sim, plant: {a1: 0, a2: -7.1429, b: 0.2656}}
  slave1:
    device: {type: linear_joint_sim, plant: {a1: 0, a2: -6.25, b: 0.2729},
             environment: {type: spring_damper, k_e: 20},
             disturbance: {type: step, value: 1.0, at_s: 10}}
  slave2:
    device: {type: linear_joint_sim, plant: {a1: 0, a2: -6.25, b: 0.2729},
             environment: {type: spring_damper, k_e: 20}}

output: {dir: runs/ch12_2x2}
