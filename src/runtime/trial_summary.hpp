// csc-teleop — the summary printed at the end of csc-launch and csc-sim (a table, or JSON).
#pragma once

#include <map>
#include <nlohmann/json_fwd.hpp>
#include <string>

#include "runtime/steady_state.hpp"
#include "runtime/trial.hpp"

namespace csc::runtime {

/// Steady state (means over the last `window_s` of the recordings in `dir`) of every node's
/// headline signals, and — when node summaries (*.summary.yaml) exist — their loop and
/// latency statistics. Missing files are reported in the table, not thrown. Nodes in
/// `elsewhere` ran on another machine: their row is that text (e.g. their last status). A node
/// in `finals` (computed while simulating, the same numbers) is not read from its recording;
/// `dir` "" says the run was not recorded.
std::string format_trial_summary(const Trial& trial, const std::string& dir, double window_s = 1.0,
                                 const std::map<std::string, std::string>& elsewhere = {},
                                 const TrialFinals* finals = nullptr);

/// The same for scripts, as one JSON object: {"trial", "architecture", "fingerprint",
/// "output_dir", "window_s", "nodes": {name: {"summary": <its *.summary.yaml as JSON, null if
/// missing>, "final": {signal: mean over the last window_s, …}}}}. Numbers stay numbers,
/// `.nan`/`.inf` become null; a tool adds its own members (exit code, processes, …). A node in
/// `finals` (computed while simulating) is not read from its recording.
nlohmann::ordered_json trial_summary_json(const Trial& trial, const std::string& dir, double window_s = 1.0,
                                          const TrialFinals* finals = nullptr);

/// Writes `j` to `path` as one line of JSON: ASCII only (other characters as \u escapes), bytes
/// that are not UTF-8 as U+FFFD. False when the file could not be written.
bool write_json_file(const std::string& path, const nlohmann::ordered_json& j);

}  // namespace csc::runtime
