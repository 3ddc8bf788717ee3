# The Ch 6 Qube trial of config/ch6_qube.yaml on REAL hardware: a Geomagic Touch on the
# operator's side (OpenHaptics HD API) and two Quanser Qube-Servo 2 (Quanser HIL API) as master
# and slave, each node paced by its device's own servo loop (loop_clock: device: the HD
# scheduler callback, the Qubes' HIL tasks on their hardware clocks). Gains and delays are those
# of ch6_qube.yaml (Eq 6.47-style design from the nominal Qube model Eq 12.32).
#
# NOT TESTED ON HARDWARE: the drivers are tested against fake vendor libraries only
# (tests/fake_vendor/, README "Vendor drivers"). Before a first run: check the Touch's axis and
# sign (axis, invert), the joint offset, the force and voltage limits and the watchdogs below,
# and keep a hand on the amplifiers' power. Needs libHD.so and libhil.so on the dynamic
# linker's path (or `library:` paths); without them each node stops before the trial (exit 7).
#
#   csc-launch config/ch6_qube_hardware.yaml          # all three nodes on this machine
#   csc-sim config/ch6_qube.yaml                      # the same trial, simulated, to compare
#
# The virtual environment of the simulated slave (k_e = 1 V/rad) is the real disk's contact here:
# design.environment should be the measured one.
trial:
  id: ch6_qube_hardware
  architecture: csc_bilateral
  duration_s: 20
  rate_hz: 1000

design:
  master: {a1: 0, a2: -6.67, b: 149.34}   # nominal Qube-Servo 2 (Eq 12.32)
  slave: {a1: 0, a2: -6.67, b: 149.34}
  environment: {k_e: 1, b_e: 0}
  k_f: 0.1
  lambda_m: 1
  lambda_s: 1
  T_s: 0.1
  p: 4
  q: 10

runtime:
  overrun_policy: skip         # the vendors' ticks cannot be replayed (catch_up is refused)

nodes:
  operator:
    loop_clock: device         # the OpenHaptics scheduler callback paces this node
    device:
      type: plugin
      plugin: geomagic_touch
      axis: x                  # left-right on the Touch's base
      offset_m: 0.15           # the centre of the thesis' [0.1, 0.2] m operator range
      force_limit_N: 3.3
      command_timeout_s: 0.05  # the driver's watchdog: zero force after 50 ms without a command
    force: {from: position, k_op_N_per_m: 0.5, x0_m: 0}
  master:
    loop_clock: device         # the Qube's HIL task on hardware clock 0
    device:
      type: plugin
      plugin: quanser_qube_servo2
      card_identifier: "0"
      voltage_limit_V: 10
      clock_task: true
      command_timeout_s: 0.05  # the board's watchdog: 0 V and amplifier off
  slave:
    loop_clock: device
    device:
      type: plugin
      plugin: quanser_qube_servo2
      card_identifier: "1"
      voltage_limit_V: 10
      clock_task: true
      command_timeout_s: 0.05
