// csc-teleop — the extended state observer of thesis Ch 9 (Eq 9.4-9.6), private to the
// csc_dob architecture (a generic ESO for every chapter is being written in control/eso.hpp;
// this one is to be merged into it).
//
// Model (Eq 9.4/9.5 with the input where Eq 9.3 puts it: B = [0 b 0]ᵀ, not the printed
// [0 0 b]ᵀ):
//   x1' = x2,  x2' = x3 + b u,  x3' = h   (x3 = d, the lumped uncertainty; h = d' unknown)
// Observer (Eq 9.6), measuring the position y = x1 only:
//   x̂' = A x̂ + B u + L (y − x̂1),   L = (l1, l2, l3)
// so that e = x − x̂ obeys e' = (A − L C) e + E h (Eq 9.8) with |sI − (A − L C)| =
// s³ + l1 s² + l2 s + l3.
//
// Discrete time (what runs in the loop): between two calls the observer ODE is integrated
// with one classical RK4 step over the elapsed time h = t_k − t_{k−1} (measured from the
// law's clock, so late or skipped periods are handled), with the input u held at the value
// applied over that interval (the device's zero-order hold: exact) and the measurement
// interpolated linearly between y_{k−1} and y_k (first-order hold; both are known at t_k).
// The estimate at t_k therefore uses y_k; the law then computes u_k from it. Local error
// O(h⁵ |A − L C|⁴): at 1 kHz with observer poles at −30 about 1e-10 per step.
//
// Real-time: every member is noexcept and allocation-free; the struct is trivially copyable.
#pragma once

#include <array>
#include <type_traits>

namespace csc::control {

struct CscDobObserver {
  double b = 1.0;                 ///< nominal input gain b_z
  std::array<double, 3> L{};      ///< (l1, l2, l3)

  // State.
  std::array<double, 3> x{};      ///< (x̂1, x̂2, x̂3 = d̂)
  double t_prev = 0.0;            ///< time of the last update, s
  double y_prev = 0.0;            ///< measurement at t_prev
  double u_held = 0.0;            ///< input applied since t_prev
  bool started = false;

  CscDobObserver() = default;
  CscDobObserver(double b_nominal, const std::array<double, 3>& gains) noexcept : b(b_nominal), L(gains) {}

  /// Continuous right-hand side of Eq (9.6): x̂' for estimate `xh`, measurement y, input u.
  std::array<double, 3> derivative(const std::array<double, 3>& xh, double y, double u) const noexcept {
    const double e1 = y - xh[0];
    return {xh[1] + L[0] * e1, xh[2] + b * u + L[1] * e1, L[2] * e1};
  }

  /// Back to the initial condition (the next update starts from x̂ = (y, 0, 0)).
  void reset() noexcept { *this = CscDobObserver(b, L); }

  /// Advances the estimate to time t_s with the new measurement y (see the file comment).
  /// The first call initialises x̂ = (y, 0, 0): at rest with no disturbance known.
  void update(double t_s, double y) noexcept;

  /// The input the plant receives from now until the next update.
  void hold_input(double u) noexcept { u_held = u; }

  double position() const noexcept { return x[0]; }
  double velocity() const noexcept { return x[1]; }
  double disturbance() const noexcept { return x[2]; }
};

static_assert(std::is_trivially_copyable_v<CscDobObserver>);

}  // namespace csc::control
