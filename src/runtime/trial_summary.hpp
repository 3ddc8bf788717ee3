// csc-teleop — the summary table printed at the end of csc-launch and csc-sim.
#pragma once

#include <map>
#include <string>

#include "runtime/trial.hpp"

namespace csc::runtime {

/// Steady state (means over the last `window_s` of the recordings in `dir`) of every node's
/// headline signals, and — when node summaries (*.summary.yaml) exist — their loop and
/// latency statistics. Missing files are reported in the table, not thrown. Nodes in
/// `elsewhere` ran on another machine: their row is that text (e.g. their last status).
std::string format_trial_summary(const Trial& trial, const std::string& dir, double window_s = 1.0,
                                 const std::map<std::string, std::string>& elsewhere = {});

}  // namespace csc::runtime
