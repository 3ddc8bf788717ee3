// csc-teleop — command-line pieces shared by csc-sim, csc-design and csc-launch.
#pragma once

#include <CLI/CLI.hpp>
#include <cstdio>
#include <fstream>
#include <memory>
#include <string>
#include <vector>

#include "config/value.hpp"
#include "dashboard/report_html.hpp"
#include "runtime/child_process.hpp"
#include "runtime/node_process.hpp"
#include "runtime/trial.hpp"
#include "version.hpp"

namespace csc::cli {

/// Options every trial tool takes.
struct TrialArgs {
  std::string trial;
  std::vector<std::string> overrides;
};

inline void add_trial_args(CLI::App& app, TrialArgs& a) {
  app.add_option("trial", a.trial, "trial file (YAML)")->required();
  app.add_option("--set", a.overrides, "override any key: path.to.key=value (repeatable), e.g. --set design.p=2");
  app.set_version_flag("--version", std::string("csc-teleop ") + kVersion);
}

/// True when no `--json` path is given or the file can be written; else prints why. Checked
/// before any work, so a bad path costs no trial.
inline bool json_output_writable(const std::string& path) {
  if (path.empty() || std::ofstream(path)) return true;
  std::fprintf(stderr, "error: --json %s: cannot write that file\n", path.c_str());
  return false;
}

/// Loads the trial or prints the error (file:line:col: key: problem) and returns nullptr.
inline std::unique_ptr<runtime::Trial> load_or_report(const TrialArgs& a, const runtime::LoadOptions& o = {}) {
  try {
    return runtime::load_trial(a.trial, a.overrides, o);
  } catch (const config::ConfigError& e) {
    std::fprintf(stderr, "error: %s\n", e.what());
  } catch (const std::exception& e) {
    std::fprintf(stderr, "error: %s: %s\n", a.trial.c_str(), e.what());
  }
  return nullptr;
}

/// Writes report.html beside the recordings in `dir` and names it; a report that cannot be
/// written is a warning, not an error of the run.
inline void write_report(const runtime::Trial& trial, const std::string& dir, const char* tool,
                         const nlohmann::json& extra = nullptr) {
  try {
    const std::string path = dashboard::write_report_html(trial, dir, tool, extra);
    std::printf("report: %s\n", path.c_str());
  } catch (const std::exception& e) {
    std::fprintf(stderr, "warning: report.html not written: %s\n", e.what());
  }
}

/// Runs a plot script (scripts/plot, scripts/plot_compare) as a child process with an argument
/// vector — never through a shell — and warns when it fails; plotting failing is not an error
/// of the run.
inline void run_plot_script(const std::vector<std::string>& argv) {
  try {
    const int code = runtime::run_child(argv);
    if (code != 0) std::fprintf(stderr, "warning: plotting failed (%s exited with %d)\n", argv[0].c_str(), code);
  } catch (const std::exception& e) {
    std::fprintf(stderr, "warning: plotting failed: %s\n", e.what());
  }
}

}  // namespace csc::cli
