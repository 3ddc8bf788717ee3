// csc-teleop — solve time of the generalized CSC design (Ch 11) for k = l = n = 1…8.
//
// Problem family (thesis plants of Section 11.3, varied per node so no symmetry helps):
//   master j: a2 = −7.1429 (1 + 0.05 j), b = 0.2656 (1 + 0.03 j); slave j: a2 = −6.25 (1 + 0.04 j),
//   b = 0.2729 (1 − 0.02 j); authority α_sj^i ∝ 1 + ((i + 2j) mod 3), rows summing to 1;
//   k_e = 20, k_f = 0.1 / n (each master sums n slaves' forces, so the total reflected gain
//   stays that of one 0.1 link for every n); poles p_i = 2 + 1.5 i, q_j = 4 + 1.5 j;
//   delays T_mj^i = 0.1 + 0.02 ((i + j) mod 3), T_sj^i = 0.15 + 0.02 ((i + 2j) mod 3) s.
// Design: delays discarded (as the thesis), per-block conditions, default options except no
// true-delay root computation; the stability verdict (Taylor-delayed Ã at the link delays) is
// computed for every solution and the Eq (B.1) LMI (DSDP) for the chosen one.
// Counters: solutions = distinct real solutions returned, exhaustive = 1 when the search is
// certified complete (n!·n! ≤ 1000: n ≤ 4), stable = 1 when the chosen design is stable.
// BM_CscMultilateralTaylor: the same with the Taylor-delay design (continuation + full system).
#include <benchmark/benchmark.h>

#include "design/csc_multilateral.hpp"

using namespace csc::design;

namespace {

CscMultilateralParams family(int n) {
  CscMultilateralParams P;
  for (int j = 0; j < n; ++j) {
    P.masters.push_back({0.0, -7.1429 * (1 + 0.05 * j), 0.2656 * (1 + 0.03 * j)});
    P.slaves.push_back({0.0, -6.25 * (1 + 0.04 * j), 0.2729 * (1 - 0.02 * j)});
  }
  P.alpha.resize(n, n);
  for (int j = 0; j < n; ++j) {
    for (int i = 0; i < n; ++i) P.alpha(j, i) = 1.0 + ((i + 2 * j) % 3);
    P.alpha.row(j) /= P.alpha.row(j).sum();
  }
  P.k_e = Eigen::VectorXd::Constant(n, 20.0);
  P.k_f = Eigen::MatrixXd::Constant(n, n, 0.1 / n);
  P.T_m.resize(n, n);
  P.T_s.resize(n, n);
  for (int j = 0; j < n; ++j)
    for (int i = 0; i < n; ++i) {
      P.T_m(j, i) = 0.1 + 0.02 * ((i + j) % 3);
      P.T_s(j, i) = 0.15 + 0.02 * ((i + 2 * j) % 3);
    }
  P.p.resize(n);
  P.q.resize(n);
  for (int i = 0; i < n; ++i) {
    P.p(i) = 2.0 + 1.5 * i;
    P.q(i) = 4.0 + 1.5 * i;
  }
  return P;
}

void run(benchmark::State& state, DelayModel model) {
  const int n = static_cast<int>(state.range(0));
  const CscMultilateralParams P = family(n);
  CscMultilateralOptions o;
  o.delays = model;
  o.true_delay_roots = false;
  o.lmi_all_max = 0;
  std::size_t solutions = 0;
  bool complete = false, stable = false;
  for (auto _ : state) {
    const CscMultilateralDesign d = design_csc_multilateral(P, o);
    solutions = d.solutions.size();
    complete = d.complete;
    const auto& s = d.chosen_solution().stability;
    stable = s.hurwitz && s.lmi && s.lmi->feasible;
    benchmark::DoNotOptimize(d.solutions.data());
  }
  state.counters["solutions"] = static_cast<double>(solutions);
  state.counters["exhaustive"] = complete ? 1 : 0;
  state.counters["stable"] = stable ? 1 : 0;
}

void BM_CscMultilateralSolve(benchmark::State& state) { run(state, DelayModel::Discarded); }
void BM_CscMultilateralTaylor(benchmark::State& state) { run(state, DelayModel::Taylor); }

}  // namespace

BENCHMARK(BM_CscMultilateralSolve)->DenseRange(1, 8)->Unit(benchmark::kMillisecond);
BENCHMARK(BM_CscMultilateralTaylor)->DenseRange(1, 8)->Unit(benchmark::kMillisecond);

BENCHMARK_MAIN();
