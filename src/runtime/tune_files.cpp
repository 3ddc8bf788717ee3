#include "runtime/tune_files.hpp"

#include <yaml-cpp/yaml.h>

#include <cstdio>

#include "config/value.hpp"
#include "config/yaml_emit.hpp"

namespace csc::runtime {

namespace {

using config::Number;
using config::Text;

Number g17(double v) { return Number{v, "%.17g"}; }

std::string g6(double v) {
  char b[40];
  std::snprintf(b, sizeof b, "%.6g", v);
  return b;
}

bool starts_with(const std::string& s, const char* p) { return s.rfind(p, 0) == 0; }

void emit_evaluation(YAML::Emitter& e, const char* key, const TuneEvaluation& ev, const std::vector<TunedParam>& ps) {
  e << YAML::Key << key << YAML::Value << YAML::BeginMap;
  e << YAML::Key << "objective" << YAML::Value << g17(ev.objective);
  if (ev.penalized) {
    e << YAML::Key << "penalized" << YAML::Value << true << YAML::Key << "reason" << YAML::Value << Text{ev.reason};
  } else {
    e << YAML::Key << "itae_position" << YAML::Value << g17(ev.itae.position);
    e << YAML::Key << "itae_force" << YAML::Value << g17(ev.itae.force);
  }
  if (!ev.values.empty()) {
    e << YAML::Key << "values" << YAML::Value << YAML::Flow << YAML::BeginMap;
    for (std::size_t i = 0; i < ps.size() && i < ev.values.size(); ++i) e << YAML::Key << ps[i].path << YAML::Value << g17(ev.values[i]);
    e << YAML::EndMap;
  }
  e << YAML::EndMap;
}

void emit_parameters(YAML::Emitter& e, const std::vector<TunedParam>& ps) {
  e << YAML::Key << "parameters" << YAML::Value << YAML::BeginSeq;
  for (const auto& t : ps) {
    e << YAML::Flow << YAML::BeginMap << YAML::Key << "path" << YAML::Value << Text{t.path} << YAML::Key << "lower"
      << YAML::Value << g17(t.lower) << YAML::Key << "upper" << YAML::Value << g17(t.upper) << YAML::Key << "initial"
      << YAML::Value << g17(t.initial) << YAML::Key << "tuned" << YAML::Value << g17(t.tuned);
    if (t.automatic_bounds) e << YAML::Key << "automatic_bounds" << YAML::Value << true;
    if (t.initial_outside_bounds) e << YAML::Key << "initial_outside_bounds" << YAML::Value << true;
    e << YAML::EndMap;
  }
  e << YAML::EndSeq;
}

}  // namespace

std::string tuned_trial_yaml(const TuneResult& r) {
  std::string head = "Tuned by csc-tune from " + r.trial_path;
  for (const auto& s : r.overrides) head += " --set " + s;
  std::string tuned;
  for (const auto& t : r.params) tuned += " " + t.path + "=" + g6(t.tuned);
  std::string out;
  for (const std::string& line : {head,
                                  "ITAE (Eq 6.51/9.30) over " + g6(r.duration_s) + " s: " + g6(r.before.objective) + " -> " +
                                      g6(r.best.objective) + " (" + r.algorithm + ", " + std::to_string(r.evaluations) +
                                      " evaluations, seed " + std::to_string(r.seed) + ")",
                                  tuned, std::string("(comments of the original file are not carried over)")})
    out += "#" + std::string(line.empty() || line[0] == ' ' ? "" : " ") + config::comment_text(line) + "\n";
  config::Value tree = config::parse_file(r.trial_path);
  for (const auto& s : r.tuned_overrides) config::apply_override(tree, s);
  return out + config::to_yaml(tree);
}

std::string tune_report_yaml(const TuneResult& r, const TuneOptions& o) {
  bool gains_mode = false;
  for (const auto& t : r.params) gains_mode = gains_mode || starts_with(t.path, "design.gains.");
  const auto& c = o.columns;
  YAML::Emitter e;
  config::start_ascii_yaml(e);
  e << YAML::BeginMap << YAML::Key << "tuning" << YAML::Value << YAML::BeginMap;
  e << YAML::Key << "trial" << YAML::Value << Text{r.trial_path};
  e << YAML::Key << "overrides" << YAML::Value << YAML::Flow << YAML::BeginSeq;
  for (const auto& s : r.overrides) e << Text{s};
  e << YAML::EndSeq;
  e << YAML::Key << "architecture" << YAML::Value << Text{r.architecture};
  e << YAML::Key << "objective" << YAML::Value
    << Text{"ITAE, Eq (6.51)/(9.30): integral over [0, " + g6(r.duration_s) + " s] of t (|" + c.x_master + " - " + c.x_slave +
            "| + |" + c.f_master + " - " + c.f_env + "|) dt"};
  e << YAML::Key << "duration_s" << YAML::Value << g17(r.duration_s);
  e << YAML::Key << "mode" << YAML::Value
    << Text{gains_mode ? "raw gains (design.gains; the design conditions are not solved)"
                       : "design parameters (the gains follow from the design conditions)"};
  if (!r.gains_not_settable.empty()) {
    e << YAML::Key << "gains_not_settable" << YAML::Value << YAML::Flow << YAML::BeginSeq;
    for (const auto& g : r.gains_not_settable) e << Text{g};
    e << YAML::EndSeq << YAML::Comment("reported, but not accepted in design.gains: left to the architecture");
  }
  e << YAML::Key << "algorithm" << YAML::Value << Text{r.algorithm};
  e << YAML::Key << "seed" << YAML::Value << r.seed << YAML::Key << "max_evals" << YAML::Value << r.max_evals;
  e << YAML::Key << "optimizer_calls" << YAML::Value << r.optimizer_calls;
  e << YAML::Key << "evaluations" << YAML::Value << r.evaluations << YAML::Comment("simulations (repeated points are not re-run)");
  e << YAML::Key << "penalized" << YAML::Value << r.penalized << YAML::Key << "penalty" << YAML::Value << g17(o.penalty);
  e << YAML::Key << "stop" << YAML::Value << Text{r.stop_reason};
  e << YAML::Key << "objective_before" << YAML::Value << g17(r.before.objective);
  e << YAML::Key << "objective_after" << YAML::Value << g17(r.best.objective);
  e << YAML::Key << "improvement" << YAML::Value
    << g17(r.before.objective > 0 ? 1 - r.best.objective / r.before.objective : 0.0);
  emit_parameters(e, r.params);
  emit_evaluation(e, "before", r.before, r.params);
  emit_evaluation(e, "after", r.best, r.params);
  e << YAML::EndMap << YAML::EndMap;
  return std::string(e.c_str()) + "\n";
}

}  // namespace csc::runtime
