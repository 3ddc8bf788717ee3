# Thesis Ch 5, Sec 5.4, Figs 5.13/5.14: the asymmetric 1 master x 2 slaves experiment
# (architecture sc_extended_dob) with two (here simulated) Quanser Qube-Servo 2 slaves and a
# virtual master. Nominal models Eq (5.25): master a2 = -8.671, b = 179.208; slaves a2 = -6.67,
# b = 149.34. Soft environment k_e = 1 N·m/rad (b_e = 0.1 in the device, Table 5.2), force
# feedback 0.1, unity authority factors, no delays in the design, p(s) = (s+5)^2,
# q(s) = (s+10)^4, observers (s+30)^3. The gains of Eq (5.26) are withheld in this copy of
# the thesis; the design computes them (2 real per-block solutions, the slaves' roles
# swapped; the rule keeps the first). Channels: T_m11 = T_s11 = 0.1 s, T_m12 = T_s21 = 0.2 s.
# The operator's force is a ramp profile (the thesis uses an Omni with K_op = 5); the Qube
# sims saturate at 10 V and measure velocity by a 30 rad/s derivative filter, as Sec 5.4 says.
#   csc-design config/ch5_qube_1x2.yaml     csc-sim config/ch5_qube_1x2.yaml
trial:
  id: ch5_qube_1x2
  architecture: sc_extended_dob
  duration_s: 20
  rate_hz: 1000

design:
  masters:
    - {a1: 0, a2: -8.671, b: 179.208, k_f: 0.1, T_from_slaves_s: [0.1, 0.2]}
  slaves:
    - {a1: 0, a2: -6.67, b: 149.34, k_e: 1, alpha: 1, T_from_masters_s: 0.1}
    - {a1: 0, a2: -6.67, b: 149.34, k_e: 1, alpha: 1, T_from_masters_s: 0.2}
  master_poly: [10, 25]
  error_poly: [40, 600, 4000, 10000]
  observer: {poly: [90, 2700, 27000]}

nodes:
  operator1:
    device: {type: constant_force, profile: {type: ramp, from_N: 0, to_N: 0.1, start_s: 1, duration_s: 4}}
    force: {from: sensor}
  master1:
    device: {type: linear_joint_sim, plant: nominal}
  slave1:
    device: {type: qube_servo2_sim, environment: {type: spring_damper, k_e: 1, b_e: 0.1}}
  slave2:
    device: {type: qube_servo2_sim, environment: {type: spring_damper, k_e: 1, b_e: 0.1}}

output: {dir: runs/ch5_qube_1x2}
