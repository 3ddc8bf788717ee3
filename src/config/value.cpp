#include "config/value.hpp"
#include "config/excerpt.hpp"
#include "config/yaml_emit.hpp"

#include <yaml-cpp/emitter.h>
#include <yaml-cpp/eventhandler.h>
#include <yaml-cpp/exceptions.h>
#include <yaml-cpp/mark.h>
#include <yaml-cpp/parser.h>

#include <cstdio>
#include <fstream>
#include <map>
#include <sstream>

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

// Builds a Value tree from yaml-cpp events.
class TreeBuilder : public YAML::EventHandler {
 public:
  TreeBuilder(std::string source, const ParseLimits& limits) : source_(std::move(source)), limits_(limits) {}

  Value take() { return std::move(root_); }
  int documents() const { return documents_; }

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
    add(std::move(v), anchor);
  }
  void OnSequenceStart(const YAML::Mark& m, const std::string&, YAML::anchor_t anchor, YAML::EmitterStyle::value) override {
    open(Value::Kind::Sequence, m, anchor);
  }
  void OnSequenceEnd() override { close(); }
  void OnMapStart(const YAML::Mark& m, const std::string&, YAML::anchor_t anchor, YAML::EmitterStyle::value) override {
    open(Value::Kind::Map, m, anchor);
  }
  void OnMapEnd() override {
    if (stack_.back().have_key) throw ConfigError(stack_.back().key_mark, key_here(), "key without a value");
    close();
  }

 private:
  struct Frame {
    Value value;
    YAML::anchor_t anchor = 0;
    bool have_key = false;  // map: a key was read, its value is next
    std::string key;
    Mark key_mark;
  };

  Mark mk(const YAML::Mark& m) const { return Mark{source_, m.line + 1, m.column + 1}; }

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

  void open(Value::Kind kind, const YAML::Mark& m, YAML::anchor_t anchor) {
    Frame f;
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
  TreeBuilder builder(source, limits);
  try {
    YAML::Parser parser(in);
    while (parser.HandleNextDocument(builder)) {
    }
  } catch (const YAML::Exception& e) {
    throw ConfigError(Mark{source, e.mark.line + 1, e.mark.column + 1}, "", "invalid YAML: " + e.msg);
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
  for (char c : text) {
    const auto u = static_cast<unsigned char>(c);
    // Cut at a character boundary (not inside a UTF-8 sequence); the count is of bytes.
    if (shown >= max_chars && (u & 0xC0) != 0x80) return out + "… (" + std::to_string(text.size()) + " bytes)";
    if (c == '\n') out += "\\n";
    else if (c == '\t') out += "\\t";
    else if (u < 0x20 || u == 0x7f) {
      char b[8];
      std::snprintf(b, sizeof b, "\\x%02x", u);
      out += b;
    } else out += c;
    ++shown;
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
