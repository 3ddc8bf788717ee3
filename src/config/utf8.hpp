// csc-teleop — UTF-8, strictly: one decoder for every place text from outside is checked
// (the YAML and JSON the tools write, the text peers send, transport/text_checks.hpp).
#pragma once

#include <cstddef>
#include <string>
#include <string_view>

namespace csc::config {

/// Length of the valid UTF-8 sequence starting at s[i] and its code point in `cp`; 0 when the
/// bytes there are not one (a stray continuation byte, a truncated sequence, an overlong form,
/// a surrogate, a code point above U+10FFFF).
std::size_t utf8_sequence(std::string_view s, std::size_t i, char32_t& cp) noexcept;

/// `s` with every byte that is not part of a valid UTF-8 sequence replaced by U+FFFD.
std::string valid_utf8(std::string_view s);

/// Code points a terminal acts on or that hide or reorder text: the C0 controls, DEL, the C1
/// controls, the line and paragraph separators and the bidirectional marks and overrides.
bool is_terminal_control(char32_t cp) noexcept;

/// The visible escape of such a code point: \xHH up to U+00FF, \uHHHH above.
std::string control_escape(char32_t cp);

}  // namespace csc::config
