// report.html: one self-contained file per run (opens offline, makes no request) with the
// trial's design report, its summary, interactive figures of the recorded signals, per-link
// delay histograms, warnings and faults, and the trial file with its fingerprint.
#pragma once

#include <string>

#include <nlohmann/json.hpp>

#include "runtime/trial.hpp"

namespace csc::dashboard {

/// Chart.js as Debian installs it (libjs-chart.js), found at build time.
std::string chartjs_path();

/// Rows of a recording kept in a report's figures at most (every k-th row, and the last).
inline constexpr std::size_t kReportRowsPerNode = 2500;

/// The design report as JSON: parameters, gains, every solution, discarded roots and why, the
/// choice rule, Taylor poles and the true delayed loop's rightmost roots ([re, im] pairs), the
/// delay margin, the analysed delays and the warnings.
nlohmann::json design_report_json(const control::DesignReport& r);

/// Writes `dir`/report.html from the trial and the recordings and node summaries in `dir`
/// (those missing are named in the report, not thrown); `tool` names the writer ("csc-sim", …),
/// `extra` adds a section of the tool's own (e.g. csc-compare's ITAE). Returns the path; throws
/// std::runtime_error naming the file when it cannot be written or Chart.js is missing.
std::string write_report_html(const runtime::Trial& trial, const std::string& dir, const std::string& tool,
                              const nlohmann::json& extra = nullptr);

}  // namespace csc::dashboard
