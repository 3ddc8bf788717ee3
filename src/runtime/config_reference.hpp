// csc-teleop — the trial-file reference, generated from the schema the loader records (every
// key it asks for, with type, unit, range, default and meaning) while it reads trial files.
#pragma once

#include <string>
#include <vector>

namespace csc::runtime {

/// Loads every trial file of `files` (design solved, nothing started) and returns the Markdown
/// reference of the keys they made the loader ask for: the keys every architecture shares, then
/// the `design:` keys per architecture. Node names are written `<node>`; a default that differs
/// between files (e.g. output.dir = runs/<trial id>) is shown as varying. Throws
/// config::ConfigError for a file that does not load.
std::string config_reference(const std::vector<std::string>& files);

}  // namespace csc::runtime
