// csc-teleop fuzz target: the trial-file loader (runtime::load_trial) and `--set` overrides.
//
// Input: YAML text, optionally followed by a NUL byte and `--set` assignments, one per line
// ("path.to.key=value", at most 8). Every input must end either in a loaded trial or in a
// config::ConfigError; any other exception, a crash, a hang, an ASan or UBSan report is a
// finding. The text goes to a memfd (load_trial reads a path, as csc-launch does): no file is
// left behind.
#include <sys/mman.h>
#include <unistd.h>

#include <cstdint>
#include <cstdio>
#include <cstdlib>
#include <exception>
#include <string>
#include <vector>

#include "config/value.hpp"
#include "runtime/trial.hpp"

namespace {

int trial_fd() {
  static const int fd = [] {
    const int f = memfd_create("csc-fuzz-trial", 0);
    if (f < 0) {
      std::perror("memfd_create");
      std::abort();
    }
    return f;
  }();
  return fd;
}

}  // namespace

extern "C" int LLVMFuzzerTestOneInput(const std::uint8_t* data, std::size_t size) {
  const std::string input(reinterpret_cast<const char*>(data), size);
  const std::size_t nul = input.find('\0');
  const std::string text = input.substr(0, nul);
  std::vector<std::string> overrides;
  if (nul != std::string::npos) {
    std::size_t p = nul + 1;
    while (p <= input.size() && overrides.size() < 8) {
      std::size_t e = input.find('\n', p);
      if (e == std::string::npos) e = input.size();
      if (e > p) overrides.push_back(input.substr(p, e - p));
      p = e + 1;
    }
  }
  const int fd = trial_fd();
  if (ftruncate(fd, 0) != 0 || pwrite(fd, text.data(), text.size(), 0) != static_cast<ssize_t>(text.size())) {
    std::perror("memfd write");
    std::abort();
  }
  const std::string path = "/proc/self/fd/" + std::to_string(fd);
  try {
    auto trial = csc::runtime::load_trial(path, overrides);
    // A loaded trial is complete: every node has its device, law and ports.
    for (const auto& n : trial->nodes)
      if (!n.device || !n.law || n.spec.fingerprint != trial->fingerprint) {
        std::fprintf(stderr, "fuzz: loaded trial with an incomplete node %s\n", n.name.c_str());
        std::abort();
      }
  } catch (const csc::config::ConfigError&) {
    // The expected outcome for a bad file.
  } catch (const std::exception& e) {
    std::fprintf(stderr, "fuzz: load_trial threw a non-ConfigError: %s\n", e.what());
    std::abort();
  } catch (...) {
    std::fprintf(stderr, "fuzz: load_trial threw a non-std exception\n");
    std::abort();
  }
  return 0;
}
