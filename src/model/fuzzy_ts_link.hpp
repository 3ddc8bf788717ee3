// csc-teleop — the two-rule Takagi–Sugeno model of a single link, thesis Ch 4, Eq (4.14)–(4.16).
//
// The link (Eq 4.13, Table 4.1):   J θ'' + B θ' + m g l sin θ = u
// in phase variables x1 = θ, x2 = θ':   x2' = −(m g l / J) sin x1 − (B / J) x2 + u / J.
// With the scheduling variable z = sin(x1) / x1 (the print's "sin(x1/x1)" is a misprint) and
// the sector [z_min, z_max] = [0.827, 1] (|x1| ≤ π/3), two rules give
//   x2' = −Σ_i h_i(z) a_i1 x1 − a_2 x2 + u / J,   a_i1 = m g l z_i / J,  a_2 = B / J  (Eq 4.21)
// with z_1 = z_max, z_2 = z_min and the memberships of Eq (4.16)
//   h_1 = μ_1 = (z − z_min) / (z_max − z_min)  (1 at x1 = 0),   h_2 = 1 − h_1.
// Inside the sector Σ h_i z_i = z exactly, so the model reproduces m g l sin x1 without error.
// Beyond it we clamp h_1 to [0, 1] (a membership is a degree in [0, 1]; the print does not say
// what happens there): the model is then the nearest rule and the difference belongs to the
// lumped disturbance δ of Eq (4.3), which the NDOB estimates.
//
// Header-only, noexcept, allocation-free: used by the runtime laws and by the offline checks.
#pragma once

#include <cmath>

namespace csc::model {

/// Physical parameters of one link, J θ'' + B θ' + m g l sin θ = u (Eq 4.13).
struct FuzzyLinkParams {
  double J = 1.0;   ///< inertia about the joint, kg·m²
  double B = 0.0;   ///< viscous friction, N·m·s/rad
  double m = 0.0;   ///< mass, kg
  double l = 0.0;   ///< length in m g l sin θ, m
  double g = 9.81;  ///< gravity, m/s²
};

/// Scheduling variable z = sin(x1)/x1 (1 at x1 = 0), Eq (4.14)/(4.15).
inline double fuzzy_scheduling_variable(double x1) noexcept {
  if (std::abs(x1) < 1e-4) return 1.0 - x1 * x1 / 6.0;  // series: exact to rounding here
  return std::sin(x1) / x1;
}

/// The two-rule TS model of one link built from (nominal) parameters.
struct FuzzyTsLink {
  double a11 = 0.0;    ///< rule 1 (z = z_max): m g l z_max / J, 1/s²
  double a21 = 0.0;    ///< rule 2 (z = z_min): m g l z_min / J, 1/s²
  double a2 = 0.0;     ///< B / J, 1/s
  double inv_J = 1.0;  ///< 1 / J, 1/(kg·m²)
  double z_min = 0.827;
  double z_max = 1.0;

  FuzzyTsLink() = default;
  FuzzyTsLink(const FuzzyLinkParams& p, double zmin, double zmax) noexcept
      : a11(p.m * p.g * p.l * zmax / p.J),
        a21(p.m * p.g * p.l * zmin / p.J),
        a2(p.B / p.J),
        inv_J(1.0 / p.J),
        z_min(zmin),
        z_max(zmax) {}

  /// Normalised firing strength h_1 of rule 1, Eq (4.16), clamped to [0, 1]; h_2 = 1 − h_1.
  double h1(double x1) const noexcept {
    if (x1 == 0.0) return 1.0;
    const double mu = (fuzzy_scheduling_variable(x1) - z_min) / (z_max - z_min);
    return mu < 0.0 ? 0.0 : (mu > 1.0 ? 1.0 : mu);
  }

  /// The model's drift f(x) = −Σ h_i a_i1 x1 − a_2 x2 (rad/s²), Eq (4.14).
  double drift(double x1, double x2) const noexcept {
    const double h = h1(x1);
    return -(h * a11 + (1.0 - h) * a21) * x1 - a2 * x2;
  }
};

}  // namespace csc::model
