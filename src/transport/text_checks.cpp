#include "transport/text_checks.hpp"

#include <algorithm>
#include <cstdint>

#include "config/utf8.hpp"

namespace csc::transport {

namespace {

constexpr std::string_view kReplacement = "\xEF\xBF\xBD";  // U+FFFD
constexpr std::string_view kEllipsis = "\xE2\x80\xA6";     // U+2026

}  // namespace

std::string sanitize_text(std::string_view in, std::size_t max_bytes) {
  std::string out;
  out.reserve(std::min(in.size(), max_bytes) + 8);
  // Where to cut if the result turns out too long: the last character boundary that leaves
  // room for the ellipsis.
  const std::size_t room = max_bytes >= kEllipsis.size() ? max_bytes - kEllipsis.size() : 0;
  std::size_t cut = 0;
  for (std::size_t i = 0; i < in.size() && out.size() <= max_bytes;) {
    char32_t cp = 0;
    const std::size_t n = config::utf8_sequence(in, i, cp);
    if (n == 0) out += kReplacement;
    else if (config::is_terminal_control(cp)) out += config::control_escape(cp);
    else out.append(in.substr(i, n));
    i += n == 0 ? 1 : n;
    if (out.size() <= room) cut = out.size();
  }
  if (out.size() <= max_bytes) return out;
  out.resize(cut);
  if (max_bytes >= kEllipsis.size()) out += kEllipsis;
  return out;
}

void sanitize(NodeStatus& s) {
  s.node = sanitize_text(s.node, kMaxNodeNameBytes);
  s.role = sanitize_text(s.role, kMaxRoleBytes);
  s.message = sanitize_text(s.message, kMaxTextBytes);
  if (static_cast<std::uint8_t>(s.state) > static_cast<std::uint8_t>(NodeState::Failed)) s.state = NodeState::Starting;
}

void sanitize(TrialCommand& c) {
  c.from = sanitize_text(c.from, kMaxNodeNameBytes);
  c.reason = sanitize_text(c.reason, kMaxTextBytes);
}

}  // namespace csc::transport
