// csc-teleop — the nonlinear disturbance observer (NDOB) of thesis Ch 4, Eq (4.5), (4.18), (4.20).
//
// For a plant whose last state obeys   x_n' = f(x) + g u + δ   (f, g: the nominal model; δ: the
// lumped disturbance of Eq 4.3 — model error, parameter error, external disturbance), the
// observer is
//   δ̂ = ξ − λ x_n,     ξ' = λ (δ̂ + f(x) + g u),     λ < 0               (Eq 4.5/4.18/4.20)
// so that δ̂' = λ (δ̂ − δ): the estimation error δ_e = δ − δ̂ obeys δ_e' = λ δ_e + δ' (Eq 4.10)
// and a constant δ is estimated exactly at rest.
//
// Discrete form used at run time (one period h between two measurements x_n,k and x_n,k+1,
// with f and g u held over the period as the zero-order-hold input is):
//   δ̂_k+1 = e^{λh} δ̂_k + (1 − e^{λh}) ((x_n,k+1 − x_n,k)/h − f_k − g u_k),   ξ = δ̂ + λ x_n.
// This is the exact solution of δ̂' = λ(δ̂ − δ) over the period for the period's average δ, i.e.
// of Eq (4.18) integrated with f, g u held; it is stable for every h > 0 and unbiased for a
// constant δ. The velocity increment is what the continuous observer's −λ x_n term integrates;
// no derivative is taken.
//
// Header-only; every member is noexcept and allocation-free (real-time path).
#pragma once

#include <cmath>
#include <type_traits>

namespace csc::control {

struct Ndob {
  double lambda = -50.0;  ///< observer constant λ < 0, 1/s (Eq 4.5: "a negative constant")
  double xi = 0.0;        ///< internal state ξ, rad/s²

  Ndob() = default;
  explicit Ndob(double lambda_) noexcept : lambda(lambda_) {}

  /// δ̂ = ξ − λ x_n (rad/s²).
  double estimate(double x_n) const noexcept { return xi - lambda * x_n; }

  /// Sets ξ so that δ̂ = `delta0` at the current x_n.
  void reset(double x_n, double delta0 = 0.0) noexcept { xi = delta0 + lambda * x_n; }

  /// Continuous right-hand side ξ' = λ (ξ − λ x_n + f + g u) (Eq 4.18), for analyses.
  double xi_rate(double xi_, double x_n, double f, double g_u) const noexcept {
    return lambda * (xi_ - lambda * x_n + f + g_u);
  }

  /// Advances over one period h > 0 from the previous measurement (x_n_prev, with f_prev and
  /// g u_prev applied over the period) to the new one x_n_now. A non-positive h leaves ξ as is.
  void advance(double h, double x_n_prev, double f_prev, double g_u_prev, double x_n_now) noexcept {
    if (!(h > 0.0)) return;
    const double e = std::exp(lambda * h);
    const double delta_avg = (x_n_now - x_n_prev) / h - f_prev - g_u_prev;
    const double d_new = e * estimate(x_n_prev) + (1.0 - e) * delta_avg;
    xi = d_new + lambda * x_n_now;
  }
};

static_assert(std::is_trivially_copyable_v<Ndob>);

}  // namespace csc::control
