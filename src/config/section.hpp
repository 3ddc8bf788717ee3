// csc-teleop — typed, validated access to one map of a trial file.
//
// Every getter names the key, its unit and its range; a value of the wrong type, out of
// range, non-finite or missing throws ConfigError at the value's file position. Keys nobody
// asked for are rejected by `check_unknown_keys` (typos must not become silent defaults),
// and every key asked for is recorded in a `Schema` from which the config reference is
// generated.
#pragma once

#include <limits>
#include <map>
#include <optional>
#include <string>
#include <vector>

#include "config/value.hpp"

namespace csc::config {

/// Constraints and documentation of one numeric key.
struct NumberSpec {
  const char* unit = "";    ///< e.g. "s", "rad", "N·m/rad", "" for dimensionless
  double min = -std::numeric_limits<double>::infinity();
  double max = std::numeric_limits<double>::infinity();
  bool min_exclusive = false;  ///< value must be > min (not ≥)
  const char* doc = "";
};

/// Documentation of a non-numeric key.
struct KeySpec {
  const char* doc = "";
};

/// Documentation of a list of rows of numbers, e.g. `[[t_s, x_m], ...]`.
struct RowsSpec {
  const char* row_form = "";    ///< how one row is written, e.g. "[t_s, x_m]"
  const char* unit = "";        ///< units of the columns, e.g. "s, m"
  const char* constraint = "";  ///< rules the caller checks (with fail_row), for the reference
  const char* doc = "";
};

/// One key as the schema records it.
struct SchemaEntry {
  std::string type;     ///< "number", "integer", "bool", "string", "list of numbers", "map"
  std::string unit;
  std::string range;    ///< e.g. "[0, inf)", "one of: a, b"
  std::string fallback; ///< default, "" if required
  std::string doc;
};

/// Keys requested so far, by dotted path with list indices written as "[]".
class Schema {
 public:
  void record(const std::string& path, SchemaEntry e);
  const std::map<std::string, SchemaEntry>& entries() const noexcept { return entries_; }
  /// The reference as a Markdown table.
  std::string markdown() const;

 private:
  std::map<std::string, SchemaEntry> entries_;
};

/// A map of the document, read with types.
class Section {
 public:
  /// `path` is the dotted path of `map` ("" for the root). `schema` may be null.
  Section(const Value& map, std::string path, Schema* schema);

  bool has(const std::string& key) const;
  const std::string& path() const noexcept { return path_; }
  const Mark& mark() const noexcept { return map_->mark; }
  /// Dotted path of `key` in this section.
  std::string key_path(const std::string& key) const;

  double number(const std::string& key, const NumberSpec& spec) const;
  double number_or(const std::string& key, double fallback, const NumberSpec& spec) const;
  long integer(const std::string& key, const NumberSpec& spec) const;
  long integer_or(const std::string& key, long fallback, const NumberSpec& spec) const;
  bool boolean(const std::string& key, const KeySpec& spec) const;
  bool boolean_or(const std::string& key, bool fallback, const KeySpec& spec) const;
  std::string text(const std::string& key, const KeySpec& spec) const;
  std::string text_or(const std::string& key, const std::string& fallback, const KeySpec& spec) const;
  /// A file or directory path: a non-empty string without control characters (a newline or an
  /// escape in a path would corrupt the files and terminal lines that name it).
  std::string path(const std::string& key, const KeySpec& spec) const;
  std::string path_or(const std::string& key, const std::string& fallback, const KeySpec& spec) const;
  /// A string restricted to `choices`.
  std::string choice(const std::string& key, const std::vector<std::string>& choices, const KeySpec& spec) const;
  std::string choice_or(const std::string& key, const std::string& fallback,
                        const std::vector<std::string>& choices, const KeySpec& spec) const;
  /// Type names generic readers (templates shared with the device plugin SDK) spell.
  using number_spec = NumberSpec;
  using key_spec = KeySpec;
  using rows_spec = RowsSpec;

  /// A list of rows of `columns` finite numbers each (`[[a, b], [c, d]]`). Absent or null:
  /// empty when `required` is false, an error otherwise. Range rules between rows (increasing
  /// times, …) are the caller's, reported with `fail_row`.
  std::vector<std::vector<double>> rows(const std::string& key, std::size_t columns, const RowsSpec& spec,
                                        bool required) const;
  /// Throws at row `row` of the list `key` (its own line), path `key[row]`.
  [[noreturn]] void fail_row(const std::string& key, std::size_t row, const std::string& problem) const;
  /// A list of numbers (a scalar is accepted as a list of one when `allow_scalar`).
  std::vector<double> numbers(const std::string& key, const NumberSpec& spec, std::size_t min_count = 1,
                              std::size_t max_count = 64, bool allow_scalar = false) const;
  std::vector<std::string> texts(const std::string& key, const KeySpec& spec) const;
  std::vector<std::string> texts_or(const std::string& key, const std::vector<std::string>& fallback,
                                    const KeySpec& spec) const;
  /// A nested map (required).
  Section section(const std::string& key, const KeySpec& spec = {}) const;
  /// A nested map if present.
  std::optional<Section> optional_section(const std::string& key, const KeySpec& spec = {}) const;
  /// A list of maps.
  std::vector<Section> sections(const std::string& key, const KeySpec& spec = {}) const;
  /// The raw value of `key` (marks it used), or nullptr.
  const Value* raw(const std::string& key) const;
  /// Records `key` in the schema (the config reference) when its value is read through raw(),
  /// e.g. a list of pairs.
  void document(const std::string& key, SchemaEntry e) const { record(key, std::move(e)); }
  /// Keys present in this map, in file order.
  std::vector<std::string> keys() const;

  /// Throws at the value of `key` (or at the section when the key is absent).
  [[noreturn]] void fail(const std::string& key, const std::string& problem) const;
  /// Throws at the section itself.
  [[noreturn]] void fail_here(const std::string& problem) const;

 private:
  const Value::Entry* entry(const std::string& key) const;
  const Value::Entry& require(const std::string& key, const char* what) const;
  double to_number(const Value::Entry& e, const NumberSpec& spec, const std::string& key) const;
  void record(const std::string& key, SchemaEntry e) const;

  const Value* map_;
  std::string path_;
  Schema* schema_;
};

/// Walks the whole tree and throws at the first key of a read map that nobody asked for,
/// listing the keys that are understood there.
void check_unknown_keys(const Value& root, const std::string& path = "");

/// Parses a finite number written in plain YAML (decimal or scientific). Returns false for
/// anything else (including .nan, .inf, hex, empty).
bool parse_finite_number(const std::string& text, double& out);

}  // namespace csc::config
