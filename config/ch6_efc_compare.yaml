# Thesis Ch 6, Sec 6.2 "Comparative study", Fig 6.11: the error-force-compensated (EFC)
# three-channel scheme of Eq (6.49)/(6.50) on the plants of Eq (6.44), T = 0.1 s both ways,
# k_e = 50 N·m/rad, constant operator force 1 N, with the parameters the thesis' genetic
# algorithm found (ITAE, Eq 6.51): ξ_m = 0.3855, ξ_s = 0.983, ω_m = 0.0348, ω_s = 3.0386,
# C6 = 0, C2 = 1 (C5 = −1). J = 1/b of each plant.
#
# The CSC side of Fig 6.11 is csc_bilateral with the GA gains printed in the same paragraph
# (G2 = 0.5377, k_m = −10.9353, k_s = −7.4588, r_s = 0.4489, r_m = −8.8197). Compare the two
# (position and force errors side by side, ITAE of each):
#   csc-compare config/ch6_delay.yaml config/ch6_efc_compare.yaml \
#     --set-csc trial.id=ch6_csc_ga --set-csc trial.duration_s=10 --set-csc design.T_s=0.1 \
#     --set-csc 'design.gains={G2: 0.5377, k_m: -10.9353, k_s: -7.4588, r_s: 0.4489, r_m: -8.8197}'
trial:
  id: ch6_efc_compare
  architecture: efc
  duration_s: 10
  rate_hz: 1000

design:
  master: {a1: 0, a2: -7.1429, b: 0.2656}
  slave: {a1: 0, a2: -6.25, b: 0.2729}
  environment: {k_e: 50, b_e: 0}
  T_s: 0.1
  xi_m: 0.3855
  xi_s: 0.983
  omega_m_rad_s: 0.0348
  omega_s_rad_s: 3.0386
  C6: 0
  C2: 1
  derivative_filter_rad_s: 200   # the s of C1, C4 as N s/(s + N)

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
