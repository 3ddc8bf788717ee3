// csc-teleop — the disturbance-observer TS-fuzzy state convergence architecture of thesis
// Ch 4 ("sc_fuzzy_ndob"): PDC regulators on the two-rule TS models of single links (Eq 4.14–
// 4.16, 4.21), the NDOB of Eq (4.18)/(4.20) on each side, and the state convergence coupling
// of Eq (4.17)/(4.19) with gains from the conditions Eq (4.22)–(4.28) (design/sc_fuzzy_ndob.hpp).
//
//   operator ──F_m──▶ master ──x_m = (x_m1, x_m2), F_m──▶ slave
//            ◀──F_r──        ◀──────x_s = (x_s1, x_s2)────
//
// Laws (nominal parameters J_n, B_n, m_n, l_n; h_i from Eq 4.16; d_ij = c_j + a_ij, Eq 4.21):
//   u_m = J_mn Σ_i h_i Σ_j d_mij x_mj + r_m1 x_s1(t−T) + r_m2 x_s2(t−T) + F_m − J_mn δ̂_m     (4.17)
//   u_s = J_sn Σ_i h_i Σ_j d_sij x_sj + r_s1 x_m1(t−T) + r_s2 x_m2(t−T) + g2 F_m(t−T) − J_sn δ̂_s
//         + k_e x_s1 + b_e x_s2                                                            (4.19)
// The last line compensates the NOMINAL environment, as the standard SC's K_s = [k_s1* + k_e,
// k_s2* + b_e] does (Sec 3.1); Ch 4 does not write it, but without it the design's slave
// closed loop (the environment-free c_s) would not hold on the nominal plant; any error in it
// is part of the slave's lumped disturbance δ_s, which the NDOB removes at rest anyway.
// The NDOB of each side works on the same nominal model the PDC cancels:
//   x2' = f_TS(x) + (u − F_e,nominal)/J_n + δ,   f_TS = −Σ h_i a_i1 x1 − a_2 x2
// (F_e,nominal = 0 on the master), so δ̂ → the lumped disturbance of Eq (4.3).
// Reflected force F_r = r_m1 x_s1(t−T) + r_m2 x_s2(t−T): what R_m feeds into u_m; the operator
// device renders −F_r (it opposes F_m), at rest F_r = k_f F_e.
#pragma once

#include <type_traits>

#include "control/architecture.hpp"
#include "control/architecture_kit.hpp"
#include "control/ndob.hpp"
#include "design/sc_fuzzy_ndob.hpp"
#include "model/fuzzy_ts_link.hpp"

namespace csc::control {

std::unique_ptr<Architecture> make_sc_fuzzy_ndob_architecture();

/// PDC part J_n Σ_i h_i(z) Σ_j d_ij x_j of Eq (4.17)/(4.19).
struct FuzzyPdc {
  model::FuzzyTsLink ts{};  ///< nominal two-rule TS model (memberships, drift)
  double J_n = 1.0;         ///< nominal inertia, kg·m²
  double d[2][2] = {{0, 0}, {0, 0}};  ///< implemental gains d[rule][state]

  double input(double x1, double x2) const noexcept {
    const double h = ts.h1(x1);
    return J_n * (h * (d[0][0] * x1 + d[0][1] * x2) + (1.0 - h) * (d[1][0] * x1 + d[1][1] * x2));
  }
};

/// Master law, Eq (4.17). Real-time: noexcept, allocation-free, trivially copyable.
struct FuzzyNdobMasterLaw {
  FuzzyPdc pdc{};
  double r_m1 = 0.0, r_m2 = 0.0;  ///< R_m = k_f [k_e, b_e]

  /// u_m for the state, the delayed slave state, the operator force and the NDOB estimate (rad/s²).
  double input(double x1, double x2, double xs1_d, double xs2_d, double F_m, double delta_hat) const noexcept {
    return pdc.input(x1, x2) + r_m1 * xs1_d + r_m2 * xs2_d + F_m - pdc.J_n * delta_hat;
  }
  /// F_r = R_m x_s(t − T).
  double reflected_force(double xs1_d, double xs2_d) const noexcept { return r_m1 * xs1_d + r_m2 * xs2_d; }
  /// The NDOB's nominal model: x2' = drift + input_rate(u) + δ.
  double drift(double x1, double x2) const noexcept { return pdc.ts.drift(x1, x2); }
  double input_rate(double /*x1*/, double /*x2*/, double u) const noexcept { return u * pdc.ts.inv_J; }
};

/// Slave law, Eq (4.19) with the nominal environment compensation. Real-time.
struct FuzzyNdobSlaveLaw {
  FuzzyPdc pdc{};
  double r_s1 = 0.0, r_s2 = 0.0, g2 = 0.0;
  double k_e = 0.0, b_e = 0.0;  ///< nominal environment

  double input(double x1, double x2, double xm1_d, double xm2_d, double F_m_d, double delta_hat) const noexcept {
    return pdc.input(x1, x2) + r_s1 * xm1_d + r_s2 * xm2_d + g2 * F_m_d - pdc.J_n * delta_hat +
           nominal_environment_force(x1, x2);
  }
  double nominal_environment_force(double x1, double x2) const noexcept { return k_e * x1 + b_e * x2; }
  double drift(double x1, double x2) const noexcept { return pdc.ts.drift(x1, x2); }
  /// (u − F_e,nominal) / J_n: the nominal environment belongs to the slave's nominal model.
  double input_rate(double x1, double x2, double u) const noexcept {
    return (u - nominal_environment_force(x1, x2)) * pdc.ts.inv_J;
  }
};

static_assert(std::is_trivially_copyable_v<FuzzyNdobMasterLaw>);
static_assert(std::is_trivially_copyable_v<FuzzyNdobSlaveLaw>);

/// Both laws of a design.
FuzzyNdobMasterLaw make_fuzzy_master_law(const design::ScFuzzyNdobParams& p, const design::ScFuzzyNdobGains& g,
                                         const design::FuzzyImplementalGains& d) noexcept;
FuzzyNdobSlaveLaw make_fuzzy_slave_law(const design::ScFuzzyNdobParams& p, const design::ScFuzzyNdobGains& g,
                                       const design::FuzzyImplementalGains& d) noexcept;

/// The observer of one side as it runs in a node: started at the first step (δ̂ = 0 there),
/// then advanced each period with the measured period length (design NDOB off: δ̂ ≡ 0).
struct NdobRunner {
  Ndob ndob{};
  bool enabled = true;
  bool started = false;
  double t_prev = 0.0, x2_prev = 0.0, f_prev = 0.0, gu_prev = 0.0;

  /// The unfiltered one-period estimate (x2 − x2_prev)/h − f_prev − g u_prev of the last
  /// update (the NDOB's input, i.e. the observer with λ → −∞): with exact sensors it is the
  /// lumped disturbance δ of Eq (4.3) averaged over the period, what Figs 4.5/4.6 compare
  /// δ̂ with. 0 before the second update. Computed whether or not the NDOB is enabled.
  double raw = 0.0;

  /// δ̂ at time t for the measured velocity x2 (0 when the NDOB is off).
  double update(double t_s, double x2) noexcept {
    const double h = t_s - t_prev;
    if (started && h > 0.0) raw = (x2 - x2_prev) / h - f_prev - gu_prev;
    if (!started) {
      if (enabled) ndob.reset(x2, 0.0);
      started = true;
    } else if (enabled) {
      ndob.advance(h, x2_prev, f_prev, gu_prev, x2);
    }
    return enabled ? ndob.estimate(x2) : 0.0;
  }
  /// What the nominal model says was applied from t on (f and g u held over the period).
  void applied(double t_s, double x2, double f, double g_u) noexcept {
    t_prev = t_s;
    x2_prev = x2;
    f_prev = f;
    gu_prev = g_u;
  }
};

/// Master node law. Ports: in[0] operator force, in[1] slave state (x_s1, x_s2);
/// out[0] master state (x_m1, x_m2), out[1] operator force forwarded, out[2] reflected force.
class FuzzyNdobMasterNodeLaw final : public NodeLaw {
 public:
  FuzzyNdobMasterNodeLaw(const FuzzyNdobMasterLaw& law, bool ndob, double lambda) : law_(law) {
    obs_.enabled = ndob;
    obs_.ndob.lambda = lambda;
  }
  std::vector<std::string> record_columns() const override;
  void step(LawStep& io) noexcept override;

 private:
  FuzzyNdobMasterLaw law_;
  NdobRunner obs_;
};

/// Slave node law. Ports: in[0] master state (x_m1, x_m2), in[1] operator force (both
/// delayed); out[0] slave state (x_s1, x_s2).
class FuzzyNdobSlaveNodeLaw final : public NodeLaw {
 public:
  FuzzyNdobSlaveNodeLaw(const FuzzyNdobSlaveLaw& law, bool ndob, double lambda) : law_(law) {
    obs_.enabled = ndob;
    obs_.ndob.lambda = lambda;
  }
  std::vector<std::string> record_columns() const override;
  void step(LawStep& io) noexcept override;

 private:
  FuzzyNdobSlaveLaw law_;
  NdobRunner obs_;
};

/// The linear delayed loop of the runtime laws on the NOMINAL plants (pendulum links of the
/// nominal parameters, nominal environment, δ = 0), built by probing the law objects inside
/// the scheduling sector, where the PDC cancels m g l sin x1 exactly and the loop is linear.
/// State [x_m1, x_m2, x_s1, x_s2, ξ_m, ξ_s] (the last two only with the NDOB on):
///   v' = A0 v + A_ms v(t − T_ms) + A_sm v(t − T_sm) + B F_m + c.
struct FuzzyNdobLoop {
  design::DelaySystem system;
  Eigen::VectorXd B, c;
  double affinity_defect = 0.0;  ///< largest difference between probes at two amplitudes
};
FuzzyNdobLoop build_fuzzy_ndob_loop(const FuzzyNdobMasterLaw& m, const FuzzyNdobSlaveLaw& s,
                                    const model::FuzzyLinkParams& master_nominal,
                                    const model::FuzzyLinkParams& slave_nominal, bool ndob, double lambda_m,
                                    double lambda_s, double T_ms, double T_sm);

class ScFuzzyNdobArchitecture final : public Architecture {
 public:
  CSC_ARCHITECTURE_INTERFACE("sc_fuzzy_ndob");

  const design::ScFuzzyNdobParams& params() const noexcept { return params_; }
  const design::ScFuzzyNdobDesign& design() const noexcept { return design_; }

 private:
  design::ScFuzzyNdobParams params_;
  GivenGains<design::ScFuzzyNdobGains> given_;  ///< design.gains: used as they are, conditions not solved
  design::ScFuzzyNdobDesign design_;
};

}  // namespace csc::control
