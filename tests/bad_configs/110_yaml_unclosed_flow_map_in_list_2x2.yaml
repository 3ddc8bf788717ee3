# Malformed trial file for tests/unit/test_bad_config_corpus.cpp: a flow map in a list whose closing brace is missing: the next item's dash is where yaml-cpp notices, the error also names where the '{' began.
# Made from config/ch11_2x2.yaml by that one change; the loader must refuse it as declared below.
# expect: key=none line=27 message="while parsing a flow mapping started at line 26, column 7"
# Thesis Ch 11, Sec 11.3, Figs 11.2/11.3: generalized composite state convergence, two masters
# and two slaves (k = l = 2). Plants of Sec 11.3 (those of Eq 6.44), soft environments
# k_e = 20 N·m/rad, all force-feedback gains k_f = 0.1, authority factors α_s1 = (0.7, 0.3),
# α_s2 = (0.6, 0.4), poles p = 2, 10 and q = 4, 10. The gains are designed with the delays
# discarded (as the thesis does) and are those of Eq (11.20) (one of the 4 real solutions of
# the per-block conditions, selected by the printed set as initial guess); the channels delay
# by T_mi^i = 0.1 s, T_si^i = 0.3 s, T_mi^j = T_si^j = 0.2 s (i ≠ j), the delays of Appendix B
# (their Taylor-delayed Ã is Eq B.2; the LMI of Eq B.1 certifies it).
# The thesis does not state the operators' forces: operator1 pushes 1 N from t = 0, operator2
# 0.5 N from t = 5 s. Each slave tracks s_s,ref = α s_m and x_s → λ_s⁻¹ α λ_m x_m.
#   csc-design config/ch11_2x2.yaml     csc-sim config/ch11_2x2.yaml
trial:
  id: ch11_2x2
  architecture: csc_multilateral
  duration_s: 20
  rate_hz: 1000

design:
  masters:                       # node names master1, master2; k_f, T per slave 1, 2
    - {a1: 0, a2: -7.1429, b: 0.2656, lambda: 1, k_f: 0.1, T_from_slaves_s: [0.1, 0.2]}
    - {a1: 0, a2: -7.1429, b: 0.2656, lambda: 1, k_f: 0.1, T_from_slaves_s: [0.2, 0.1]}
  slaves:                        # alpha, T per master 1, 2
    - {a1: 0, a2: -6.25, b: 0.2729, lambda: 1, k_e: 20, alpha: [0.7, 0.3], T_from_masters_s: [0.3, 0.2]
    - {a1: 0, a2: -6.25, b: 0.2729, lambda: 1, k_e: 20, alpha: [0.6, 0.4], T_from_masters_s: [0.2, 0.3]}
  p: [2, 10]
  q: [4, 10]
  condition: per_block
  delay_model: discarded
  solution:
    initial_guess:               # Eq (11.20), refined to the exact root
      {k_m1: -10.6583, k_m2: -2.4041, k_s1: -3.5162, k_s2: -9.4214,
       r_s1_1: -15.7894, r_s1_2: 2.5851, r_s2_1: -0.1891, r_s2_2: 11.6481,
       G_s1_1: 0.6813, G_s1_2: 0.2920, G_s2_1: 0.5840, G_s2_2: 0.3893}

nodes:
  operator1:
    device: {type: constant_force, force_N: 1.0}
    force: {from: sensor}
  operator2:
    device: {type: constant_force, profile: {type: step, before_N: 0, after_N: 0.5, at_s: 5}}
    force: {from: sensor}
  master1:
    device: {type: linear_joint_sim, plant: nominal}
  master2:
    device: {type: linear_joint_sim, plant: nominal}
  slave1:
    device: {type: linear_joint_sim, plant: nominal, environment: {type: spring_damper, k_e: 20}}
  slave2:
    device: {type: linear_joint_sim, plant: nominal, environment: {type: spring_damper, k_e: 20}}

output: {dir: runs/ch11_2x2}
