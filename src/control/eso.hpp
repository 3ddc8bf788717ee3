// csc-teleop — the runtime extended state observer (ESO) of an n-th order plant, shared by
// the observer architectures (Ch 3 sc_eso, Ch 9). Thesis Eq (3.4)-(3.9).
//
// Nominal model (design/eso_gains.hpp): x_i' = x_{i+1}, x_n' = a·x + d + b u, d' = h, y = x_1.
// The observer x̂' = A_e x̂ + B_e u + L (y − x̂_1) is run once per loop period with u and y held
// over the period (zero-order hold), either
//  - update(u, y): exact for the period h given at construction,
//      x̂[k+1] = Φ x̂[k] + Γ_u u[k] + Γ_y y[k]  (Φ, Γ from design::eso_discretize), or
//  - advance(u, y, dt): any dt (the measured period of a real node), classical RK4 in
//    sub-steps of at most 0.5 / ρ(A_e − L C_e) (error ~ (0.5)^5/120 per sub-step relative).
// Use per period: read y[k], use the estimates x̂[k] (they depend on y and u up to k−1),
// compute u[k], then update(u[k], y[k]) — or, when the period is only known from the
// clock, at the next period advance(u[k], y[k], t[k+1] − t[k]) before using the estimates.
//
// Construction allocates (offline); everything else is noexcept, allocation-free and
// trivially copyable (fixed-size storage, order ≤ kEsoMaxOrder).
#pragma once

#include <array>
#include <cstddef>
#include <string>
#include <type_traits>

#include <Eigen/Dense>

#include "control/node_law.hpp"
#include "design/eso_gains.hpp"

namespace csc::control {

/// Largest plant order n an observer supports (extended state n + 1).
inline constexpr int kEsoMaxOrder = 7;

class ExtendedStateObserver {
 public:
  static constexpr int kMax = kEsoMaxOrder + 1;

  ExtendedStateObserver() = default;

  /// Offline: nominal model, gains L (n + 1 entries) and the update period h (s) of update();
  /// h = 0: only advance() is used. Throws design::DesignError on bad sizes or values.
  ExtendedStateObserver(const design::EsoNominal& nominal, const Eigen::VectorXd& L, double h) {
    if (nominal.order() < 1 || nominal.order() > kEsoMaxOrder)
      throw design::DesignError("ESO: plant order must be 1.." + std::to_string(kEsoMaxOrder));
    if (!(h >= 0.0)) throw design::DesignError("ESO: the update period must be >= 0");
    const design::EsoDiscrete d = design::eso_discretize(nominal, L, h > 0.0 ? h : 1e-3);  // validates L
    const Eigen::MatrixXd A = design::eso_extended_A(nominal);
    {
      Eigen::MatrixXd F = A;
      F.col(0) -= L;
      const double rho = F.eigenvalues().cwiseAbs().maxCoeff();
      max_substep_ = rho > 0.0 ? 0.5 / rho : 1.0;
    }
    const Eigen::VectorXd B = design::eso_extended_B(nominal);
    n_ = nominal.order();
    b_ = nominal.b;
    h_ = h;
    const int N = n_ + 1;
    for (int i = 0; i < N; ++i) {
      L_[idx(i)] = L(i);
      Bc_[idx(i)] = B(i);
      Gu_[idx(i)] = d.Gu(i);
      Gy_[idx(i)] = d.Gy(i);
      for (int j = 0; j < N; ++j) {
        Phi_[idx(i * kMax + j)] = d.Phi(i, j);
        Ac_[idx(i * kMax + j)] = A(i, j);
      }
    }
  }

  /// Plant order n (the observer has n + 1 states).
  int order() const noexcept { return n_; }
  /// Nominal input gain b.
  double b() const noexcept { return b_; }
  /// Update period, s.
  double period() const noexcept { return h_; }
  /// Gain l_i (i = 0..n).
  double gain(int i) const noexcept { return L_[idx(i)]; }

  /// Sets every estimate to zero.
  void reset() noexcept { x_.fill(0.0); }
  /// Sets the estimates x̂_1..x̂_{n+1} from `x0` (n + 1 values).
  void reset(const double* x0) noexcept {
    for (int i = 0; i <= n_; ++i) x_[idx(i)] = x0[i];
  }

  /// One period h (the constructor's; h must have been > 0): u and y held over [t_k, t_k + h).
  void update(double u, double y) noexcept {
    std::array<double, kMax> next{};
    const int N = n_ + 1;
    for (int i = 0; i < N; ++i) {
      double acc = Gu_[idx(i)] * u + Gy_[idx(i)] * y;
      for (int j = 0; j < N; ++j) acc += Phi_[idx(i * kMax + j)] * x_[idx(j)];
      next[idx(i)] = acc;
    }
    x_ = next;
  }

  /// Propagates the estimates over dt (s) with u and y held (RK4 sub-steps). dt ≤ 0: nothing.
  void advance(double u, double y, double dt) noexcept {
    if (!(dt > 0.0)) return;
    const int steps = dt <= max_substep_ ? 1 : static_cast<int>(dt / max_substep_) + 1;
    const double hs = dt / steps;
    const int N = n_ + 1;
    std::array<double, kMax> k1{}, k2{}, k3{}, k4{}, tmp{};
    for (int s = 0; s < steps; ++s) {
      derivative(x_.data(), u, y, k1.data());
      for (int i = 0; i < N; ++i) tmp[idx(i)] = x_[idx(i)] + 0.5 * hs * k1[idx(i)];
      derivative(tmp.data(), u, y, k2.data());
      for (int i = 0; i < N; ++i) tmp[idx(i)] = x_[idx(i)] + 0.5 * hs * k2[idx(i)];
      derivative(tmp.data(), u, y, k3.data());
      for (int i = 0; i < N; ++i) tmp[idx(i)] = x_[idx(i)] + hs * k3[idx(i)];
      derivative(tmp.data(), u, y, k4.data());
      for (int i = 0; i < N; ++i)
        x_[idx(i)] += hs / 6.0 * (k1[idx(i)] + 2.0 * k2[idx(i)] + 2.0 * k3[idx(i)] + k4[idx(i)]);
    }
  }

  /// Estimate x̂_{i+1} (i = 0..n−1: states; i = n: the disturbance d̂).
  double estimate(int i) const noexcept { return x_[idx(i)]; }
  /// The lumped disturbance estimate d̂ = x̂_{n+1}.
  double disturbance() const noexcept { return x_[idx(n_)]; }
  /// All n + 1 estimates.
  const std::array<double, kMax>& estimates() const noexcept { return x_; }

  /// Right-hand side of the continuous observer Eq (3.9) at x̂ (n + 1 values) — what update()
  /// integrates exactly; used to build the loop for the stability report.
  void derivative(const double* xhat, double u, double y, double* dxhat) const noexcept {
    const int N = n_ + 1;
    const double innovation = y - xhat[0];
    for (int i = 0; i < N; ++i) {
      double acc = Bc_[idx(i)] * u + L_[idx(i)] * innovation;
      for (int j = 0; j < N; ++j) acc += Ac_[idx(i * kMax + j)] * xhat[j];
      dxhat[i] = acc;
    }
  }

 private:
  static constexpr std::size_t idx(int i) noexcept { return static_cast<std::size_t>(i); }

  int n_ = 0;
  double b_ = 1.0;
  double h_ = 0.0;
  double max_substep_ = 1.0;
  std::array<double, kMax * kMax> Phi_{}, Ac_{};
  std::array<double, kMax> Gu_{}, Gy_{}, Bc_{}, L_{}, x_{};
};

static_assert(std::is_trivially_copyable_v<ExtendedStateObserver>);

/// A node law whose law acts on the estimates of one extended state observer (Ch 3, 5, 12),
/// which the node runs at its loop: started at the first period (x̂ = (y, 0, …) when
/// `from_measurement`, else 0) and at every later period advanced over the time since the
/// previous one with that period's observer input and output held (zero-order hold).
template <class Law>
class ObservedLawNode : public LawNode<Law> {
 public:
  ObservedLawNode(const Law& law, const ExtendedStateObserver& obs, bool from_measurement = true)
      : LawNode<Law>(law), obs_(obs), from_measurement_(from_measurement) {}

 protected:
  /// Brings the estimates to this period (time t_s, measured position y).
  void update_observer(double t_s, double y) noexcept {
    if (!started_) {
      obs_.reset();
      if (from_measurement_) {
        std::array<double, ExtendedStateObserver::kMax> x0{};
        x0[0] = y;
        obs_.reset(x0.data());
      }
      started_ = true;
    } else {
      obs_.advance(u_prev_, y_prev_, t_s - t_prev_);  // ZOH of the last period's input and output
    }
  }
  /// Holds this period's observer input u and output y from t_s on.
  void hold(double t_s, double u, double y) noexcept {
    u_prev_ = u;
    y_prev_ = y;
    t_prev_ = t_s;
  }
  /// The observer input held last.
  double held_input() const noexcept { return u_prev_; }

  ExtendedStateObserver obs_;

 private:
  bool from_measurement_;
  bool started_ = false;
  double t_prev_ = 0.0, u_prev_ = 0.0, y_prev_ = 0.0;
};

}  // namespace csc::control
