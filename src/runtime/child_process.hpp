// csc-teleop — starting child processes without a shell: an executable path and an argument
// vector, passed to execve as they are. Every process the tools start (node processes, the
// plot scripts) goes through here, so no text from a trial file or the network is ever parsed
// by a shell: a quote, `$( )`, a backtick or a `;` in a path is just a byte of that path.
#pragma once

#include <sys/types.h>

#include <string>
#include <vector>

namespace csc::runtime {

/// How a child starts.
struct ChildOptions {
  /// stdout and stderr of the child go to this file (created or truncated, mode 0644); empty:
  /// the child shares the parent's.
  std::string output_path;
  /// The child receives SIGTERM when the parent dies (PR_SET_PDEATHSIG), so node processes never
  /// outlive csc-launch.
  bool die_with_parent = false;
  /// The child leads a process group of its own: Ctrl-C in the terminal reaches the parent only.
  bool own_process_group = false;
  /// "NAME=value" entries added to (or replacing in) the parent's environment for the child.
  std::vector<std::string> environment;
  /// The child's working directory; empty: the parent's.
  std::string working_directory;
};

/// Starts `argv[0]` (a path: no PATH search, no shell) with `argv` as its arguments. Returns
/// once the child has executed its program; throws std::runtime_error naming the program and
/// the reason when it could not (no such file, not executable, the output file cannot be
/// opened, fork failed): a failed exec is reported to the caller, not as a child exit code.
pid_t start_child(const std::vector<std::string>& argv, const ChildOptions& options = {});

/// Waits for `pid`: its exit status, 128 + the signal that ended it, or -1 when it is not a child.
int wait_child(pid_t pid);

/// start_child then wait_child.
int run_child(const std::vector<std::string>& argv, const ChildOptions& options = {});

/// `path` as an argument no program can take for an option: made absolute, so it never
/// starts with '-'.
std::string path_argument(const std::string& path);

}  // namespace csc::runtime
