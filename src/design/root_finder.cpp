#include "design/root_finder.hpp"

#include "design/monic_polynomial.hpp"

#include <algorithm>
#include <cmath>
#include <limits>

namespace csc::design {

namespace {

double max_abs(const Eigen::VectorXd& v) { return v.size() ? v.cwiseAbs().maxCoeff() : 0.0; }

bool finite(const Eigen::VectorXd& v) { return v.allFinite(); }

Eigen::MatrixXd jacobian(const ResidualFn& f, const Eigen::VectorXd& x, const Eigen::VectorXd& fx) {
  Eigen::MatrixXd J(fx.size(), x.size());
  Eigen::VectorXd xp = x;
  for (Eigen::Index i = 0; i < x.size(); ++i) {
    const double h = 1e-7 * std::max(1.0, std::abs(x(i)));
    xp(i) = x(i) + h;
    J.col(i) = (f(xp) - fx) / h;
    xp(i) = x(i);
  }
  return J;
}

using Rng = SplitMix64;

}  // namespace

bool refine_root(const ResidualFn& f, Eigen::VectorXd& x, const RootSearch& search, Root* out) {
  Eigen::VectorXd fx = f(x);
  if (!finite(fx)) return false;
  double cost = fx.squaredNorm();
  double mu = 1e-3;
  int it = 0;
  for (; it < search.max_iterations && max_abs(fx) > search.tolerance; ++it) {
    const Eigen::MatrixXd J = jacobian(f, x, fx);
    if (!J.allFinite()) return false;
    const Eigen::MatrixXd JtJ = J.transpose() * J;
    const Eigen::VectorXd g = J.transpose() * fx;
    bool improved = false;
    for (int tries = 0; tries < 30; ++tries) {
      Eigen::MatrixXd A = JtJ;
      A.diagonal().array() += mu * (1.0 + JtJ.diagonal().array());
      const Eigen::VectorXd step = A.ldlt().solve(-g);
      if (!step.allFinite()) {
        mu *= 10;
        continue;
      }
      const Eigen::VectorXd xn = x + step;
      const Eigen::VectorXd fn = f(xn);
      const double cn = fn.squaredNorm();
      if (finite(fn) && cn < cost) {
        x = xn;
        fx = fn;
        cost = cn;
        mu = std::max(mu / 5.0, 1e-15);
        improved = true;
        break;
      }
      mu *= 10;
    }
    if (!improved) break;  // stuck in a local minimum of ||f||
  }
  const bool ok = max_abs(fx) <= search.tolerance;
  if (out) {
    out->x = x;
    out->residual = max_abs(fx);
    out->iterations = it;
    out->hits = 1;
  }
  return ok;
}

std::vector<Root> find_real_roots(const ResidualFn& f, int n, const RootSearch& search) {
  std::vector<Root> roots;
  auto consider = [&](Eigen::VectorXd x) {
    Root r;
    if (!refine_root(f, x, search, &r)) return;
    for (auto& known : roots) {
      if ((known.x - r.x).norm() <= search.distinct * std::max(1.0, known.x.norm())) {
        ++known.hits;
        if (r.residual < known.residual) {
          known.x = r.x;
          known.residual = r.residual;
        }
        return;
      }
    }
    roots.push_back(r);
  };
  for (const auto& s : search.seeds)
    if (s.size() == n) consider(s);
  Rng rng{search.seed};
  const double lmin = std::log(search.box_min), lmax = std::log(search.box_max);
  for (int k = 0; k < search.random_starts; ++k) {
    Eigen::VectorXd x(n);
    for (int i = 0; i < n; ++i) {
      const double mag = std::exp(lmin + (lmax - lmin) * rng.uniform());
      x(i) = rng.uniform() < 0.5 ? -mag : mag;
    }
    consider(x);
  }
  std::sort(roots.begin(), roots.end(), [](const Root& a, const Root& b) { return a.x.norm() < b.x.norm(); });
  return roots;
}

}  // namespace csc::design
