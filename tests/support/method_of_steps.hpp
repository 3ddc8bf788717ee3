// Test support: an independent solution of delayed differential equations, to compare the
// runtime's trajectories with.
#pragma once

#include <Eigen/Dense>

#include <cmath>
#include <cstddef>
#include <functional>
#include <vector>

namespace csc::test {

/// RK4 with step h for y' = f(t, y, y(t − T)), zero history before t = 0; y(t − T) at the
/// stages by linear interpolation of the stored grid (T a multiple of h). Returns y at
/// t = 0, h, 2h, … t_end.
inline std::vector<Eigen::VectorXd> method_of_steps(
    const std::function<Eigen::VectorXd(double, const Eigen::VectorXd&, const Eigen::VectorXd&)>& f,
    const Eigen::VectorXd& y0, double T, double h, double t_end) {
  const auto steps = static_cast<std::size_t>(std::llround(t_end / h));
  std::vector<Eigen::VectorXd> y{y0};
  auto past = [&](double t) -> Eigen::VectorXd {
    if (t < 0) return Eigen::VectorXd::Zero(y0.size());
    const double k = t / h;
    const auto i = static_cast<std::size_t>(std::floor(k + 1e-9));
    if (i + 1 >= y.size()) return y.back();
    const double a = k - static_cast<double>(i);
    return (1 - a) * y[i] + a * y[i + 1];
  };
  for (std::size_t k = 0; k < steps; ++k) {
    const double t = static_cast<double>(k) * h;
    const Eigen::VectorXd& yk = y.back();
    const Eigen::VectorXd k1 = f(t, yk, past(t - T));
    const Eigen::VectorXd k2 = f(t + h / 2, yk + h / 2 * k1, past(t + h / 2 - T));
    const Eigen::VectorXd k3 = f(t + h / 2, yk + h / 2 * k2, past(t + h / 2 - T));
    const Eigen::VectorXd k4 = f(t + h, yk + h * k3, past(t + h - T));
    y.push_back(yk + h / 6 * (k1 + 2 * k2 + 2 * k3 + k4));
  }
  return y;
}

/// One classical RK4 step of x' = deriv(t, x) from t to t + h, in place, for a container of
/// doubles (std::vector, std::array); `deriv` returns the same container type. The delayed
/// tests keep their history in `deriv` (delays multiples of h, half steps interpolated).
template <typename State, typename Deriv>
void rk4_step(State& x, double t, double h, Deriv&& deriv) {
  auto add = [](const State& a, const State& b, double c) {
    State r = a;
    for (std::size_t i = 0; i < r.size(); ++i) r[i] += c * b[i];
    return r;
  };
  const State k1 = deriv(t, x), k2 = deriv(t + h / 2, add(x, k1, h / 2)), k3 = deriv(t + h / 2, add(x, k2, h / 2)),
              k4 = deriv(t + h, add(x, k3, h));
  for (std::size_t i = 0; i < x.size(); ++i) x[i] += h / 6 * (k1[i] + 2 * k2[i] + 2 * k3[i] + k4[i]);
}

}  // namespace csc::test
