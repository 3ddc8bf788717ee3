#include "runtime/trial_summary.hpp"

#include <yaml-cpp/yaml.h>

#include <cmath>
#include <cstdio>
#include <filesystem>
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

std::string json_string(const std::string& s) {
  std::string o = "\"";
  for (const char ch : s) {
    const auto c = static_cast<unsigned char>(ch);
    if (ch == '"') o += "\\\"";
    else if (ch == '\\') o += "\\\\";
    else if (ch == '\n') o += "\\n";
    else if (ch == '\t') o += "\\t";
    else if (c < 0x20) {
      char b[8];
      std::snprintf(b, sizeof b, "\\u%04x", c);
      o += b;
    } else {
      o += ch;
    }
  }
  return o + "\"";
}

namespace {

std::string json_number(double v) {
  if (!std::isfinite(v)) return "null";
  char b[48];
  std::snprintf(b, sizeof b, "%.17g", v);
  return b;
}

// -?(0|[1-9][0-9]*): written as is (JSON has no leading '+' or zeros).
bool is_json_integer(const std::string& s) {
  std::size_t i = s.size() > 0 && s[0] == '-' ? 1 : 0;
  if (i >= s.size()) return false;
  if (s[i] == '0') return i + 1 == s.size();
  for (; i < s.size(); ++i)
    if (s[i] < '0' || s[i] > '9') return false;
  return true;
}

// A YAML scalar as the JSON value a script expects: numbers and booleans unquoted.
std::string json_scalar(const YAML::Node& n) {
  const std::string& s = n.Scalar();
  if (n.Tag() == "!") return json_string(s);  // quoted in the file: a string
  if (s == "true" || s == "false") return s;
  if (s == "~" || s == "null" || s.empty()) return "null";
  if (s == ".nan" || s == ".NaN" || s == ".inf" || s == "-.inf" || s == ".Inf" || s == "-.Inf") return "null";
  double v = 0;
  if (config::parse_finite_number(s, v)) return is_json_integer(s) ? s : json_number(v);  // uint64 counters exact
  return json_string(s);
}

std::string to_json(const YAML::Node& n) {
  switch (n.Type()) {
    case YAML::NodeType::Scalar: return json_scalar(n);
    case YAML::NodeType::Sequence: {
      std::string o = "[";
      bool first = true;
      for (const auto& i : n) {
        o += (first ? "" : ",") + to_json(i);
        first = false;
      }
      return o + "]";
    }
    case YAML::NodeType::Map: {
      std::string o = "{";
      bool first = true;
      for (const auto& kv : n) {
        o += (first ? "" : ",") + json_string(kv.first.as<std::string>()) + ":" + to_json(kv.second);
        first = false;
      }
      return o + "}";
    }
    default: return "null";
  }
}

}  // namespace

std::string trial_summary_json(const Trial& trial, const std::string& dir, double window_s,
                               const std::map<std::string, std::string>& extra, const TrialFinals* finals) {
  std::string o = "{";
  o += "\"trial\":" + json_string(trial.id);
  o += ",\"architecture\":" + json_string(trial.arch->name());
  o += ",\"fingerprint\":" + json_string(fingerprint_hex(trial.fingerprint));
  o += ",\"output_dir\":" + json_string(dir);
  o += ",\"window_s\":" + json_number(window_s);
  for (const auto& [k, v] : extra) o += "," + json_string(k) + ":" + v;
  o += ",\"nodes\":{";
  bool first_node = true;
  for (const auto& n : trial.nodes) {
    o += (first_node ? "" : ",") + json_string(n.name) + ":{";
    first_node = false;
    const std::string summary = dir + "/" + n.name + ".summary.yaml";
    std::string s = "null";
    if (std::filesystem::exists(summary)) {
      try {
        s = to_json(YAML::LoadFile(summary));
      } catch (const std::exception& e) {
        s = "{\"unreadable\":" + json_string(e.what()) + "}";
      }
    }
    o += "\"summary\":" + s + ",\"final\":";
    std::string f = "{";
    try {
      const std::optional<NodeFinals> nf = finals_of(n.name, dir + "/" + n.name + ".csv", window_s, finals);
      if (!nf) {
        o += "null}";
        continue;
      }
      for (std::size_t i = 0; i < nf->names.size(); ++i)
        f += (i ? "," : "") + json_string(nf->names[i]) + ":" + json_number(nf->means[i]);
      f += "}";
    } catch (const std::exception& e) {
      f = "{\"unreadable\":" + json_string(e.what()) + "}";
    }
    o += f + "}";
  }
  return o + "}}\n";
}

}  // namespace csc::runtime
