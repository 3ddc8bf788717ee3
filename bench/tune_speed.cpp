// bench/tune_speed — csc-tune at the thesis' scale (a printed table, not a test): 1,000
// evaluations of config/ch6_tune_example.yaml (10 s trials, Sec 6.2 / Fig 6.11) with ISRES,
// the NLopt algorithm closest to the thesis' genetic algorithm, on one thread and on every
// core — the same result checked — and where one evaluation's time goes.
//
//  [1] runtime::tune, 1,000 evaluations (goal: under 5 s on this 2-core machine), for
//      (a) the design choices p, q (the gains then solve Theorem 6.2) and
//      (b) the raw gains (--gains, r_m in [-40, 60]) as the thesis' GA tuned them.
//  [2] for candidates of each search (every 20th of its history): loading the trial and solving
//      the design, the stability check of the true delayed loop (its rightmost roots, which the
//      loader computes too), the 10 s simulation without recordings, the ITAE.
//
//   bench_tune_speed [evaluations=1000]
#include <algorithm>
#include <chrono>
#include <cstdio>
#include <cstdlib>
#include <string>
#include <thread>
#include <vector>

#include "config/number_text.hpp"
#include "control/closed_loop.hpp"
#include "control/architectures/csc_bilateral.hpp"
#include "control/loop_analysis.hpp"
#include "runtime/offline_sim.hpp"
#include "runtime/trial.hpp"
#include "runtime/tuning.hpp"

using namespace csc;

namespace {

using Clock = std::chrono::steady_clock;
double seconds_since(Clock::time_point t0) { return std::chrono::duration<double>(Clock::now() - t0).count(); }

struct Search {
  const char* name;
  std::vector<runtime::TuneParam> params;
  bool all_gains;
};

runtime::TuneOptions options(const Search& s, int evals, int jobs) {
  runtime::TuneOptions o;
  o.algorithm = runtime::TuneAlgorithm::Isres;
  o.max_evals = evals;
  o.seed = 1;
  o.all_gains = s.all_gains;
  o.jobs = jobs;
  return o;
}

struct Phases {
  double load = 0, stability = 0, simulate = 0, itae = 0;
  int n = 0, simulated = 0;
};

/// Times the phases of an evaluation on some of the candidates of `r`.
Phases phases(const std::string& file, const runtime::TuneResult& r) {
  Phases p;
  for (std::size_t k = 0; k < r.history.size(); k += 20) {
    const auto& e = r.history[k];
    std::vector<std::string> ov = r.tuned_overrides;  // the caller's and the gains the file lacked, then the values
    ov.resize(ov.size() - r.params.size());
    for (std::size_t i = 0; i < r.params.size(); ++i) ov.push_back(r.params[i].path + "=" + config::g17(e.values[i]));
    ov.push_back("safety.allow_unstable_design=true");
    auto t0 = Clock::now();
    std::unique_ptr<runtime::Trial> trial;
    try {
      trial = runtime::load_trial(file, ov);
    } catch (const std::exception&) {
      continue;  // a candidate the loader refuses (penalized without a simulation)
    }
    p.load += seconds_since(t0);
    // The same stability check again, on its own: the loop of the designed laws, its roots.
    const auto& arch = dynamic_cast<const control::CscBilateralArchitecture&>(*trial->arch);
    const auto& P = arch.params();
    const auto loop = control::build_bilateral_loop(control::make_master_law(P, arch.design().gains),
                                                    control::make_slave_law(P, arch.design().gains), P.master, P.slave,
                                                    P.k_e, P.b_e, P.T, P.T);
    control::DesignReport rep;
    t0 = Clock::now();
    control::analyse_loop(loop.system, false, rep);
    p.stability += seconds_since(t0);
    ++p.n;
    if (e.penalized) continue;
    runtime::SimOptions so;
    so.capture = {"x_m1", "F_m", "x_s1", "F_e"};
    t0 = Clock::now();
    const auto res = runtime::simulate(*trial, so);
    p.simulate += seconds_since(t0);
    t0 = Clock::now();
    (void)runtime::itae_from_recordings(res.captured);
    p.itae += seconds_since(t0);
    ++p.simulated;
  }
  return p;
}

}  // namespace

int main(int argc, char** argv) {
  runtime::keep_freed_memory();  // as csc-tune does
  const int evals = argc > 1 ? std::atoi(argv[1]) : 1000;
  const std::string file = std::string(CSC_SOURCE_DIR) + "/config/ch6_tune_example.yaml";
  const int cores = static_cast<int>(std::max(1u, std::thread::hardware_concurrency()));
  const std::vector<Search> searches{
      {"p, q (Theorem 6.2)", {runtime::parse_tune_param("design.p=0.5:5"), runtime::parse_tune_param("design.q=1:20")}, false},
      {"raw gains (GA of Fig 6.11)", {runtime::parse_tune_param("design.gains.r_m=-40:60")}, true}};
  double l[3] = {0, 0, 0};
  std::printf("bench_tune_speed: %d evaluations of ch6_tune_example (10 s trials), ISRES seed 1, %d cores, load %.2f\n\n",
              evals, cores, getloadavg(l, 3) > 0 ? l[0] : -1.0);
  std::printf("[1] runtime::tune\n  %-28s %7s %10s %10s %9s %10s %s\n", "search", "evals", "1 thread", "all cores", "speed-up",
              "penalized", "same result");
  std::vector<runtime::TuneResult> results;
  for (const auto& s : searches) {
    auto t0 = Clock::now();
    const auto serial = runtime::tune(file, {}, s.params, options(s, evals, 1));
    const double t1 = seconds_since(t0);
    t0 = Clock::now();
    const auto par = runtime::tune(file, {}, s.params, options(s, evals, cores));
    const double tn = seconds_since(t0);
    const bool same = par.report_yaml == serial.report_yaml && par.tuned_yaml == serial.tuned_yaml;
    std::printf("  %-28s %7d %9.2fs %9.2fs %8.2fx %10d %s\n", s.name, par.evaluations, t1, tn, t1 / tn, par.penalized,
                same ? "yes" : "NO");
    std::fflush(stdout);
    results.push_back(par);
  }
  std::printf("  goal: 1,000 evaluations in under 5 s on 2 cores\n");

  std::printf("\n[2] one evaluation, mean ms (candidates sampled from each search)\n");
  std::printf("  %-28s %6s %14s %16s %14s %8s\n", "search", "n", "load+design", "of it stability", "simulate 10 s", "ITAE");
  for (std::size_t i = 0; i < searches.size(); ++i) {
    const Phases p = phases(file, results[i]);
    const double ms = 1e3;
    std::printf("  %-28s %6d %14.2f %16.2f %14.2f %8.3f\n", searches[i].name, p.n, ms * p.load / std::max(p.n, 1),
                ms * p.stability / std::max(p.n, 1), ms * p.simulate / std::max(p.simulated, 1),
                ms * p.itae / std::max(p.simulated, 1));
  }
  std::printf("  (a penalized candidate, an unstable true delayed loop, is not simulated)\n");
  return 0;
}
