// csc-teleop — tuning an architecture on a scenario by minimising the ITAE criterion of the
// thesis, Eq (6.51) (Sec 6.2, Fig 6.11) and Eq (9.30) (Sec 9.4, Figs 9.8/9.9):
//
//     f = ∫₀ᵗ t (|e_m| + |e_f|) dt,   e_m = x_m − x_s (position error), e_f = F_m − F_e (force error)
//
// The thesis found its comparison gains with a genetic algorithm; here NLopt's derivative-free
// optimizers do the same job on either
//  (a) free design choices of the architecture (poles p, q, λ_m, λ_s, … : any numeric key of
//      the trial, by its dotted path, e.g. `design.p`), the gains then following from the
//      design conditions, or
//  (b) the raw gains (r_m included) through `design.gains.<name>`, the names being those of
//      the architecture's DesignReport::gains; the conditions are then not solved.
//
// Every evaluation loads the trial with the overrides and the candidate values, rejects
// designs that cannot be solved or whose true delayed loop is unstable (a penalty, graded
// by the spectral abscissa so the optimizer is pushed back towards stability), runs
// runtime::simulate without recordings (the error signals kept in memory) and integrates the
// ITAE with runtime/itae.hpp (exact for the piecewise-linear interpolant of the samples).
// Candidates are simulated on several cores at once (TuneOptions::jobs), the result the same
// as with one. Nothing is written: the caller (csc-tune) writes the tuned trial and the report
// returned here.
#pragma once

#include <cstdint>
#include <functional>
#include <string>
#include <vector>

#include "runtime/itae.hpp"
#include "runtime/recording.hpp"

namespace csc::runtime {

// ---------------------------------------------------------------------------------------
// The objective (the integral and the error signals are runtime/itae.hpp's)

/// Eq (6.51)/(9.30) of a run from its recordings (one per node, as runtime::simulate writes
/// them): the master's recording is the first holding both `x_master` and `f_master` (so the
/// operator's recording, which also has F_m, is skipped), the slave's the first holding
/// `x_slave` and `f_env`. Throws std::runtime_error naming the missing columns, and
/// std::invalid_argument for non-finite samples (a diverged run).
ItaeParts itae_from_recordings(const std::vector<Recording>& recordings, const ErrorColumns& columns = {});

// ---------------------------------------------------------------------------------------
// The tuner

/// One tuned quantity: a numeric key of the trial by dotted path (list items by index, as in
/// `--set`) and its bounds.
struct TuneParam {
  std::string path;  ///< e.g. "design.p" or "design.gains.k_m"
  double lower = 0;
  double upper = 0;
};

/// Parses "path=lower:upper" (csc-tune's --param). Throws config::ConfigError.
TuneParam parse_tune_param(const std::string& spec);

enum class TuneAlgorithm {
  Sbplx,   ///< NLopt LN_SBPLX: Subplex, local, deterministic (default)
  Cobyla,  ///< NLopt LN_COBYLA: local, deterministic
  Crs2,    ///< NLopt GN_CRS2_LM: controlled random search, global, seeded
  Isres,   ///< NLopt GN_ISRES: evolutionary strategy, global, seeded (closest to the thesis' GA)
};
/// "sbplx", "cobyla", "crs2", "isres"; throws config::ConfigError otherwise.
TuneAlgorithm parse_tune_algorithm(const std::string& name);
const char* to_string(TuneAlgorithm a) noexcept;
/// NLopt's name of the algorithm, e.g. "LN_SBPLX".
const char* nlopt_name(TuneAlgorithm a) noexcept;

/// One objective evaluation.
struct TuneEvaluation {
  int index = 0;               ///< 1-based, in the order evaluated (0: the untuned trial)
  std::vector<double> values;  ///< one per parameter, in TuneResult::params order
  double objective = 0;        ///< ITAE, or the penalty
  ItaeParts itae;              ///< when not penalized
  bool penalized = false;
  std::string reason;          ///< why it was penalized
};

struct TuneOptions {
  TuneAlgorithm algorithm = TuneAlgorithm::Sbplx;
  int max_evals = 100;           ///< simulations the optimizer may ask for
  std::uint32_t seed = 1;        ///< NLopt's random seed (global algorithms)
  int population = 0;            ///< CRS2/ISRES population, 0: NLopt's default
  /// Parameters are optimised in coordinates normalised to [0, 1] over their bounds; the
  /// local algorithms start with this step and stop when a step is below xtol (both in
  /// normalised units) or the objective changes by less than ftol_rel.
  double initial_step = 0.1;
  double xtol = 1e-4;
  double ftol_rel = 1e-6;
  /// Objective of a rejected candidate: `penalty`·(1 + a/(1 + a)) for an unstable true delayed
  /// loop (spectral abscissa a > 0; a marginal loop is simulated), 2·`penalty` when the design has no solution, the loader refuses
  /// it, or the simulation faults or diverges. Must exceed any ITAE of interest.
  double penalty = 1e6;
  /// Tune every gain of the architecture's report (through design.gains) besides `params`;
  /// a gain g not given in `params` gets the bounds g ± gain_span·max(|g|, gain_floor).
  bool all_gains = false;
  double gain_span = 1.0;
  double gain_floor = 1e-2;
  ErrorColumns columns;
  /// Candidates simulated at once (0: the machine's cores). The result does not depend on it:
  /// the same seed gives the same evaluations, history and optimum with any number.
  int jobs = 0;
  /// Called after every evaluation (progress output); may be empty.
  std::function<void(const TuneEvaluation&)> progress;
};

struct TunedParam {
  std::string path;
  double lower = 0, upper = 0;
  double initial = 0;            ///< the trial's value (clamped into the bounds for the start)
  double tuned = 0;
  bool initial_outside_bounds = false;
  bool automatic_bounds = false; ///< from TuneOptions::all_gains
};

struct TuneResult {
  std::string trial_path;
  std::vector<std::string> overrides;   ///< the caller's --set overrides
  std::string architecture;
  double duration_s = 0;                ///< simulated length of every evaluation
  std::string algorithm;                ///< e.g. "sbplx (NLopt LN_SBPLX)"
  std::uint32_t seed = 0;
  int max_evals = 0;
  std::vector<TunedParam> params;
  /// Gains of the report that the architecture does not accept in design.gains (derived or
  /// fixed quantities): not written, not tuned.
  std::vector<std::string> gains_not_settable;
  TuneEvaluation before;                ///< the trial as given
  TuneEvaluation best;                  ///< the best candidate (the trial as given if nothing beat it)
  int optimizer_calls = 0;              ///< objective calls by NLopt (≤ max_evals; repeats are not re-simulated)
  int evaluations = 0;                  ///< simulations run for the optimizer (the untuned run not counted)
  int penalized = 0;                    ///< evaluations that were penalized
  std::string stop_reason;              ///< NLopt's result
  std::vector<TuneEvaluation> history;  ///< every optimizer evaluation, in order
  /// Overrides that turn the trial file into the tuned trial: the caller's, then (gains mode)
  /// every design.gains.<name> the file lacked, then the tuned values (%.17g).
  std::vector<std::string> tuned_overrides;
  std::string tuned_yaml;               ///< tuned_trial_yaml(*this) (runtime/tune_files.hpp)
  std::string report_yaml;              ///< tune_report_yaml(*this, options): the report (tuning: {...})
};

/// Tunes `params` of the trial at `trial_path` (with `overrides`, "path.to.key=value") by
/// minimising the ITAE of runtime::simulate over trial.duration_s. Throws config::ConfigError
/// when the trial as given does not load, a parameter path names no numeric key of the trial
/// (or no gain of the architecture), bounds are empty or reversed, a parameter is repeated, or
/// no parameter is given; std::runtime_error on I/O problems. Writes nothing.
TuneResult tune(const std::string& trial_path, const std::vector<std::string>& overrides,
                const std::vector<TuneParam>& params, const TuneOptions& options);

/// Makes the allocator keep freed blocks for reuse instead of returning them to the kernel
/// (glibc mallopt; process-wide, for a tool's main): a tuner builds and drops thousands of
/// simulations of a few megabytes each, and fresh pages cost page faults (about 1 ms per
/// simulation here, a quarter of its time).
void keep_freed_memory() noexcept;

/// The objective for one trial with `overrides`, as the tuner evaluates it (the loader is told
/// to accept truly unstable designs so that they can be penalized by their abscissa).
/// `strict`: load errors propagate instead of being penalized.
TuneEvaluation evaluate_objective(const std::string& trial_path, const std::vector<std::string>& overrides,
                                  const TuneOptions& options, bool strict = false);

}  // namespace csc::runtime
