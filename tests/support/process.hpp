// Test support: running the project's executables as child processes with a hard timeout,
// and making sure nothing they started outlives the test.
#pragma once

#include <signal.h>
#include <sys/wait.h>
#include <unistd.h>

#include <chrono>
#include <cstdio>
#include <filesystem>
#include <fstream>
#include <iterator>
#include <set>
#include <string>
#include <thread>
#include <vector>

#include "runtime/child_process.hpp"
#include "support/time_scale.hpp"

namespace csc::test {

struct ProcessResult {
  int exit_code = -1;     ///< exit status, 128+signal when killed
  bool timed_out = false;
  std::string output;     ///< stdout and stderr
};

/// PIDs of running processes whose command name starts with "csc-".
inline std::set<pid_t> csc_processes() {
  std::set<pid_t> out;
  for (const auto& e : std::filesystem::directory_iterator("/proc")) {
    const std::string name = e.path().filename().string();
    if (name.find_first_not_of("0123456789") != std::string::npos) continue;
    std::ifstream comm(e.path() / "comm");
    std::string c;
    if (std::getline(comm, c) && c.rfind("csc-", 0) == 0) out.insert(static_cast<pid_t>(std::stol(name)));
  }
  return out;
}

/// The tag every process this test run starts carries in its environment (inherited by
/// grandchildren), so cleanup touches only what this run started.
/// Initialised when the test binary starts, so a forked child sees the parent's tag.
inline const std::string kRunTag = "CSC_TEST_RUN=" + std::to_string(getpid());
inline const std::string& run_tag() { return kRunTag; }

/// True when process `p` carries this run's tag.
inline bool started_by_this_run(pid_t p) {
  std::ifstream in("/proc/" + std::to_string(p) + "/environ", std::ios::binary);
  std::string env((std::istreambuf_iterator<char>(in)), std::istreambuf_iterator<char>());
  std::size_t at = 0;
  while (at < env.size()) {
    const std::size_t end = env.find('\0', at);
    if (env.compare(at, (end == std::string::npos ? env.size() : end) - at, run_tag()) == 0) return true;
    if (end == std::string::npos) break;
    at = end + 1;
  }
  return false;
}

/// csc processes started by this test run (see run_tag()) that are still alive.
inline std::vector<pid_t> our_csc_processes() {
  std::vector<pid_t> out;
  for (pid_t p : csc_processes())
    if (p != getpid() && started_by_this_run(p)) out.push_back(p);
  return out;
}

/// Kills (SIGKILL) every csc process this test run started that is still alive.
inline std::vector<pid_t> kill_our_csc_processes() {
  const auto ours = our_csc_processes();
  for (pid_t p : ours) kill(p, SIGKILL);
  return ours;
}

/// Starts argv[0] with arguments in the background (tagged, output to `output_file`) through
/// the runtime's own child-process path (no shell); the caller waits for it. Returns the pid.
inline pid_t spawn_tagged(const std::vector<std::string>& argv, const std::string& output_file) {
  return runtime::start_child(argv, {output_file, false, false, {run_tag()}});
}

/// Waits up to `timeout` for `pid`; SIGKILLs it after that. Exit status, or -1 if killed.
inline int wait_or_kill(pid_t pid, std::chrono::milliseconds timeout) {
  const auto deadline = std::chrono::steady_clock::now() + timeout;
  int st = 0;
  while (std::chrono::steady_clock::now() < deadline) {
    if (waitpid(pid, &st, WNOHANG) == pid) return WIFEXITED(st) ? WEXITSTATUS(st) : 128 + WTERMSIG(st);
    std::this_thread::sleep_for(std::chrono::milliseconds(50));
  }
  kill(pid, SIGKILL);
  waitpid(pid, &st, 0);
  return -1;
}

/// Runs argv[0] with arguments, output captured, killed after `timeout` (times time_scale():
/// an instrumented tool runs several times slower; the limit says "it hangs", not how fast).
inline ProcessResult run(const std::vector<std::string>& argv, std::chrono::seconds timeout,
                         const std::string& output_file) {
  ProcessResult r;
  const pid_t pid = spawn_tagged(argv, output_file);
  r.exit_code = wait_or_kill(pid, scaled(timeout));
  r.timed_out = r.exit_code == -1;
  std::ifstream in(output_file);
  r.output.assign(std::istreambuf_iterator<char>(in), std::istreambuf_iterator<char>());
  return r;
}

/// The whole text of a file ("" if it cannot be read), e.g. a process's captured output.
inline std::string text_of(const std::string& path) {
  std::ifstream f(path);
  return std::string(std::istreambuf_iterator<char>(f), std::istreambuf_iterator<char>());
}

/// Lines of a file so far (0 if absent), e.g. rows a running node has recorded.
inline std::size_t lines_of(const std::string& path) {
  std::ifstream f(path);
  std::size_t n = 0;
  std::string l;
  while (std::getline(f, l)) ++n;
  return n;
}

/// Files in /dev/shm that Fast DDS creates.
inline std::set<std::string> fastdds_shm_files() {
  std::set<std::string> out;
  for (const auto& e : std::filesystem::directory_iterator("/dev/shm")) {
    const std::string n = e.path().filename().string();
    if (n.rfind("fastrtps", 0) == 0 || n.rfind("fast_datasharing", 0) == 0 || n.rfind("sem.fastrtps", 0) == 0)
      out.insert(n);
  }
  return out;
}

}  // namespace csc::test
