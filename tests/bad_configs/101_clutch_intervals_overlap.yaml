# Malformed trial file for tests/unit/test_bad_config_corpus.cpp: overlapping clutch intervals of the simulated Omni.
# Made from config/ch6_omni_clutch.yaml by that one change; the loader must refuse it as declared below.
# expect: key=nodes.operator.device.clutch_held[1] line=39 message="must not overlap"
# Thesis Ch 6, Sec 6.3 set-up (the demo trial config/ch6_omni.yaml) with the engagement
# lifecycle a real haptic station needs: the operator couples to the trial only while holding
# the stylus' deadman button, a clutch button lets the hand reposition without moving the
# slave, and every engagement, release and clutch is ramped (no force step on the hand or on
# the master). The simulated hand (a scripted operator) holds the stylus at 0.15 m, presses
# the deadman at 1 s, lets go at 4 s, presses again at 6 s, holds the clutch from 11 s to 13 s
# and meanwhile moves the stylus to 0.12 m (12 s). Expect (recordings operator.csv, slave.csv):
# engagement (operator column) ramps 0 → 1 over 0.5 s at 1 s and 6 s and 1 → 0 at 4 s; F_m and
# F_render are exactly 0 from 4.5 s to 6 s; F_m stays 0.75 N through the clutch although the
# hand moved 3 cm, and the slave does not follow the hand (without the clutch, F_m drops to
# 0.6 N and x_s1 falls by 0.15 N × x_s1/F).
trial:
  id: ch6_omni_clutch
  architecture: csc_bilateral
  duration_s: 16
  rate_hz: 1000

design:
  master: {a1: 0, a2: -7.1429, b: 0.2656}
  slave: {a1: 0, a2: -6.25, b: 0.2729}
  environment: {k_e: 10, b_e: 0.1}
  k_f: 1
  lambda_m: 1
  lambda_s: 1
  T_s: 0.5
  p: 1.15
  q: 6

nodes:
  operator:
    device:
      type: omni_sim
      range: [0.1, 0.2]
      intent: {type: steps, steps: [[0, 0.15], [12, 0.12]]}
      button_released: [[0, 1], [4, 6]]   # the deadman: let go before 1 s and from 4 s to 6 s
      clutch_held: [[11, 13], [12, 14]]
    force: {from: position, k_op_N_per_m: 5, x0_m: 0}
    engagement: {deadman: true, clutch: true, align: false, ramp_s: 0.5}
  master:
    device: {type: linear_joint_sim, plant: nominal}
  slave:
    device:
      type: linear_joint_sim
      plant: nominal
      environment: {type: spring_damper, k_e: 10, b_e: 0.1}

safety:
  peer_timeout_s: 0.1
  ramp_down_s: 0.2
