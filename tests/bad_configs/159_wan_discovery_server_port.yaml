# Malformed trial file for tests/unit/test_bad_config_corpus.cpp: a discovery server without its port.
# Made from config/ch6_every_option.yaml by that change; the loader must refuse it as declared below.
# expect: key=network.wan.discovery_server.port line=57 message="port"
# Every optional section of a trial file written out, on the Ch 6 delayed scenario of
# ch6_delay.yaml (Theorem 6.2, T = 0.5 s, Eq 6.47 gains): what a lab's trial file looks like
# when it names its deployment. The values are the defaults except where a comment says
# otherwise; docs/config-reference.md lists every key (it is generated from this file and the
# other scenarios). The master → slave link adds 1 ms uniform jitter and 1 % sample loss to
# the design delay, which the CSC loop rides through (the stability report uses the maximum).
#   csc-sim config/ch6_every_option.yaml          csc-launch config/ch6_every_option.yaml
trial:
  id: ch6_every_option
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
  T_s: 0.5
  p: 1.7
  q: 4

links:
  master_to_slave:                # not a default: jitter and loss on top of T = 0.5 s
    delay:
      type: constant
      T_s: 0.5
      jitter: {type: uniform, half_width_s: 0.001}
      loss: {probability: 0.01}
      seed: 7
  slave_to_master:
    delay: {type: constant, T_s: 0.5}

safety:
  peer_timeout_s: 0.1             # no sample from a peer for this long: safe state
  ramp_down_s: 0.2                # command ramped to zero over this
  reengage: true                  # a peer that comes back is re-engaged ...
  reengage_hold_s: 0.25           # ... once its samples have flowed this long ...
  reengage_ramp_s: 1.0            # ... by ramping the coupling in over this
  allow_unstable_design: false
  delay_guard: {band_s: 0.1, hold_s: 0.1, action: safe_state, max_redesigns: 3}  # outside design ± band: safe state (or redesign)

network:
  backend: fastdds
  domain: 0
  partition: csc-ch6_every_option
  interfaces: [127.0.0.1]
  profile: wan
  wan:
    public_address: 198.51.100.10
    listen_port: 7410
    discovery_server: {address: 198.51.100.10}

runtime:
  lock_memory: true
  sched_fifo: true
  priority: 80
  cpu: -1
  overrun_policy: skip
  max_consecutive_overruns: 50    # loop watchdog: stop safely after 50 overruns in a row (0: never)
  stagger_loops: true
  start_delay_s: 0.5
  ready_timeout_s: 20
  processes: per_node
  sender_priority: 0

output: {dir: runs/ch6_every_option}

nodes:
  operator:
    host: ""                      # a name per machine for csc-launch --host; "" = any
    device: {type: constant_force, force_N: 1.0}
    force: {from: sensor}
  master:
    device: {type: linear_joint_sim, plant: nominal}
    limits: {velocity: 20, position_min: -3.2, position_max: 3.2}  # rad/s, rad: safe state beyond
  slave:
    process: ""                   # a name shared by the nodes that run in one process
    inject_busy: {from_s: 1.0, for_s: 0.5, extra_us: 0}  # fault injection (0 = off): extra_us ≥ 1000 overruns every tick
    inject_faults: {from_s: 1.0, for_s: 0.5, nonfinite: 0, reorder: 0, duplicate: 0, seed: 1}  # sent-sample faults (0 = off)
    network: {backend: fastdds}   # a node may override any key of network:
    device:
      type: linear_joint_sim
      plant: nominal
      environment: {type: spring_damper, k_e: 50, b_e: 0}
