# Thesis Ch 12, Sec 12.3, Figs 12.7-12.10: the disturbance-observer composite state
# convergence architecture on three simulated Quanser Qube-Servo 2 units forming a 1 × 2
# system (one master, two slaves). Design and observers on the NOMINAL model of Eq (12.32),
# θ'' = −6.67 θ' + 149.34 V, for all three; the simulated units have other ACTUAL parameters
# (about ±10 %), ±10 V amplifier saturation and a 2048 count/rev encoder (the laws use only the
# encoder angle: the observers estimate velocity and the lumped uncertainty). Soft virtual
# environments k_e = 1 V/rad on both slave disks, delays master ↔ slave1 0.1 s and master ↔
# slave2 0.2 s (both ways), poles p = 27.4, q = (10, 40), observer poles all at −30 (Eq 12.34:
# L = [0.0083 0.2144 2.70] × 10⁴). The design includes the per-link Taylor delays (the thesis
# solves the conditions with these delays). Ch 12 states neither k_f nor α: k_f = 0.1 (as
# config/ch6_qube.yaml), α = 1 (each slave follows the master). Eq (12.33) is withheld; the
# gains are computed (csc-design prints them). The operator moves the master disk through a
# simulated Touch (k_op = 0.5 V/m, as config/ch6_qube.yaml); "forces" are input-equivalent volts.
#   csc-design config/ch12_1x2_qube.yaml     csc-sim config/ch12_1x2_qube.yaml
trial:
  id: ch12_1x2_qube
  architecture: csc_multilateral_dob
  duration_s: 40
  rate_hz: 1000

design:
  observer_poly: [90, 2700, 27000]   # (s + 30)^3
  masters:
    - {a1: 0, a2: -6.67, b: 149.34, lambda: 1, k_f: 0.1, T_from_slaves_s: [0.1, 0.2],
       analysis_plant: {a1: 0, a2: -7.3, b: 138.0}}
  slaves:
    - {a1: 0, a2: -6.67, b: 149.34, lambda: 1, k_e: 1, alpha: 1, T_from_masters_s: 0.1,
       analysis_plant: {a1: 0, a2: -6.1, b: 161.0}}
    - {a1: 0, a2: -6.67, b: 149.34, lambda: 1, k_e: 1, alpha: 1, T_from_masters_s: 0.2,
       analysis_plant: {a1: 0, a2: -7.0, b: 142.0}}
  p: [27.4]
  q: [10, 40]
  condition: per_block
  delay_model: taylor

nodes:
  operator1:
    device:
      type: omni_sim
      range: [0.1, 0.2]
      intent: {type: sine, center_m: 0.15, amplitude_m: 0.045, frequency_Hz: 0.05, phase_rad: -1.5708}
    force: {from: position, k_op_N_per_m: 0.5, x0_m: 0}
  master1:
    device:
      type: qube_servo2_sim
      actual: {a2: -7.3, b: 138.0}       # slower and weaker than nominal
  slave1:
    device:
      type: qube_servo2_sim
      actual: {a2: -6.1, b: 161.0}       # faster and stronger
      environment: {type: spring_damper, k_e: 1, b_e: 0}
  slave2:
    device:
      type: qube_servo2_sim
      actual: {a2: -7.0, b: 142.0}
      environment: {type: spring_damper, k_e: 1, b_e: 0}

output: {dir: runs/ch12_1x2_qube}
