# Malformed trial file for tests/unit/test_bad_config_corpus.cpp: a double quote that is not closed: the string runs to the end of the file, which yaml-cpp accepts; the loader refuses it there, naming where the quote began.
# Made from config/ch6_delay.yaml by that one change; the loader must refuse it as declared below.
# expect: key=none line=36 message="while scanning a quoted scalar started at line 9, column 7: found the end of the file"
# Thesis Ch 6, Sec 6.2: bilateral composite state convergence with a constant delay
# T = 0.5 s (Theorem 6.2 / Appendix A). Virtual plants of Eq (6.44), stiffer environment
# k_e = 50 N·m/rad, p = 1.7, q = 4, constant 1 N operator force. Gains: Eq (6.47).
# Reproduces Figs 6.7/6.8. The design's spurious root k_m = k_s = 1/T is discarded.
trial:
  id: "ch6_delay
  architecture: csc_bilateral
  duration_s: 20
  rate_hz: 1000

design:
  master: {a1: 0, a2: -7.1429, b: 0.2656}
  slave: {a1: 0, a2: -6.25, b: 0.2729}
  environment: {k_e: 50, b_e: 0}
  k_f: 1
  lambda_m: 1
  lambda_s: 1
  T_s: 0.5          # design delay; the links inject the same delay both ways by default
  p: 1.7
  q: 4

nodes:
  operator:
    device: {type: constant_force, force_N: 1.0}
    force: {from: sensor}
  master:
    device: {type: linear_joint_sim, plant: nominal}
  slave:
    device:
      type: linear_joint_sim
      plant: nominal
      environment: {type: spring_damper, k_e: 50, b_e: 0}
