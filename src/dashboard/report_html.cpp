#include "dashboard/report_html.hpp"

#include <algorithm>
#include <cmath>
#include <ctime>
#include <filesystem>
#include <fstream>
#include <sstream>
#include <utility>
#include <vector>
#include <stdexcept>

#include "runtime/recording.hpp"
#include "runtime/trial_summary.hpp"
#include "version.hpp"

namespace csc::dashboard {

const std::string& asset_report_html();  // generated: cmake/embed_assets.cmake
const std::string& asset_plots_js();

namespace {

std::string slurp(const std::string& path, std::size_t max_bytes) {
  std::ifstream in(path, std::ios::binary);
  if (!in) return {};
  std::string s(max_bytes, '\0');
  in.read(s.data(), static_cast<std::streamsize>(max_bytes));
  s.resize(static_cast<std::size_t>(in.gcount()));
  return s;
}

nlohmann::json quantities(const std::vector<control::Quantity>& q) {
  nlohmann::json a = nlohmann::json::array();
  for (const auto& x : q) a.push_back({{"name", x.name}, {"value", x.value}, {"unit", x.unit}});
  return a;
}

nlohmann::json roots(const std::vector<std::complex<double>>& r) {
  nlohmann::json a = nlohmann::json::array();
  for (const auto& z : r) a.push_back({z.real(), z.imag()});
  return a;
}

/// A node's recording for the figures: every k-th row (and the last), k keeping at most
/// kReportRowsPerNode; null when the file is missing or unreadable (with why).
nlohmann::json recording_json(const std::string& path, std::string& problem) {
  runtime::Recording r;
  try {
    r = runtime::read_recording(path);
  } catch (const std::exception& e) {
    problem = e.what();
    return nullptr;
  }
  const std::size_t n = r.rows();
  const std::size_t every = std::max<std::size_t>(1, (n + kReportRowsPerNode - 1) / kReportRowsPerNode);
  nlohmann::json rows = nlohmann::json::array();
  for (std::size_t i = 0; i < n; i += every) {
    nlohmann::json row = nlohmann::json::array();
    for (const auto& col : r.data) row.push_back(col[i]);
    rows.push_back(std::move(row));
  }
  if (n > 0 && (n - 1) % every != 0) {
    nlohmann::json row = nlohmann::json::array();
    for (const auto& col : r.data) row.push_back(col[n - 1]);
    rows.push_back(std::move(row));
  }
  nlohmann::json hist = nlohmann::json::array();
  for (std::size_t c = 0; c < r.columns.size(); ++c) {
    const std::string& name = r.columns[c];
    if (name.size() < 9 || name.compare(name.size() - 9, 9, "_delay_ms") != 0) continue;
    std::vector<double> v;
    for (double x : r.data[c])
      if (std::isfinite(x)) v.push_back(x);
    if (v.empty()) continue;
    const auto [lo, hi] = std::minmax_element(v.begin(), v.end());
    const int bins = 40;
    const double width = *hi > *lo ? (*hi - *lo) / bins : 1e-3;
    std::vector<std::uint64_t> count(bins, 0);
    for (double x : v) ++count[std::min<std::size_t>(bins - 1, static_cast<std::size_t>((x - *lo) / width))];
    nlohmann::json b = nlohmann::json::array();
    for (int k = 0; k < bins; ++k)
      if (count[static_cast<std::size_t>(k)]) b.push_back({*lo + k * width, *lo + (k + 1) * width, count[static_cast<std::size_t>(k)]});
    hist.push_back({{"input", name.substr(0, name.size() - 9)}, {"samples", v.size()}, {"bins", std::move(b)}});
  }
  return {{"columns", r.columns}, {"rows_recorded", n}, {"every", every}, {"rows", std::move(rows)},
          {"delay_histograms", std::move(hist)}, {"truncated_last_line", r.truncated_last_line}};
}

/// JSON safe inside a <script> element: no '<' at all (escaped in strings; none outside them).
std::string script_json(const nlohmann::json& j) {
  const std::string s = j.dump(-1, ' ', true, nlohmann::json::error_handler_t::replace);
  std::string out;
  out.reserve(s.size());
  for (char c : s) {
    if (c == '<') out += "\\u003c";
    else out += c;
  }
  return out;
}

/// The template with each marker replaced by its text; markers are found in the template only
/// (a trial file quoting a marker stays text).
std::string fill(const std::string& tpl, const std::vector<std::pair<std::string, const std::string*>>& parts) {
  std::vector<std::pair<std::size_t, std::size_t>> at;  // (position, part)
  for (std::size_t k = 0; k < parts.size(); ++k) {
    const auto p = tpl.find(parts[k].first);
    if (p == std::string::npos) throw std::logic_error("report template lacks " + parts[k].first);
    at.emplace_back(p, k);
  }
  std::sort(at.begin(), at.end());
  std::string out;
  std::size_t from = 0;
  for (const auto& [p, k] : at) {
    out.append(tpl, from, p - from);
    out += *parts[k].second;
    from = p + parts[k].first.size();
  }
  out.append(tpl, from, std::string::npos);
  return out;
}

std::string utc_now() {
  const std::time_t t = std::time(nullptr);
  std::tm tm{};
  gmtime_r(&t, &tm);
  char b[32];
  std::strftime(b, sizeof b, "%Y-%m-%d %H:%M:%S UTC", &tm);
  return b;
}

}  // namespace

std::string chartjs_path() { return CSC_CHARTJS_PATH; }

nlohmann::json design_report_json(const control::DesignReport& r) {
  nlohmann::json solutions = nlohmann::json::array();
  for (const auto& s : r.solutions) solutions.push_back(quantities(s));
  return {{"architecture", r.architecture},
          {"theorem", r.theorem},
          {"parameters", quantities(r.parameters)},
          {"gains", quantities(r.gains)},
          {"solutions", std::move(solutions)},
          {"discarded", r.discarded},
          {"choice_rule", r.choice_rule},
          {"taylor_poles", roots(r.taylor_poles)},
          {"taylor_verdict", r.taylor_verdict},
          {"delayed_roots", roots(r.delayed_roots)},
          {"delayed_verdict", r.delayed_verdict},
          {"spectral_abscissa", r.spectral_abscissa},
          {"delay_margin",
           {{"computed", r.delay_margin_computed},
            {"unbounded", r.delay_margin_unbounded},
            {"factor", r.delay_margin_factor},
            {"complete", r.delay_margin_complete}}},
          {"analysed_delays", quantities(r.analysed_delays)},
          {"steady_state", quantities(r.steady_state)},
          {"warnings", r.warnings},
          {"truly_unstable", r.truly_unstable}};
}

std::string write_report_html(const runtime::Trial& trial, const std::string& dir, const std::string& tool,
                              const nlohmann::json& extra) {
  const std::string chartjs = slurp(chartjs_path(), 4u << 20);
  if (chartjs.empty())
    throw std::runtime_error("report.html: cannot read Chart.js at " + chartjs_path() +
                             " (Debian package libjs-chart.js; scripts/setup installs it)");
  nlohmann::json recordings = nlohmann::json::object(), missing = nlohmann::json::object();
  for (const auto& n : trial.nodes) {
    std::string problem;
    nlohmann::json r = recording_json(dir + "/" + n.name + ".csv", problem);
    if (r.is_null()) missing[n.name] = problem;
    else recordings[n.name] = std::move(r);
  }
  nlohmann::json data = {
      {"tool", tool},
      {"version", kVersion},
      {"written", utc_now()},
      {"trial",
       {{"id", trial.id},
        {"path", trial.path},
        {"architecture", trial.arch->name()},
        {"fingerprint", runtime::fingerprint_hex(trial.fingerprint)},
        {"duration_s", trial.duration_s},
        {"period_s", static_cast<double>(trial.period_ns) * 1e-9},
        {"text", slurp(trial.path, 1u << 20)}}},
      {"design", design_report_json(trial.report)},
      {"summary_text", runtime::format_trial_summary(trial, dir)},
      {"summary", nlohmann::json::parse(runtime::trial_summary_json(trial, dir).dump())},
      {"recordings", std::move(recordings)},
      {"missing_recordings", std::move(missing)},
      {"extra", extra}};
  const std::string json = script_json(data);
  const std::string html =
      fill(asset_report_html(), {{"/*CSC_CHARTJS*/", &chartjs}, {"/*CSC_PLOTS*/", &asset_plots_js()}, {"\"CSC_DATA\"", &json}});
  const std::string path = dir + "/report.html";
  std::ofstream out(path, std::ios::binary | std::ios::trunc);
  out << html;
  out.close();
  if (!out) throw std::runtime_error("cannot write " + path);
  return path;
}

}  // namespace csc::dashboard
