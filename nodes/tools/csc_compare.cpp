// csc-compare: runs one scenario under a CSC architecture and under a baseline (offline, as
// csc-sim does), computes the position error e_m = x_m1 − x_s1 and the force error
// e_f = F_m − F_e of both over time, prints the ITAE of each (thesis Eq 6.51/9.30:
// ∫ t (|e_m| + |e_f|) dt) and writes them side by side like Figs 3.6, 6.11, 9.8/9.9:
//
//   <output>/csc/*.csv, <output>/baseline/*.csv   the two runs' recordings
//   <output>/compare.csv                          t_s, e_m_csc, e_f_csc, e_m_baseline, e_f_baseline
//   <output>/compare.yaml                         trials, architectures, ITAE parts
//   <output>/compare.png                          scripts/plot_compare (unless --no-plot)
//
// The two runs come from two trial files, or from one file plus --set-baseline overrides.
#include <algorithm>
#include <cmath>
#include <cstdio>
#include <cstdlib>
#include <filesystem>
#include <fstream>

#include <yaml-cpp/yaml.h>

#include "cli_common.hpp"
#include "config/yaml_emit.hpp"
#include "runtime/itae.hpp"
#include "runtime/offline_sim.hpp"
#include "runtime/recording.hpp"

namespace {

using namespace csc;

struct Run {
  std::string label;  ///< "csc" or "baseline"
  std::string file;
  std::unique_ptr<runtime::Trial> trial;
  std::string dir;
  runtime::TrackingErrors errors;
  runtime::ItaeParts itae;
  std::vector<std::string> faults;
};

double interpolate(const std::vector<double>& t, const std::vector<double>& v, double at) {
  if (t.empty() || at < t.front() || at > t.back()) return std::nan("");
  std::size_t lo = 0, hi = t.size() - 1;
  while (hi - lo > 1) {
    const std::size_t mid = (lo + hi) / 2;
    (t[mid] <= at ? lo : hi) = mid;
  }
  if (t[hi] == t[lo]) return v[lo];
  return v[lo] + (at - t[lo]) / (t[hi] - t[lo]) * (v[hi] - v[lo]);
}

}  // namespace

int main(int argc, char** argv) {
  CLI::App app{"csc-compare: one scenario under a CSC architecture and a baseline; position and force errors, ITAE"};
  std::string csc_file, baseline_file, output;
  std::vector<std::string> both, csc_set, base_set;
  double duration = -1;
  bool plot = true;
  app.add_option("csc_trial", csc_file, "trial file of the CSC run (YAML)")->required();
  app.add_option("baseline_trial", baseline_file,
                 "trial file of the baseline run (default: the CSC trial file with the --set-baseline overrides)");
  app.add_option("--set", both, "override a key in both runs: path.to.key=value (repeatable)");
  app.add_option("--set-csc", csc_set, "override a key in the CSC run only (repeatable)");
  app.add_option("--set-baseline", base_set, "override a key in the baseline run only (repeatable)");
  app.add_option("--output", output, "output directory (default: runs/compare_<csc id>_vs_<baseline id>)");
  app.add_option("--duration", duration, "simulated time of both runs, s (default: the CSC trial's duration_s)")
      ->check(CLI::Range(0.0, 1e6));
  app.add_flag("!--no-plot", plot, "do not write compare.png (scripts/plot_compare)");
  bool report = true;
  app.add_flag("!--no-report", report, "do not write report.html beside each run's recordings");
  app.set_version_flag("--version", std::string("csc-teleop ") + kVersion);
  try {
    app.parse(argc, argv);
  } catch (const CLI::ParseError& e) {
    return app.exit(e) == 0 ? 0 : runtime::kExitConfig;
  }
  if (baseline_file.empty()) {
    if (base_set.empty()) {
      std::fprintf(stderr, "error: give a baseline trial file or --set-baseline overrides for the second run\n");
      return runtime::kExitConfig;
    }
    baseline_file = csc_file;
  }

  Run runs[2];
  runs[0].label = "csc";
  runs[0].file = csc_file;
  runs[1].label = "baseline";
  runs[1].file = baseline_file;
  for (int k = 0; k < 2; ++k) {
    std::vector<std::string> ov = both;
    for (const auto& s : k == 0 ? csc_set : base_set) ov.push_back(s);
    runs[k].trial = cli::load_or_report({runs[k].file, ov});
    if (!runs[k].trial) return runtime::kExitConfig;
    const runtime::TrialNode* m = runs[k].trial->node("master");
    const runtime::TrialNode* s = runs[k].trial->node("slave");
    if (!m || !s || !m->law || !s->law) {
      std::fprintf(stderr, "error: %s: csc-compare needs a bilateral trial (nodes 'master' and 'slave'), got architecture %s\n",
                   runs[k].file.c_str(), runs[k].trial->arch->name().c_str());
      return runtime::kExitConfig;
    }
    // The signals of the errors must be recorded (checked before anything runs or is written).
    const runtime::ErrorColumns cols;
    for (const auto& [node, column] : {std::pair{m, cols.x_master}, std::pair{m, cols.f_master},
                                       std::pair{s, cols.x_slave}, std::pair{s, cols.f_env}}) {
      const auto have = node->law->record_columns();
      if (std::find(have.begin(), have.end(), column) == have.end()) {
        std::fprintf(stderr, "error: %s: architecture %s: the %s does not record '%s' (needed for e_m = x_m1 − x_s1, e_f = F_m − F_e)\n",
                     runs[k].file.c_str(), runs[k].trial->arch->name().c_str(), node->name.c_str(), column.c_str());
        return runtime::kExitConfig;
      }
    }
  }
  if (duration < 0) {
    duration = runs[0].trial->duration_s;
    if (!(duration > 0)) {
      std::fprintf(stderr, "error: %s: trial.duration_s is 0 (run until stopped); give --duration\n", csc_file.c_str());
      return runtime::kExitConfig;
    }
  } else if (!(duration > 0)) {
    std::fprintf(stderr, "error: --duration must be > 0 s, got %g\n", duration);
    return runtime::kExitConfig;
  }
  if (output.empty()) output = "runs/compare_" + runs[0].trial->id + "_vs_" + runs[1].trial->id;

  try {
    std::filesystem::create_directories(output);
    for (auto& r : runs) {
      for (const auto& w : r.trial->report.warnings)
        std::fprintf(stderr, "warning: %s (%s): %s\n", r.label.c_str(), r.trial->id.c_str(), w.c_str());
      r.dir = output + "/" + r.label;
      std::filesystem::remove_all(r.dir);
      // The recordings are written; the errors come from the same rows kept in memory.
      runtime::SimOptions so(r.dir, duration);
      const runtime::ErrorColumns cols;
      so.capture = {cols.x_master, cols.f_master, cols.x_slave, cols.f_env};
      const auto res = runtime::simulate(*r.trial, so);
      r.faults = res.faults;
      for (const auto& f : res.faults) std::fprintf(stderr, "warning: %s run ended in the safe state: %s\n", r.label.c_str(), f.c_str());
      auto captured = [&](const std::string& node) -> const runtime::Recording& {
        for (const auto& c : res.captured)
          if (c.path == node) return c;
        throw std::runtime_error("no node " + node);
      };
      r.errors = runtime::tracking_errors(captured("master"), captured("slave"));
      r.itae = runtime::itae_parts(r.errors);
    }

    // compare.csv on the CSC run's sample times (the baseline interpolated if its grid differs).
    {
      std::ofstream csv(output + "/compare.csv");
      if (!csv) throw std::runtime_error("cannot write " + output + "/compare.csv");
      csv << "t_s,e_m_csc,e_f_csc,e_m_baseline,e_f_baseline\n";
      const auto& a = runs[0].errors;
      const auto& b = runs[1].errors;
      const bool same = a.t == b.t;
      char line[160];
      for (std::size_t i = 0; i < a.t.size(); ++i) {
        const double em = same ? b.e_m[i] : interpolate(b.t, b.e_m, a.t[i]);
        const double ef = same ? b.e_f[i] : interpolate(b.t, b.e_f, a.t[i]);
        std::snprintf(line, sizeof line, "%.6f,%.9g,%.9g,%.9g,%.9g\n", a.t[i], a.e_m[i], a.e_f[i], em, ef);
        csv << line;
      }
      if (!csv) throw std::runtime_error("cannot write " + output + "/compare.csv");
    }
    {
      using config::Text;
      YAML::Emitter e;
      config::start_ascii_yaml(e);
      e.SetDoublePrecision(10);
      e << YAML::BeginMap;
      e << YAML::Key << "criterion" << YAML::Value << Text{"ITAE = integral of t (|x_m1 - x_s1| + |F_m - F_e|) dt (Eq 6.51/9.30)"};
      e << YAML::Key << "duration_s" << YAML::Value << duration;
      for (const auto& r : runs) {
        e << YAML::Key << r.label << YAML::Value << YAML::BeginMap;
        e << YAML::Key << "file" << YAML::Value << Text{r.file};
        e << YAML::Key << "trial" << YAML::Value << Text{r.trial->id};
        e << YAML::Key << "architecture" << YAML::Value << Text{r.trial->arch->name()};
        e << YAML::Key << "itae_position" << YAML::Value << r.itae.position;
        e << YAML::Key << "itae_force" << YAML::Value << r.itae.force;
        e << YAML::Key << "itae" << YAML::Value << r.itae.total();
        e << YAML::Key << "faults" << YAML::Value << YAML::BeginSeq;
        for (const auto& f : r.faults) e << Text{f};
        e << YAML::EndSeq;
        e << YAML::EndMap;
      }
      e << YAML::Key << "itae_ratio_baseline_over_csc" << YAML::Value
        << config::Number{runs[0].itae.total() > 0 ? runs[1].itae.total() / runs[0].itae.total() : std::nan(""), "%.10g"};
      e << YAML::EndMap;
      std::ofstream y(output + "/compare.yaml");
      y << e.c_str() << "\n";
      if (!y) throw std::runtime_error("cannot write " + output + "/compare.yaml");
    }

    std::printf("ITAE = ∫ t (|e_m| + |e_f|) dt over %.3g s (Eq 6.51/9.30); e_m = x_m1 − x_s1, e_f = F_m − F_e\n", duration);
    std::printf("  %-9s %-16s %-24s %14s %14s %14s\n", "run", "architecture", "trial", "position", "force", "ITAE");
    for (const auto& r : runs)
      std::printf("  %-9s %-16s %-24s %14.6g %14.6g %14.6g\n", r.label.c_str(), r.trial->arch->name().c_str(),
                  r.trial->id.c_str(), r.itae.position, r.itae.force, r.itae.total());
    if (runs[0].itae.total() > 0)
      std::printf("baseline / csc = %.4g (%s has the lower ITAE)\n", runs[1].itae.total() / runs[0].itae.total(),
                  runs[0].itae.total() <= runs[1].itae.total() ? "csc" : "baseline");
    std::printf("wrote %s/compare.csv, %s/compare.yaml\n", output.c_str(), output.c_str());
    if (report)
      for (const auto& r : runs)
        csc::cli::write_report(*r.trial, r.dir, "csc-compare",
                               {{"run", r.label},
                                {"criterion", "ITAE = integral of t (|x_m1 - x_s1| + |F_m - F_e|) dt (Eq 6.51/9.30)"},
                                {"itae_position", r.itae.position},
                                {"itae_force", r.itae.force},
                                {"itae", r.itae.total()}});
    std::fflush(stdout);
    if (plot) {
      char legend[2][200];
      for (int k = 0; k < 2; ++k)
        std::snprintf(legend[k], sizeof legend[k], "%s (%s), ITAE %.4g", runs[k].trial->arch->name().c_str(),
                      runs[k].trial->id.c_str(), runs[k].itae.total());
      // "--opt=VALUE" so that a label starting with '-' stays a value.
      csc::cli::run_plot_script({std::string(CSC_SOURCE_DIR) + "/scripts/plot_compare",
                                 std::string("--label-csc=") + legend[0], std::string("--label-baseline=") + legend[1],
                                 "--title=csc-compare: " + runs[0].trial->id + " vs " + runs[1].trial->id, "--",
                                 runtime::path_argument(output + "/compare.csv")});
    }
    return runs[0].faults.empty() && runs[1].faults.empty() ? 0 : runtime::kExitSafeStop;
  } catch (const std::exception& e) {
    std::fprintf(stderr, "error: %s\n", e.what());
    return runtime::kExitInternal;
  }
}
