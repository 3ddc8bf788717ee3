# config/ch6_delay.yaml with the slave's plant in another process behind UDP (device type
# udp_bridge), the way a Quanser/QUARC or Simulink rig with stream blocks is attached
# (Sec 12.3). Start the plant first — here csc-udp-peer running the slave device of the
# unchanged trial — then the nodes:
#   build/nodes/csc-udp-peer config/ch6_delay.yaml slave --listen 127.0.0.1:25000 --send-to 127.0.0.1:25001 &
#   build/nodes/csc-launch config/ch6_delay_udp_slave.yaml
# Expect the results of ch6_delay.yaml (x_s1 → 0.02044). Not for csc-sim (a peer runs on the
# wall clock). Stop the peer with Ctrl-C afterwards; it zeroes its output by itself 0.1 s after
# the last command.
trial:
  id: ch6_delay_udp_slave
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
    device:                          # the plant (with its k_e = 50 spring) lives in the peer
      type: udp_bridge
      local: "127.0.0.1:25001"       # states arrive here
      remote: "127.0.0.1:25000"      # commands go there
      dof: 1
      unit: torque_Nm
      command_limit: 1e6             # the virtual plant's input limit (linear_joint_sim default)
      position_unit: rad
      force_sensor: true             # the peer's force channel carries F_e (the spring's force)
      byte_order: little
      timeout_s: 0.1
      connect_timeout_s: 5
