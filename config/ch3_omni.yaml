# Thesis Ch 3, Sec 3.4: the semi-real-time experiment of Figs 3.9-3.11, with the Geomagic
# Touch simulated (omni_sim: the device held by a hand following an intent). The operator
# moves the stylus along x between the cardboard marks '2' and '8' (x_op in [0.1, 0.2] m);
# F_m(t) = k_op (x_op(t) − x_0) with k_op = 5 N/m, x_0 = 0 (Table 3.1), and the reflected
# force is rendered back on the device. Everything else as config/ch3_sim.yaml: nonlinear
# plants of Eq (3.20)/(3.22), design model Eq (3.21), gains Eq (3.24), T = 0.2 s,
# k_e = 20 N·m/rad, b_e = 0.1 N·m·s/rad, k_f = 1.
trial:
  id: ch3_omni
  architecture: sc_eso
  duration_s: 20
  rate_hz: 1000

design:
  master: {a: [0, 0], b: 1}
  slave:  {a: [0, 0], b: 1}
  environment: {k_e: 20, b_e: 0.1}
  k_f: 1
  T_s: 0.2
  slave_poly: [1, 15, 20]
  error_poly: [1, 16, 64]
  observer:
    master_poly: [1, 90, 2700, 27000]
    slave_poly: [1, 90, 2700, 27000]
    slave_input: sensor
  analysis_plants:
    master: {a: [-1.0, -7.1429], b: 0.2656}
    slave:  {a: [-0.5, -6.25],   b: 0.2729}

nodes:
  operator:
    device:
      type: omni_sim
      range: [0.1, 0.2]           # marks '2' to '8' (Figs 3.7/3.8)
      intent:                     # slow sweeps back and forth over the range
        type: sine
        center_m: 0.15
        amplitude_m: 0.045
        frequency_Hz: 0.1
        phase_rad: -1.5708        # start at the low end
    force: {from: position, k_op_N_per_m: 5, x0_m: 0}
  master:
    device:
      type: linear_joint_sim
      plant: {a1: 0, a2: -7.1429, b: 0.2656}
      nonlinear: {c_sin: -1.0}
  slave:
    device:
      type: linear_joint_sim
      plant: {a1: 0, a2: -6.25, b: 0.2729}
      nonlinear: {c_sin: -0.5}
      environment: {type: spring_damper, k_e: 20, b_e: 0.1}

links:
  master_to_slave: {delay: {type: constant, T_s: 0.2}}
  slave_to_master: {delay: {type: constant, T_s: 0.2}}

safety:
  peer_timeout_s: 0.1
  ramp_down_s: 0.2
