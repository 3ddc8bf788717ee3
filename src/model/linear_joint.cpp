#include "model/linear_joint.hpp"

#include <cmath>

#include "model/rk4.hpp"

namespace csc::model {

LinearJoint::LinearJoint(JointModel plant, Environment env, State initial, JointNonlinearity nl,
                         JointDisturbance d) noexcept
    : plant_(plant), env_(env), nl_(nl), dist_(d), x_(initial) {}

void LinearJoint::reset(State x, double t_s) noexcept {
  x_ = x;
  t_ = t_s;
}

void LinearJoint::step(double u, double h) noexcept {
  x_ = rk4_step([this, u](double t, const State& x) noexcept { return derivative(t, x, u); }, t_, x_, h);
  t_ += h;
}

}  // namespace csc::model
