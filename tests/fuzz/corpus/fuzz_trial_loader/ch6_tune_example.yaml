# Thesis Ch 6, Sec 6.2, Fig 6.11: the bilateral CSC tuned by the ITAE criterion, Eq (6.51),
#   f = ∫ t (|x_m − x_s| + |F_m − F_e|) dt,
# on the comparison scenario of the thesis: plants of Eq (6.44), delay T = 100 ms both ways,
# environment k_e = 50 N·m/rad, a constant 1 N operator force. The thesis tuned the raw gains
# with a genetic algorithm (population 50) and printed G2 = 0.5377, k_m = -10.9353,
# k_s = -7.4588, r_s = 0.4489, r_m = -8.8197; here NLopt does the job, either on the free
# design choices (the gains then solve Theorem 6.2's conditions) or on the raw gains:
#   csc-tune config/ch6_tune_example.yaml --param design.p=0.5:5 --param design.q=1:20
#   csc-tune config/ch6_tune_example.yaml --gains --param design.gains.r_m=-40:60 \
#            --algorithm isres --max-evals 400 --seed 1
#   csc-sim runs/ch6_tune_example/tuned.yaml
# Untuned starting point: p = 1.7, q = 4 (as in ch6_delay.yaml).
trial:
  id: ch6_tune_example
  architecture: csc_bilateral
  duration_s: 10
  rate_hz: 1000

design:
  master: {a1: 0, a2: -7.1429, b: 0.2656}   # Eq (6.44)
  slave: {a1: 0, a2: -6.25, b: 0.2729}
  environment: {k_e: 50, b_e: 0}
  k_f: 1
  lambda_m: 1
  lambda_s: 1
  T_s: 0.1          # design delay; the links inject the same delay both ways by default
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
