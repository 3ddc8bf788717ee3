// csc-teleop — quoting a configuration value in an error message.
#pragma once

#include <cstddef>
#include <string>

namespace csc::config {

/// `text` as error messages quote it: line breaks and other control characters escaped
/// (\n, \t, \xNN) and cut after about `max_chars` bytes with "… (N bytes)", so a hostile value (a
/// runaway quoted string, a megabyte scalar) cannot turn one error into pages of output.
std::string excerpt(const std::string& text, std::size_t max_chars = 60);

}  // namespace csc::config
