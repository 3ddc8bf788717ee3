#include "config/section.hpp"
#include "config/excerpt.hpp"

#include <algorithm>
#include <cerrno>
#include <cmath>
#include <cstdlib>
#include <sstream>

namespace csc::config {

namespace {

std::string fmt_num(double v) {
  if (std::isinf(v)) return v > 0 ? "inf" : "-inf";
  std::ostringstream s;
  s.precision(10);
  s << v;
  return s.str();
}

std::string range_of(const NumberSpec& spec) {
  const bool lo = std::isfinite(spec.min), hi = std::isfinite(spec.max);
  if (!lo && !hi) return "any finite number";
  return std::string(lo ? (spec.min_exclusive ? "(" : "[") : "(") + (lo ? fmt_num(spec.min) : "-inf") + ", " +
         (hi ? fmt_num(spec.max) : "inf") + (hi ? "]" : ")");
}

std::string join(const std::vector<std::string>& v, const char* sep) {
  std::string s;
  for (std::size_t i = 0; i < v.size(); ++i) s += (i ? sep : "") + v[i];
  return s;
}

std::string show(const Value& v) {
  if (v.is_scalar()) return v.quoted ? "the string \"" + excerpt(v.scalar) + "\"" : "'" + excerpt(v.scalar) + "'";
  return v.kind_name();
}

std::string schema_path(const std::string& p) {
  // Replace "[n]" by "[]" so list items share one schema entry.
  std::string out;
  for (std::size_t i = 0; i < p.size(); ++i) {
    if (p[i] == '[') {
      out += "[]";
      while (i < p.size() && p[i] != ']') ++i;
    } else {
      out += p[i];
    }
  }
  return out;
}

}  // namespace

bool parse_finite_number(const std::string& text, double& out) {
  if (text.empty() || text.size() > 64) return false;
  for (char c : text)
    if (!(std::isdigit(static_cast<unsigned char>(c)) || c == '.' || c == '-' || c == '+' || c == 'e' || c == 'E'))
      return false;
  errno = 0;
  char* end = nullptr;
  const double v = std::strtod(text.c_str(), &end);
  if (end != text.c_str() + text.size() || errno == ERANGE || !std::isfinite(v)) return false;
  out = v;
  return true;
}

void Schema::record(const std::string& path, SchemaEntry e) {
  auto [it, inserted] = entries_.emplace(schema_path(path), e);
  if (!inserted && it->second.doc.empty()) it->second = std::move(e);
}

std::string Schema::markdown() const {
  std::string s = "| key | type | unit | range | default | meaning |\n|---|---|---|---|---|---|\n";
  for (const auto& [k, e] : entries_)
    s += "| `" + k + "` | " + e.type + " | " + e.unit + " | " + e.range + " | " +
         (e.fallback.empty() ? "required" : e.fallback) + " | " + e.doc + " |\n";
  return s;
}

Section::Section(const Value& map, std::string path, Schema* schema) : map_(&map), path_(std::move(path)), schema_(schema) {
  map.visited = true;
}

std::string Section::key_path(const std::string& key) const { return path_.empty() ? key : path_ + "." + key; }

bool Section::has(const std::string& key) const {
  const Value::Entry* e = map_->find(key);
  return e && !e->value.is_null();
}

const Value::Entry* Section::entry(const std::string& key) const {
  if (std::find(map_->requested.begin(), map_->requested.end(), key) == map_->requested.end())
    map_->requested.push_back(key);
  const Value::Entry* e = map_->find(key);
  if (e) e->used = true;
  return e;
}

const Value::Entry& Section::require(const std::string& key, const char* what) const {
  const Value::Entry* e = entry(key);
  if (!e || e->value.is_null())
    throw ConfigError(e ? e->key_mark : map_->mark, key_path(key), std::string("missing; expected ") + what);
  return *e;
}

void Section::fail(const std::string& key, const std::string& problem) const {
  const Value::Entry* e = map_->find(key);
  throw ConfigError(e ? e->value.mark : map_->mark, key_path(key), problem);
}

void Section::fail_here(const std::string& problem) const { throw ConfigError(map_->mark, path_, problem); }

void Section::record(const std::string& key, SchemaEntry e) const {
  if (schema_) schema_->record(key_path(key), std::move(e));
}

double Section::to_number(const Value::Entry& e, const NumberSpec& spec, const std::string& key) const {
  const Value& v = e.value;
  double x = 0;
  if (!v.is_scalar() || v.quoted || !parse_finite_number(v.scalar, x)) {
    std::string got = show(v);
    if (v.is_scalar() && !v.quoted) {
      std::string low = v.scalar;
      std::transform(low.begin(), low.end(), low.begin(), ::tolower);
      if (low.find("nan") != std::string::npos || low.find("inf") != std::string::npos) got += " (not finite)";
    }
    throw ConfigError(v.mark, key_path(key),
                      std::string("expected a finite number") + (*spec.unit ? std::string(" in ") + spec.unit : "") +
                          ", got " + got);
  }
  const bool below = spec.min_exclusive ? !(x > spec.min) : x < spec.min;
  if (below || x > spec.max)
    throw ConfigError(v.mark, key_path(key),
                      "expected a number in " + range_of(spec) + (*spec.unit ? std::string(" ") + spec.unit : "") +
                          ", got " + v.scalar);
  return x;
}

double Section::number(const std::string& key, const NumberSpec& spec) const {
  record(key, {"number", spec.unit, range_of(spec), "", spec.doc});
  return to_number(require(key, "a number"), spec, key);
}

double Section::number_or(const std::string& key, double fallback, const NumberSpec& spec) const {
  record(key, {"number", spec.unit, range_of(spec), fmt_num(fallback), spec.doc});
  const Value::Entry* e = entry(key);
  if (!e || e->value.is_null()) return fallback;
  return to_number(*e, spec, key);
}

long Section::integer(const std::string& key, const NumberSpec& spec) const {
  record(key, {"integer", spec.unit, range_of(spec), "", spec.doc});
  const auto& e = require(key, "an integer");
  const double x = to_number(e, spec, key);
  if (x != std::floor(x) || std::fabs(x) > 9e15) fail(key, "expected an integer, got " + e.value.scalar);
  return static_cast<long>(x);
}

long Section::integer_or(const std::string& key, long fallback, const NumberSpec& spec) const {
  record(key, {"integer", spec.unit, range_of(spec), std::to_string(fallback), spec.doc});
  const Value::Entry* e = entry(key);
  if (!e || e->value.is_null()) return fallback;
  const double x = to_number(*e, spec, key);
  if (x != std::floor(x) || std::fabs(x) > 9e15) fail(key, "expected an integer, got " + e->value.scalar);
  return static_cast<long>(x);
}

namespace {
bool to_bool(const Value& v, bool& out) {
  if (!v.is_scalar() || v.quoted) return false;
  if (v.scalar == "true" || v.scalar == "True" || v.scalar == "yes" || v.scalar == "on") return out = true, true;
  if (v.scalar == "false" || v.scalar == "False" || v.scalar == "no" || v.scalar == "off") return out = false, true;
  return false;
}
}  // namespace

bool Section::boolean(const std::string& key, const KeySpec& spec) const {
  record(key, {"bool", "", "true or false", "", spec.doc});
  const auto& e = require(key, "true or false");
  bool b = false;
  if (!to_bool(e.value, b)) throw ConfigError(e.value.mark, key_path(key), "expected true or false, got " + show(e.value));
  return b;
}

bool Section::boolean_or(const std::string& key, bool fallback, const KeySpec& spec) const {
  record(key, {"bool", "", "true or false", fallback ? "true" : "false", spec.doc});
  const Value::Entry* e = entry(key);
  if (!e || e->value.is_null()) return fallback;
  bool b = false;
  if (!to_bool(e->value, b)) throw ConfigError(e->value.mark, key_path(key), "expected true or false, got " + show(e->value));
  return b;
}

std::string Section::text(const std::string& key, const KeySpec& spec) const {
  record(key, {"string", "", "", "", spec.doc});
  const auto& e = require(key, "a string");
  if (!e.value.is_scalar()) throw ConfigError(e.value.mark, key_path(key), "expected a string, got " + show(e.value));
  return e.value.scalar;
}

std::string Section::text_or(const std::string& key, const std::string& fallback, const KeySpec& spec) const {
  record(key, {"string", "", "", fallback.empty() ? "\"\"" : fallback, spec.doc});
  const Value::Entry* e = entry(key);
  if (!e || e->value.is_null()) return fallback;
  if (!e->value.is_scalar()) throw ConfigError(e->value.mark, key_path(key), "expected a string, got " + show(e->value));
  return e->value.scalar;
}

namespace {
/// Refuses an empty path and one holding a control character (bytes 0x00-0x1f, 0x7f).
void check_path(const Value& v, const std::string& key_path) {
  if (v.scalar.empty()) throw ConfigError(v.mark, key_path, "expected a path, got an empty string");
  for (std::size_t i = 0; i < v.scalar.size(); ++i) {
    const auto c = static_cast<unsigned char>(v.scalar[i]);
    if (c < 0x20 || c == 0x7f) {
      char hex[8];
      std::snprintf(hex, sizeof hex, "0x%02x", c);
      throw ConfigError(v.mark, key_path,
                        std::string("expected a path without control characters, got byte ") + hex + " at offset " +
                            std::to_string(i) + " of \"" + excerpt(v.scalar) + "\"");
    }
  }
}
}  // namespace

std::string Section::path(const std::string& key, const KeySpec& spec) const {
  record(key, {"path", "", "no control characters", "", spec.doc});
  const auto& e = require(key, "a path");
  if (!e.value.is_scalar()) throw ConfigError(e.value.mark, key_path(key), "expected a path (a string), got " + show(e.value));
  check_path(e.value, key_path(key));
  return e.value.scalar;
}

std::string Section::path_or(const std::string& key, const std::string& fallback, const KeySpec& spec) const {
  record(key, {"path", "", "no control characters", fallback.empty() ? "\"\"" : fallback, spec.doc});
  const Value::Entry* e = entry(key);
  if (!e || e->value.is_null()) return fallback;
  if (!e->value.is_scalar()) throw ConfigError(e->value.mark, key_path(key), "expected a path (a string), got " + show(e->value));
  check_path(e->value, key_path(key));
  return e->value.scalar;
}

std::string Section::choice(const std::string& key, const std::vector<std::string>& choices, const KeySpec& spec) const {
  record(key, {"string", "", "one of: " + join(choices, ", "), "", spec.doc});
  const auto& e = require(key, ("one of: " + join(choices, ", ")).c_str());
  if (!e.value.is_scalar() || std::find(choices.begin(), choices.end(), e.value.scalar) == choices.end())
    throw ConfigError(e.value.mark, key_path(key), "expected one of: " + join(choices, ", ") + "; got " + show(e.value));
  return e.value.scalar;
}

std::string Section::choice_or(const std::string& key, const std::string& fallback,
                               const std::vector<std::string>& choices, const KeySpec& spec) const {
  record(key, {"string", "", "one of: " + join(choices, ", "), fallback, spec.doc});
  const Value::Entry* e = entry(key);
  if (!e || e->value.is_null()) return fallback;
  if (!e->value.is_scalar() || std::find(choices.begin(), choices.end(), e->value.scalar) == choices.end())
    throw ConfigError(e->value.mark, key_path(key), "expected one of: " + join(choices, ", ") + "; got " + show(e->value));
  return e->value.scalar;
}

std::vector<double> Section::numbers(const std::string& key, const NumberSpec& spec, std::size_t min_count,
                                     std::size_t max_count, bool allow_scalar) const {
  record(key, {"list of numbers", spec.unit, range_of(spec), "", spec.doc});
  const auto& e = require(key, "a list of numbers");
  std::vector<double> out;
  if (e.value.is_scalar() && allow_scalar) {
    out.push_back(to_number(e, spec, key));
  } else if (e.value.is_sequence()) {
    for (std::size_t i = 0; i < e.value.items.size(); ++i) {
      Value::Entry tmp;
      tmp.value = e.value.items[i];
      out.push_back(to_number(tmp, spec, key + "[" + std::to_string(i) + "]"));
    }
  } else {
    throw ConfigError(e.value.mark, key_path(key), "expected a list of numbers, got " + show(e.value));
  }
  if (out.size() < min_count || out.size() > max_count)
    throw ConfigError(e.value.mark, key_path(key),
                      "expected " + (min_count == max_count ? std::to_string(min_count)
                                                            : std::to_string(min_count) + " to " + std::to_string(max_count)) +
                          " numbers, got " + std::to_string(out.size()));
  return out;
}

std::vector<std::vector<double>> Section::rows(const std::string& key, std::size_t columns, const RowsSpec& spec,
                                               bool required) const {
  record(key, {std::string("list of ") + spec.row_form, spec.unit, spec.constraint, required ? "" : "[]", spec.doc});
  const Value::Entry* e = entry(key);
  std::vector<std::vector<double>> out;
  if (!e || e->value.is_null()) {
    if (required) fail(key, std::string("missing; expected a list of ") + spec.row_form + (columns == 2 ? " pairs" : " rows"));
    return out;
  }
  const Value& v = e->value;
  if (!v.is_sequence() || (required && v.items.empty()))
    throw ConfigError(v.mark, key_path(key),
                      std::string(required ? "expected a non-empty list of " : "expected a list of ") + spec.row_form +
                          (columns == 2 ? " pairs" : " rows") + ", got " + show(v));
  for (std::size_t i = 0; i < v.items.size(); ++i) {
    const Value& item = v.items[i];
    std::vector<double> row(columns);
    bool good = item.is_sequence() && item.items.size() == columns;
    for (std::size_t k = 0; good && k < columns; ++k)
      good = item.items[k].is_scalar() && !item.items[k].quoted && parse_finite_number(item.items[k].scalar, row[k]);
    if (!good)
      throw ConfigError(item.mark, key_path(key) + "[" + std::to_string(i) + "]",
                        std::string(columns == 2 ? "expected a pair " : "expected a row ") + spec.row_form +
                            " of finite numbers");
    out.push_back(std::move(row));
  }
  return out;
}

void Section::fail_row(const std::string& key, std::size_t row, const std::string& problem) const {
  const Value::Entry* e = entry(key);
  if (!e || !e->value.is_sequence() || row >= e->value.items.size()) fail(key, problem);
  throw ConfigError(e->value.items[row].mark, key_path(key) + "[" + std::to_string(row) + "]", problem);
}

std::vector<std::string> Section::texts(const std::string& key, const KeySpec& spec) const {
  record(key, {"list of strings", "", "", "", spec.doc});
  const auto& e = require(key, "a list of strings");
  if (!e.value.is_sequence()) throw ConfigError(e.value.mark, key_path(key), "expected a list of strings, got " + show(e.value));
  std::vector<std::string> out;
  for (const auto& i : e.value.items) {
    if (!i.is_scalar()) throw ConfigError(i.mark, key_path(key), "expected a string, got " + show(i));
    out.push_back(i.scalar);
  }
  return out;
}

std::vector<std::string> Section::texts_or(const std::string& key, const std::vector<std::string>& fallback,
                                           const KeySpec& spec) const {
  // Recorded with its default first, whether or not the file sets it (texts() would record it
  // as required).
  record(key, {"list of strings", "", "", "[" + join(fallback, ", ") + "]", spec.doc});
  const Value::Entry* e = entry(key);
  if (!e || e->value.is_null()) return fallback;
  return texts(key, spec);
}

Section Section::section(const std::string& key, const KeySpec& spec) const {
  record(key, {"map", "", "", "", spec.doc});
  const auto& e = require(key, "a map");
  if (!e.value.is_map()) throw ConfigError(e.value.mark, key_path(key), "expected a map, got " + show(e.value));
  return Section(e.value, key_path(key), schema_);
}

std::optional<Section> Section::optional_section(const std::string& key, const KeySpec& spec) const {
  record(key, {"map", "", "", "absent", spec.doc});
  const Value::Entry* e = entry(key);
  if (!e || e->value.is_null()) return std::nullopt;
  if (!e->value.is_map()) throw ConfigError(e->value.mark, key_path(key), "expected a map, got " + show(e->value));
  return Section(e->value, key_path(key), schema_);
}

std::vector<Section> Section::sections(const std::string& key, const KeySpec& spec) const {
  record(key, {"list of maps", "", "", "", spec.doc});
  const auto& e = require(key, "a list of maps");
  if (!e.value.is_sequence()) throw ConfigError(e.value.mark, key_path(key), "expected a list of maps, got " + show(e.value));
  std::vector<Section> out;
  for (std::size_t i = 0; i < e.value.items.size(); ++i) {
    const Value& item = e.value.items[i];
    if (!item.is_map()) throw ConfigError(item.mark, key_path(key) + "[" + std::to_string(i) + "]", "expected a map, got " + show(item));
    out.emplace_back(item, key_path(key) + "[" + std::to_string(i) + "]", schema_);
  }
  return out;
}

const Value* Section::raw(const std::string& key) const {
  const Value::Entry* e = entry(key);
  return e ? &e->value : nullptr;
}

std::vector<std::string> Section::keys() const {
  std::vector<std::string> k;
  for (const auto& e : map_->entries) k.push_back(e.key);
  return k;
}

void check_unknown_keys(const Value& v, const std::string& path) {
  if (v.is_map() && v.visited) {
    for (const auto& e : v.entries) {
      const std::string p = path.empty() ? e.key : path + "." + e.key;
      if (!e.used) {
        std::vector<std::string> known = v.requested;
        std::sort(known.begin(), known.end());
        throw ConfigError(e.key_mark, p,
                          "unknown key" + (known.empty() ? std::string(" (this map takes no keys)")
                                                         : "; expected one of: " + join(known, ", ")));
      }
      check_unknown_keys(e.value, p);
    }
  } else if (v.is_sequence()) {
    for (std::size_t i = 0; i < v.items.size(); ++i) check_unknown_keys(v.items[i], path + "[" + std::to_string(i) + "]");
  }
}

}  // namespace csc::config
