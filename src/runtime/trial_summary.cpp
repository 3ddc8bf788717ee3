#include "runtime/trial_summary.hpp"

#include <yaml-cpp/yaml.h>

#include <charconv>
#include <cmath>
#include <cstdio>
#include <filesystem>
#include <fstream>
#include <nlohmann/json.hpp>
#include <optional>

#include "config/section.hpp"
#include "runtime/recording.hpp"

namespace csc::runtime {

namespace {
std::string num(double v, const char* fmt = "%.5g") {
  if (!std::isfinite(v)) return "-";
  char b[48];
  std::snprintf(b, sizeof b, fmt, v);
  return b;
}
std::string pad(const std::string& s, std::size_t w) { return s.size() >= w ? s : s + std::string(w - s.size(), ' '); }
// A node's finals: from `finals` when there, else from its recording (nullopt: none).
std::optional<NodeFinals> finals_of(const std::string& node, const std::string& csv, double window_s,
                                    const TrialFinals* finals) {
  if (finals)
    if (auto f = finals->find(node); f != finals->end()) return f->second;
  if (!std::filesystem::exists(csv)) return std::nullopt;
  return node_finals(read_recording(csv), window_s);
}
}  // namespace

std::string format_trial_summary(const Trial& trial, const std::string& dir, double window_s,
                                 const std::map<std::string, std::string>& elsewhere, const TrialFinals* finals) {
  std::string out;
  char line[512];
  std::snprintf(line, sizeof line, "trial %s (%s), fingerprint %s, %s%s\n", trial.id.c_str(), trial.arch->name().c_str(),
                fingerprint_hex(trial.fingerprint).c_str(), dir.empty() ? "not recorded" : "recordings in ", dir.c_str());
  out += line;
  out += "steady state (mean of the last " + num(window_s, "%g") + " s):\n";
  out += "  " + pad("node", 10);
  for (const char* h : kHeadlineSignals) out += pad(h, 11);
  out += "\n";
  for (const auto& n : trial.nodes) {
    out += "  " + pad(n.name, 10);
    if (auto e = elsewhere.find(n.name); e != elsewhere.end()) {
      out += e->second + "\n";
      continue;
    }
    try {
      const std::optional<NodeFinals> f = finals_of(n.name, dir + "/" + n.name + ".csv", window_s, finals);
      if (!f) {
        out += "(no recording)\n";
        continue;
      }
      for (const char* h : kHeadlineSignals) {
        // One value, or one per joint (x_s1_j1/x_s1_j2/... of multi-DOF architectures).
        std::string v;
        if (const int i = f->find(h); i >= 0) {
          v = num(f->means[static_cast<std::size_t>(i)]);
        } else {
          for (int j = 1, k; (k = f->find(std::string(h) + "_j" + std::to_string(j))) >= 0; ++j)
            v += (j > 1 ? "/" : "") + num(f->means[static_cast<std::size_t>(k)]);
        }
        out += pad(v, 11) + (v.size() >= 11 ? " " : "");
      }
    } catch (const std::exception& e) {
      out += std::string("(unreadable: ") + e.what() + ")";
    }
    out += "\n";
  }
  bool any = false;
  for (const auto& n : trial.nodes) any = any || (!dir.empty() && std::filesystem::exists(dir + "/" + n.name + ".summary.yaml"));
  if (!any) return out;
  out += "loop and links:\n  " + pad("node", 10) + pad("exit", 6) + pad("ticks", 8) + pad("rate Hz", 10) +
         pad("err p50 us", 12) + pad("p99 us", 9) + pad("max us", 10) + pad("overruns", 15) + pad(">1ms", 6) +
         "inputs (latency p50 / age at visibility p50 / rtt p50, ms)\n";
  for (const auto& n : trial.nodes) {
    const std::string path = dir + "/" + n.name + ".summary.yaml";
    out += "  " + pad(n.name, 10);
    if (auto e = elsewhere.find(n.name); e != elsewhere.end()) {
      out += e->second + "\n";
      continue;
    }
    if (!std::filesystem::exists(path)) {
      out += "(no summary: the node did not finish)\n";
      continue;
    }
    try {
      const YAML::Node y = YAML::LoadFile(path);
      const YAML::Node l = y["loop"];
      out += pad(y["exit_code"].as<std::string>(), 6) + pad(l["ticks"].as<std::string>(), 8) +
             pad(num(l["rate_hz"].as<double>(), "%.2f"), 10) + pad(num(l["period_error_us"]["p50"].as<double>(), "%.1f"), 12) +
             pad(num(l["period_error_us"]["p99"].as<double>(), "%.1f"), 9) +
             pad(num(l["period_error_us"]["max"].as<double>(), "%.0f"), 10) +
             pad(l["overruns"].as<std::string>() + " (" + num(100 * l["overrun_fraction"].as<double>(), "%.2f") + "%)", 15) +
             pad(l["stalls_over_1ms"].as<std::string>(), 6);
      bool first = true;
      for (const auto& in : y["inputs"]) {
        const YAML::Node v = in.second;
        out += (first ? "" : "; ") + in.first.as<std::string>() + " " + num(v["latency_ms"]["p50"].as<double>(), "%.3f") + "/" +
               num(v["age_at_visibility_ms"]["p50"].as<double>(), "%.1f") + "/" + num(v["rtt_ms"]["p50"].as<double>(), "%.3f");
        // A peer on another clock (another host): say by how much, as the latencies are corrected by it.
        if (const YAML::Node co = v["clock_offset_ms"]; co && co.IsMap() && !co["shared_clock"].as<bool>())
          out += " (clock " + num(co["estimate"].as<double>(), "%+.3f") + "±" + num(co["uncertainty"].as<double>(), "%.3f") + ")";
        first = false;
      }
      const std::string msg = y["message"].as<std::string>();
      if (!msg.empty()) out += "  [" + msg + "]";
    } catch (const std::exception& e) {
      out += std::string("(unreadable summary: ") + e.what() + ")";
    }
    out += "\n";
  }
  return out;
}

}  // namespace csc::runtime

namespace csc::runtime {

namespace {

using Json = nlohmann::ordered_json;

// A YAML scalar as the JSON value a script expects: quoted text stays a string; unquoted
// numbers and booleans become numbers and booleans (uint64 counters exact); NaN, infinities
// and null become null.
Json json_scalar(const YAML::Node& n) {
  const std::string& s = n.Scalar();
  if (n.Tag() == "!") return s;  // quoted in the file: a string
  if (s == "true" || s == "false") return s == "true";
  if (s == "~" || s == "null" || s.empty()) return nullptr;
  if (s == ".nan" || s == ".NaN" || s == ".inf" || s == "-.inf" || s == ".Inf" || s == "-.Inf") return nullptr;
  std::uint64_t u = 0;
  std::int64_t i = 0;
  const char* end = s.data() + s.size();
  if (auto r = std::from_chars(s.data(), end, u); r.ec == std::errc() && r.ptr == end) return u;
  if (auto r = std::from_chars(s.data(), end, i); r.ec == std::errc() && r.ptr == end) return i;
  double v = 0;
  if (config::parse_finite_number(s, v)) return v;
  return s;
}

Json to_json(const YAML::Node& n) {
  switch (n.Type()) {
    case YAML::NodeType::Scalar: return json_scalar(n);
    case YAML::NodeType::Sequence: {
      Json a = Json::array();
      for (const auto& i : n) a.push_back(to_json(i));
      return a;
    }
    case YAML::NodeType::Map: {
      Json o = Json::object();
      for (const auto& kv : n) o[kv.first.as<std::string>()] = to_json(kv.second);
      return o;
    }
    default: return nullptr;
  }
}

// Means over the last window_s of the node's headline signals (from `finals` when there, else
// from its recording), or null without either.
Json final_values(const std::string& node, const std::string& csv, double window_s, const TrialFinals* finals) {
  try {
    const std::optional<NodeFinals> nf = finals_of(node, csv, window_s, finals);
    if (!nf) return nullptr;
    Json f = Json::object();
    for (std::size_t i = 0; i < nf->names.size(); ++i)
      f[nf->names[i]] = std::isfinite(nf->means[i]) ? Json(nf->means[i]) : Json(nullptr);
    return f;
  } catch (const std::exception& e) {
    return Json{{"unreadable", e.what()}};
  }
}

}  // namespace

nlohmann::ordered_json trial_summary_json(const Trial& trial, const std::string& dir, double window_s,
                                          const TrialFinals* finals) {
  Json o = {{"trial", trial.id},
            {"architecture", trial.arch->name()},
            {"fingerprint", fingerprint_hex(trial.fingerprint)},
            {"output_dir", dir},
            {"window_s", window_s}};
  Json& nodes = o["nodes"] = Json::object();
  for (const auto& n : trial.nodes) {
    const std::string summary = dir + "/" + n.name + ".summary.yaml";
    Json s = nullptr;
    if (std::filesystem::exists(summary)) {
      try {
        s = to_json(YAML::LoadFile(summary));
      } catch (const std::exception& e) {
        s = Json{{"unreadable", e.what()}};
      }
    }
    nodes[n.name] = {{"summary", std::move(s)}, {"final", final_values(n.name, dir + "/" + n.name + ".csv", window_s, finals)}};
  }
  return o;
}

bool write_json_file(const std::string& path, const nlohmann::ordered_json& j) {
  // ASCII only (every other character as \u escapes); bytes that are not UTF-8 as U+FFFD.
  std::ofstream out(path);
  out << j.dump(-1, ' ', true, nlohmann::ordered_json::error_handler_t::replace) << "\n";
  return static_cast<bool>(out);
}

}  // namespace csc::runtime
