// csc-teleop — quoting a configuration value in an error message.
#pragma once

#include <cstddef>
#include <string>

namespace csc::config {

/// `text` as error messages quote it: line breaks, other control characters and bytes that are
/// not UTF-8 escaped (\n, \t, \xNN, \uNNNN: config/utf8.hpp's is_terminal_control), and cut
/// after about `max_chars` bytes with "… (N bytes)", so a hostile value (a runaway quoted string, a
/// megabyte scalar, terminal escapes) cannot turn one error into pages of output or drive the
/// terminal.
std::string excerpt(const std::string& text, std::size_t max_chars = 60);

}  // namespace csc::config
