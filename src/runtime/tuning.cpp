#include "runtime/tuning.hpp"

#include "config/number_text.hpp"

#include <malloc.h>
#include <nlopt.hpp>

#include <algorithm>
#include <cmath>
#include <cstdio>
#include <cstdlib>
#include <exception>
#include <filesystem>
#include <map>
#include <memory>
#include <set>
#include <stdexcept>
#include <thread>
#include <atomic>

#include "config/section.hpp"
#include "config/value.hpp"
#include "control/loop_analysis.hpp"
#include "design/delay_system.hpp"
#include "runtime/offline_sim.hpp"
#include "runtime/trial.hpp"
#include "runtime/tune_files.hpp"

namespace csc::runtime {

namespace {

using config::g17;

std::string g6(double v) {
  char b[40];
  std::snprintf(b, sizeof b, "%.6g", v);
  return b;
}

constexpr const char* kAllowUnstable = "safety.allow_unstable_design=true";
constexpr const char* kGainsPrefix = "design.gains.";

bool starts_with(const std::string& s, const std::string& p) { return s.compare(0, p.size(), p) == 0; }

}  // namespace

// ---------------------------------------------------------------------------------------
// ITAE of a run, Eq (6.51) / (9.30)

namespace {

int find_recording(const std::vector<Recording>& recs, const std::string& a, const std::string& b) {
  for (std::size_t i = 0; i < recs.size(); ++i)
    if (recs[i].column(a) >= 0 && recs[i].column(b) >= 0) return static_cast<int>(i);
  return -1;
}

std::string recording_names(const std::vector<Recording>& recs) {
  std::string s;
  for (const auto& r : recs) s += (s.empty() ? "" : ", ") + (r.path.empty() ? std::string("(unnamed)") : r.path);
  return s.empty() ? "none" : s;
}

}  // namespace

ItaeParts itae_from_recordings(const std::vector<Recording>& recs, const ErrorColumns& c) {
  const int im = find_recording(recs, c.x_master, c.f_master), is = find_recording(recs, c.x_slave, c.f_env);
  if (im < 0)
    throw std::runtime_error("no recording has the master's columns '" + c.x_master + "' and '" + c.f_master + "' (" +
                             recording_names(recs) + ")");
  if (is < 0)
    throw std::runtime_error("no recording has the slave's columns '" + c.x_slave + "' and '" + c.f_env + "' (" +
                             recording_names(recs) + ")");
  return itae_parts(tracking_errors(recs[static_cast<std::size_t>(im)], recs[static_cast<std::size_t>(is)], c));
}

// ---------------------------------------------------------------------------------------
// Parameters and algorithms

TuneParam parse_tune_param(const std::string& spec) {
  const config::Mark where{"--param " + spec, 0, 0};
  const auto eq = spec.find('=');
  if (eq == std::string::npos || eq == 0) throw config::ConfigError(where, "", "expected path.to.key=lower:upper");
  TuneParam p;
  p.path = spec.substr(0, eq);
  const std::string range = spec.substr(eq + 1);
  // The separator is the first ':' after the first character (a leading '-' belongs to lower).
  const auto colon = range.find(':');
  if (colon == std::string::npos)
    throw config::ConfigError(where, p.path, "expected bounds lower:upper, got '" + range + "'");
  const std::string lo = range.substr(0, colon), hi = range.substr(colon + 1);
  if (!config::parse_finite_number(lo, p.lower))
    throw config::ConfigError(where, p.path, "expected a finite lower bound, got '" + lo + "'");
  if (!config::parse_finite_number(hi, p.upper))
    throw config::ConfigError(where, p.path, "expected a finite upper bound, got '" + hi + "'");
  if (!(p.lower < p.upper))
    throw config::ConfigError(where, p.path, "expected lower < upper, got " + lo + ":" + hi);
  return p;
}

TuneAlgorithm parse_tune_algorithm(const std::string& name) {
  if (name == "sbplx") return TuneAlgorithm::Sbplx;
  if (name == "cobyla") return TuneAlgorithm::Cobyla;
  if (name == "crs2") return TuneAlgorithm::Crs2;
  if (name == "isres") return TuneAlgorithm::Isres;
  throw config::ConfigError({"--algorithm " + name, 0, 0}, "", "expected one of: sbplx, cobyla, crs2, isres");
}

const char* to_string(TuneAlgorithm a) noexcept {
  switch (a) {
    case TuneAlgorithm::Sbplx: return "sbplx";
    case TuneAlgorithm::Cobyla: return "cobyla";
    case TuneAlgorithm::Crs2: return "crs2";
    case TuneAlgorithm::Isres: return "isres";
  }
  return "?";
}

const char* nlopt_name(TuneAlgorithm a) noexcept {
  switch (a) {
    case TuneAlgorithm::Sbplx: return "LN_SBPLX";
    case TuneAlgorithm::Cobyla: return "LN_COBYLA";
    case TuneAlgorithm::Crs2: return "GN_CRS2_LM";
    case TuneAlgorithm::Isres: return "GN_ISRES";
  }
  return "?";
}

namespace {

nlopt::algorithm to_nlopt(TuneAlgorithm a) {
  switch (a) {
    case TuneAlgorithm::Sbplx: return nlopt::LN_SBPLX;
    case TuneAlgorithm::Cobyla: return nlopt::LN_COBYLA;
    case TuneAlgorithm::Crs2: return nlopt::GN_CRS2_LM;
    case TuneAlgorithm::Isres: return nlopt::GN_ISRES;
  }
  return nlopt::LN_SBPLX;
}

bool is_global(TuneAlgorithm a) { return a == TuneAlgorithm::Crs2 || a == TuneAlgorithm::Isres; }

const char* describe(nlopt::result r) {
  switch (r) {
    case nlopt::SUCCESS: return "success";
    case nlopt::STOPVAL_REACHED: return "objective below the stop value";
    case nlopt::FTOL_REACHED: return "objective change below ftol_rel";
    case nlopt::XTOL_REACHED: return "step below xtol (normalised)";
    case nlopt::MAXEVAL_REACHED: return "evaluation budget used (max_evals)";
    case nlopt::MAXTIME_REACHED: return "time limit";
    default: return "stopped";
  }
}

TuneEvaluation penalized(double objective, std::string reason) {
  TuneEvaluation e;
  e.objective = objective;
  e.penalized = true;
  e.reason = std::move(reason);
  return e;
}

/// One evaluation: loads the candidate, rejects it or simulates it without recordings (the
/// ITAE's columns are kept in memory) and integrates the ITAE. Thread-safe (candidates are
/// evaluated concurrently).
TuneEvaluation evaluate_in(const std::string& path, std::vector<std::string> overrides, const TuneOptions& o, bool strict) {
  overrides.push_back(kAllowUnstable);
  std::unique_ptr<Trial> trial;
  try {
    trial = load_trial(path, overrides);
  } catch (const config::ConfigError& e) {
    if (strict) throw;
    return penalized(2 * o.penalty, std::string("rejected by the loader: ") + e.what());
  } catch (const std::exception& e) {
    if (strict) throw;
    return penalized(2 * o.penalty, std::string("no design: ") + e.what());
  }
  if (!(trial->duration_s > 0))
    throw config::ConfigError({path, 0, 0}, "trial.duration_s", "tuning needs a positive duration (0 runs until stopped)");
  const control::DesignReport& r = trial->report;
  // The true delayed loop decides (Taylor-stable or not): unstable → penalty graded by the
  // spectral abscissa a > 0, so that less unstable candidates look better. A marginal loop
  // (a root on the axis, e.g. the common-mode integrator of PD-on-position-error schemes such
  // as EFC-PD, Eq 9.28/9.29) is simulated: its ITAE judges it.
  if (!r.delayed_roots.empty() &&
      design::verdict(r.spectral_abscissa, control::kLoopVerdictTol) == design::Verdict::Unstable) {
    const double a = std::max(0.0, r.spectral_abscissa);
    return penalized(o.penalty * (1 + a / (1 + a)),
                     "true delayed loop unstable (spectral abscissa " + g6(r.spectral_abscissa) + " 1/s)");
  }
  SimOptions so;
  so.capture = {o.columns.time, o.columns.x_master, o.columns.f_master, o.columns.x_slave, o.columns.f_env};
  const SimResult res = simulate(*trial, so);
  if (!res.faults.empty()) {
    std::string f;
    for (const auto& s : res.faults) f += (f.empty() ? "" : "; ") + s;
    return penalized(2 * o.penalty, "simulation ended in the safe state: " + f);
  }
  TuneEvaluation e;
  try {
    e.itae = itae_from_recordings(res.captured, o.columns);
  } catch (const std::invalid_argument& ex) {  // non-finite samples: the run diverged
    return penalized(2 * o.penalty, std::string("simulation diverged: ") + ex.what());
  }
  e.objective = e.itae.total();
  if (!std::isfinite(e.objective)) return penalized(2 * o.penalty, "simulation diverged: ITAE not finite");
  return e;
}

/// The value at a dotted path ("a.b.0.c", list items by index), or nullptr.
const config::Value* find_path(const config::Value& root, const std::string& path) {
  const config::Value* cur = &root;
  std::size_t start = 0;
  while (true) {
    const auto dot = path.find('.', start);
    const std::string part = path.substr(start, dot == std::string::npos ? std::string::npos : dot - start);
    if (part.empty()) return nullptr;
    if (cur->is_sequence()) {
      char* end = nullptr;
      const long idx = std::strtol(part.c_str(), &end, 10);
      if (*end != '\0' || idx < 0 || static_cast<std::size_t>(idx) >= cur->items.size()) return nullptr;
      cur = &cur->items[static_cast<std::size_t>(idx)];
    } else if (cur->is_map()) {
      const config::Value::Entry* e = cur->find(part);
      if (!e) return nullptr;
      cur = &e->value;
    } else {
      return nullptr;
    }
    if (dot == std::string::npos) return cur;
    start = dot + 1;
  }
}

/// "a.b.0.c" → "a.b[].c" (the schema's spelling of list items).
std::string schema_key(const std::string& path) {
  std::string out;
  std::size_t start = 0;
  while (true) {
    const auto dot = path.find('.', start);
    const std::string part = path.substr(start, dot == std::string::npos ? std::string::npos : dot - start);
    const bool index = !part.empty() && std::all_of(part.begin(), part.end(), [](char c) { return c >= '0' && c <= '9'; });
    if (index) out += "[]";
    else out += (out.empty() ? "" : ".") + part;
    if (dot == std::string::npos) return out;
    start = dot + 1;
  }
}

/// Keys present in the map holding `path`'s last component (for error messages).
std::string sibling_keys(const config::Value& root, const std::string& path) {
  const auto dot = path.rfind('.');
  const config::Value* parent = dot == std::string::npos ? &root : find_path(root, path.substr(0, dot));
  if (!parent || !parent->is_map()) return "";
  std::string s;
  for (const auto& e : parent->entries) s += (s.empty() ? "" : ", ") + e.key;
  return s;
}

/// The starting value of a (non-gain) parameter: the trial's value, or the default of a key
/// the trial does not set. Throws ConfigError when the path names no real-valued key.
double initial_value(const config::Value& tree, const config::Schema& schema, const TuneParam& p,
                     const std::string& arch) {
  const config::Mark where{"--param " + p.path + "=" + g17(p.lower) + ":" + g17(p.upper), 0, 0};
  const auto& entries = schema.entries();
  const auto se = entries.find(schema_key(p.path));
  if (se != entries.end() && se->second.type != "number")
    throw config::ConfigError(where, p.path, "is a key of type " + se->second.type + "; only real-valued keys (numbers) can be tuned");
  if (const config::Value* v = find_path(tree, p.path)) {
    double x = 0;
    if (!v->is_scalar() || v->quoted || !config::parse_finite_number(v->scalar, x))
      throw config::ConfigError(v->mark, p.path,
                                "is " + std::string(v->is_scalar() ? "'" + v->scalar + "'" : v->kind_name()) +
                                    ", not a number; give a numeric starting value with --set " + p.path + "=...");
    if (se == entries.end())
      throw config::ConfigError(v->mark, p.path, "is not read by the trial loader or architecture " + arch);
    return x;
  }
  if (se != entries.end()) {
    double x = 0;
    if (config::parse_finite_number(se->second.fallback, x)) return x;
    throw config::ConfigError(where, p.path, "is not set in the trial and has no numeric default; give it with --set " + p.path + "=...");
  }
  const std::string keys = sibling_keys(tree, p.path);
  throw config::ConfigError(where, p.path,
                            "no such numeric key in the trial (architecture " + arch + ")" +
                                (keys.empty() ? std::string() : "; keys there: " + keys));
}

}  // namespace

void keep_freed_memory() noexcept {
  mallopt(M_MMAP_THRESHOLD, 64 << 20);  // blocks up to 64 MB from the heap, reused when freed
  mallopt(M_TRIM_THRESHOLD, 256 << 20);
}

TuneEvaluation evaluate_objective(const std::string& trial_path, const std::vector<std::string>& overrides,
                                  const TuneOptions& options, bool strict) {
  return evaluate_in(trial_path, overrides, options, strict);
}

// ---------------------------------------------------------------------------------------
// The tuner

namespace {

std::vector<double> denormalise(const std::vector<TunedParam>& ps, const double* u) {
  std::vector<double> x(ps.size());
  for (std::size_t i = 0; i < ps.size(); ++i) {
    const double ui = std::clamp(u[i], 0.0, 1.0);
    x[i] = std::clamp(ps[i].lower + ui * (ps[i].upper - ps[i].lower), ps[i].lower, ps[i].upper);
  }
  return x;
}

std::vector<std::string> value_overrides(const std::vector<TunedParam>& ps, const std::vector<double>& x) {
  std::vector<std::string> o;
  for (std::size_t i = 0; i < ps.size(); ++i) o.push_back(ps[i].path + "=" + g17(x[i]));
  return o;
}

// NLopt asks for one point at a time, yet the next points it asks often do not depend on the
// value just returned (a generation of ISRES, CRS2's initial population, a simplex's
// vertices). So after a point never evaluated, a run goes on speculatively: it answers
// kSpeculative ("bad") and collects the new points asked, up to `batch_`; then they are
// evaluated concurrently and NLopt runs again from the start, same seed. Evaluated points are
// answered from memory: up to its first new point a run is the run on true values. The run
// that asks nothing new is the result — the points, history and optimum of one serial run,
// whatever the number of threads; speculated points the true run never asks only cost time.
// With one thread a new point is evaluated when asked (no speculation, one run).
constexpr double kSpeculative = 1e300;
constexpr std::size_t kMaxBatch = 256;

class Search {
 public:
  Search(const std::string& path, std::vector<std::string> base, const std::vector<TunedParam>& params,
         const TuneOptions& o, const TuneEvaluation* start)
      : path_(path), base_(std::move(base)), params_(params), o_(o) {
    jobs_ = o.jobs > 0 ? static_cast<std::size_t>(o.jobs) : std::max(1u, std::thread::hardware_concurrency());
    batch_ = jobs_ > 1 ? jobs_ : 1;
    if (start) {  // the start is evaluated already; asked, it is no new evaluation
      evaluated_.emplace(start->values, Point{*start, nullptr});
      start_ = start->values;
    }
  }

  /// Runs NLopt to its end from u0 (normalised coordinates).
  void run(const std::vector<double>& u0) {
    while (true) {
      const std::vector<std::vector<double>> previous = std::move(wanted_);
      replay(u0);
      adapt_batch(previous);
      if (!speculating_) return;
      evaluate_wanted();
    }
  }

  std::vector<TuneEvaluation> history;  ///< the true run's evaluations, in order
  int calls = 0;                        ///< the true run's objective calls
  std::string stop_reason;

 private:
  struct Point {
    TuneEvaluation e;
    std::exception_ptr error;  // I/O or internal error: ends the tuning if the true run asks it
  };

  /// One NLopt run from the start.
  void replay(const std::vector<double>& u0) {
    history.clear();
    seen_.clear();
    if (!start_.empty()) seen_.insert(start_);
    calls = 0;
    speculating_ = false;
    wanted_.clear();
    error_ = nullptr;
    const auto n = static_cast<unsigned>(params_.size());
    nlopt::opt opt(to_nlopt(o_.algorithm), n);
    opt.set_lower_bounds(std::vector<double>(n, 0.0));
    opt.set_upper_bounds(std::vector<double>(n, 1.0));
    opt.set_min_objective(objective, this);
    opt.set_maxeval(o_.max_evals);
    opt.set_xtol_abs(o_.xtol);
    opt.set_ftol_rel(o_.ftol_rel);
    if (!is_global(o_.algorithm)) opt.set_initial_step(o_.initial_step);
    if (o_.population > 0) opt.set_population(static_cast<unsigned>(o_.population));
    nlopt::srand(o_.seed);
    std::vector<double> u = u0;
    double fmin = 0;
    try {
      stop_reason = describe(opt.optimize(u, fmin));
    } catch (const nlopt::roundoff_limited&) {
      stop_reason = "roundoff limited";
    } catch (const nlopt::forced_stop&) {
      if (error_) std::rethrow_exception(error_);
      stop_reason = "forced stop";
    } catch (const std::exception& e) {
      if (error_) std::rethrow_exception(error_);
      if (speculating_) return;  // NLopt choked on the speculative answers: the true run may not
      throw std::runtime_error(std::string("NLopt ") + nlopt_name(o_.algorithm) + ": " + e.what());
    }
    if (error_) std::rethrow_exception(error_);
  }

  static double objective(unsigned, const double* u, double*, void* data) {
    auto* s = static_cast<Search*>(data);
    try {
      return s->answer(denormalise(s->params_, u));
    } catch (const nlopt::forced_stop&) {
      throw;
    } catch (...) {
      // I/O and internal errors end the run; they are rethrown after NLopt returns.
      s->error_ = std::current_exception();
      throw nlopt::forced_stop();
    }
  }

  double answer(const std::vector<double>& x) {
    if (!speculating_) {
      ++calls;
      auto it = evaluated_.find(x);
      if (it == evaluated_.end() && batch_ <= 1) it = evaluated_.emplace(x, Point{evaluate(x), nullptr}).first;
      if (it != evaluated_.end()) {
        if (it->second.error) std::rethrow_exception(it->second.error);
        if (seen_.insert(x).second) record(x, it->second.e);
        return it->second.e.objective;
      }
      speculating_ = true;
    }
    if (auto it = evaluated_.find(x); it != evaluated_.end() && !it->second.error) return it->second.e.objective;
    if (std::find(wanted_.begin(), wanted_.end(), x) == wanted_.end()) wanted_.push_back(x);
    if (wanted_.size() >= batch_) throw nlopt::forced_stop();
    return kSpeculative;
  }

  void record(const std::vector<double>& x, TuneEvaluation e) {
    e.index = static_cast<int>(history.size()) + 1;
    e.values = x;
    history.push_back(std::move(e));
    if (history.size() > reported_) {  // each evaluation reported once, in the true order
      reported_ = history.size();
      if (o_.progress) o_.progress(history.back());
    }
  }

  TuneEvaluation evaluate(const std::vector<double>& x) const {
    std::vector<std::string> ov = base_;
    for (auto& s : value_overrides(params_, x)) ov.push_back(std::move(s));
    return evaluate_in(path_, ov, o_, false);
  }

  /// The speculated points, `jobs_` at a time; results keyed by point (deterministic).
  void evaluate_wanted() {
    std::vector<Point> out(wanted_.size());
    std::atomic<std::size_t> next{0};
    auto work = [&] {
      for (std::size_t i; (i = next.fetch_add(1)) < wanted_.size();) {
        try {
          out[i].e = evaluate(wanted_[i]);
        } catch (...) {
          out[i].error = std::current_exception();
        }
      }
    };
    std::vector<std::thread> pool;
    for (std::size_t k = 1; k < std::min(jobs_, wanted_.size()); ++k) pool.emplace_back(work);
    work();
    for (auto& t : pool) t.join();
    for (std::size_t i = 0; i < wanted_.size(); ++i) evaluated_.emplace(wanted_[i], std::move(out[i]));
  }

  /// Speculate further while every speculated point is used; at the first that is not (the
  /// end of a generation, a step that needed the value) keep the batch at the run that was
  /// used (speed only: the result does not depend on it).
  void adapt_batch(const std::vector<std::vector<double>>& previous) {
    if (jobs_ <= 1 || previous.empty()) return;
    std::size_t used = 0;
    for (const auto& x : previous) used += seen_.count(x);
    if (used < previous.size()) {
      batch_ = std::max(jobs_, (used + jobs_ - 1) / jobs_ * jobs_);
      batch_settled_ = true;
    } else if (!batch_settled_) {
      batch_ = std::min(2 * batch_, kMaxBatch);
    }
  }

  const std::string& path_;
  std::vector<std::string> base_;  // caller's overrides + gains the file lacks
  const std::vector<TunedParam>& params_;
  const TuneOptions& o_;
  std::size_t jobs_ = 1, batch_ = 1;
  bool batch_settled_ = false;
  std::map<std::vector<double>, Point> evaluated_;  // every point simulated so far
  std::vector<double> start_;
  std::set<std::vector<double>> seen_;              // points the current run asked (true part)
  std::vector<std::vector<double>> wanted_;         // new points the current run asked
  bool speculating_ = false;
  std::size_t reported_ = 0;
  std::exception_ptr error_;
};


}  // namespace

TuneResult tune(const std::string& trial_path, const std::vector<std::string>& overrides,
                const std::vector<TuneParam>& params, const TuneOptions& o) {
  if (params.empty() && !o.all_gains)
    throw config::ConfigError({"csc-tune", 0, 0}, "", "no parameter to tune: give --param path=lower:upper or --gains");
  if (o.max_evals < 1) throw config::ConfigError({"--max-evals", 0, 0}, "", "expected at least 1 evaluation");
  if (!(o.penalty > 0)) throw config::ConfigError({"penalty", 0, 0}, "", "expected a positive penalty");
  if (!(o.initial_step > 0 && o.initial_step <= 1))
    throw config::ConfigError({"initial_step", 0, 0}, "", "expected a step in (0, 1] (normalised units)");
  TuneResult R;
  R.trial_path = trial_path;
  R.overrides = overrides;
  R.algorithm = std::string(to_string(o.algorithm)) + " (NLopt " + nlopt_name(o.algorithm) + ")";
  R.seed = o.seed;
  R.max_evals = o.max_evals;

  // The trial as given must load (a truly unstable design is allowed: it gets penalized).
  std::vector<std::string> strict_ov = overrides;
  strict_ov.push_back(kAllowUnstable);
  std::unique_ptr<Trial> trial0 = load_trial(trial_path, strict_ov);
  R.architecture = trial0->arch->name();
  R.duration_s = trial0->duration_s;
  if (!(trial0->duration_s > 0))
    throw config::ConfigError({trial_path, 0, 0}, "trial.duration_s", "tuning needs a positive duration (0 runs until stopped)");
  config::Value tree = config::parse_file(trial_path);
  for (const auto& s : overrides) config::apply_override(tree, s);

  // Gains mode: every gain of the report is written into design.gains (the file's own
  // design.gains entries are kept), so the conditions are not solved and the untuned gains
  // stay at their designed values.
  bool gains_mode = o.all_gains;
  std::set<std::string> seen;
  for (const auto& p : params) {
    if (!seen.insert(p.path).second)
      throw config::ConfigError({"--param " + p.path, 0, 0}, p.path, "is given twice");
    if (!(std::isfinite(p.lower) && std::isfinite(p.upper) && p.lower < p.upper))
      throw config::ConfigError({"--param " + p.path, 0, 0}, p.path, "expected finite bounds with lower < upper");
    if (starts_with(p.path, kGainsPrefix)) gains_mode = true;
  }
  std::vector<std::string> base = overrides;
  std::map<std::string, double> gains;
  std::string gain_list;
  if (gains_mode) {
    for (const auto& g : trial0->report.gains) {
      gains[g.name] = g.value;
      gain_list += (gain_list.empty() ? "" : ", ") + g.name;
      const std::string path = kGainsPrefix + g.name;
      if (!find_path(tree, path)) {
        const std::string ov = path + "=" + g17(g.value);
        base.push_back(ov);
        config::apply_override(tree, ov);
      }
    }
    if (gains.empty())
      throw config::ConfigError({"--gains", 0, 0}, "design.gains", "architecture " + R.architecture + " reports no gains to tune");
    // A reported gain the architecture does not take in design.gains (a derived or fixed
    // quantity, e.g. EFC's C5 = −1 of Eq 6.50) is left out, unless it is to be tuned.
    while (true) {
      std::vector<std::string> check = base;
      check.push_back(kAllowUnstable);
      try {
        trial0 = load_trial(trial_path, check);
        break;
      } catch (const config::ConfigError& e) {
        const std::string& k = e.key();
        const std::string name = starts_with(k, kGainsPrefix) ? k.substr(std::string(kGainsPrefix).size()) : "";
        const auto own = std::find_if(base.begin() + static_cast<std::ptrdiff_t>(overrides.size()), base.end(),
                                      [&](const std::string& ov) { return starts_with(ov, k + "="); });
        const bool droppable = !name.empty() && e.problem().rfind("unknown key", 0) == 0 && gains.count(name) &&
                               !seen.count(k) && own != base.end();
        if (!name.empty() && e.problem().rfind("unknown key", 0) == 0 && gains.count(name) && seen.count(k))
          throw config::ConfigError({"--param " + k, 0, 0}, k,
                                    "architecture " + R.architecture + " reports the gain '" + name +
                                        "' but derives it (design.gains does not accept it), so it cannot be tuned "
                                        "directly; tune what it is derived from");
        if (!droppable)
          throw config::ConfigError(e.mark(), e.key(),
                                    e.problem() + " (tuning raw gains sets design.gains.<name> for every gain of the "
                                                  "report; architecture " + R.architecture + " must accept design.gains)");
        base.erase(own);
        gains.erase(name);
        R.gains_not_settable.push_back(name);
      }
    }
    tree = config::parse_file(trial_path);
    for (const auto& s : base) config::apply_override(tree, s);
  }

  for (const auto& p : params) {
    TunedParam t;
    t.path = p.path;
    t.lower = p.lower;
    t.upper = p.upper;
    if (starts_with(p.path, kGainsPrefix)) {
      const std::string name = p.path.substr(std::string(kGainsPrefix).size());
      if (!gains.count(name))
        throw config::ConfigError({"--param " + p.path, 0, 0}, p.path,
                                  "architecture " + R.architecture + " has no gain '" + name + "'; its gains are: " + gain_list);
      double x = 0;
      const config::Value* v = find_path(tree, p.path);
      if (!v || !v->is_scalar() || !config::parse_finite_number(v->scalar, x))
        throw config::ConfigError(v ? v->mark : config::Mark{"--param " + p.path, 0, 0}, p.path, "expected a numeric gain");
      t.initial = x;
    } else {
      t.initial = initial_value(tree, trial0->schema, p, R.architecture);
    }
    R.params.push_back(t);
  }
  if (o.all_gains) {
    for (const auto& g : trial0->report.gains) {
      const std::string path = kGainsPrefix + g.name;
      if (seen.count(path) || !gains.count(g.name)) continue;
      double x = g.value;
      if (const config::Value* v = find_path(tree, path)) config::parse_finite_number(v->scalar, x);
      const double half = o.gain_span * std::max(std::abs(x), o.gain_floor);
      TunedParam t;
      t.path = path;
      t.lower = x - half;
      t.upper = x + half;
      t.initial = x;
      t.automatic_bounds = true;
      R.params.push_back(t);
    }
  }
  for (auto& t : R.params) t.initial_outside_bounds = t.initial < t.lower || t.initial > t.upper;

  // Before: the trial as given (in gains mode with its designed gains written out, which
  // reproduces the solved design exactly: %.17g round-trips).
  R.before = evaluate_in(trial_path, base, o, true);
  R.before.index = 0;
  for (const auto& t : R.params) R.before.values.push_back(t.initial);
  if (o.progress) o.progress(R.before);

  const bool start_inside = std::none_of(R.params.begin(), R.params.end(), [](const TunedParam& t) { return t.initial_outside_bounds; });
  Search search(trial_path, base, R.params, o, start_inside ? &R.before : nullptr);
  std::vector<double> u(R.params.size());
  for (std::size_t i = 0; i < u.size(); ++i) {
    const auto& t = R.params[i];
    u[i] = std::clamp((t.initial - t.lower) / (t.upper - t.lower), 0.0, 1.0);
  }
  search.run(u);
  R.stop_reason = search.stop_reason;
  R.history = std::move(search.history);
  R.evaluations = static_cast<int>(R.history.size());
  R.optimizer_calls = search.calls;
  for (const auto& e : R.history) R.penalized += e.penalized ? 1 : 0;
  // The best candidate within the bounds; the start counts when it lies within them.
  const TuneEvaluation* best = start_inside ? &R.before : nullptr;
  for (const auto& e : R.history)
    if (!best || e.objective < best->objective) best = &e;
  if (!best) throw std::runtime_error("the optimizer evaluated nothing");
  R.best = *best;
  for (std::size_t i = 0; i < R.params.size(); ++i) R.params[i].tuned = R.best.values[i];

  // The tuned trial: the file with the caller's overrides, the gains it lacked and the
  // tuned values.
  R.tuned_overrides = base;
  for (auto& s : value_overrides(R.params, R.best.values)) R.tuned_overrides.push_back(std::move(s));
  R.tuned_yaml = tuned_trial_yaml(R);
  R.report_yaml = tune_report_yaml(R, o);
  return R;
}

}  // namespace csc::runtime
