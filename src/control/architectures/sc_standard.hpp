// csc-teleop — the standard state convergence architecture ("sc_standard", thesis Sec 2.3 and
// Sec 3.1) for n-th order plants, with a constant delay: design keys, gains, report, and the
// three roles. The master sends its full state x_m and the operator force F_m, the slave its
// full state x_s (Composite streams whose n primary values are the states).
//
//   operator ──F_m──▶ master ──x_m, F_m──▶ slave
//            ◀──F_r──        ◀────x_s─────
//
// Laws (Sec 3.1; Eq 3.12/3.13 without observers):
//   u_m = K_m x_m + R_m x_s(t − T) + F_m,        F_r = R_m x_s(t − T) (= k_f F_e(t − T) on
//   u_s = K_s x_s + R_s x_m(t − T) + G_2 F_m(t − T)                   the nominal environment)
// Gains from design/sc_standard.hpp. The devices measure position and velocity, so the
// runtime runs plants of order n ≤ 2; csc-design handles any n.
//
// Design keys (`design:`):
//   master, slave: {a: [a_1, …, a_n], b}  x_n' = a_1 x_1 + … + a_n x_n + b u (Eq 6.1 signs;
//                  Eq 3.2 prints −a_z0 … −a_z(n−1)); for n = 2 also {a1, a2, b} as in Eq 6.1
//   environment: {k_e, b_e}  nominal F_e = k_e x_s1 + b_e x_s2 (in K_s and R_m, Sec 3.1)
//   k_f          R_m = k_f [k_e, b_e, 0, …]
//   T_s          design delay (0: Eq 2.4, > 0: Eq 2.5)
//   slave_poly | slave_poles    s^n + p_{n−1} s^{n−1} + … + p_0 as [1, p_{n−1}, …, p_0]
//                               (descending, monic) or its n real roots
//   error_poly | error_poles    likewise for q
//                               (exactly one of each pair; `null` counts as absent, so
//                               `--set design.error_poly=null --set design.error_poles=[-8,-8]`
//                               switches forms)
//   gains: {G2, K_m: [..], K_s: [..], R_s: [..], R_m: [..] (default k_f K_e)}  explicit
//                               gains: the conditions are then not solved
#pragma once

#include <array>
#include <functional>
#include <type_traits>

#include <Eigen/Dense>

#include "control/architecture.hpp"
#include "control/architecture_kit.hpp"
#include "design/delay_system.hpp"
#include "design/sc_standard.hpp"

namespace csc::config {
class Section;
}

namespace csc::control {

std::unique_ptr<Architecture> make_sc_standard_architecture();

/// Largest plant order the runtime SC laws hold.
inline constexpr int kScMaxOrder = 8;
using ScRow = std::array<double, kScMaxOrder>;

/// Master law u_m = K_m x_m + R_m x_s(t − T) + F_m. Real-time: noexcept, no allocation.
struct ScMasterLaw {
  int n = 0;
  ScRow K_m{}, R_m{};
  double input(const double* x_m, const double* x_s_delayed, double F_m) const noexcept {
    double u = F_m;
    for (int i = 0; i < n; ++i) u += K_m[static_cast<std::size_t>(i)] * x_m[i] + R_m[static_cast<std::size_t>(i)] * x_s_delayed[i];
    return u;
  }
  /// F_r = R_m x_s(t − T): the operator's device renders −F_r.
  double reflected_force(const double* x_s_delayed) const noexcept {
    double f = 0.0;
    for (int i = 0; i < n; ++i) f += R_m[static_cast<std::size_t>(i)] * x_s_delayed[i];
    return f;
  }
};

/// Slave law u_s = K_s x_s + R_s x_m(t − T) + G_2 F_m(t − T).
struct ScSlaveLaw {
  int n = 0;
  ScRow K_s{}, R_s{};
  double G2 = 0.0;
  double input(const double* x_s, const double* x_m_delayed, double F_m_delayed) const noexcept {
    double u = G2 * F_m_delayed;
    for (int i = 0; i < n; ++i) u += K_s[static_cast<std::size_t>(i)] * x_s[i] + R_s[static_cast<std::size_t>(i)] * x_m_delayed[i];
    return u;
  }
};

static_assert(std::is_trivially_copyable_v<ScMasterLaw>);
static_assert(std::is_trivially_copyable_v<ScSlaveLaw>);

ScMasterLaw make_sc_master_law(const design::ScGains& g);
ScSlaveLaw make_sc_slave_law(const design::ScGains& g);

// --- shared with sc_eso -----------------------------------------------------------------

/// `{a: [...], b}` or (order 2) `{a1, a2, b}`.
design::PhasePlant read_sc_plant(const config::Section& s);
/// `<base>_poly: [1, c_{d−1}, …, c_0]` or `<base>_poles: [r_1, …, r_d]` (real roots);
/// returns the ascending coefficients c_0..c_{d−1} of the monic polynomial of degree d.
Eigen::VectorXd read_sc_poly(const config::Section& s, const std::string& base, int degree, const char* doc);
/// Every key of the standard SC design (master, slave, environment, k_f, T_s, slave/error poly).
design::ScStandardParams read_sc_standard_params(const config::Section& d);
/// `gains:` {G2, K_m, K_s, R_s, R_m (optional)} for order n.
design::ScGains read_sc_gains(const config::Section& g, const design::ScStandardParams& P);
/// Report quantities G2, K_m1.., K_s1.., R_s1.., R_m1...
std::vector<Quantity> sc_gain_quantities(const design::ScGains& g);
/// Report parameters of the standard SC design.
std::vector<Quantity> sc_parameter_quantities(const design::ScStandardParams& P);
/// "%.17g" of every value, ':'-separated (canonical text).
std::string sc_canonical_numbers(const std::vector<double>& v);

/// A linear delayed loop built by probing an affine right-hand side
///   z' = f(z, z(t − T_ms), z(t − T_sm), F_m)
/// (exact for affine f): A0 = ∂f/∂z, A_ms, A_sm the delayed Jacobians, B = ∂f/∂F_m, c = f(0).
/// `scale` is the probe size (1: exact for affine f; small: the Jacobian at 0 of a piecewise
/// affine f such as a law with a boundary-layer saturation, exact inside the linear region).
struct ScProbedLoop {
  design::DelaySystem system;
  Eigen::VectorXd B, c;
};
using ScLoopRhs = std::function<Eigen::VectorXd(const Eigen::VectorXd& z, const Eigen::VectorXd& z_ms,
                                              const Eigen::VectorXd& z_sm, double F_m)>;
ScProbedLoop sc_probe_loop(const ScLoopRhs& f, int dim, double T_ms, double T_sm, double scale = 1.0);

/// Reads the state of a 1- or 2-state plant from the device (position, velocity).
inline void sc_read_state(const seam::DeviceState& d, int n, double* x) noexcept {
  x[0] = d.position[0];
  if (n >= 2) x[1] = d.velocity[0];
}

class ScStandardArchitecture final : public Architecture {
 public:
  CSC_ARCHITECTURE_INTERFACE("sc_standard");

  const design::ScStandardParams& params() const noexcept { return params_; }
  const design::ScStandardDesign& design() const noexcept { return design_; }

 private:
  design::ScStandardParams params_;
  GivenGains<design::ScGains> given_;  ///< design.gains: used as they are, conditions not solved
  design::ScStandardDesign design_;
  model::JointModel master_joint_{}, slave_joint_{};
};

/// Ports: in[0] operator force, in[1] slave state (n); out[0] master state (n), out[1]
/// operator force forwarded, out[2] reflected force.
CSC_NODE_LAW(ScMasterNodeLaw, ScMasterLaw);

/// Ports: in[0] master state (n), in[1] operator force (both delayed); out[0] slave state.
CSC_NODE_LAW(ScSlaveNodeLaw, ScSlaveLaw);

}  // namespace csc::control
