// csc-teleop — the RBFNN tele-controller the thesis compares Ch 3's observer-based SC with
// ("rbfnn", Sec 3.3, Eq 3.25/3.26, Fig 3.6; after its ref. [35]).
//
// Eq (3.25), per side z = m, s:
//   u_z = l_z s_z + Ŵ_zᵀ h_z(x_z) + η_z sgn(s_z) − τ_z,   s_z = ė_z + k_z e_z,
//   Ŵ_z' = (1/δ_z) s_z h_z(x_z),
// with Gaussian features h_j(x) = exp(−‖x − c_j‖² / (2 b_j²)) of x_z = [x_z1, x_z2] and the
// parameters of Eq (3.26): η = 0.25, δ = 0.05, l = 15, k = 15, τ_f = 0.025, sat = ±0.05,
// n = 5 nodes with b_j = 0.5 and centres C_i = −1 : 0.5 : 1, M_r = 1, C_r = 4, G_r = 4.
//
// The chapter prints only these laws and numbers; what the errors e_z track and what τ_z,
// τ_f, sat and M_r, C_r, G_r act on is not stated. Our reading (documented, configurable):
//  - master: e_m = x_r − x_m1 with the reference from a trajectory creator (an admittance)
//      M_r x_r'' + C_r x_r' + G_r x_r = F_m − c_fb F_r,   c_fb = `trajectory.force_feedback`
//    (default 0: the operator force alone shapes the reference; with c_fb > 0 the reflected
//    force closes a delayed loop — see the stability report); τ_m = 0 (the virtual master
//    has no other external torque);
//  - slave: e_s = x_d − x_s1 with the "slave trajectory creator" (Table 2.2)
//      M_r x_d'' + C_r x_d' + G_r x_d = G_r x_m1(t − T)   (unit DC gain),
//    and τ_s = −F_e (the measured contact torque, cancelled: `cancel_environment`);
//  - sgn(s) → sat(s / φ) with the boundary layer φ = 0.05 ("sat = ±0.05"; φ = 0: sgn);
//  - τ_f: a first-order filter on the measured F_e before it is sent back, and the operator
//    feels F_r = k_f F̂_e(t − T).
// Weights start at 0; the creators start at rest at the first measured position.
//
//   operator ──F_m──▶ master ──x_m──▶ slave
//            ◀──F_r──        ◀──F̂_e──
//
// Design keys (`design:`):
//   T_s                  default injected delay of both master–slave links, s (not used by the laws)
//   k_f                  F_r = k_f F̂_e(t − T)
//   master, slave: {l, k_surface, eta, delta}   l_z, k_z, η_z, δ_z of Eq (3.25)
//   network: {centres: [...], width}             c_j (each used for both inputs), b_j
//   boundary_layer       φ (0: pure sign)
//   force_filter_tau_s   τ_f (0: no filter)
//   trajectory: {M_r, C_r, G_r, force_feedback (0)}
//   cancel_environment   true: τ_s = −F_e from the slave device's force channel
//   analysis_plants: {master: {a1, a2, b}, slave: {a1, a2, b}, environment: {k_e, b_e}}
//                        the models the stability report linearizes on (the laws do not use
//                        them) and what `plant: nominal` devices simulate
#pragma once

#include <array>
#include <cmath>
#include <type_traits>

#include "control/architecture.hpp"

namespace csc::control {

std::unique_ptr<Architecture> make_rbfnn_architecture();

/// Most network nodes.
inline constexpr int kRbfnnMaxNodes = 16;

struct RbfnnNetwork {
  int nodes = 0;
  std::array<double, kRbfnnMaxNodes> centre{};  ///< c_j (the same for x1 and x2)
  double width = 0.5;                            ///< b_j
  /// h_j(x1, x2) = exp(−((x1 − c_j)² + (x2 − c_j)²) / (2 b²)).
  void features(double x1, double x2, double* h) const noexcept {
    const double k = 1.0 / (2.0 * width * width);
    for (int j = 0; j < nodes; ++j) {
      const double c = centre[static_cast<std::size_t>(j)];
      h[j] = std::exp(-((x1 - c) * (x1 - c) + (x2 - c) * (x2 - c)) * k);
    }
  }
};

/// One side's parameters of Eq (3.25).
struct RbfnnGains {
  double l = 15.0;      ///< l_z, input per unit of s
  double k = 15.0;      ///< k_z, 1/s (s_z = ė_z + k_z e_z)
  double eta = 0.25;    ///< η_z, switching gain (input units)
  double delta = 0.05;  ///< δ_z, Ŵ' = s h / δ
};

/// The trajectory creator M x'' + C x' + G x = input.
struct RbfnnCreator {
  double M = 1.0, C = 4.0, G = 4.0;
  /// (x, v)' for the given input.
  void derivative(double x, double v, double input, double& dx, double& dv) const noexcept {
    dx = v;
    dv = (input - C * v - G * x) / M;
  }
  /// RK4 over dt with the input held.
  void advance(double& x, double& v, double input, double dt) const noexcept {
    double k1x, k1v, k2x, k2v, k3x, k3v, k4x, k4v;
    derivative(x, v, input, k1x, k1v);
    derivative(x + 0.5 * dt * k1x, v + 0.5 * dt * k1v, input, k2x, k2v);
    derivative(x + 0.5 * dt * k2x, v + 0.5 * dt * k2v, input, k3x, k3v);
    derivative(x + dt * k3x, v + dt * k3v, input, k4x, k4v);
    x += dt / 6.0 * (k1x + 2 * k2x + 2 * k3x + k4x);
    v += dt / 6.0 * (k1v + 2 * k2v + 2 * k3v + k4v);
  }
};

/// Eq (3.25) for one side, given the reference (x_ref, v_ref) and the weights.
struct RbfnnLaw {
  RbfnnGains g;
  RbfnnNetwork net;
  double phi = 0.05;  ///< boundary layer (0: sgn)
  /// s = ė + k e with e = x_ref − x1.
  double surface(double x1, double x2, double x_ref, double v_ref) const noexcept {
    return (v_ref - x2) + g.k * (x_ref - x1);
  }
  double switching(double s) const noexcept {
    if (phi <= 0.0) return s > 0 ? 1.0 : s < 0 ? -1.0 : 0.0;
    const double r = s / phi;
    return r > 1.0 ? 1.0 : r < -1.0 ? -1.0 : r;
  }
  /// u = l s + Ŵᵀ h(x) + η sat(s/φ) − τ.
  double input(double x1, double x2, double x_ref, double v_ref, const double* W, double tau) const noexcept {
    const double s = surface(x1, x2, x_ref, v_ref);
    std::array<double, kRbfnnMaxNodes> h{};
    net.features(x1, x2, h.data());
    double wh = 0.0;
    for (int j = 0; j < net.nodes; ++j) wh += W[j] * h[static_cast<std::size_t>(j)];
    return g.l * s + wh + g.eta * switching(s) - tau;
  }
  /// Ŵ' = s h(x) / δ.
  void weight_rate(double x1, double x2, double s, double* dW) const noexcept {
    std::array<double, kRbfnnMaxNodes> h{};
    net.features(x1, x2, h.data());
    for (int j = 0; j < net.nodes; ++j) dW[j] = s * h[static_cast<std::size_t>(j)] / g.delta;
  }
};

struct RbfnnParams {
  double T = 0.0;
  double k_f = 1.0;
  RbfnnLaw master, slave;
  RbfnnCreator creator;
  double force_feedback = 0.0;  ///< c_fb
  double tau_f = 0.0;           ///< force filter time constant, s
  bool cancel_environment = true;
  model::JointModel analysis_master{}, analysis_slave{};
  double k_e = 0.0, b_e = 0.0;  ///< analysis environment
};

static_assert(std::is_trivially_copyable_v<RbfnnLaw>);
static_assert(std::is_trivially_copyable_v<RbfnnParams>);

class RbfnnArchitecture final : public Architecture {
 public:
  CSC_ARCHITECTURE_INTERFACE("rbfnn");

  const RbfnnParams& params() const noexcept { return p_; }

 private:
  RbfnnParams p_;
};

/// Ports: in[0] operator force, in[1] slave force F̂_e; out[0] master state [x_m1, x_m2],
/// out[1] reflected force.
class RbfnnMasterNodeLaw final : public NodeLaw {
 public:
  explicit RbfnnMasterNodeLaw(const RbfnnParams& p) : p_(p) {}
  std::vector<std::string> record_columns() const override;
  void step(LawStep& io) noexcept override;

 private:
  RbfnnParams p_;
  bool started_ = false;
  double t_prev_ = 0, x_r_ = 0, v_r_ = 0, in_prev_ = 0, s_prev_ = 0, x1_prev_ = 0, x2_prev_ = 0;
  std::array<double, kRbfnnMaxNodes> W_{};
};

/// Ports: in[0] master state (delayed); out[0] slave force F̂_e.
class RbfnnSlaveNodeLaw final : public NodeLaw {
 public:
  explicit RbfnnSlaveNodeLaw(const RbfnnParams& p) : p_(p) {}
  std::vector<std::string> record_columns() const override;
  void step(LawStep& io) noexcept override;

 private:
  RbfnnParams p_;
  bool started_ = false;
  double t_prev_ = 0, x_d_ = 0, v_d_ = 0, in_prev_ = 0, s_prev_ = 0, x1_prev_ = 0, x2_prev_ = 0;
  double F_f_ = 0, F_prev_ = 0;
  std::array<double, kRbfnnMaxNodes> W_{};
};

}  // namespace csc::control
