// csc-teleop — the two files csc-tune writes from a TuneResult (runtime/tuning.hpp): the tuned
// trial file and the report, both emitted with yaml-cpp (config/yaml_emit.hpp), so they stay
// well-formed whatever the trial's path, the overrides and the messages hold.
#pragma once

#include <string>

#include "runtime/tuning.hpp"

namespace csc::runtime {

/// The tuned trial: comment lines saying what was tuned from what (printable ASCII, other
/// bytes as \xHH), then the trial file at r.trial_path with r.tuned_overrides applied (the
/// file's comments are not carried over).
std::string tuned_trial_yaml(const TuneResult& r);

/// The report, one map `tuning:` (trial, overrides, architecture, objective, algorithm,
/// evaluations, the parameters with their bounds, start and tuned values, before/after).
std::string tune_report_yaml(const TuneResult& r, const TuneOptions& o);

}  // namespace csc::runtime
