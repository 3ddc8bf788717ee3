// csc-teleop — child processes by fork + execve with an argument vector (see child_process.hpp).
#include "runtime/child_process.hpp"

#include <fcntl.h>
#include <signal.h>
#include <sys/prctl.h>
#include <sys/wait.h>
#include <unistd.h>

#include <cerrno>
#include <cstring>
#include <filesystem>
#include <stdexcept>

extern char** environ;

namespace csc::runtime {
namespace {

/// The parent's environment with `extra` ("NAME=value") added or replacing entries of that name.
std::vector<std::string> child_environment(const std::vector<std::string>& extra) {
  std::vector<std::string> env;
  for (char** e = environ; e && *e; ++e) {
    const std::string entry(*e);
    const std::string name = entry.substr(0, entry.find('='));
    bool replaced = false;
    for (const auto& x : extra) replaced = replaced || x.substr(0, x.find('=')) == name;
    if (!replaced) env.push_back(entry);
  }
  env.insert(env.end(), extra.begin(), extra.end());
  return env;
}

std::vector<char*> c_strings(const std::vector<std::string>& v) {
  std::vector<char*> out;
  out.reserve(v.size() + 1);
  for (const auto& s : v) out.push_back(const_cast<char*>(s.c_str()));
  out.push_back(nullptr);
  return out;
}

enum : int { kFailedOutput = 1, kFailedDirectory = 2, kFailedExec = 3 };

/// In the forked child: only async-signal-safe calls until execve. Reports errno through
/// `report_fd` (close-on-exec) when it cannot run the program.
[[noreturn]] void exec_in_child(char* const* argv, char* const* envp, int output_fd, int report_fd, pid_t parent,
                                const ChildOptions& o) {
  sigset_t none;
  sigemptyset(&none);
  sigprocmask(SIG_SETMASK, &none, nullptr);
  if (o.die_with_parent) {
    prctl(PR_SET_PDEATHSIG, SIGTERM);
    if (getppid() != parent) _exit(127);  // the parent died before the prctl took effect
  }
  if (o.own_process_group) setpgid(0, 0);
  int failure[2] = {kFailedOutput, 0};  // {stage, errno}
  if (output_fd < 0 || (dup2(output_fd, STDOUT_FILENO) >= 0 && dup2(output_fd, STDERR_FILENO) >= 0)) {
    failure[0] = kFailedDirectory;
    if (o.working_directory.empty() || chdir(o.working_directory.c_str()) == 0) {
      failure[0] = kFailedExec;
      execve(argv[0], argv, envp);
    }
  }
  failure[1] = errno;
  (void)!write(report_fd, failure, sizeof failure);
  _exit(127);
}

}  // namespace

pid_t start_child(const std::vector<std::string>& argv, const ChildOptions& o) {
  if (argv.empty() || argv[0].empty()) throw std::runtime_error("start_child: no program given");
  const std::vector<std::string> env = child_environment(o.environment);
  const std::vector<char*> c_argv = c_strings(argv);
  const std::vector<char*> c_env = c_strings(env);
  int output_fd = -1;
  if (!o.output_path.empty()) {
    output_fd = ::open(o.output_path.c_str(), O_WRONLY | O_CREAT | O_TRUNC | O_CLOEXEC, 0644);
    if (output_fd < 0)
      throw std::runtime_error("cannot open '" + o.output_path + "' for the output of " + argv[0] + ": " +
                               std::strerror(errno));
  }
  int report[2];
  if (pipe2(report, O_CLOEXEC) != 0) {
    if (output_fd >= 0) ::close(output_fd);
    throw std::runtime_error(std::string("cannot start ") + argv[0] + ": pipe: " + std::strerror(errno));
  }
  const pid_t parent = getpid();
  const pid_t pid = fork();
  if (pid == 0) exec_in_child(c_argv.data(), c_env.data(), output_fd, report[1], parent, o);
  const int fork_errno = errno;
  ::close(report[1]);
  if (output_fd >= 0) ::close(output_fd);
  if (pid < 0) {
    ::close(report[0]);
    throw std::runtime_error(std::string("cannot start ") + argv[0] + ": fork: " + std::strerror(fork_errno));
  }
  int failure[2] = {0, 0};
  ssize_t n;
  do n = ::read(report[0], failure, sizeof failure);
  while (n < 0 && errno == EINTR);
  ::close(report[0]);
  if (n == static_cast<ssize_t>(sizeof failure)) {  // the child could not run the program and has exited
    wait_child(pid);
    const char* what = failure[0] == kFailedOutput      ? "cannot redirect the output of "
                       : failure[0] == kFailedDirectory ? "cannot enter the working directory of "
                                                        : "cannot execute ";
    throw std::runtime_error(what + argv[0] + (failure[0] == kFailedDirectory ? " (" + o.working_directory + ")" : "") +
                             ": " + std::strerror(failure[1]));
  }
  return pid;
}

int wait_child(pid_t pid) {
  int st = 0;
  while (waitpid(pid, &st, 0) < 0)
    if (errno != EINTR) return -1;
  return WIFEXITED(st) ? WEXITSTATUS(st) : 128 + WTERMSIG(st);
}

int run_child(const std::vector<std::string>& argv, const ChildOptions& options) {
  return wait_child(start_child(argv, options));
}

std::string path_argument(const std::string& path) { return std::filesystem::absolute(path).lexically_normal().string(); }

}  // namespace csc::runtime
