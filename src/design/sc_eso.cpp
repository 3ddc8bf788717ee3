// csc-teleop — SC with extended state observers: controller and observer gains (Ch 3).
#include "design/sc_eso.hpp"

#include <algorithm>
#include <cmath>

namespace csc::design {

EsoNominal sc_eso_nominal(const PhasePlant& p) { return EsoNominal{p.a, p.b}; }

ScEsoDesign design_sc_eso(const ScEsoParams& P) {
  ScEsoDesign D;
  D.sc = design_sc_standard(P.sc);                                     // Eq (3.18), (3.19) rows 1-2
  D.L_se = eso_gains(sc_eso_nominal(P.sc.slave), P.slave_observer);    // Eq (3.19) row 3
  D.L_me = eso_gains(sc_eso_nominal(P.sc.master), P.master_observer);  // Eq (3.19) row 4
  return D;
}

Eigen::VectorXd sc_eso_conditions(const ScEsoParams& P, const ScEsoGains& g) {
  const Eigen::VectorXd c = sc_conditions(P.sc, g.sc);
  const int n = P.sc.master.order();
  Eigen::VectorXd r(c.size() + 2 * (n + 1));
  r.head(c.size()) = c;
  const Eigen::VectorXd es = eso_error_poly(sc_eso_nominal(P.sc.slave), g.L_se);
  const Eigen::VectorXd em = eso_error_poly(sc_eso_nominal(P.sc.master), g.L_me);
  for (int i = 0; i <= n; ++i) {
    r(c.size() + i) = (es(i) - P.slave_observer(i)) / std::max(1.0, std::abs(P.slave_observer(i)));
    r(c.size() + n + 1 + i) = (em(i) - P.master_observer(i)) / std::max(1.0, std::abs(P.master_observer(i)));
  }
  return r;
}

}  // namespace csc::design
