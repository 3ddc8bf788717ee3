# Ch 6 delayed bilateral CSC (ch6_delay.yaml: Theorem 6.2, T = 0.5 s, Eq 6.47 gains) between
# two labs: the operator and the master at site a, the slave at site b, each lab behind its own
# NAT with one TCP port forwarded to the process of its nodes (network.profile: wan, Fast DDS
# over TCPv4, discovery through the server that site a's node process runs). One csc-launch per
# site, started in either order:
#   site a:  csc-launch config/ch6_two_sites.yaml --host a
#   site b:  csc-launch config/ch6_two_sites.yaml --host b
# The addresses are placeholders (documentation ranges): put each lab's own (interfaces: the
# host's address in its lab, public_address: the lab's NAT seen from outside) and forward
# listen_port (TCP) on each lab's NAT to that host. README "Trials between two sites".
trial:
  id: ch6_two_sites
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

network:
  backend: fastdds
  profile: wan

safety:
  # Across sites TCP repairs a lost segment by sending it again: a sample may arrive a few
  # hundred ms late, never lost. The design delay T_s = 0.5 s hides any lateness below it (a
  # sample becomes visible at its stamp + 0.5 s), so a sample is stale, and a silent peer lost,
  # only after 0.4 s (the LAN defaults, 0.05 s and 0.1 s, would stop the trial at each repair).
  max_latency_s: 0.4
  peer_timeout_s: 0.4

runtime:
  processes: per_host   # one process (one participant, one forwarded port) per site
  ready_timeout_s: 60   # the other lab may start later

nodes:
  operator:
    host: a
    device: {type: constant_force, force_N: 1.0}
    force: {from: sensor}
    network: &site_a
      interfaces: [192.168.10.20]       # this host's address in lab a
      wan:
        public_address: 198.51.100.10   # lab a's NAT, seen from lab b
        listen_port: 7410               # forwarded (TCP) by lab a's NAT to this host
        serve_discovery: true           # this site's node process runs the discovery server
        uplink_kbit_s: 10000            # lab a's uplink: csc-design warns when its streams need more
  master:
    host: a
    device: {type: linear_joint_sim, plant: nominal}
    network: *site_a
  slave:
    host: b
    device:
      type: linear_joint_sim
      plant: nominal
      environment: {type: spring_damper, k_e: 50, b_e: 0}
    network:
      interfaces: [192.168.20.30]       # this host's address in lab b
      wan:
        public_address: 203.0.113.20    # lab b's NAT, seen from lab a
        listen_port: 7420               # forwarded (TCP) by lab b's NAT to this host
        discovery_server: {address: 198.51.100.10, port: 7410}  # lab a's NAT and port
        uplink_kbit_s: 10000            # lab b's uplink
