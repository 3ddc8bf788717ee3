// csc-teleop — how the tools write YAML (node summaries, compare.yaml, csc-tune's files,
// csc-design --format yaml): yaml-cpp's emitter with three rules, so that every file is
// well-formed whatever text it holds (names and messages from the network, paths from the
// command line):
//  * the file is ASCII: every other character is an escape inside double quotes
//    (start_ascii_yaml), so any YAML reader (yaml-cpp, PyYAML) accepts it and reads each text
//    back as it was — except bytes that are not UTF-8, which read back as U+FFFD each;
//  * a text value is always double-quoted (Text), so "true", "12", "null" or "" stays a string;
//  * a number is written plain with a printf format (Number), so readers see a number;
//  * a comment holds printable ASCII only (comment_text).
#pragma once

#include <yaml-cpp/emitter.h>
#include <yaml-cpp/emittermanip.h>

#include <cmath>
#include <cstdio>
#include <string>
#include <string_view>

#include "config/utf8.hpp"

namespace csc::config {

/// Sets `e` up for a file the tools write: non-ASCII characters escaped (see above).
inline void start_ascii_yaml(YAML::Emitter& e) { e << YAML::EscapeNonAscii; }

/// A text value, always double-quoted.
struct Text {
  std::string_view s;
};
inline YAML::Emitter& operator<<(YAML::Emitter& e, const Text& t) {
  return e << YAML::DoubleQuoted << valid_utf8(t.s);  // yaml-cpp would decode overlong forms
}

/// A number printed with printf format `fmt` (one double); NaN and infinities as YAML's
/// .nan, .inf and -.inf.
struct Number {
  double v;
  const char* fmt = "%.9g";
};
inline YAML::Emitter& operator<<(YAML::Emitter& e, const Number& n) {
  if (std::isnan(n.v)) return e << ".nan";
  if (std::isinf(n.v)) return e << (n.v > 0 ? ".inf" : "-.inf");
  char b[64];
  std::snprintf(b, sizeof b, n.fmt, n.v);
  return e << b;
}

/// `s` for a comment line: printable ASCII kept, every other byte as \xHH (a YAML comment has
/// no escapes, and a newline would end it).
inline std::string comment_text(std::string_view s) {
  std::string out;
  for (const char c : s) {
    const auto u = static_cast<unsigned char>(c);
    if (u >= 0x20 && u < 0x7f) {
      out += c;
    } else {
      char b[8];
      std::snprintf(b, sizeof b, "\\x%02x", u);
      out += b;
    }
  }
  return out;
}

}  // namespace csc::config
