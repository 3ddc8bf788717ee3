#include "model/two_link_arm.hpp"

#include <cmath>

#include "model/rk4.hpp"

namespace csc::model {

TwoLinkArmModel::Mat2 TwoLinkArmModel::inertia(const Vec2& q) const noexcept {
  const double m1 = p_.m1_kg, m2 = p_.m2_kg, l1 = p_.l1_m, l2 = p_.l2_m;
  const double c2 = std::cos(q(1));
  Mat2 M;
  M(0, 0) = (m1 + m2) * l1 * l1 + m2 * l2 * l2 + 2.0 * m2 * l1 * l2 * c2;  // Eq (8.2)
  M(0, 1) = m2 * l2 * l2 + m2 * l1 * l2 * c2;
  M(1, 0) = M(0, 1);
  M(1, 1) = m2 * l2 * l2;
  return M;
}

TwoLinkArmModel::Mat2 TwoLinkArmModel::coriolis(const Vec2& q, const Vec2& qd) const noexcept {
  const double h = p_.m2_kg * p_.l1_m * p_.l2_m * std::sin(q(1));
  Mat2 C;
  C(0, 0) = -h * qd(1);  // Eq (8.3)
  C(0, 1) = -h * (qd(0) + qd(1));
  C(1, 0) = h * qd(0);   // Eq (8.3) prints −h q1': a misprint (Ṁ − 2C would not be skew)
  C(1, 1) = 0.0;
  return C;
}

TwoLinkArmModel::Vec2 TwoLinkArmModel::gravity(const Vec2& q) const noexcept {
  const double m1 = p_.m1_kg, m2 = p_.m2_kg, l1 = p_.l1_m, l2 = p_.l2_m, g = p_.g_m_s2;
  const double s12 = std::sin(q(0) + q(1));
  return Vec2((m1 + m2) * g * l1 * std::sin(q(0)) + m2 * g * l2 * s12, m2 * g * l2 * s12);  // Eq (8.4)
}

TwoLinkArmModel::Mat2 TwoLinkArmModel::inertia_rate(const Vec2& q, const Vec2& qd) const noexcept {
  const double r = -p_.m2_kg * p_.l1_m * p_.l2_m * std::sin(q(1)) * qd(1);
  Mat2 Md;
  Md << 2.0 * r, r, r, 0.0;
  return Md;
}

TwoLinkArmModel::Vec2 TwoLinkArmModel::acceleration(const Vec2& q, const Vec2& qd, const Vec2& tau) const noexcept {
  // 2×2: the closed-form inverse (M is positive definite for positive masses and lengths).
  return inertia(q).inverse() * (tau - coriolis(q, qd) * qd - gravity(q));
}

double TwoLinkArmModel::energy(const Vec2& q, const Vec2& qd) const noexcept {
  const double V = -(p_.m1_kg + p_.m2_kg) * p_.g_m_s2 * p_.l1_m * std::cos(q(0)) -
                   p_.m2_kg * p_.g_m_s2 * p_.l2_m * std::cos(q(0) + q(1));
  return 0.5 * qd.dot(inertia(q) * qd) + V;
}

TwoLinkArm::TwoLinkArm(const TwoLinkArmParams& p, const std::array<Environment, 2>& env, const State& initial) noexcept
    : model_(p), env_(env), x_(initial) {}

Eigen::Vector2d TwoLinkArm::environment_force(const State& x) const noexcept {
  return Eigen::Vector2d(env_[0].force(x(0), x(2)), env_[1].force(x(1), x(3)));
}

TwoLinkArm::State TwoLinkArm::derivative(const State& x, const Eigen::Vector2d& tau) const noexcept {
  const Eigen::Vector2d q = x.head<2>(), qd = x.tail<2>();
  State dx;
  dx.head<2>() = qd;
  dx.tail<2>() = model_.acceleration(q, qd, tau - environment_force(x));  // τ − F_e (Eq 8.1)
  return dx;
}

void TwoLinkArm::step(const Eigen::Vector2d& tau, double h) noexcept {
  x_ = rk4_step<4>([&](double, const State& x) noexcept { return derivative(x, tau); }, 0.0, x_, h);
}

}  // namespace csc::model
