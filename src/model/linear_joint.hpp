// csc-teleop — the single-joint plant of Eq (6.1)/(6.2) with an optional environment and the
// nonlinear terms and disturbance the other chapters add:
//   x1' = x2,
//   x2' = a1 x1 + a2 x2 + c_sin sin x1 + c_xsin x1 sin x1 + b (u − F_e(x1, x2)) + d(t)
// (c_sin: gravity of a pendulum/link, Eq 3.20, 4.14, 7.1; c_xsin: Eq 9.25; d: an injected
// disturbance for the observer chapters), integrated with RK4 under a zero-order-hold input u
// over each step h. A master plant has no environment (F_e ≡ 0).
#pragma once

#include <array>
#include <cmath>

#include "model/environment.hpp"
#include "model/joint_model.hpp"

namespace csc::model {

/// Terms beyond Eq (6.1): zero by default (the linear plant).
struct JointNonlinearity {
  double c_sin = 0.0;   ///< coefficient of sin x1, 1/s² (a pendulum: −m g l / J)
  double c_xsin = 0.0;  ///< coefficient of x1 sin x1, 1/s² (Eq 9.25: −a1)
  bool any() const noexcept { return c_sin != 0.0 || c_xsin != 0.0; }
};

/// An external disturbance d(t) added to x2' (rad/s²): none, constant, step or sine.
struct JointDisturbance {
  enum class Kind { None, Constant, Step, Sine };
  Kind kind = Kind::None;
  double value = 0.0;   ///< constant value, value after the step, or sine amplitude
  double at_s = 0.0;    ///< step time, s
  double frequency_hz = 0.0, phase_rad = 0.0, offset = 0.0;  ///< sine: offset + value sin(2πft + φ)
  /// d at time t (s since start). Inline: the integrator evaluates it four times a step.
  double at(double t_s) const noexcept {
    switch (kind) {
      case Kind::None: return 0.0;
      case Kind::Constant: return value;
      case Kind::Step: return t_s >= at_s ? value : 0.0;
      case Kind::Sine: return offset + value * std::sin(2.0 * M_PI * frequency_hz * t_s + phase_rad);
    }
    return 0.0;
  }
};

class LinearJoint {
 public:
  using State = std::array<double, 2>;  ///< [x1, x2]: rad (or m), rad/s (or m/s)

  explicit LinearJoint(JointModel plant = {}, Environment env = {}, State initial = {0.0, 0.0},
                       JointNonlinearity nl = {}, JointDisturbance d = {}) noexcept;

  /// Sets the state and the time (s).
  void reset(State x, double t_s = 0.0) noexcept;
  /// Advances by h (s) with u held constant over the step. Real-time safe.
  void step(double u, double h) noexcept;

  /// Right-hand side of the ODE at time t (s) and state x under input u (inline: RK4 calls it
  /// four times a step).
  State derivative(double t_s, const State& x, double u) const noexcept {
    double a = plant_.a1 * x[0] + plant_.a2 * x[1] + plant_.b * (u - env_.force(x[0], x[1]));
    if (nl_.any()) {
      const double s = std::sin(x[0]);
      a += nl_.c_sin * s + nl_.c_xsin * x[0] * s;
    }
    return {x[1], a + dist_.at(t_s)};
  }

  const State& state() const noexcept { return x_; }
  double position() const noexcept { return x_[0]; }
  double velocity() const noexcept { return x_[1]; }
  double time() const noexcept { return t_; }
  /// F_e at the current state (input unit; 0 without an environment).
  double environment_force() const noexcept { return env_.force(x_[0], x_[1]); }
  /// The injected disturbance now, rad/s².
  double disturbance() const noexcept { return dist_.at(t_); }

  const JointModel& plant() const noexcept { return plant_; }
  const Environment& environment() const noexcept { return env_; }
  const JointNonlinearity& nonlinearity() const noexcept { return nl_; }

 private:
  JointModel plant_;
  Environment env_;
  JointNonlinearity nl_;
  JointDisturbance dist_;
  State x_{};
  double t_ = 0.0;
};

}  // namespace csc::model
