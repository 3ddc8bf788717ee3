// csc-teleop — the two-link planar arm of thesis Ch 8 (Eq 8.1–8.4), point masses at the link
// ends, joint angles measured from the downward vertical (q = 0: hanging at rest):
//
//   M(q) q'' + C(q, q') q' + G(q) = τ                                           (Eq 8.1)
//
//   M11 = (m1 + m2) l1² + m2 l2² + 2 m2 l1 l2 cos q2,   M12 = M21 = m2 l2² + m2 l1 l2 cos q2,
//   M22 = m2 l2²                                                                 (Eq 8.2)
//   h = m2 l1 l2 sin q2:
//   C11 = −h q2',  C12 = −h (q1' + q2'),  C21 = +h q1',  C22 = 0                 (Eq 8.3)
//   G1 = (m1 + m2) g l1 sin q1 + m2 g l2 sin(q1 + q2),  G2 = m2 g l2 sin(q1 + q2)  (Eq 8.4)
//
// With l1 = l2 = l these are the thesis' Eq 8.2 and 8.4. MISPRINT: Eq 8.3 prints
// C21 = −q1' m2 l² sin q2; with that sign Ṁ − 2C is not skew-symmetric and C q' is not the
// Coriolis/centrifugal torque of the Lagrangian (the centrifugal torque on joint 2 is
// +m2 l1 l2 sin q2 q1'²). We use C21 = +h q1' (tests/unit/test_two_link_arm.cpp checks the
// skew symmetry and the Lagrangian identity).
//
// Everything here is noexcept and allocation-free (fixed-size Eigen), for the device's RK4
// and for the control laws' cancellation terms (Eq 8.9/8.10).
#pragma once

#include <array>

#include <Eigen/Core>
#include <Eigen/LU>

#include "model/environment.hpp"

namespace csc::model {

struct TwoLinkArmParams {
  double m1_kg = 2.0;   ///< mass of link 1 (point mass at its end), kg
  double m2_kg = 2.0;   ///< mass of link 2 (point mass at its end), kg
  double l1_m = 1.0;    ///< length of link 1, m
  double l2_m = 1.0;    ///< length of link 2, m
  double g_m_s2 = 9.81; ///< gravity, m/s²
};

/// The rigid-body terms of Eq 8.1–8.4 for given parameters (pure functions of the state).
class TwoLinkArmModel {
 public:
  using Vec2 = Eigen::Vector2d;
  using Mat2 = Eigen::Matrix2d;

  TwoLinkArmModel() = default;
  explicit TwoLinkArmModel(const TwoLinkArmParams& p) noexcept : p_(p) {}
  const TwoLinkArmParams& params() const noexcept { return p_; }

  /// M(q), Eq (8.2). Symmetric positive definite for m1 > 0, m2 > 0, l1, l2 > 0.
  Mat2 inertia(const Vec2& q) const noexcept;
  /// C(q, q'), Eq (8.3) with C21 = +m2 l1 l2 sin q2 q1' (see the file comment).
  Mat2 coriolis(const Vec2& q, const Vec2& qd) const noexcept;
  /// G(q), Eq (8.4).
  Vec2 gravity(const Vec2& q) const noexcept;
  /// dM/dt along q' (for the skew-symmetry property Ṁ − 2C = −(Ṁ − 2C)ᵀ).
  Mat2 inertia_rate(const Vec2& q, const Vec2& qd) const noexcept;
  /// q'' = M⁻¹ (τ − C q' − G).
  Vec2 acceleration(const Vec2& q, const Vec2& qd, const Vec2& tau) const noexcept;
  /// ½ q'ᵀ M q' + V(q), V = −(m1 + m2) g l1 cos q1 − m2 g l2 cos(q1 + q2) (G = ∂V/∂q), J.
  double energy(const Vec2& q, const Vec2& qd) const noexcept;

 private:
  TwoLinkArmParams p_{};
};

/// The arm as a plant: state [q1, q2, q1', q2'], joint torque τ held over each RK4 step, and an
/// optional environment per joint acting as τ − F_e (Eq 8.1, slave side), F_e_j = env_j(q_j, q_j').
class TwoLinkArm {
 public:
  using State = Eigen::Matrix<double, 4, 1>;  ///< rad, rad, rad/s, rad/s

  TwoLinkArm() = default;
  TwoLinkArm(const TwoLinkArmParams& p, const std::array<Environment, 2>& env, const State& initial) noexcept;

  void reset(const State& x) noexcept { x_ = x; }
  /// One RK4 step of h seconds with τ held. Real-time safe.
  void step(const Eigen::Vector2d& tau, double h) noexcept;
  /// x' at state x under τ (environment included).
  State derivative(const State& x, const Eigen::Vector2d& tau) const noexcept;

  const State& state() const noexcept { return x_; }
  Eigen::Vector2d position() const noexcept { return x_.head<2>(); }
  Eigen::Vector2d velocity() const noexcept { return x_.tail<2>(); }
  /// F_e per joint at the current state (0 where a joint has no environment), N·m.
  Eigen::Vector2d environment_force() const noexcept { return environment_force(x_); }
  Eigen::Vector2d environment_force(const State& x) const noexcept;
  const TwoLinkArmModel& model() const noexcept { return model_; }
  const std::array<Environment, 2>& environment() const noexcept { return env_; }

 private:
  TwoLinkArmModel model_{};
  std::array<Environment, 2> env_{};
  State x_ = State::Zero();
};

}  // namespace csc::model
