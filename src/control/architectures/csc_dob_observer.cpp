// csc-teleop — one RK4 step of the Ch 9 extended state observer per control period.
#include "control/architectures/csc_dob_observer.hpp"

namespace csc::control {

void CscDobObserver::update(double t_s, double y) noexcept {
  if (!started) {
    x = {y, 0.0, 0.0};
    t_prev = t_s;
    y_prev = y;
    started = true;
    return;
  }
  const double h = t_s - t_prev;
  if (!(h > 0.0)) {  // same instant (or a clock step back): keep the estimate, take the sample
    y_prev = y;
    t_prev = t_s;
    return;
  }
  const double y0 = y_prev, dy = y - y_prev, u = u_held;
  auto f = [&](const std::array<double, 3>& s, double frac) noexcept { return derivative(s, y0 + frac * dy, u); };
  auto add = [](const std::array<double, 3>& a, const std::array<double, 3>& k, double c) noexcept {
    return std::array<double, 3>{a[0] + c * k[0], a[1] + c * k[1], a[2] + c * k[2]};
  };
  const auto k1 = f(x, 0.0);
  const auto k2 = f(add(x, k1, 0.5 * h), 0.5);
  const auto k3 = f(add(x, k2, 0.5 * h), 0.5);
  const auto k4 = f(add(x, k3, h), 1.0);
  for (int i = 0; i < 3; ++i) x[static_cast<std::size_t>(i)] += h / 6.0 * (k1[i] + 2.0 * k2[i] + 2.0 * k3[i] + k4[i]);
  t_prev = t_s;
  y_prev = y;
}

}  // namespace csc::control
