#include "control/loop_analysis.hpp"

#include <cmath>

namespace csc::control {

void analyse_loop(const design::DelaySystem& sys, bool with_margin, DesignReport& r, int roots) {
  const Eigen::VectorXcd taylor = design::taylor_eigenvalues(sys);
  double taylor_abscissa = -INFINITY;
  r.taylor_poles.clear();
  for (Eigen::Index i = 0; i < taylor.size(); ++i) {
    r.taylor_poles.push_back(taylor(i));
    taylor_abscissa = std::max(taylor_abscissa, taylor(i).real());
  }
  const design::Verdict tv = design::verdict(taylor_abscissa, kLoopVerdictTol);
  r.taylor_verdict = design::to_string(tv);
  const design::CharacteristicRoots cr = design::rightmost_roots(sys, roots);
  r.delayed_roots = cr.roots;
  r.spectral_abscissa = cr.spectral_abscissa;
  const design::Verdict dv = design::verdict(cr.spectral_abscissa, kLoopVerdictTol);
  r.delayed_verdict = design::to_string(dv);
  r.delay_margin_computed = with_margin;
  if (with_margin) {
    const design::DelayMargin m = design::delay_margin(sys);
    r.delay_margin_unbounded = m.unbounded;
    r.delay_margin_factor = m.factor;
    r.delay_margin_complete = m.complete;
    if (!m.complete)
      r.warnings.push_back("delay margin search stopped at its work limit: only factors up to x" +
                           std::to_string(m.factor) + " were verified");
  }
  r.truly_unstable = tv == design::Verdict::Stable && dv != design::Verdict::Stable;
  if (r.truly_unstable) r.warnings.push_back("Taylor model stable, true delayed loop NOT stable at the analysed delays");
}

Eigen::VectorXd loop_steady_state(const design::DelaySystem& sys, const Eigen::VectorXd& Bu) {
  Eigen::MatrixXd A = sys.A0;
  for (const auto& d : sys.delayed) A += d.A;
  Eigen::FullPivLU<Eigen::MatrixXd> lu(A);
  if (!lu.isInvertible()) throw design::DesignError("closed loop has no unique steady state (A0 + Σ A_k is singular)");
  return lu.solve(-Bu);
}

Eigen::MatrixXd probe_affine(const std::function<Eigen::VectorXd(const Eigen::VectorXd&)>& f, int n,
                             Eigen::VectorXd* offset) {
  const Eigen::VectorXd f0 = f(Eigen::VectorXd::Zero(n));
  Eigen::MatrixXd J(f0.size(), n);
  for (int i = 0; i < n; ++i) J.col(i) = f(Eigen::VectorXd::Unit(n, i)) - f0;
  if (offset) *offset = f0;
  return J;
}

}  // namespace csc::control
