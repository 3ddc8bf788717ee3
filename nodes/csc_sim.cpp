// csc-sim: runs a trial offline — every node in one process on the in-process transport and
// a virtual clock, with the same laws, devices and delay injection as csc-launch.
#include <cstdio>
#include <nlohmann/json.hpp>

#include "cli_common.hpp"
#include "runtime/offline_sim.hpp"
#include "runtime/trial_summary.hpp"

int main(int argc, char** argv) {
  CLI::App app{"csc-sim: offline simulation of a trial, faster than real time"};
  csc::cli::TrialArgs args;
  csc::cli::add_trial_args(app, args);
  std::string output;
  double duration = -1;
  bool plot = true, record = true;
  auto* output_opt = app.add_option("--output", output, "directory for recordings (default: <output.dir>/sim)");
  app.add_flag("!--no-record", record, "write no recordings (and no plot): the summary is computed while simulating")
      ->excludes(output_opt);
  app.add_option("--duration", duration, "simulated time, s (default: trial.duration_s)")->check(CLI::Range(0.0, 1e6));
  app.add_flag("!--no-plot", plot, "do not write the PNG of the run (scripts/plot)");
  bool report = true;
  app.add_flag("!--no-report", report, "do not write report.html beside the recordings");
  std::string json_path;
  app.add_option("--json", json_path,
                 "also write the summary as JSON to this file: exit code, periods, faults, every node's final values");
  try {
    app.parse(argc, argv);
  } catch (const CLI::ParseError& e) {
    return app.exit(e) == 0 ? 0 : csc::runtime::kExitConfig;
  }
  if (!csc::cli::json_output_writable(json_path)) return csc::runtime::kExitConfig;
  auto trial = csc::cli::load_or_report(args);
  if (!trial) return csc::runtime::kExitConfig;
  if (duration < 0 && trial->duration_s <= 0) {
    std::fprintf(stderr, "error: %s: trial.duration_s is 0 (run until stopped); give csc-sim --duration\n", args.trial.c_str());
    return csc::runtime::kExitConfig;
  }
  if (output.empty()) output = trial->output_dir + "/sim";
  if (!record) output.clear();
  for (const auto& w : trial->report.warnings) std::fprintf(stderr, "warning: %s\n", w.c_str());
  try {
    const auto res = csc::runtime::simulate(*trial, {output, duration, 0});
    std::printf("%s", csc::runtime::format_trial_summary(*trial, output, 1.0, {}, &res.finals).c_str());
    std::printf("simulated %.3f s (%llu periods) in %.3f s wall: %.1fx real time\n", res.simulated_s,
                static_cast<unsigned long long>(res.ticks), res.wall_s, res.simulated_s / std::max(res.wall_s, 1e-9));
    for (const auto& r : res.redesigns) std::printf("%s\n", r.c_str());
    for (const auto& f : res.faults) std::printf("safe state: %s\n", f.c_str());
    if (plot && record) csc::cli::run_plot_script({CSC_PLOT_SCRIPT, "--", csc::runtime::path_argument(output)});
    if (report && record) csc::cli::write_report(*trial, output, "csc-sim");
    const int code = res.faults.empty() ? 0 : csc::runtime::kExitSafeStop;
    if (!json_path.empty()) {
      auto j = csc::runtime::trial_summary_json(*trial, output, 1.0, &res.finals);
      j["exit_code"] = code;
      j["faults"] = res.faults;
      j["simulation"] = {{"periods", res.ticks}, {"simulated_s", res.simulated_s}, {"wall_s", res.wall_s}};
      if (!csc::runtime::write_json_file(json_path, j)) std::fprintf(stderr, "warning: --json %s: writing failed\n", json_path.c_str());
    }
    return code;
  } catch (const std::exception& e) {
    std::fprintf(stderr, "error: %s\n", e.what());
    return csc::runtime::kExitInternal;
  }
}
