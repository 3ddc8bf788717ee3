// What another account on a node's machine can see of a trial (docs/security.md, "A local user"):
//  * every file and directory the tools create has the mode the umask leaves (0666/0777 minus
//    it): recordings, logs, summaries, JSON, tuned files are as private as the umask makes them;
//  * Fast DDS's shared-memory files (network.shared_memory: true) are mode 0644 whatever the
//    umask: an unsecured trial's traffic is readable there (its partition name is found in
//    them), a secured trial's is not (DDS-Security encrypts before the transport);
//  * csc-tune's scratch directory lives under $TMPDIR and is removed.
// Shared memory is watched in a private /dev/shm (a mount namespace), so only this test's files
// are seen and none outlives it.
#include <gtest/gtest.h>
#include <sys/stat.h>
#include <yaml-cpp/yaml.h>

#include <filesystem>
#include <fstream>
#include <set>
#include <sstream>
#include <string>
#include <vector>

#include "support/dds_trial.hpp"
#include "support/process.hpp"
#include "support/reference.hpp"
#include "support/security_yaml.hpp"

using namespace csc;
using namespace std::chrono_literals;
namespace fs = std::filesystem;

namespace {

std::string exe(const std::string& name) { return test::binary_path("nodes/" + name); }

/// `argv` run with umask `mask` (octal text, e.g. "077").
std::vector<std::string> with_umask(const std::string& mask, const std::vector<std::string>& argv) {
  return test::cat({"/bin/sh", "-c", "umask " + mask + "; exec \"$@\"", "sh"}, argv);
}

/// Every entry below `root` whose permission bits differ from 0666 (files) or 0777
/// (directories) minus `mask`, as "path mode" lines; empty when all match. `count` gets the
/// number of entries checked.
std::string wrong_modes(const fs::path& root, unsigned mask, std::size_t& count) {
  std::string out;
  count = 0;
  for (const auto& e : fs::recursive_directory_iterator(root)) {
    struct stat st {};
    if (::lstat(e.path().c_str(), &st) != 0) continue;
    const unsigned want = (S_ISDIR(st.st_mode) ? 0777u : 0666u) & ~mask;
    ++count;
    if ((st.st_mode & 07777) != want) {
      std::ostringstream s;
      s << e.path().string() << " " << std::oct << (st.st_mode & 07777) << " (want " << want << ")\n";
      out += s.str();
    }
  }
  return out;
}

}  // namespace

TEST(LocalUser, ToolsCreateEveryFileWithTheModeTheUmaskLeaves) {
  test::Leftovers guard;
  test::TempDir dir("local-modes");
  const test::Isolation iso(61);
  const std::string trial = test::source_path("config/ch6_nodelay.yaml");
  for (const auto& [mask, bits] : {std::pair{std::string("077"), 077u}, std::pair{std::string("022"), 022u}}) {
    SCOPED_TRACE("umask " + mask);
    const std::string out = dir / ("u" + mask);
    const auto sim = test::run(with_umask(mask, {exe("csc-sim"), trial, "--duration", "0.5", "--output", out + "/sim", "--json",
                                                 out + "-sim.json"}),
                               60s, dir / "sim.out");
    ASSERT_EQ(sim.exit_code, 0) << sim.output;
    const auto launch = test::run(
        with_umask(mask, test::cat({exe("csc-launch"), trial, "--no-live", "--output", out + "/dds", "--json", out + "/dds.json"},
                                   test::cat(iso.sets(), {"--set", "trial.duration_s=1"}))),
        120s, dir / "launch.out");
    ASSERT_EQ(launch.exit_code, 0) << launch.output;
    const auto tune = test::run(with_umask(mask, {exe("csc-tune"), trial, "--param", "design.p=1.5:3", "--max-evals", "1",
                                                  "--quiet", "--output", out + "/tune/tuned.yaml"}),
                                120s, dir / "tune.out");
    ASSERT_EQ(tune.exit_code, 0) << tune.output;
    guard.expect_none();
    std::size_t checked = 0;
    EXPECT_EQ(wrong_modes(out, bits, checked), "");
    EXPECT_GT(checked, 15u) << "recordings, logs, summaries, plots, JSON, tuned files and their directories";
    for (const char* f : {"/dds/slave.summary.yaml", "/dds/slave.log", "/dds/slave.csv", "/dds.json", "/tune/tuned.report.yaml"})
      EXPECT_TRUE(fs::exists(out + f)) << f;
  }
}

namespace {

/// csc-launch `argv` in a private /dev/shm, which is watched while the launch runs: the mode of
/// every Fast DDS file there and whether it holds `needle`.
struct ShmWatch {
  test::ProcessResult r;
  std::vector<std::string> modes;  ///< "644 /dev/shm/fastrtps_…" lines
  std::size_t files_with_needle = 0;
};
ShmWatch watch_shared_memory(const std::vector<std::string>& argv, const std::string& needle, const test::TempDir& dir,
                             const std::string& tag) {
  const std::string modes = dir / (tag + ".modes"), hits = dir / (tag + ".hits");
  const std::string script =
      "mount -t tmpfs -o size=256m csc-local /dev/shm || exit 97\n"
      "needle=$1 modes=$2 hits=$3; shift 3\n"
      ": > \"$modes\"; : > \"$hits\"\n"
      "\"$@\" & pid=$!\n"
      "while kill -0 $pid 2>/dev/null; do\n"  // two processes a round: the trial must keep its pace
      "  stat -c '%a %n' /dev/shm/fastrtps_* >> \"$modes\" 2>/dev/null\n"
      "  grep -a -l -F -e \"$needle\" /dev/shm/fastrtps_* >> \"$hits\" 2>/dev/null\n"
      "  sleep 0.5\n"
      "done\n"
      "wait $pid\n";
  ShmWatch w;
  w.r = test::run(test::cat({"/usr/bin/unshare", "--mount", "--propagation", "private", "/bin/sh", "-c", script, "sh", needle,
                             modes, hits},
                            argv),
                  180s, dir / (tag + ".out"));
  std::ifstream m(modes);
  for (std::string l; std::getline(m, l);) w.modes.push_back(l);
  std::ifstream h(hits);
  std::set<std::string> files;
  for (std::string l; std::getline(h, l);) files.insert(l);
  w.files_with_needle = files.size();
  return w;
}

}  // namespace

TEST(LocalUser, SharedMemoryFilesAreReadableByAnyLocalUserAndHoldOnlyCipherTextWhenSecured) {
  test::Leftovers guard;
  test::TempDir dir("local-shm");
  const test::Isolation iso(62);
  const auto made = test::run({"/bin/bash", test::source_path("scripts/security"), dir / "creds", "operator", "master", "slave",
                               "--domain", std::to_string(iso.domain)},
                              60s, dir / "security.out");
  ASSERT_EQ(made.exit_code, 0) << made.output;
  const std::string base = test::text_of(test::source_path("config/ch6_nodelay.yaml")) + "\nnetwork:\n  shared_memory: true\n";
  std::ofstream(dir / "plain.yaml") << base;
  std::ofstream(dir / "secured.yaml") << base << test::kSecurityBlock;
  const auto sets = test::cat(iso.sets(), {"--set", "trial.duration_s=3", "--set", "runtime.start_delay_s=1.5"});
  for (const bool secured : {false, true}) {
    SCOPED_TRACE(secured ? "secured" : "unsecured");
    const std::string tag = secured ? "secured" : "plain";
    const auto w = watch_shared_memory(
        with_umask("077", test::cat({exe("csc-launch"), dir / (tag + ".yaml"), "--no-live", "--output", dir / tag}, sets)),
        iso.partition, dir, tag);
    ASSERT_NE(w.r.exit_code, 97) << "could not mount a private /dev/shm (needs root)";
    // The trial ran and its samples crossed (a secured shared-memory trial on a loaded 2-core
    // machine may lose a peer for a moment: exit 5; what is asserted is what the files hold).
    EXPECT_TRUE(w.r.exit_code == 0 || w.r.exit_code == 5) << w.r.output;
    guard.expect_none();
    const YAML::Node s = YAML::LoadFile(dir / (tag + "/slave.summary.yaml"));
    EXPECT_GT(s["inputs"]["master_composite"]["received"].as<std::uint64_t>(), 1000u) << w.r.output;
    ASSERT_FALSE(w.modes.empty()) << "Fast DDS made no shared-memory file";
    // The segments and ports (the "_el" files beside them are empty locks, made with the umask).
    std::size_t data_files = 0;
    for (const auto& l : w.modes) {
      if (l.size() > 3 && l.compare(l.size() - 3, 3, "_el") == 0) continue;
      ++data_files;
      EXPECT_EQ(l.substr(0, 4), "644 ") << l << ": readable by every local user, umask or not";
    }
    EXPECT_GT(data_files, 0u);
    if (secured) EXPECT_EQ(w.files_with_needle, 0u) << "the partition name in clear text";
    else EXPECT_GT(w.files_with_needle, 0u) << "positive control: an unsecured trial's discovery is readable there";
  }
}

TEST(LocalUser, TheTunersScratchDirectoryIsUnderTmpdirAndRemoved) {
  test::TempDir dir("local-tmp");
  fs::create_directories(dir / "tmp");
  const auto tune = test::run({"/usr/bin/env", "TMPDIR=" + dir / "tmp", exe("csc-tune"), test::source_path("config/ch6_nodelay.yaml"),
                               "--param", "design.p=1.5:3", "--max-evals", "2", "--quiet", "--output", dir / "tuned.yaml"},
                              120s, dir / "tune.out");
  ASSERT_EQ(tune.exit_code, 0) << tune.output;
  EXPECT_TRUE(fs::exists(dir / "tuned.yaml"));
  EXPECT_TRUE(fs::is_empty(dir / "tmp")) << "its simulations ran in a scratch directory there, removed at the end";
}
