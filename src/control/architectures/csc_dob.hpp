// csc-teleop — the disturbance-observer three-channel composite state convergence
// architecture of thesis Ch 9 ("csc_dob"): extended state observers on both sides, composites
// from their estimates, laws Eq (9.9)/(9.10), design Eq (9.19)-(9.21) (design/csc_dob.hpp).
//
//   operator ──F_m──▶ master ──s_m, F_m──▶ slave        s_z = x̂_z2 + λ_z x̂_z1
//            ◀──F_r──        ◀────s_s─────              F_r = r_m s_s(t − T)
//
// Design keys (`design:`):
//   master, slave: {a1 (0), a2, b}   plant x2' = a1 x1 + a2 x2 + b u. b is the nominal input
//       gain the observer and law use (Eq 9.3); a1, a2 are only the linear part of f_z for
//       the stability analysis and for devices with `plant: nominal`. For Eq (9.25),
//       f_z = −a_z1 x1 sin x1 − a_z2 x2: a2 = −a_z2 and the device's nonlinear.c_xsin = −a_z1
//       (the analysis linearises at rest, where x1 sin x1 has zero slope).
//   environment: {k_e, b_e (0)}      nominal environment: r_m = k_f k_e; the analysis' F_e
//   k_f, lambda_m (1), lambda_s (1), T_s, p (number or `full_reflection`), q
//   observer: {master_poly: [w2, w1, w0], slave_poly: [r2, r1, r0]}  (Eq 9.21; default
//       [90, 2700, 27000] = (s + 30)³, Eq 9.26)
//   gains: {G2, k_m, k_s, r_s, r_m (k_f k_e), l_m1, l_m2, l_m3, l_s1, l_s2, l_s3}
//       (optional, explicit: the conditions are then not solved; l_* default from the polys)
//
// The lumped disturbance each observer estimates is everything in x_z2' except b_z u_z with
// the NOMINAL b_z: f_z, the environment force −b_s F_e on the slave, (b_actual − b_z) u_z and
// injected disturbances. The slave law therefore has no explicit environment compensation.
#pragma once

#include <array>
#include <memory>
#include <type_traits>

#include <Eigen/Dense>

#include "control/architecture.hpp"
#include "control/architecture_kit.hpp"
#include "control/architectures/csc_dob_observer.hpp"
#include "design/csc_dob.hpp"
#include "design/delay_system.hpp"

namespace csc::control {

/// Master law Eq (9.9) on the observer estimate x̂ = (x̂1, x̂2, d̂):
///   u_m = (1/b_m)(−d̂_m − λ_m x̂_m2 + k_m s_m) + r_m s_s(t − T) + F_m.
struct CscDobMasterLaw {
  double lambda = 1.0, k_m = 0.0, r_m = 0.0, inv_b = 1.0;
  double composite(const std::array<double, 3>& xh) const noexcept { return xh[1] + lambda * xh[0]; }
  double input(const std::array<double, 3>& xh, double s_s_delayed, double F_m) const noexcept {
    return inv_b * (-xh[2] - lambda * xh[1] + k_m * composite(xh)) + r_m * s_s_delayed + F_m;
  }
  /// F_r = r_m s_s(t − T): the operator's device renders −F_r. At rest F_r = k_f λ_s F_e.
  double reflected_force(double s_s_delayed) const noexcept { return r_m * s_s_delayed; }
};

/// Slave law Eq (9.10): u_s = (1/b_s)(−d̂_s − λ_s x̂_s2 + k_s s_s) + r_s s_m(t − T) + G2 F_m(t − T).
struct CscDobSlaveLaw {
  double lambda = 1.0, k_s = 0.0, r_s = 0.0, G2 = 0.0, inv_b = 1.0;
  double composite(const std::array<double, 3>& xh) const noexcept { return xh[1] + lambda * xh[0]; }
  double input(const std::array<double, 3>& xh, double s_m_delayed, double F_m_delayed) const noexcept {
    return inv_b * (-xh[2] - lambda * xh[1] + k_s * composite(xh)) + r_s * s_m_delayed + G2 * F_m_delayed;
  }
};

static_assert(std::is_trivially_copyable_v<CscDobMasterLaw>);
static_assert(std::is_trivially_copyable_v<CscDobSlaveLaw>);

CscDobMasterLaw make_csc_dob_master_law(const design::CscDobParams& P, const design::CscDobGains& g) noexcept;
CscDobSlaveLaw make_csc_dob_slave_law(const design::CscDobParams& P, const design::CscDobGains& g) noexcept;
CscDobObserver make_csc_dob_master_observer(const design::CscDobParams& P, const design::CscDobGains& g) noexcept;
CscDobObserver make_csc_dob_slave_observer(const design::CscDobParams& P, const design::CscDobGains& g) noexcept;

/// The linear delayed closed loop of plants, observers and laws, assembled by probing the law
/// and observer objects (probe_affine) — independent of the design equations. State
/// (x_m1, x_m2, x̂_m1, x̂_m2, d̂_m, x_s1, x_s2, x̂_s1, x̂_s2, d̂_s):
///   x' = A0 x + A_ms x(t − T_ms) + A_sm x(t − T_sm) + B F_m + c
/// with linear plants x2' = a1 x1 + a2 x2 + b (u − F_e), F_e = k_e x_s1 + b_e x_s2 on the slave
/// (the observers use the continuous Eq 9.6 their discrete update integrates).
struct CscDobLoop {
  design::DelaySystem system;  ///< A0; delayed = {A_ms at T_ms, A_sm at T_sm}
  Eigen::VectorXd B, c;
};
CscDobLoop build_csc_dob_loop(const CscDobMasterLaw& ml, const CscDobObserver& mo, const CscDobSlaveLaw& sl,
                              const CscDobObserver& so, const model::JointModel& master_plant,
                              const model::JointModel& slave_plant, double k_e, double b_e, double T_ms, double T_sm);

class CscDobArchitecture final : public Architecture {
 public:
  CSC_ARCHITECTURE_INTERFACE("csc_dob");

  const design::CscDobParams& params() const noexcept { return params_; }
  const design::CscDobDesign& design() const noexcept { return design_; }

 private:
  design::CscDobParams params_;
  bool p_full_reflection_ = false;
  GivenGains<design::CscDobGains> given_;  ///< design.gains: used as they are, conditions not solved
  design::CscDobDesign design_;
};

/// Ports: in[0] operator force, in[1] slave composite (delayed); out[0] master composite,
/// out[1] operator force forwarded, out[2] reflected force.
class CscDobMasterNodeLaw final : public NodeLaw {
 public:
  CscDobMasterNodeLaw(const CscDobMasterLaw& law, const CscDobObserver& obs) : law_(law), obs_(obs) {}
  std::vector<std::string> record_columns() const override;
  void step(LawStep& io) noexcept override;

 private:
  CscDobMasterLaw law_;
  CscDobObserver obs_;
};

/// Ports: in[0] master composite, in[1] operator force (both delayed); out[0] slave composite.
class CscDobSlaveNodeLaw final : public NodeLaw {
 public:
  CscDobSlaveNodeLaw(const CscDobSlaveLaw& law, const CscDobObserver& obs) : law_(law), obs_(obs) {}
  std::vector<std::string> record_columns() const override;
  void step(LawStep& io) noexcept override;

 private:
  CscDobSlaveLaw law_;
  CscDobObserver obs_;
};

std::unique_ptr<Architecture> make_csc_dob_architecture();

}  // namespace csc::control
