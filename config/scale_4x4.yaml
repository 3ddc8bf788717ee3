# Scale trial (not a thesis experiment): the Ch 11 generalized CSC with k = l = 4, i.e. 12 nodes
# (4 operators, 4 masters, 4 slaves) at 1 kHz, to measure what one machine holds (CPU, overruns,
# latency). Plants of Sec 11.3, soft environments k_e = 20 N·m/rad, k_f = 0.1 on every link,
# each slave weighting the masters differently (rows of α sum to 1), 0.1–0.3 s per link.
# Gains: the solver's choice (stable first, then smallest gain norm), delays discarded.
#   csc-design config/scale_4x4.yaml     csc-sim config/scale_4x4.yaml
#   csc-launch config/scale_4x4.yaml     (all 12 nodes in one process: runtime.processes below)
#   bench/scale_trial                    (the three layouts side by side, as a table)
# Measured on the 2-core CI VM (Fast DDS, loopback). One process per node
# (--set runtime.processes=per_node): the loops hold their rate (999 Hz, 0.1 % overruns) but
# the 56 streams of 1 kHz samples take 1.9 of the 2 cores and delivery falls behind by seconds,
# so the nodes declare their peers lost and ramp to zero (exit 5), with or without shared
# memory; it runs clean only at trial.rate_hz=500 (1.6 cores). All nodes in one process, one
# participant with intraprocess delivery and a SCHED_FIFO sender thread: 1.1 cores, every node
# exit 0, input latency p50 0.5 ms, p99 2.3 ms, overruns 0.09 %.
trial:
  id: scale_4x4
  architecture: csc_multilateral
  duration_s: 20
  rate_hz: 1000

design:
  masters:                       # node names master1..4; k_f, T per slave 1..4
    - {a1: 0, a2: -7.1429, b: 0.2656, lambda: 1, k_f: 0.1, T_from_slaves_s: [0.1, 0.2, 0.2, 0.3]}
    - {a1: 0, a2: -7.1429, b: 0.2656, lambda: 1, k_f: 0.1, T_from_slaves_s: [0.2, 0.1, 0.3, 0.2]}
    - {a1: 0, a2: -7.1429, b: 0.2656, lambda: 1, k_f: 0.1, T_from_slaves_s: [0.2, 0.3, 0.1, 0.2]}
    - {a1: 0, a2: -7.1429, b: 0.2656, lambda: 1, k_f: 0.1, T_from_slaves_s: [0.3, 0.2, 0.2, 0.1]}
  slaves:                        # alpha, T per master 1..4
    - {a1: 0, a2: -6.25, b: 0.2729, lambda: 1, k_e: 20, alpha: [0.4, 0.3, 0.2, 0.1], T_from_masters_s: [0.1, 0.2, 0.2, 0.3]}
    - {a1: 0, a2: -6.25, b: 0.2729, lambda: 1, k_e: 20, alpha: [0.1, 0.4, 0.3, 0.2], T_from_masters_s: [0.2, 0.1, 0.3, 0.2]}
    - {a1: 0, a2: -6.25, b: 0.2729, lambda: 1, k_e: 20, alpha: [0.2, 0.1, 0.4, 0.3], T_from_masters_s: [0.2, 0.3, 0.1, 0.2]}
    - {a1: 0, a2: -6.25, b: 0.2729, lambda: 1, k_e: 20, alpha: [0.3, 0.2, 0.1, 0.4], T_from_masters_s: [0.3, 0.2, 0.2, 0.1]}
  p: [2, 4, 6, 10]
  q: [4, 6, 8, 10]
  condition: per_block
  delay_model: discarded

nodes:
  operator1:
    device: {type: constant_force, force_N: 1.0}
    force: {from: sensor}
  operator2:
    device: {type: constant_force, profile: {type: step, before_N: 0, after_N: 0.5, at_s: 5}}
    force: {from: sensor}
  operator3:
    device: {type: constant_force, profile: {type: step, before_N: 0, after_N: -0.5, at_s: 2}}
    force: {from: sensor}
  operator4:
    device: {type: constant_force, force_N: 0.25}
    force: {from: sensor}
  master1: {device: {type: linear_joint_sim, plant: nominal}}
  master2: {device: {type: linear_joint_sim, plant: nominal}}
  master3: {device: {type: linear_joint_sim, plant: nominal}}
  master4: {device: {type: linear_joint_sim, plant: nominal}}
  slave1: {device: {type: linear_joint_sim, plant: nominal, environment: {type: spring_damper, k_e: 20}}}
  slave2: {device: {type: linear_joint_sim, plant: nominal, environment: {type: spring_damper, k_e: 20}}}
  slave3: {device: {type: linear_joint_sim, plant: nominal, environment: {type: spring_damper, k_e: 20}}}
  slave4: {device: {type: linear_joint_sim, plant: nominal, environment: {type: spring_damper, k_e: 20}}}

runtime:
  processes: per_host   # the 12 nodes share one process and one DDS participant
  sender_priority: 70   # its one sender thread carries all 56 streams: SCHED_FIFO, below the loops (80)

output: {dir: runs/scale_4x4}
