// csc-teleop — a YAML document as a tree that remembers where every value came from.
//
// yaml-cpp accepts duplicate keys silently and expands aliases without bound; this tree is
// built from yaml-cpp's event stream instead, so duplicates are refused at the second key,
// alias expansion is budgeted, and every value keeps its file, line and column for errors.
#pragma once

#include <cstddef>
#include <stdexcept>
#include <string>
#include <utility>
#include <vector>

namespace csc::config {

/// A place in a configuration source. `line`/`column` are 1-based; 0 means "not a file
/// position" (e.g. a command-line override).
struct Mark {
  std::string source;  ///< file path, or e.g. "--set trial.duration_s=5"
  int line = 0;
  int column = 0;
  /// "file:line:col" or just the source when there is no line.
  std::string str() const;
};

/// Any configuration problem. `what()` reads "file:line:col: key 'a.b': problem".
class ConfigError : public std::runtime_error {
 public:
  ConfigError(Mark mark, std::string key, std::string problem);
  const Mark& mark() const noexcept { return mark_; }
  /// Dotted path of the offending key ("" for whole-file problems).
  const std::string& key() const noexcept { return key_; }
  const std::string& problem() const noexcept { return problem_; }

 private:
  Mark mark_;
  std::string key_;
  std::string problem_;
};

/// One node of a parsed document.
struct Value {
  enum class Kind { Null, Scalar, Map, Sequence };
  struct Entry;  // a key of a map with its value

  Kind kind = Kind::Null;
  Mark mark;
  std::string scalar;        ///< text of a scalar (as written)
  bool quoted = false;       ///< scalar was quoted ('…' or "…"): a string, never a number
  std::vector<Entry> entries;  ///< map entries in file order
  std::vector<Value> items;    ///< sequence items

  // Bookkeeping of the typed reader: which keys of this map were asked for.
  mutable std::vector<std::string> requested;
  mutable bool visited = false;  ///< this map was read as a section

  bool is_map() const noexcept { return kind == Kind::Map; }
  bool is_scalar() const noexcept { return kind == Kind::Scalar; }
  bool is_sequence() const noexcept { return kind == Kind::Sequence; }
  bool is_null() const noexcept { return kind == Kind::Null; }
  /// Entry of a map by key, or nullptr.
  const Entry* find(const std::string& key) const;
  Entry* find(const std::string& key);
  /// Human name of the kind: "a map", "a list", "a scalar", "nothing".
  const char* kind_name() const noexcept;
};

struct Value::Entry {
  std::string key;
  Mark key_mark;
  Value value;
  mutable bool used = false;
};

/// Limits that keep a hostile file from exhausting memory.
struct ParseLimits {
  std::size_t max_bytes = 1u << 20;     ///< 1 MiB per file
  std::size_t max_nodes = 200000;       ///< values after alias expansion
  int max_depth = 64;
};

/// Parses one YAML document from `path`. Throws ConfigError (bad YAML, duplicate key,
/// alias budget exceeded, file unreadable or too big, several documents, empty file).
Value parse_file(const std::string& path, const ParseLimits& limits = {});
/// Same, from text; `source` names it in errors.
Value parse_text(const std::string& text, const std::string& source, const ParseLimits& limits = {});

/// Applies one `--set path.to.key=value` override: `value` is parsed as YAML (so lists and
/// maps work: `--set design.p=[2,3]`); missing maps along the path are created, list items
/// are addressed by index. Throws ConfigError naming the assignment.
void apply_override(Value& root, const std::string& assignment);

/// Writes `v` back as YAML text (block style, keys in file order) with yaml-cpp's emitter, as
/// every file the tools write (config/yaml_emit.hpp): parsing the text gives `v` again, whatever
/// its strings hold.
std::string to_yaml(const Value& v);

}  // namespace csc::config
