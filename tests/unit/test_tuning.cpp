// The tuner of item 8 (issue 3): the ITAE criterion of Eq (6.51)/(9.30) against closed forms
// and against an integral computed here from the simulator's recordings; NLopt improving the
// Ch 6 delayed scenario within a bounded number of evaluations; the tuned file reproducing the
// reported objective; bounds, penalties, bad parameter paths, and seeded reproducibility; and
// the same on a second architecture (csc_nonlinear, Ch 7: design choices and raw gains, the
// tuned file re-run through runtime::simulate and the ITAE recomputed here), clear errors
// for specs that do not fit an architecture, csc-design / csc-sim accepting the tuned file.
#include <gtest/gtest.h>

#include <cmath>
#include <fstream>
#include <numbers>

#include "config/value.hpp"
#include "runtime/offline_sim.hpp"
#include "runtime/recording.hpp"
#include "runtime/trial.hpp"
#include "runtime/tune_files.hpp"
#include "runtime/tuning.hpp"
#include "support/process.hpp"
#include "support/reference.hpp"

using namespace csc;

namespace {

bool rel_close(double a, double b, double rel) { return std::abs(a - b) <= rel * std::max(std::abs(a), std::abs(b)); }

std::vector<double> grid(double t_end, double dt) {
  std::vector<double> t;
  const auto n = static_cast<std::size_t>(std::llround(t_end / dt));
  for (std::size_t i = 0; i <= n; ++i) t.push_back(static_cast<double>(i) * dt);
  return t;
}

const std::string kDelay = test::source_path("config/ch6_delay.yaml");
// Short runs keep the suite fast: 2 s of the 20 s scenario still show the transient.
const std::vector<std::string> kShort = {"trial.duration_s=2"};

// An independent ITAE from the recordings of a run, written here (not through the library,
// trapezoidal rule):
// master.csv holds x_m1 and F_m, slave.csv x_s1 and F_e, both on the same 1 ms grid.
double itae_here(const runtime::Recording& m, const runtime::Recording& s) {
  const auto& t = m.data[static_cast<std::size_t>(m.column("t_s"))];
  const auto& xm = m.data[static_cast<std::size_t>(m.column("x_m1"))];
  const auto& fm = m.data[static_cast<std::size_t>(m.column("F_m"))];
  const auto& ts = s.data[static_cast<std::size_t>(s.column("t_s"))];
  const auto& xs = s.data[static_cast<std::size_t>(s.column("x_s1"))];
  const auto& fe = s.data[static_cast<std::size_t>(s.column("F_e"))];
  EXPECT_EQ(t, ts);
  double f = 0;
  for (std::size_t i = 1; i < t.size(); ++i) {
    const double g0 = t[i - 1] * (std::abs(xm[i - 1] - xs[i - 1]) + std::abs(fm[i - 1] - fe[i - 1]));
    const double g1 = t[i] * (std::abs(xm[i] - xs[i]) + std::abs(fm[i] - fe[i]));
    f += 0.5 * (t[i] - t[i - 1]) * (g0 + g1);
  }
  return f;
}

runtime::TuneOptions quick(runtime::TuneAlgorithm a, int evals) {
  runtime::TuneOptions o;
  o.algorithm = a;
  o.max_evals = evals;
  return o;
}

}  // namespace

// ---- the objective ---------------------------------------------------------------------

TEST(TuningObjective, ItaeOfSyntheticRecordingsMatchesClosedForms) {
  // Master at 1 kHz, slave at 2 kHz on another grid, an operator recording first that also has
  // F_m (and must not be taken for the master's). x_m = 1, x_s = 1 − e^{−t}: e_m = e^{−t};
  // F_m = 0.5, F_e = 0.5 − sin t: e_f = sin t, which changes sign.
  //   ∫₀ᵀ t e^{−t} dt = 1 − (1 + T) e^{−T},   ∫₀^{2π} t |sin t| dt = π + 3π = 4π.
  const double T = 2 * std::numbers::pi;
  runtime::Recording op, m, s;
  op.path = "operator.csv";
  op.columns = {"t_s", "F_m"};
  op.data.assign(2, {});
  m.path = "master.csv";
  m.columns = {"t_s", "x_m1", "F_m"};
  m.data.assign(3, {});
  for (double x : grid(T, T / 6000)) {
    op.data[0].push_back(x);
    op.data[1].push_back(100.0);
    m.data[0].push_back(x);
    m.data[1].push_back(1.0);
    m.data[2].push_back(0.5);
  }
  s.path = "slave.csv";
  s.columns = {"t_s", "u_s", "x_s1", "F_e"};
  s.data.assign(4, {});
  for (double x : grid(T, T / 12000)) {
    s.data[0].push_back(x);
    s.data[1].push_back(123.0);
    s.data[2].push_back(1 - std::exp(-x));
    s.data[3].push_back(0.5 - std::sin(x));
  }
  const runtime::ItaeParts r = runtime::itae_from_recordings({op, m, s});
  EXPECT_TRUE(rel_close(r.position, 1 - (1 + T) * std::exp(-T), 1e-5)) << r.position;
  EXPECT_TRUE(rel_close(r.force, 4 * std::numbers::pi, 1e-5)) << r.force;
  EXPECT_TRUE(rel_close(r.total(), 1 - (1 + T) * std::exp(-T) + 4 * std::numbers::pi, 1e-5));

  // A diverged run (non-finite samples) is an invalid_argument, which the tuner penalizes.
  auto bad = m;
  bad.data[1][100] = NAN;
  EXPECT_THROW(runtime::itae_from_recordings({op, bad, s}), std::invalid_argument);
  // A missing column is named.
  s.columns[3] = "F_other";
  try {
    runtime::itae_from_recordings({op, m, s});
    FAIL() << "a missing F_e column must be an error";
  } catch (const std::runtime_error& e) {
    EXPECT_NE(std::string(e.what()).find("'F_e'"), std::string::npos) << e.what();
  }
}

// ---- the tuner on the Ch 6 delayed scenario -------------------------------------------

TEST(Tuning, ObjectiveOfTheUntunedTrialIsTheItaeOfItsRecordings) {
  test::TempDir dir("tune-itae");
  auto trial = runtime::load_trial(kDelay, kShort);
  const auto res = runtime::simulate(*trial, {dir.path(), -1, 0});
  ASSERT_TRUE(res.faults.empty());
  const double here = itae_here(runtime::read_recording(dir / "master.csv"), runtime::read_recording(dir / "slave.csv"));
  const runtime::TuneEvaluation e = runtime::evaluate_objective(kDelay, kShort, {}, true);
  ASSERT_FALSE(e.penalized) << e.reason;
  // The tuner integrates the piecewise-linear interpolant exactly, the trapezoidal rule here
  // differs by O(h²) at 1 ms; wrong columns or times would be off by far more.
  EXPECT_TRUE(rel_close(e.objective, here, 1e-5)) << e.objective << " vs " << here;
  EXPECT_GT(e.itae.position, 0);
  EXPECT_GT(e.itae.force, 0);
}

TEST(Tuning, ImprovesTheDelayedScenarioAndTheTunedFileReproducesTheObjective) {
  const std::vector<runtime::TuneParam> params{runtime::parse_tune_param("design.p=0.5:5"),
                                               runtime::parse_tune_param("design.q=1:20")};
  const int budget = 12;
  const runtime::TuneOptions o = quick(runtime::TuneAlgorithm::Sbplx, budget);
  const runtime::TuneResult r = runtime::tune(kDelay, kShort, params, o);
  EXPECT_EQ(r.architecture, "csc_bilateral");
  EXPECT_EQ(r.duration_s, 2.0);
  EXPECT_LE(r.evaluations, budget);
  EXPECT_GE(r.evaluations, 4);
  EXPECT_LE(r.optimizer_calls, budget);
  EXPECT_GE(r.optimizer_calls, r.evaluations);
  EXPECT_EQ(r.history.size(), static_cast<std::size_t>(r.evaluations));
  ASSERT_FALSE(r.before.penalized) << r.before.reason;
  ASSERT_FALSE(r.best.penalized) << r.best.reason;
  // p = 1.7, q = 4 of Eq (6.47) are not ITAE-optimal: a clear improvement within the budget.
  EXPECT_LT(r.best.objective, 0.95 * r.before.objective) << r.before.objective << " -> " << r.best.objective;
  ASSERT_EQ(r.params.size(), 2u);
  EXPECT_EQ(r.params[0].initial, 1.7);
  EXPECT_EQ(r.params[1].initial, 4.0);
  // The files csc-tune writes are runtime/tune_files' text, which tune() returns.
  const std::string report = runtime::tune_report_yaml(r, o);
  EXPECT_EQ(r.report_yaml, report);
  EXPECT_EQ(r.tuned_yaml, runtime::tuned_trial_yaml(r));
  EXPECT_NE(report.find("objective_before: "), std::string::npos);
  EXPECT_NE(report.find("sbplx (NLopt LN_SBPLX)"), std::string::npos);

  // The tuned YAML (with the shortened duration it was tuned on) loads and reproduces the
  // reported objective; the report parses as YAML and says the same.
  test::TempDir dir("tune-out");
  const std::string tuned = dir / "tuned.yaml";
  std::ofstream(tuned) << runtime::tuned_trial_yaml(r);
  auto trial = runtime::load_trial(tuned, {});
  double p = NAN, q = NAN;
  for (const auto& x : trial->report.parameters) {
    if (x.name == "p") p = x.value;
    if (x.name == "q") q = x.value;
  }
  EXPECT_EQ(p, r.params[0].tuned);
  EXPECT_EQ(q, r.params[1].tuned);
  const runtime::TuneEvaluation again = runtime::evaluate_objective(tuned, {}, {}, true);
  EXPECT_TRUE(rel_close(again.objective, r.best.objective, 1e-12)) << again.objective << " vs " << r.best.objective;
  const YAML::Node rep = YAML::Load(report)["tuning"];
  EXPECT_EQ(rep["objective_after"].as<double>(), r.best.objective);
  EXPECT_EQ(rep["objective_before"].as<double>(), r.before.objective);
  EXPECT_EQ(rep["evaluations"].as<int>(), r.evaluations);
  EXPECT_EQ(rep["parameters"][0]["tuned"].as<double>(), r.params[0].tuned);

  // The reproduction check can fail: a 1 % change of the tuned p changes the objective.
  const runtime::TuneEvaluation moved =
      runtime::evaluate_objective(tuned, {"design.p=" + std::to_string(1.01 * r.params[0].tuned)}, {}, true);
  EXPECT_FALSE(rel_close(moved.objective, r.best.objective, 1e-6));
}

TEST(Tuning, RawGainsIncludingRmThroughDesignGains) {
  runtime::TuneOptions o = quick(runtime::TuneAlgorithm::Sbplx, 10);
  o.all_gains = true;
  // (Bounds keep r_m away from 0: there the delayed coupling vanishes and the root finder of
  // the stability report takes about a minute; reported to the lead.)
  const std::vector<runtime::TuneParam> params{runtime::parse_tune_param("design.gains.r_m=10:90")};
  const runtime::TuneResult r = runtime::tune(kDelay, kShort, params, o);
  // r_m (given) first, then the report's other gains with automatic bounds g ± |g|.
  ASSERT_EQ(r.params.size(), 5u);
  EXPECT_EQ(r.params[0].path, "design.gains.r_m");
  EXPECT_EQ(r.params[0].initial, 50.0);  // k_f k_e
  for (std::size_t i = 1; i < r.params.size(); ++i) {
    EXPECT_TRUE(r.params[i].automatic_bounds);
    EXPECT_NEAR(r.params[i].upper - r.params[i].lower, 2 * std::abs(r.params[i].initial), 1e-12);
  }
  // Writing the designed gains out explicitly reproduces the solved design exactly.
  const runtime::TuneEvaluation solved = runtime::evaluate_objective(kDelay, kShort, {}, true);
  EXPECT_EQ(r.before.objective, solved.objective);
  EXPECT_LT(r.best.objective, r.before.objective);
  const std::string report = runtime::tune_report_yaml(r, o);
  EXPECT_EQ(r.report_yaml, report);
  EXPECT_EQ(YAML::Load(report)["tuning"]["mode"].as<std::string>(), "raw gains (design.gains; the design conditions are not solved)");

  test::TempDir dir("tune-gains");
  const std::string tuned = dir / "tuned.yaml";
  std::ofstream(tuned) << runtime::tuned_trial_yaml(r);
  auto trial = runtime::load_trial(tuned, {});
  for (const auto& g : trial->report.gains)
    for (const auto& p : r.params)
      if (p.path == "design.gains." + g.name) EXPECT_EQ(g.value, p.tuned) << g.name;
  EXPECT_TRUE(rel_close(runtime::evaluate_objective(tuned, {}, {}, true).objective, r.best.objective, 1e-12));
}

TEST(Tuning, BoundsAreRespectedEvenFromAStartOutsideThem) {
  // q = 4 lies outside [5, 20]: the search starts from the clamped value and every candidate,
  // including the result, stays within the bounds. A global algorithm probes the edges.
  runtime::TuneOptions o = quick(runtime::TuneAlgorithm::Crs2, 10);
  o.seed = 5;
  const std::vector<runtime::TuneParam> params{runtime::parse_tune_param("design.p=1:3"),
                                               runtime::parse_tune_param("design.q=5:20")};
  const runtime::TuneResult r = runtime::tune(kDelay, {"trial.duration_s=1"}, params, o);
  EXPECT_TRUE(r.params[1].initial_outside_bounds);
  EXPECT_FALSE(r.params[0].initial_outside_bounds);
  ASSERT_FALSE(r.history.empty());
  for (const auto& e : r.history)
    for (std::size_t i = 0; i < params.size(); ++i) {
      EXPECT_GE(e.values[i], params[i].lower) << e.index;
      EXPECT_LE(e.values[i], params[i].upper) << e.index;
    }
  for (std::size_t i = 0; i < params.size(); ++i) {
    EXPECT_GE(r.params[i].tuned, params[i].lower);
    EXPECT_LE(r.params[i].tuned, params[i].upper);
  }
}

TEST(Tuning, SameSeedSameRunOtherSeedOtherRun) {
  const std::vector<runtime::TuneParam> params{runtime::parse_tune_param("design.p=0.5:5"),
                                               runtime::parse_tune_param("design.q=1:20")};
  const std::vector<std::string> ov{"trial.duration_s=1"};
  runtime::TuneOptions o = quick(runtime::TuneAlgorithm::Isres, 5);
  o.seed = 11;
  const auto a = runtime::tune(kDelay, ov, params, o);
  const auto b = runtime::tune(kDelay, ov, params, o);
  ASSERT_EQ(a.history.size(), b.history.size());
  for (std::size_t k = 0; k < a.history.size(); ++k) {
    EXPECT_EQ(a.history[k].values, b.history[k].values) << k;
    EXPECT_EQ(a.history[k].objective, b.history[k].objective) << k;
  }
  EXPECT_EQ(a.tuned_yaml, b.tuned_yaml);
  o.seed = 12;
  const auto c = runtime::tune(kDelay, ov, params, o);
  bool differs = c.history.size() != a.history.size();
  for (std::size_t k = 0; !differs && k < a.history.size(); ++k) differs = a.history[k].values != c.history[k].values;
  EXPECT_TRUE(differs) << "another seed must give another search";
}

TEST(Tuning, ParallelCandidatesGiveTheSerialResult) {
  // Candidates are simulated on several threads; whatever their number, the run is the serial
  // one (one thread: each candidate simulated when NLopt asks for it): the same evaluations in
  // the same order, the same optimum, report and tuned file, progress in the same order.
  const std::vector<runtime::TuneParam> params{runtime::parse_tune_param("design.p=0.5:5"),
                                               runtime::parse_tune_param("design.q=1:20")};
  const std::string file = test::source_path("config/ch6_tune_example.yaml");
  const std::vector<std::string> ov{"trial.duration_s=1"};
  // ISRES over two generations and a half (population 60), CRS2 past its initial population.
  for (auto [alg, evals] : {std::pair{runtime::TuneAlgorithm::Isres, 150}, std::pair{runtime::TuneAlgorithm::Crs2, 70},
                            std::pair{runtime::TuneAlgorithm::Sbplx, 40}}) {
    runtime::TuneOptions o = quick(alg, evals);
    o.seed = 3;
    o.jobs = 1;
    const auto serial = runtime::tune(file, ov, params, o);
    ASSERT_GE(serial.evaluations, 10) << runtime::to_string(alg);
    for (int jobs : {2, 3}) {
      std::vector<int> order;
      o.jobs = jobs;
      o.progress = [&](const runtime::TuneEvaluation& e) { order.push_back(e.index); };
      const auto par = runtime::tune(file, ov, params, o);
      o.progress = nullptr;
      const std::string what = std::string(runtime::to_string(alg)) + ", " + std::to_string(jobs) + " jobs";
      ASSERT_EQ(par.history.size(), serial.history.size()) << what;
      for (std::size_t k = 0; k < serial.history.size(); ++k) {
        EXPECT_EQ(par.history[k].values, serial.history[k].values) << what << " evaluation " << k;
        EXPECT_EQ(par.history[k].objective, serial.history[k].objective) << what << " evaluation " << k;
        EXPECT_EQ(par.history[k].reason, serial.history[k].reason) << what << " evaluation " << k;
      }
      EXPECT_EQ(par.optimizer_calls, serial.optimizer_calls) << what;
      EXPECT_EQ(par.stop_reason, serial.stop_reason) << what;
      EXPECT_EQ(par.report_yaml, serial.report_yaml) << what;
      EXPECT_EQ(par.tuned_yaml, serial.tuned_yaml) << what;
      std::vector<int> want(serial.history.size() + 1);
      for (std::size_t i = 0; i < want.size(); ++i) want[i] = static_cast<int>(i);  // the start (0), then 1, 2, …
      EXPECT_EQ(order, want) << what;
    }
  }
}

// ---- a second architecture: the nonlinear CSC of Ch 7 -----------------------------------

namespace {

const std::string kCh7 = test::source_path("config/ch7_delay.yaml");
// 4 s of the 20 s scenario: long enough for the steady force error to dominate the ITAE.
const std::vector<std::string> kCh7Short = {"trial.duration_s=4"};

// The tuned file, re-run through runtime::simulate here, and its ITAE computed here.
double itae_of_file(const std::string& file, const std::string& tag) {
  test::TempDir dir(tag);
  auto trial = runtime::load_trial(file, {});
  const auto res = runtime::simulate(*trial, {dir.path(), -1, 0});
  EXPECT_TRUE(res.faults.empty());
  return itae_here(runtime::read_recording(dir / "master.csv"), runtime::read_recording(dir / "slave.csv"));
}

}  // namespace

TEST(Tuning, NonlinearCscDesignChoicesImproveAndTheFileReproducesThroughSimulate) {
  const runtime::TuneResult r =
      runtime::tune(kCh7, kCh7Short, {runtime::parse_tune_param("design.p=0.5:8"), runtime::parse_tune_param("design.q=5:40")},
                    quick(runtime::TuneAlgorithm::Sbplx, 12));
  EXPECT_EQ(r.architecture, "csc_nonlinear");
  ASSERT_FALSE(r.before.penalized) << r.before.reason;
  ASSERT_FALSE(r.best.penalized) << r.best.reason;
  EXPECT_LE(r.evaluations, 12);
  EXPECT_LT(r.best.objective, 0.7 * r.before.objective) << r.before.objective << " -> " << r.best.objective;
  // The force term dominates: F_e → k_e F_m / (λ_s p (1 + T r_m)) equals F_m at p = 10/3, so
  // the tuner must move p from 2 towards it.
  const double p_match = 10.0 / (1.0 * (1.0 + 0.2 * 10.0));
  EXPECT_LT(std::abs(r.params[0].tuned - p_match), std::abs(2.0 - p_match)) << r.params[0].tuned;

  test::TempDir dir("tune-ch7");
  const std::string tuned = dir / "tuned.yaml";
  std::ofstream(tuned) << r.tuned_yaml;
  const double here = itae_of_file(tuned, "tune-ch7-sim");
  EXPECT_TRUE(rel_close(here, r.best.objective, 1e-5)) << here << " vs " << r.best.objective;
  // The check can fail: the untuned trial's ITAE is far from it.
  EXPECT_FALSE(rel_close(here, r.before.objective, 0.1));
}

TEST(Tuning, NonlinearCscRawGainsIncludingRm) {
  runtime::TuneOptions o = quick(runtime::TuneAlgorithm::Sbplx, 12);
  o.all_gains = true;
  const runtime::TuneResult r = runtime::tune(kCh7, kCh7Short, {}, o);
  ASSERT_EQ(r.params.size(), 5u);
  std::vector<std::string> names;
  for (const auto& p : r.params) names.push_back(p.path);
  EXPECT_EQ(names, (std::vector<std::string>{"design.gains.G2", "design.gains.k_m", "design.gains.k_s", "design.gains.r_s",
                                             "design.gains.r_m"}));
  EXPECT_EQ(r.params[4].initial, 10.0);  // r_m = k_f k_e
  EXPECT_TRUE(r.gains_not_settable.empty());
  // Raw gains written out reproduce the solved design exactly, then the tuner improves on it.
  EXPECT_EQ(r.before.objective, runtime::evaluate_objective(kCh7, kCh7Short, {}, true).objective);
  EXPECT_LT(r.best.objective, 0.8 * r.before.objective) << r.before.objective << " -> " << r.best.objective;

  test::TempDir dir("tune-ch7-gains");
  const std::string tuned = dir / "tuned.yaml";
  std::ofstream(tuned) << r.tuned_yaml;
  auto trial = runtime::load_trial(tuned, {});
  for (const auto& g : trial->report.gains)
    for (const auto& p : r.params)
      if (p.path == "design.gains." + g.name) EXPECT_EQ(g.value, p.tuned) << g.name;
  EXPECT_TRUE(rel_close(itae_of_file(tuned, "tune-ch7-gains-sim"), r.best.objective, 1e-5));
}

TEST(Tuning, BadSpecsOnOtherArchitecturesAreClearErrors) {
  const auto o = quick(runtime::TuneAlgorithm::Sbplx, 2);
  auto expect_error = [&](const std::string& trial, const std::string& spec, const std::string& key,
                          const std::string& words) {
    try {
      runtime::tune(trial, {"trial.duration_s=0.5"}, {runtime::parse_tune_param(spec)}, o);
      ADD_FAILURE() << spec << ": expected a ConfigError";
    } catch (const config::ConfigError& e) {
      EXPECT_EQ(e.key(), key) << e.what();
      EXPECT_NE(std::string(e.what()).find(words), std::string::npos) << e.what();
    }
  };
  // A Ch 6 gain name on the Ch 7 architecture: the message lists Ch 7's gains.
  expect_error(kCh7, "design.gains.c_m1=-200:0", "design.gains.c_m1",
               "architecture csc_nonlinear has no gain 'c_m1'; its gains are: G2, k_m, k_s, r_s, r_m");
  // A key of another chapter's architecture.
  expect_error(kCh7, "design.slave_poly.0=1:40", "design.slave_poly.0", "no such numeric key");
  // Ch 4 reports its PDC gains d_ij (Eq 4.21) but derives them: they cannot be tuned directly.
  expect_error(test::source_path("config/ch4_sim.yaml"), "design.gains.d_m11=-60:-30", "design.gains.d_m11",
               "architecture sc_fuzzy_ndob reports the gain 'd_m11' but derives it");
}

// ---- penalties and errors ---------------------------------------------------------------

TEST(Tuning, UnstableAndUnsolvableCandidatesArePenalized) {
  runtime::TuneOptions o;
  o.penalty = 1e5;
  // k_m = +26 instead of −26.27: the true delayed loop has a root at +26 1/s (csc-design).
  const std::vector<std::string> unstable{"trial.duration_s=1",
                                          "design.gains.G2=0.085738850780461354",
                                          "design.gains.k_m=26",
                                          "design.gains.k_s=-0.49028014330181535",
                                          "design.gains.r_s=-2.3961254131266494",
                                          "design.gains.r_m=50"};
  const auto u = runtime::evaluate_objective(kDelay, unstable, o);
  EXPECT_TRUE(u.penalized);
  EXPECT_NE(u.reason.find("unstable"), std::string::npos) << u.reason;
  EXPECT_GE(u.objective, o.penalty);
  EXPECT_LT(u.objective, 2 * o.penalty);
  // A more unstable loop costs more (the penalty is graded by the spectral abscissa).
  auto more = unstable;
  more[2] = "design.gains.k_m=60";
  EXPECT_GT(runtime::evaluate_objective(kDelay, more, o).objective, u.objective);

  // A candidate the loader refuses: penalized when tuning, an error when strict.
  const auto bad = runtime::evaluate_objective(kDelay, {"trial.duration_s=1", "design.q=-3"}, o);
  EXPECT_TRUE(bad.penalized);
  EXPECT_EQ(bad.objective, 2 * o.penalty);
  EXPECT_THROW(runtime::evaluate_objective(kDelay, {"trial.duration_s=1", "design.q=-3"}, o, true), config::ConfigError);
  // The same stable trial is not penalized.
  EXPECT_FALSE(runtime::evaluate_objective(kDelay, {"trial.duration_s=1"}, o).penalized);
}

TEST(Tuning, AParameterThatDoesNotExistIsAClearError) {
  const auto o = quick(runtime::TuneAlgorithm::Sbplx, 2);
  auto expect_error = [&](const std::string& spec, const std::string& key, const std::string& words) {
    try {
      runtime::tune(kDelay, kShort, {runtime::parse_tune_param(spec)}, o);
      ADD_FAILURE() << spec << ": expected a ConfigError";
    } catch (const config::ConfigError& e) {
      EXPECT_EQ(e.key(), key) << e.what();
      EXPECT_NE(std::string(e.what()).find(words), std::string::npos) << e.what();
    }
  };
  expect_error("design.pp=0.5:5", "design.pp", "no such numeric key");
  expect_error("design.pp=0.5:5", "design.pp", "keys there: master, slave, environment, k_f");
  expect_error("design.gains.k_x=0:1", "design.gains.k_x", "no gain 'k_x'; its gains are: G2, k_m, k_s, r_s, r_m");
  expect_error("trial.id=0:1", "trial.id", "only real-valued keys");
  expect_error("design.master=0:1", "design.master", "map");
  // Malformed --param specifications.
  EXPECT_THROW(runtime::parse_tune_param("design.p"), config::ConfigError);
  EXPECT_THROW(runtime::parse_tune_param("design.p=5:1"), config::ConfigError);
  EXPECT_THROW(runtime::parse_tune_param("design.p=a:1"), config::ConfigError);
  EXPECT_THROW(runtime::parse_tune_algorithm("ga"), config::ConfigError);
  const auto neg = runtime::parse_tune_param("design.gains.r_m=-60:-1e-3");
  EXPECT_EQ(neg.lower, -60);
  EXPECT_EQ(neg.upper, -1e-3);
  // No parameter at all; a parameter given twice.
  EXPECT_THROW(runtime::tune(kDelay, kShort, {}, o), config::ConfigError);
  EXPECT_THROW(runtime::tune(kDelay, kShort, {runtime::parse_tune_param("design.p=1:2"), runtime::parse_tune_param("design.p=1:3")}, o),
               config::ConfigError);
}

TEST(Tuning, AKeyWithADefaultCanBeTunedWithoutBeingInTheFile) {
  // ch6_delay.yaml sets lambda_s; b_e of the design's environment defaults to 0 when absent.
  const auto r = runtime::tune(kDelay, {"trial.duration_s=1", "design.environment={k_e: 50}"},
                               {runtime::parse_tune_param("design.environment.b_e=0:0.5")},
                               quick(runtime::TuneAlgorithm::Cobyla, 3));
  EXPECT_EQ(r.params[0].initial, 0.0);
  EXPECT_LE(r.evaluations, 3);
  for (const auto& e : r.history) EXPECT_FALSE(e.penalized) << e.reason;
}

// ---- the command ------------------------------------------------------------------------

TEST(CscTune, WritesTheTunedTrialAndTheReportOrExitsWithCode2) {
  using namespace std::chrono_literals;
  test::TempDir dir("tune-cli");
  const std::string tool = test::binary_path("nodes/csc-tune");
  const std::string out = dir / "tuned.yaml";
  const auto r = test::run({tool, kDelay, "--param", "design.p=0.5:5", "--param", "design.q=1:20", "--max-evals", "4",
                            "--set", "trial.duration_s=0.5", "--output", out, "--quiet"},
                           120s, dir / "log.txt");
  ASSERT_EQ(r.exit_code, 0) << r.output;
  const YAML::Node rep = YAML::LoadFile(dir / "tuned.report.yaml")["tuning"];
  EXPECT_EQ(rep["algorithm"].as<std::string>(), "sbplx (NLopt LN_SBPLX)");
  EXPECT_LE(rep["optimizer_calls"].as<int>(), 4);
  EXPECT_LE(rep["objective_after"].as<double>(), rep["objective_before"].as<double>());
  const auto again = runtime::evaluate_objective(out, {}, {}, true);
  EXPECT_TRUE(rel_close(again.objective, rep["objective_after"].as<double>(), 1e-12));
  // The tuned file is a trial file the other tools accept as is.
  const auto design = test::run({test::binary_path("nodes/csc-design"), out}, 60s, dir / "design.txt");
  EXPECT_EQ(design.exit_code, 0) << design.output;
  const auto sim = test::run({test::binary_path("nodes/csc-sim"), out, "--no-plot", "--output", dir / "sim"}, 120s,
                             dir / "sim.txt");
  EXPECT_EQ(sim.exit_code, 0) << sim.output;
  EXPECT_TRUE(std::filesystem::exists(dir / "sim/slave.csv"));

  const std::string out2 = dir / "never.yaml";
  const auto bad = test::run({tool, kDelay, "--param", "design.qq=1:20", "--output", out2}, 60s, dir / "log2.txt");
  EXPECT_EQ(bad.exit_code, 2) << bad.output;
  EXPECT_NE(bad.output.find("key 'design.qq'"), std::string::npos) << bad.output;
  EXPECT_FALSE(std::filesystem::exists(out2));
}
