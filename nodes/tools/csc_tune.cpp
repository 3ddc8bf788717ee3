// csc-tune: tunes an architecture on a scenario by minimising the ITAE criterion of the
// thesis (Eq 6.51 / 9.30) with NLopt, over either free design choices (`--param design.p=0.5:5`)
// or raw gains (`--param design.gains.k_m=-20:0`, or `--gains` for all of them), and writes
// the tuned trial file and a report, both YAML.
#include <cstdio>
#include <filesystem>
#include <fstream>

#include "cli_common.hpp"
#include "runtime/offline_sim.hpp"
#include "runtime/tune_files.hpp"
#include "runtime/tuning.hpp"

namespace {

void write_file(const std::string& path, const std::string& text) {
  const std::filesystem::path p(path);
  if (p.has_parent_path()) std::filesystem::create_directories(p.parent_path());
  std::ofstream f(path);
  if (!f) throw std::runtime_error("cannot write " + path);
  f << text;
  if (!f) throw std::runtime_error("cannot write " + path);
}

std::string values_text(const csc::runtime::TuneResult& r, const std::vector<double>& v) {
  std::string s;
  for (std::size_t i = 0; i < r.params.size() && i < v.size(); ++i) {
    char b[64];
    std::snprintf(b, sizeof b, "%.6g", v[i]);
    s += (i ? " " : "") + r.params[i].path + "=" + b;
  }
  return s;
}

}  // namespace

// The tuned trial run once, its recordings and report.html in <tuned>_run/ beside the tuned file:
// what the tuned gains do, for whoever reads the result.
void report_tuned_run(const std::string& tuned_path, const csc::runtime::TuneResult& res) {
  using namespace csc;
  try {
    auto tuned = runtime::load_trial(tuned_path, {});
    const std::filesystem::path p(tuned_path);
    const std::string dir = (p.parent_path() / (p.stem().string() + "_run")).string();
    std::filesystem::remove_all(dir);
    runtime::simulate(*tuned, {dir, -1, 0});
    cli::write_report(*tuned, dir, "csc-tune",
                      {{"tuned_trial", tuned_path},
                       {"algorithm", res.algorithm},
                       {"evaluations", res.evaluations},
                       {"stop_reason", res.stop_reason},
                       {"itae_before", res.before.objective},
                       {"itae_tuned", res.best.objective}});
  } catch (const std::exception& e) {
    std::fprintf(stderr, "warning: the tuned trial's report was not written: %s\n", e.what());
  }
}

int main(int argc, char** argv) {
  using namespace csc;
  CLI::App app{"csc-tune: tune an architecture on a scenario by minimising the ITAE (thesis Eq 6.51/9.30) with NLopt"};
  cli::TrialArgs args;
  cli::add_trial_args(app, args);
  std::vector<std::string> param_specs;
  std::string algorithm = "sbplx", output, report;
  runtime::TuneOptions opt;
  bool quiet = false;
  app.add_option("--param", param_specs,
                 "a numeric key of the trial to tune with its bounds, path=lower:upper (repeatable), e.g. "
                 "--param design.p=0.5:5, or a raw gain: --param design.gains.r_m=-20:60");
  app.add_flag("--gains", opt.all_gains,
               "tune every gain of the architecture's report through design.gains (those not given with --param get "
               "the bounds g ± gain-span·max(|g|, 0.01))");
  app.add_option("--gain-span", opt.gain_span, "relative half-width of the automatic gain bounds (default 1)")
      ->check(CLI::Range(1e-6, 1e6));
  app.add_option("--algorithm", algorithm, "NLopt algorithm: sbplx (default), cobyla (local), crs2, isres (global, seeded)");
  app.add_option("--max-evals", opt.max_evals, "simulations the optimizer may run (default 100)")->check(CLI::Range(1, 1000000));
  app.add_option("--seed", opt.seed, "random seed of the global algorithms (default 1)");
  app.add_option("--jobs", opt.jobs, "candidates simulated at once (default 0: one per core; the result is the same)")
      ->check(CLI::Range(0, 1024));
  app.add_option("--population", opt.population, "population of crs2/isres (default: NLopt's)")->check(CLI::Range(0, 100000));
  app.add_option("--initial-step", opt.initial_step, "first step of the local algorithms, as a fraction of each range (default 0.1)")
      ->check(CLI::Range(1e-9, 1.0));
  app.add_option("--penalty", opt.penalty, "objective of a rejected (unsolvable, unstable, faulting) candidate (default 1e6)")
      ->check(CLI::PositiveNumber);
  app.add_option("--output", output, "tuned trial file (default: <output.dir>/tuned.yaml)");
  app.add_option("--report", report, "report file (default: the tuned file's name with .report.yaml)");
  app.add_flag("--quiet", quiet, "no line per evaluation");
  bool with_report = true;
  app.add_flag("!--no-report", with_report, "do not run the tuned trial once for its report.html");
  try {
    app.parse(argc, argv);
  } catch (const CLI::ParseError& e) {
    return app.exit(e) == 0 ? 0 : runtime::kExitConfig;
  }
  std::vector<runtime::TuneParam> params;
  try {
    opt.algorithm = runtime::parse_tune_algorithm(algorithm);
    for (const auto& s : param_specs) params.push_back(runtime::parse_tune_param(s));
  } catch (const config::ConfigError& e) {
    std::fprintf(stderr, "error: %s\n", e.what());
    return runtime::kExitConfig;
  }
  auto trial = cli::load_or_report(args);  // the trial as given must load, before any work
  if (!trial) return runtime::kExitConfig;
  if (output.empty()) output = trial->output_dir + "/tuned.yaml";
  if (report.empty()) {
    std::filesystem::path p(output);
    report = (p.parent_path() / (p.stem().string() + ".report.yaml")).string();
  }
  trial.reset();
  runtime::keep_freed_memory();

  runtime::TuneResult res;
  if (!quiet)
    opt.progress = [](const runtime::TuneEvaluation& e) {
      std::string v;
      for (double x : e.values) {
        char b[32];
        std::snprintf(b, sizeof b, "%s%.6g", v.empty() ? "" : ", ", x);
        v += b;
      }
      std::fprintf(stderr, "%s %4d  f = %-14.8g [%s]%s%s\n", e.index == 0 ? "start" : "eval ", e.index, e.objective,
                   v.c_str(), e.penalized ? "  PENALIZED: " : "", e.penalized ? e.reason.c_str() : "");
      std::fflush(stderr);
    };
  try {
    res = runtime::tune(args.trial, args.overrides, params, opt);
  } catch (const config::ConfigError& e) {
    std::fprintf(stderr, "error: %s\n", e.what());
    return runtime::kExitConfig;
  } catch (const std::exception& e) {
    std::fprintf(stderr, "error: %s: %s\n", args.trial.c_str(), e.what());
    return runtime::kExitInternal;
  }
  try {
    write_file(output, res.tuned_yaml);  // runtime::tuned_trial_yaml / tune_report_yaml
    write_file(report, res.report_yaml);
  } catch (const std::exception& e) {
    std::fprintf(stderr, "error: %s\n", e.what());
    return runtime::kExitInternal;
  }
  std::printf("%s", res.report_yaml.c_str());
  std::printf("start: %s\ntuned: %s\n", values_text(res, res.before.values).c_str(), values_text(res, res.best.values).c_str());
  std::printf("ITAE %.6g -> %.6g in %d evaluations (%s; %s)\nwrote %s and %s\n", res.before.objective, res.best.objective,
              res.evaluations, res.algorithm.c_str(), res.stop_reason.c_str(), output.c_str(), report.c_str());
  std::fflush(stdout);
  if (with_report) report_tuned_run(output, res);
  return 0;
}
