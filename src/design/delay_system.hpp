// csc-teleop — linear retarded delay systems: Taylor model, characteristic roots, margins.
//
//   x'(t) = A0 x(t) + sum_k A_k x(t - tau_k),   tau_k >= 0
//   characteristic matrix  Delta(s) = s I - A0 - sum_k A_k exp(-s tau_k)
//
// The thesis designs with the first-order Taylor model x(t - tau) ~ x - tau x' (Eq 6.36);
// rightmost_roots() gives the true (infinite-dimensional) spectrum so the two can be
// compared. Offline analysis only: allocates, may throw DesignError.
#pragma once

#include <complex>
#include <vector>

#include <Eigen/Dense>

#include "design/design_error.hpp"

namespace csc::design {

struct DelayTerm {
  double tau = 0.0;   ///< delay [s], >= 0
  Eigen::MatrixXd A;  ///< n x n
};

struct DelaySystem {
  Eigen::MatrixXd A0;               ///< n x n
  std::vector<DelayTerm> delayed;   ///< may be empty
};

/// First-order Taylor model: (I + sum tau_k A_k) x' = (A0 + sum A_k) x. Returns
/// (I + sum tau_k A_k)^-1 (A0 + sum A_k). Throws DesignError if the left matrix is singular
/// (reciprocal condition number below 1e-12) or dimensions disagree.
Eigen::MatrixXd taylor_matrix(const DelaySystem& sys);
Eigen::VectorXcd taylor_eigenvalues(const DelaySystem& sys);

struct CharacteristicRoots {
  std::vector<std::complex<double>> roots;  ///< rightmost first (ties: larger Im first);
                                            ///< repeated by multiplicity
  double spectral_abscissa = 0.0;           ///< max Re over all roots (= Re roots[0])
  int collocation_points = 0;               ///< N of the accepted discretisation (0: no delay)
  double max_residual = 0.0;  ///< max over `roots` of sigma_min(Delta(s)) /
                              ///< (|s| + ||A0|| + sum ||A_k|| |exp(-s tau_k)|)
};

/// The `count` rightmost characteristic roots (with multiplicity).
/// Method: Chebyshev collocation of the infinitesimal generator on [-tau_max, 0] (Breda,
/// Maset, Vermiglio, SIAM J. Sci. Comput. 27 (2005)), keeping the history only of the part
/// y = W^T x the delayed terms see (r = rank of the stacked A_k; dimension n + r N). Every
/// eigenvalue is refined by Newton's method on det Delta(s) (step 1 / tr(Delta^-1 Delta'))
/// and accepted if sigma_min(Delta(s)) is small, so returned roots are true roots whatever
/// the discretisation error. N starts at about tau_max (||A0|| + sum ||A_k||) / 2 + 8 (at
/// most 64) and grows by 1.5 until the `count` rightmost refined roots agree between two
/// successive N; past a generator dimension of 1600 the last result is returned. Roots with
/// |s| tau_max much above N are not resolved. Multiplicity = number of collocation
/// eigenvalues clustered at the root. Without positive delays: the eigenvalues of
/// A0 + sum A_k. Throws DesignError on bad input or if no root could be refined.
CharacteristicRoots rightmost_roots(const DelaySystem& sys, int count = 8);

/// Largest factor by which ALL delays can be scaled together, from the present ones, before
/// a root reaches Re s >= 0:
///  - stable at factor 1: the first factor > 1 at which the spectral abscissa reaches 0,
///    found by a geometric scan (ratio 1.1) up to `max_factor` and bisection (relative 1e-6);
///    none found up to `max_factor` -> unbounded = true, factor = max_factor;
///  - unstable at factor 1: the first unstable factor scanning up from 0 (linear grid of
///    0.05, then bisection), i.e. the loop is stable for all factors in [0, factor);
///    0 if it is unstable already without delay.
/// A crossing and re-crossing within one scan step is not detected.
/// The work is bounded: every root computation costs about dim^3 for its collocation
/// generator(s) of dimension dim, and the whole search may spend `kDelayMarginWork` (about three
/// solves at the largest generator, 10–30 s here). Large scaled delays need large
/// generators (the rightmost roots crowd towards the imaginary axis as the delay grows, e.g. a
/// loop that is stable for every delay); when the budget runs out the search stops with
/// complete = false and `factor` = the largest factor verified (stable at 1: every factor up
/// to it was stable on the scan grid; unstable at 1: the loop is stable below it).
struct DelayMargin {
  bool unbounded = false;
  double factor = 0.0;
  bool complete = true;      ///< false: stopped at the work limit, `factor` is a lower bound
  double work_dim3 = 0.0;    ///< work spent: sum of dim^3 over the generators solved
};
constexpr double kDefaultMaxDelayFactor = 100.0;
/// Work limit of delay_margin(): sum over its generator eigenvalue solves of dim^3.
constexpr double kDelayMarginWork = 3.0 * 1600.0 * 1600.0 * 1600.0;
DelayMargin delay_margin(const DelaySystem& sys, double max_factor = kDefaultMaxDelayFactor,
                         double work_limit = kDelayMarginWork);

enum class Verdict { Stable, Marginal, Unstable };
/// Stable if abscissa < -tol, Unstable if abscissa > tol, Marginal otherwise.
Verdict verdict(double spectral_abscissa, double tol);
const char* to_string(Verdict v) noexcept;

/// det Delta(s) (for tests and diagnostics).
std::complex<double> characteristic_determinant(const DelaySystem& sys, std::complex<double> s);

}  // namespace csc::design
