// csc-teleop — strict LMIs through DSDP (see lmi.hpp for the normalised problem).
//
// DSDP solves the dual form  maximise bᵀy  subject to  C_b − Σ_i y_i A_{b,i} ⪰ 0  per block b,
// with every matrix given as its packed lower triangle (entry (r, c), r ≥ c, at
// r (r + 1)/2 + c) and variable 0 meaning C. The normalisation Σ_i tr X_i = 1 is eliminated:
// X = X_c + Σ_e y_e D_e with X_c = E_00 of X_1 and, for every other entry e = (i, a, b),
// D_e = E_ab of X_i minus (a == b) E_00 of X_1 (E_ab: the symmetric unit matrix of (a, b)).
// The unknowns are y = [t, y_e …] and the blocks
//   constraint j:   −F_j(X)/s − t I ⪰ 0   (C = −F_j(X_c)/s, A_t = I, A_e = F_j(D_e)/s)
//   variable i:      X_i − t I ⪰ 0        (C = X_c,i,       A_t = I, A_e = −D_e,i)
// (s: the largest entry of the F_j(D_e), so the data are of order one), b = e_t. Every point
// has t ≤ 1/Σ n_i (from X_i ⪰ t I and the trace), and t = −max|F|, X = X_c is feasible: the
// program is feasible and bounded, t* > 0 iff the strict LMIs are feasible, and t* < 0 for
// robustly infeasible ones (t* = 0 on the boundary, e.g. a marginally stable A).
#include "design/lmi.hpp"

#include <dsdp5.h>

#include <algorithm>
#include <cmath>
#include <cstdio>
#include <memory>
#include <mutex>

namespace csc::design {

namespace {

// One variable entry (a, b) of X_i, a ≤ b, and its DSDP index (1-based; t is 1).
struct Entry {
  int var = 0, a = 0, b = 0;
};

Eigen::MatrixXd unit_symmetric(int n, int a, int b) {
  Eigen::MatrixXd E = Eigen::MatrixXd::Zero(n, n);
  E(a, b) = 1.0;
  E(b, a) = 1.0;
  return E;
}

// Sparse packed lower triangle of a symmetric matrix (entries above `drop` in magnitude).
struct Packed {
  std::vector<int> ind;
  std::vector<double> val;
};

Packed pack(const Eigen::MatrixXd& M, double drop = 0.0) {
  Packed p;
  for (int r = 0; r < M.rows(); ++r)
    for (int c = 0; c <= r; ++c)
      if (std::abs(M(r, c)) > drop) {
        p.ind.push_back(r * (r + 1) / 2 + c);
        p.val.push_back(M(r, c));
      }
  return p;
}

const char* reason_text(DSDPTerminationReason r) {
  switch (r) {
    case DSDP_CONVERGED: return "converged";
    case DSDP_INFEASIBLE_START: return "infeasible start";
    case DSDP_SMALL_STEPS: return "small steps";
    case DSDP_INDEFINITE_SCHUR_MATRIX: return "indefinite Schur matrix";
    case DSDP_MAX_IT: return "iteration limit";
    case DSDP_NUMERICAL_ERROR: return "numerical error";
    case DSDP_UPPERBOUND: return "objective bound reached";
    case DSDP_USER_TERMINATION: return "user termination";
    case CONTINUE_ITERATING: return "not finished";
  }
  return "unknown";
}

const char* type_text(DSDPSolutionType t) {
  switch (t) {
    case DSDP_PDUNKNOWN: return "primal/dual status unknown";
    case DSDP_PDFEASIBLE: return "primal and dual feasible";
    case DSDP_UNBOUNDED: return "dual unbounded";
    case DSDP_INFEASIBLE: return "dual infeasible";
  }
  return "unknown";
}

struct DsdpHandle {
  DSDP p = nullptr;
  ~DsdpHandle() {
    if (p) DSDPDestroy(p);
  }
};

void check(int code, const char* what) {
  if (code != 0) throw DesignError(std::string("LMI: DSDP failed in ") + what + " (code " + std::to_string(code) + ")");
}

std::string g6(double v) {
  char b[32];
  std::snprintf(b, sizeof b, "%.6g", v);
  return b;
}

}  // namespace

LmiResult solve_lmi(const LmiProblem& prob, const LmiOptions& opt) {
  // DSDP keeps global state (its event log): one solve at a time (csc-tune designs candidates
  // on several threads).
  static std::mutex dsdp;
  const std::lock_guard<std::mutex> one_at_a_time(dsdp);
  const std::size_t nv = prob.variable_sizes.size();
  if (nv == 0) throw DesignError("LMI: no variables");
  if (prob.variable_names.size() != nv) throw DesignError("LMI: one name per variable expected");
  if (prob.constraints.empty()) throw DesignError("LMI: no constraints");
  std::vector<Eigen::MatrixXd> zero(nv);
  for (std::size_t i = 0; i < nv; ++i) {
    const int n = prob.variable_sizes[i];
    if (n < 1) throw DesignError("LMI: variable " + prob.variable_names[i] + " has size " + std::to_string(n));
    zero[i] = Eigen::MatrixXd::Zero(n, n);
  }
  // X_c (trace 1) and the directions D_e of the remaining entries.
  std::vector<Eigen::MatrixXd> Xc = zero;
  Xc[0](0, 0) = 1.0;
  std::vector<Entry> entries;
  std::vector<std::vector<Eigen::MatrixXd>> D;
  for (std::size_t i = 0; i < nv; ++i) {
    const int n = prob.variable_sizes[i];
    for (int a = 0; a < n; ++a)
      for (int b = a; b < n; ++b) {
        if (i == 0 && a == 0 && b == 0) continue;  // eliminated by the trace
        entries.push_back({static_cast<int>(i), a, b});
        std::vector<Eigen::MatrixXd> d = zero;
        d[i] = unit_symmetric(n, a, b);
        if (a == b) d[0](0, 0) -= 1.0;
        D.push_back(std::move(d));
      }
  }
  const int m = 1 + static_cast<int>(entries.size());  // t, then the entries

  // The constraint maps at X_c and the D_e (F is linear: F(X) = F(X_c) + Σ y_e F(D_e)).
  std::vector<Eigen::MatrixXd> Fc(prob.constraints.size());
  std::vector<std::vector<Eigen::MatrixXd>> FD(prob.constraints.size());
  double scale = 0.0;
  auto image = [&](const LmiConstraint& c, const std::vector<Eigen::MatrixXd>& X) {
    Eigen::MatrixXd F = c.F(X);
    if (F.rows() != c.size || F.cols() != c.size)
      throw DesignError("LMI: constraint " + c.name + " returns a " + std::to_string(F.rows()) + "×" +
                        std::to_string(F.cols()) + " matrix, expected " + std::to_string(c.size));
    if (!F.allFinite()) throw DesignError("LMI: constraint " + c.name + " has non-finite entries");
    if ((F - F.transpose()).cwiseAbs().maxCoeff() > 1e-12 * (1.0 + F.cwiseAbs().maxCoeff()))
      throw DesignError("LMI: constraint " + c.name + " is not symmetric");
    scale = std::max(scale, F.cwiseAbs().maxCoeff());
    return Eigen::MatrixXd(0.5 * (F + F.transpose()));
  };
  for (std::size_t j = 0; j < prob.constraints.size(); ++j) {
    const LmiConstraint& c = prob.constraints[j];
    if (c.size < 1 || !c.F) throw DesignError("LMI: constraint " + c.name + " has no size or no map");
    if (image(c, zero).cwiseAbs().maxCoeff() > 0.0) throw DesignError("LMI: constraint " + c.name + " is not linear (F(0) ≠ 0)");
    Fc[j] = image(c, Xc);
    for (const auto& d : D) FD[j].push_back(image(c, d));
  }
  if (!(scale > 0.0) || !std::isfinite(scale)) throw DesignError("LMI: the constraints do not depend on the variables");

  DsdpHandle h;
  check(DSDPCreate(m, &h.p), "DSDPCreate");
  SDPCone cone = nullptr;
  const int nblocks = static_cast<int>(prob.constraints.size() + nv);
  check(DSDPCreateSDPCone(h.p, nblocks, &cone), "DSDPCreateSDPCone");
  check(DSDPSetDualObjective(h.p, 1, 1.0), "DSDPSetDualObjective");
  for (int v = 2; v <= m; ++v) check(DSDPSetDualObjective(h.p, v, 0.0), "DSDPSetDualObjective");

  // DSDP keeps pointers to the data: everything lives in `store` until DSDPDestroy.
  std::vector<std::unique_ptr<Packed>> store;
  auto set = [&](int block, int var, int n, const Eigen::MatrixXd& M) {
    auto p = std::make_unique<Packed>(pack(M));
    if (p->ind.empty()) return;
    check(SDPConeSetASparseVecMat(cone, block, var, n, 1.0, 0, p->ind.data(), p->val.data(), static_cast<int>(p->ind.size())),
          "SDPConeSetASparseVecMat");
    store.push_back(std::move(p));
  };
  int block = 0;
  for (std::size_t j = 0; j < prob.constraints.size(); ++j, ++block) {
    const int n = prob.constraints[j].size;
    check(SDPConeSetBlockSize(cone, block, n), "SDPConeSetBlockSize");
    set(block, 0, n, -Fc[j] / scale);
    set(block, 1, n, Eigen::MatrixXd::Identity(n, n));
    for (std::size_t e = 0; e < entries.size(); ++e) set(block, static_cast<int>(e) + 2, n, FD[j][e] / scale);
  }
  for (std::size_t i = 0; i < nv; ++i, ++block) {
    const int n = prob.variable_sizes[i];
    check(SDPConeSetBlockSize(cone, block, n), "SDPConeSetBlockSize");
    set(block, 0, n, Xc[i]);
    set(block, 1, n, Eigen::MatrixXd::Identity(n, n));
    for (std::size_t e = 0; e < entries.size(); ++e) set(block, static_cast<int>(e) + 2, n, -D[e][i]);
  }
  check(DSDPSetGapTolerance(h.p, opt.gap_tolerance), "DSDPSetGapTolerance");
  check(DSDPSetMaxIts(h.p, opt.max_iterations), "DSDPSetMaxIts");
  check(DSDPSetup(h.p), "DSDPSetup");
  const int solve_code = DSDPSolve(h.p);
  DSDPTerminationReason why = CONTINUE_ITERATING;
  DSDPSolutionType type = DSDP_PDUNKNOWN;
  DSDPStopReason(h.p, &why);
  DSDPGetSolutionType(h.p, &type);
  std::vector<double> y(static_cast<std::size_t>(m), 0.0);
  check(DSDPGetY(h.p, y.data(), m), "DSDPGetY");
  int its = 0;
  DSDPGetIts(h.p, &its);

  LmiResult r;
  r.iterations = its;
  r.solver_status = std::string("DSDP: ") + reason_text(why) + ", " + type_text(type) + " after " + std::to_string(its) +
                    " iterations" + (solve_code != 0 ? " (DSDPSolve returned " + std::to_string(solve_code) + ")" : "");
  r.X = Xc;
  for (std::size_t e = 0; e < entries.size(); ++e)
    for (std::size_t i = 0; i < nv; ++i) r.X[i] += y[e + 1] * D[e][i];
  // Independent check of the certificate: eigenvalues with Eigen at the returned X.
  bool certified = true;
  for (std::size_t i = 0; i < nv; ++i) {
    const double lo = Eigen::SelfAdjointEigenSolver<Eigen::MatrixXd>(r.X[i], Eigen::EigenvaluesOnly).eigenvalues().minCoeff();
    r.min_eig_X.push_back(lo);
    certified = certified && lo > 0.0;
  }
  for (const auto& c : prob.constraints) {
    const Eigen::MatrixXd F = c.F(r.X);
    const double hi =
        Eigen::SelfAdjointEigenSolver<Eigen::MatrixXd>(0.5 * (F + F.transpose()), Eigen::EigenvaluesOnly).eigenvalues().maxCoeff();
    r.max_eig_F.push_back(hi);
    certified = certified && hi < 0.0;
  }
  r.margin = y[0];
  const bool solver_ok = why == DSDP_CONVERGED || why == DSDP_UPPERBOUND;
  r.feasible = certified && r.margin > opt.tolerance;
  const double min_x = *std::min_element(r.min_eig_X.begin(), r.min_eig_X.end());
  const double max_f = *std::max_element(r.max_eig_F.begin(), r.max_eig_F.end());
  if (r.feasible) {
    r.reason = "feasible: margin t* = " + g6(r.margin) + "; the certificate has min eig X = " + g6(min_x) +
               " > 0 and max eig F(X) = " + g6(max_f) + " < 0 (normalised: Σ tr X = 1)";
  } else if (!solver_ok) {
    r.reason = "undecided: the solver stopped early (" + r.solver_status + "); best margin t* = " + g6(r.margin);
  } else if (r.margin > opt.tolerance) {
    r.reason = "not certified: the solver reports margin t* = " + g6(r.margin) + " but at its point min eig X = " +
               g6(min_x) + ", max eig F(X) = " + g6(max_f);
  } else {
    r.reason = "infeasible: no X > 0 with F(X) < 0; the best normalised point (Σ tr X = 1) has margin t* = " +
               g6(r.margin) + " ≤ " + g6(opt.tolerance);
  }
  return r;
}

LmiResult lyapunov_lmi(const Eigen::MatrixXd& A, const LmiOptions& options) {
  if (A.rows() != A.cols() || A.rows() == 0) throw DesignError("Lyapunov LMI: A must be square and non-empty");
  if (!A.allFinite()) throw DesignError("Lyapunov LMI: A has non-finite entries");
  LmiProblem p;
  p.variable_names = {"P"};
  p.variable_sizes = {static_cast<int>(A.rows())};
  p.constraints.push_back({"AᵀP + PA", static_cast<int>(A.rows()),
                           [A](const std::vector<Eigen::MatrixXd>& X) -> Eigen::MatrixXd {
                             return A.transpose() * X[0] + X[0] * A;
                           }});
  return solve_lmi(p, options);
}

Eigen::MatrixXd krasovskii_matrix(const Eigen::MatrixXd& A, const std::vector<Eigen::MatrixXd>& Ad, const Eigen::MatrixXd& L1,
                                  const std::vector<Eigen::MatrixXd>& L2) {
  const Eigen::Index n = A.rows();
  const auto K = static_cast<Eigen::Index>(Ad.size());
  if (L2.size() != Ad.size()) throw DesignError("Krasovskii LMI: one L2 per delayed term expected");
  Eigen::MatrixXd M = Eigen::MatrixXd::Zero(n * (K + 1), n * (K + 1));
  Eigen::MatrixXd top = A.transpose() * L1 + L1 * A;
  for (const auto& L : L2) top += L;
  M.topLeftCorner(n, n) = top;
  for (Eigen::Index k = 0; k < K; ++k) {
    const auto kk = static_cast<std::size_t>(k);
    const Eigen::MatrixXd LA = L1 * Ad[kk];
    M.block(0, n * (k + 1), n, n) = LA;
    M.block(n * (k + 1), 0, n, n) = LA.transpose();
    M.block(n * (k + 1), n * (k + 1), n, n) = -L2[kk];
  }
  return M;
}

LmiResult delay_independent_lmi(const Eigen::MatrixXd& A, const std::vector<Eigen::MatrixXd>& Ad, const LmiOptions& options) {
  const Eigen::Index n = A.rows();
  if (A.cols() != n || n == 0) throw DesignError("delay-independent LMI: A must be square and non-empty");
  if (Ad.empty()) throw DesignError("delay-independent LMI: no delayed term (use lyapunov_lmi)");
  for (const auto& M : Ad)
    if (M.rows() != n || M.cols() != n) throw DesignError("delay-independent LMI: every A_k must be the size of A");
  if (!A.allFinite()) throw DesignError("delay-independent LMI: A has non-finite entries");
  for (const auto& M : Ad)
    if (!M.allFinite()) throw DesignError("delay-independent LMI: A_k has non-finite entries");
  LmiProblem p;
  p.variable_names = {"L1"};
  p.variable_sizes = {static_cast<int>(n)};
  for (std::size_t k = 0; k < Ad.size(); ++k) {
    p.variable_names.push_back(Ad.size() == 1 ? "L2" : "L2_" + std::to_string(k + 1));
    p.variable_sizes.push_back(static_cast<int>(n));
  }
  const int size = static_cast<int>(n * static_cast<Eigen::Index>(Ad.size() + 1));
  p.constraints.push_back({"Eq 8.24", size, [A, Ad](const std::vector<Eigen::MatrixXd>& X) -> Eigen::MatrixXd {
                             return krasovskii_matrix(A, Ad, X[0], std::vector<Eigen::MatrixXd>(X.begin() + 1, X.end()));
                           }});
  return solve_lmi(p, options);
}

std::string lyapunov_certificate_text(const LmiResult& r, const std::string& label) {
  const auto g6 = [](double v) {
    char b[40];
    std::snprintf(b, sizeof b, "%.6g", v);
    return std::string(b);
  };
  if (!r.feasible || r.X.empty()) return "No Lyapunov certificate (" + label + "): " + r.reason;
  const Eigen::MatrixXd& P = r.X.front();
  std::string s = "Lyapunov certificate (" + label + ") P = [";
  for (Eigen::Index i = 0; i < P.rows(); ++i) {
    s += i ? "; " : "";
    for (Eigen::Index j = 0; j < P.cols(); ++j) s += (j ? " " : "") + g6(P(i, j));
  }
  return s + "], margin t* = " + g6(r.margin);
}

}  // namespace csc::design
