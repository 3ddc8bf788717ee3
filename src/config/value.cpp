#include "config/value.hpp"
#include "config/excerpt.hpp"
#include "config/utf8.hpp"
#include "config/yaml_emit.hpp"

#include <yaml-cpp/emitter.h>
#include <yaml-cpp/eventhandler.h>
#include <yaml-cpp/exceptions.h>
#include <yaml-cpp/mark.h>
#include <yaml-cpp/parser.h>

#include <algorithm>
#include <cstdio>
#include <fstream>
#include <map>
#include <optional>
#include <sstream>
#include <vector>

namespace csc::config {

std::string Mark::str() const {
  if (line <= 0) return source;
  return source + ":" + std::to_string(line) + ":" + std::to_string(column);
}

namespace {
std::string compose(const Mark& m, const std::string& key, const std::string& problem) {
  std::string s = m.str() + ": ";
  if (!key.empty()) s += "key '" + key + "': ";
  return s + problem;
}
}  // namespace

ConfigError::ConfigError(Mark mark, std::string key, std::string problem)
    : std::runtime_error(compose(mark, key, problem)),
      mark_(std::move(mark)),
      key_(std::move(key)),
      problem_(std::move(problem)) {}

const Value::Entry* Value::find(const std::string& key) const {
  for (const auto& e : entries)
    if (e.key == key) return &e;
  return nullptr;
}
Value::Entry* Value::find(const std::string& key) {
  for (auto& e : entries)
    if (e.key == key) return &e;
  return nullptr;
}
const char* Value::kind_name() const noexcept {
  switch (kind) {
    case Kind::Null: return "nothing";
    case Kind::Scalar: return "a scalar";
    case Kind::Map: return "a map";
    case Kind::Sequence: return "a list";
  }
  return "?";
}

namespace {

std::size_t count_nodes(const Value& v) {
  std::size_t n = 1;
  for (const auto& e : v.entries) n += count_nodes(e.value);
  for (const auto& i : v.items) n += count_nodes(i);
  return n;
}

// A flow collection ('[' or '{') and where it began (1-based).
struct OpenFlow {
  bool seq;
  int line, column;
};

// The innermost flow collection still open at byte `upto` of `text`, from the text alone:
// quoted scalars and comments are skipped; a bracket opens a collection where a value starts
// (or anywhere inside another one). Block scalars (| and >) are not recognised.
std::optional<OpenFlow> open_flow_at(const std::string& text, std::size_t upto) {
  std::vector<OpenFlow> open;
  int line = 1, column = 1;
  char prev = '\n';  // the last character on this line that is not a space ('\n' at its start)
  upto = std::min(upto, text.size());
  for (std::size_t i = 0; i < upto; ++i, ++column) {
    const char c = text[i];
    const bool value_start = open.empty() ? (prev == ':' || prev == '-' || prev == '\n')
                                          : (prev == '[' || prev == '{' || prev == ',' || prev == ':' || prev == '\n');
    if (c == '\n') {
      ++line, column = 0, prev = '\n';
    } else if (c == ' ' || c == '\t') {
      continue;
    } else if (c == '#' && (i == 0 || text[i - 1] == ' ' || text[i - 1] == '\t' || text[i - 1] == '\n')) {
      while (i + 1 < upto && text[i + 1] != '\n') ++i, ++column;
    } else if ((c == '"' || c == '\'') && value_start) {
      while (++i < upto) {  // to the closing quote
        ++column;
        const char d = text[i];
        if (c == '"' && d == '\\' && i + 1 < upto) {
          ++i, ++column;  // the escaped character is not the closing quote
          if (text[i] == '\n') ++line, column = 0;
        } else if (d == '\n') {
          ++line, column = 0;
        } else if (d == c && c == '\'' && i + 1 < upto && text[i + 1] == '\'') {
          ++i, ++column;  // '' stands for one quote
        } else if (d == c) {
          break;
        }
      }
      prev = c;
    } else {
      if ((c == '[' || c == '{') && (!open.empty() || value_start)) open.push_back({c == '[', line, column});
      else if ((c == ']' || c == '}') && !open.empty()) open.pop_back();
      prev = c;
    }
  }
  if (open.empty()) return std::nullopt;
  return open.back();
}

// Builds a Value tree from yaml-cpp events.
class TreeBuilder : public YAML::EventHandler {
 public:
  TreeBuilder(std::string source, const std::string& text, const ParseLimits& limits)
      : source_(std::move(source)), text_(text), limits_(limits) {}

  Value take() { return std::move(root_); }
  int documents() const { return documents_; }

  /// yaml-cpp's message `what` about byte `pos` with where the innermost flow collection still
  /// open there began (yaml-cpp names only where it noticed the problem, often lines later), as
  /// PyYAML does: from the collections the parser has opened, else from the text (yaml-cpp's
  /// scanner may fail before its parser has seen the collection).
  std::string in_context(const std::string& what, std::size_t pos) const {
    std::optional<OpenFlow> f;
    for (auto s = stack_.rbegin(); s != stack_.rend() && !f; ++s)
      if (s->flow) f = OpenFlow{s->value.kind == Value::Kind::Sequence, s->value.mark.line, s->value.mark.column};
    if (!f) f = open_flow_at(text_, pos);
    if (!f) return what;
    // yaml-cpp's "end of sequence flow not found", "end of map flow not found", "illegal flow
    // end", and a block entry ("- ") inside the open collection.
    const bool unclosed = what.find("flow") != std::string::npos || what.find("block entry") != std::string::npos;
    return std::string("while parsing a flow ") + (f->seq ? "sequence" : "mapping") + " started at line " +
           std::to_string(f->line) + ", column " + std::to_string(f->column) + ": " + what +
           (!unclosed ? "" : f->seq ? " (is its ']' missing?)" : " (is its '}' missing?)");
  }

  void OnDocumentStart(const YAML::Mark& m) override {
    // Named at the second document's start (its `---`), so the error points at the stray part.
    if (++documents_ > 1) throw ConfigError(mk(m), "", "several YAML documents in one file; expected one");
  }
  void OnDocumentEnd() override {}
  void OnNull(const YAML::Mark& m, YAML::anchor_t anchor) override {
    Value v;
    v.kind = Value::Kind::Null;
    v.mark = mk(m);
    add(std::move(v), anchor);
  }
  void OnAlias(const YAML::Mark& m, YAML::anchor_t anchor) override {
    auto it = anchors_.find(anchor);
    if (it == anchors_.end()) throw ConfigError(mk(m), key_here(), "alias to an anchor that is not complete (recursive alias?)");
    nodes_ += it->second.second;
    if (nodes_ > limits_.max_nodes)
      throw ConfigError(mk(m), key_here(),
                        "alias expansion exceeds " + std::to_string(limits_.max_nodes) + " values (alias bomb?)");
    Value copy = it->second.first;
    add(std::move(copy), 0);
  }
  void OnScalar(const YAML::Mark& m, const std::string& tag, YAML::anchor_t anchor, const std::string& value) override {
    Value v;
    v.kind = Value::Kind::Scalar;
    v.mark = mk(m);
    v.scalar = value;
    if (tag == "!" || tag == "tag:yaml.org,2002:str") v.quoted = true;
    else if (tag != "?" && !tag.empty())
      throw ConfigError(v.mark, key_here(), "YAML tag '" + tag + "' is not supported");
    if (v.quoted) check_closed(m);
    add(std::move(v), anchor);
  }
  void OnSequenceStart(const YAML::Mark& m, const std::string&, YAML::anchor_t anchor,
                       YAML::EmitterStyle::value style) override {
    open(Value::Kind::Sequence, m, anchor, style == YAML::EmitterStyle::Flow);
  }
  void OnSequenceEnd() override { close(); }
  void OnMapStart(const YAML::Mark& m, const std::string&, YAML::anchor_t anchor, YAML::EmitterStyle::value style) override {
    open(Value::Kind::Map, m, anchor, style == YAML::EmitterStyle::Flow);
  }
  void OnMapEnd() override {
    if (stack_.back().have_key) throw ConfigError(stack_.back().key_mark, key_here(), "key without a value");
    close();
  }

 private:
  struct Frame {
    Value value;
    YAML::anchor_t anchor = 0;
    bool flow = false;      // written [..] or {..}
    bool have_key = false;  // map: a key was read, its value is next
    std::string key;
    Mark key_mark;
  };

  Mark mk(const YAML::Mark& m) const { return Mark{source_, m.line + 1, m.column + 1}; }
  static std::string where(const Mark& m) { return "line " + std::to_string(m.line) + ", column " + std::to_string(m.column); }

  /// yaml-cpp ends a quoted scalar whose closing quote is missing at the end of the file,
  /// silently: refused here, naming where it began.
  void check_closed(const YAML::Mark& m) const {
    const auto at = static_cast<std::size_t>(m.pos);
    if (at >= text_.size() || (text_[at] != '"' && text_[at] != '\'')) return;  // a !!str tag, not a quote
    const char q = text_[at];
    for (std::size_t i = at + 1; i < text_.size(); ++i) {
      const char c = text_[i];
      if (q == '"' && c == '\\') {
        ++i;  // an escape: the next character is not the closing quote
      } else if (c == q) {
        if (q == '\'' && i + 1 < text_.size() && text_[i + 1] == '\'') ++i;  // '' stands for one quote
        else return;
      }
    }
    throw ConfigError(end_of_text(), "", std::string("invalid YAML: while scanning a quoted scalar started at ") + where(mk(m)) +
                                             ": found the end of the file (is its closing " + q + " missing?)");
  }

  Mark end_of_text() const {
    int line = 1, column = 1;
    for (char c : text_) {
      if (c == '\n') ++line, column = 1;
      else ++column;
    }
    return Mark{source_, line, column};
  }

  std::string key_here() const {
    std::string path;
    for (const auto& f : stack_) {
      if (f.value.kind == Value::Kind::Map) {
        if (f.have_key) path += (path.empty() ? "" : ".") + f.key;
      } else if (f.value.kind == Value::Kind::Sequence) {
        path += "[" + std::to_string(f.value.items.size()) + "]";
      }
    }
    return path;
  }

  void count(const Mark& m) {
    if (++nodes_ > limits_.max_nodes)
      throw ConfigError(m, key_here(), "more than " + std::to_string(limits_.max_nodes) + " values");
  }

  void open(Value::Kind kind, const YAML::Mark& m, YAML::anchor_t anchor, bool flow) {
    Frame f;
    f.flow = flow;
    f.value.kind = kind;
    f.value.mark = mk(m);
    if (!stack_.empty() && stack_.back().value.kind == Value::Kind::Map && !stack_.back().have_key)
      throw ConfigError(f.value.mark, key_here(), "a map or list used as a key; keys must be plain words");
    count(f.value.mark);
    if (static_cast<int>(stack_.size()) >= limits_.max_depth)
      throw ConfigError(f.value.mark, key_here(), "nesting deeper than " + std::to_string(limits_.max_depth) + " levels");
    f.anchor = anchor;
    stack_.push_back(std::move(f));
  }

  void close() {
    Frame f = std::move(stack_.back());
    stack_.pop_back();
    remember(f.value, f.anchor);
    place(std::move(f.value));
  }

  void remember(const Value& v, YAML::anchor_t anchor) {
    if (anchor) anchors_[anchor] = {v, count_nodes(v)};
  }

  void add(Value v, YAML::anchor_t anchor) {
    if (v.kind != Value::Kind::Map && v.kind != Value::Kind::Sequence) count(v.mark);
    remember(v, anchor);
    place(std::move(v));
  }

  void place(Value v) {
    if (stack_.empty()) {
      root_ = std::move(v);
      have_root_ = true;
      return;
    }
    Frame& top = stack_.back();
    if (top.value.kind == Value::Kind::Sequence) {
      top.value.items.push_back(std::move(v));
      return;
    }
    // Map: alternate key, value.
    if (!top.have_key) {
      if (v.kind != Value::Kind::Scalar)
        throw ConfigError(v.mark, key_here(), std::string("a key must be a plain word, got ") + v.kind_name());
      if (const Value::Entry* prev = top.value.find(v.scalar))
        throw ConfigError(v.mark, join(key_here(), v.scalar),
                          "duplicate key (first given at line " + std::to_string(prev->key_mark.line) + ")");
      top.key = v.scalar;
      top.key_mark = v.mark;
      top.have_key = true;
      return;
    }
    Value::Entry e;
    e.key = std::move(top.key);
    e.key_mark = top.key_mark;
    e.value = std::move(v);
    top.value.entries.push_back(std::move(e));
    top.have_key = false;
  }

  static std::string join(const std::string& a, const std::string& b) { return a.empty() ? b : a + "." + b; }

  std::string source_;
  const std::string& text_;
  ParseLimits limits_;
  std::vector<Frame> stack_;
  Value root_;
  bool have_root_ = false;
  int documents_ = 0;
  std::size_t nodes_ = 0;
  std::map<YAML::anchor_t, std::pair<Value, std::size_t>> anchors_;
};

}  // namespace

Value parse_text(const std::string& text, const std::string& source, const ParseLimits& limits) {
  if (text.size() > limits.max_bytes)
    throw ConfigError(Mark{source, 0, 0}, "",
                      "file is " + std::to_string(text.size()) + " bytes; the limit is " + std::to_string(limits.max_bytes));
  std::istringstream in(text);
  TreeBuilder builder(source, text, limits);
  try {
    YAML::Parser parser(in);
    while (parser.HandleNextDocument(builder)) {
    }
  } catch (const YAML::Exception& e) {
    const auto pos = static_cast<std::size_t>(std::max(e.mark.pos, 0));
    throw ConfigError(Mark{source, e.mark.line + 1, e.mark.column + 1}, "", "invalid YAML: " + builder.in_context(e.msg, pos));
  }
  if (builder.documents() == 0) throw ConfigError(Mark{source, 0, 0}, "", "the file is empty; expected a YAML map");
  return builder.take();
}

Value parse_file(const std::string& path, const ParseLimits& limits) {
  std::ifstream in(path, std::ios::binary);
  if (!in) throw ConfigError(Mark{path, 0, 0}, "", "cannot open the file");
  in.seekg(0, std::ios::end);
  const auto size = static_cast<std::size_t>(in.tellg());
  if (size > limits.max_bytes)
    throw ConfigError(Mark{path, 0, 0}, "",
                      "file is " + std::to_string(size) + " bytes; the limit is " + std::to_string(limits.max_bytes));
  in.seekg(0);
  std::string text(size, '\0');
  in.read(text.data(), static_cast<std::streamsize>(size));
  return parse_text(text, path, limits);
}

void apply_override(Value& root, const std::string& assignment) {
  const Mark where{"--set " + assignment, 0, 0};
  const auto eq = assignment.find('=');
  if (eq == std::string::npos || eq == 0)
    throw ConfigError(where, "", "expected path.to.key=value");
  const std::string path = assignment.substr(0, eq);
  Value parsed = parse_text(assignment.substr(eq + 1), where.source);
  // Re-mark the parsed value and its children so errors name the override.
  struct Remark {
    static void apply(Value& v, const Mark& m) {
      v.mark = m;
      for (auto& e : v.entries) {
        e.key_mark = m;
        apply(e.value, m);
      }
      for (auto& i : v.items) apply(i, m);
    }
  };
  Remark::apply(parsed, where);

  if (!root.is_map()) throw ConfigError(where, path, "the document is not a map");
  Value* cur = &root;
  std::size_t start = 0;
  std::string walked;
  while (true) {
    const auto dot = path.find('.', start);
    const std::string part = path.substr(start, dot == std::string::npos ? std::string::npos : dot - start);
    if (part.empty()) throw ConfigError(where, path, "empty component in the key path");
    walked += (walked.empty() ? "" : ".") + part;
    const bool last = dot == std::string::npos;
    Value* next = nullptr;
    if (cur->is_sequence()) {
      char* end = nullptr;
      const long idx = std::strtol(part.c_str(), &end, 10);
      if (*end != '\0' || idx < 0 || static_cast<std::size_t>(idx) >= cur->items.size())
        throw ConfigError(where, walked, "is a list of " + std::to_string(cur->items.size()) + "; expected an index");
      next = &cur->items[static_cast<std::size_t>(idx)];
    } else {
      if (cur->is_null()) cur->kind = Value::Kind::Map;
      if (!cur->is_map()) throw ConfigError(where, walked, std::string("cannot descend into ") + cur->kind_name());
      Value::Entry* e = cur->find(part);
      if (!e) {
        Value::Entry ne;
        ne.key = part;
        ne.key_mark = where;
        ne.value.kind = last ? Value::Kind::Null : Value::Kind::Map;
        ne.value.mark = where;
        cur->entries.push_back(std::move(ne));
        e = &cur->entries.back();
      }
      e->key_mark = where;
      next = &e->value;
    }
    if (last) {
      *next = std::move(parsed);
      return;
    }
    cur = next;
    start = dot + 1;
  }
}

std::string excerpt(const std::string& text, std::size_t max_chars) {
  std::string out;
  std::size_t shown = 0;
  for (std::size_t i = 0; i < text.size();) {
    // Cut at a character boundary (not inside a UTF-8 sequence); the count is of bytes.
    if (shown >= max_chars) return out + "… (" + std::to_string(text.size()) + " bytes)";
    char32_t cp = 0;
    const std::size_t n = utf8_sequence(text, i, cp);
    if (n == 0) out += control_escape(static_cast<unsigned char>(text[i]));  // not UTF-8: the byte
    else if (cp == '\n') out += "\\n";
    else if (cp == '\t') out += "\\t";
    else if (is_terminal_control(cp)) out += control_escape(cp);
    else out.append(text, i, n);
    shown += n == 0 ? 1 : n;
    i += n == 0 ? 1 : n;
  }
  return out;
}

namespace {

void emit(YAML::Emitter& e, const Value& v) {
  switch (v.kind) {
    case Value::Kind::Null: e << YAML::Null; break;
    case Value::Kind::Scalar:
      // Quoted text stays quoted (a string, never a number); the emitter quotes a plain
      // scalar only when it could not be read back plain.
      if (v.quoted) e << Text{v.scalar};
      else e << v.scalar;
      break;
    case Value::Kind::Map:
      e << YAML::BeginMap;
      for (const auto& en : v.entries) {
        e << YAML::Key << en.key << YAML::Value;
        emit(e, en.value);
      }
      e << YAML::EndMap;
      break;
    case Value::Kind::Sequence:
      e << YAML::BeginSeq;
      for (const auto& i : v.items) emit(e, i);
      e << YAML::EndSeq;
      break;
  }
}

}  // namespace

std::string to_yaml(const Value& v) {
  YAML::Emitter e;
  start_ascii_yaml(e);
  emit(e, v);
  return std::string(e.c_str()) + "\n";
}

}  // namespace csc::config
