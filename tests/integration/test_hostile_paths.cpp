// A trial file is data: csc-sim, csc-launch --plot, csc-compare and csc-tune run on trial files
// whose paths and strings hold shell syntax (quotes, $( ), backticks, ';'), newlines, leading
// dashes, spaces and non-ASCII. Each payload that a shell would run creates a marker file; none
// may appear, no file may appear outside the run's output directories, and each run either
// works (its outputs where they belong) or refuses the path with exit 2 naming the key.
#include <gtest/gtest.h>
#include <yaml-cpp/yaml.h>

#include <filesystem>
#include <fstream>
#include <set>
#include <string>
#include <vector>

#include "support/dds_trial.hpp"
#include "support/process.hpp"
#include "support/reference.hpp"

using namespace csc;
using namespace std::chrono_literals;
namespace fs = std::filesystem;

namespace {

std::string exe(const std::string& name) { return test::binary_path("nodes/" + name); }

/// A directory name holding a payload; `marker` is the file a shell would create running it.
struct Payload {
  std::string name;
  std::string marker;  ///< "" when the payload runs nothing even in a shell
};

std::vector<Payload> payloads() {
  return {{"q'; touch PWNED_quote; '", "PWNED_quote"},
          {"dq\"; touch PWNED_dquote; \"", "PWNED_dquote"},
          {"$(touch PWNED_subst)", "PWNED_subst"},
          {"`touch PWNED_backtick`", "PWNED_backtick"},
          {"semi;touch PWNED_semi;x", "PWNED_semi"},
          {"amp&touch PWNED_amp|x>y", "PWNED_amp"},
          {"-rf --output=x", ""},
          {"  spaced name  ", ""},
          {"\xc3\xa9t\xc3\xa9 \xe6\x97\xa5\xe6\x9c\xac", ""}};
}

/// ch6_nodelay with a short duration and `output_dir` as its output.dir, written to `path`.
void write_trial(const std::string& path, const std::string& output_dir) {
  YAML::Node t = YAML::LoadFile(test::source_path("config/ch6_nodelay.yaml"));
  t["trial"]["duration_s"] = 0.3;
  t["output"]["dir"] = output_dir;
  YAML::Emitter e;
  e << t;
  fs::create_directories(fs::path(path).parent_path());
  std::ofstream(path) << e.c_str() << "\n";
}

/// Every regular file below `root` (recursively), as paths relative to it.
std::set<std::string> files_below(const fs::path& root) {
  std::set<std::string> out;
  for (const auto& e : fs::recursive_directory_iterator(root))
    if (!e.is_directory()) out.insert(fs::relative(e.path(), root).string());
  return out;
}

bool has_prefix(const std::string& s, const std::string& prefix) { return s.compare(0, prefix.size(), prefix) == 0; }

struct Run {
  std::string tool;
  std::vector<std::string> argv;
};

/// The four tools on trial file `trial` (output.dir `out`, relative to `cwd`).
std::vector<Run> runs_of(const std::string& trial, const std::string& compare_out, const test::Isolation& iso) {
  return {{"csc-sim", {exe("csc-sim"), trial}},
          {"csc-launch", test::cat({exe("csc-launch"), trial, "--plot", "--no-live"}, iso.sets())},
          {"csc-compare", {exe("csc-compare"), trial, "--set-baseline", "design.p=3", "--output", compare_out}},
          {"csc-tune", {exe("csc-tune"), trial, "--param", "design.p=1.5:3", "--max-evals", "2", "--quiet"}}};
}

/// What a run that worked must have written.
std::vector<std::string> expected_outputs(const std::string& tool, const std::string& out, const std::string& cmp) {
  if (tool == "csc-sim") return {out + "/sim/master.csv", out + "/sim/slave.csv", out + "/sim/trial.png"};
  if (tool == "csc-launch") return {out + "/master.csv", out + "/slave.summary.yaml", out + "/trial.png"};
  if (tool == "csc-compare") return {cmp + "/compare.csv", cmp + "/compare.yaml", cmp + "/compare.png"};
  return {out + "/tuned.yaml"};
}

}  // namespace

TEST(HostilePaths, NoPayloadInATrialFilesPathOrStringsRunsAndEveryRunWorksOrRefusesWithExit2) {
  test::Leftovers guard;
  test::TempDir sandbox("hostile");
  const test::Isolation iso(41);
  const fs::path cwd = sandbox.path();
  std::set<std::string> allowed_prefixes;  // directories a run may write into, relative to cwd
  int k = 0;
  for (const auto& p : payloads()) {
    SCOPED_TRACE("payload [" + p.name + "]");
    // The payload in the trial file's path and in its output.dir (relative: a leading dash stays
    // leading); csc-compare's --output also holds it.
    const std::string trial = sandbox / (p.name + "/trial.yaml");
    const std::string out = p.name + "/out";
    const std::string cmp = p.name + "/cmp";
    write_trial(trial, out);
    allowed_prefixes.insert(p.name + "/");
    for (const auto& r : runs_of(trial, cmp, iso)) {
      SCOPED_TRACE(r.tool);
      const std::string log = (cwd.parent_path() / ("hostile-" + std::to_string(getpid()) + "-" + std::to_string(k++) + ".log")).string();
      runtime::ChildOptions o{log, false, false, {test::run_tag()}, cwd.string()};
      const int code = runtime::wait_child(runtime::start_child(r.argv, o));
      const std::string text = test::text_of(log);
      fs::remove(log);
      ASSERT_EQ(code, 0) << text;
      for (const auto& f : expected_outputs(r.tool, out, cmp)) EXPECT_TRUE(fs::exists(cwd / f)) << f << "\n" << text;
      EXPECT_EQ(text.find("plotting failed"), std::string::npos) << text;
    }
  }
  // A newline (any control character) in a path is refused before anything runs: exit 2 naming
  // output.dir, nothing written. A newline in the trial file's own path is only a byte of it.
  {
    const std::string nl = "nl\ntouch PWNED_newline";
    const std::string refused = sandbox / (nl + "/refused.yaml");
    write_trial(refused, nl + "/out");
    const std::string works = sandbox / (nl + "/works.yaml");
    write_trial(works, "newline_ok/out");
    allowed_prefixes.insert("newline_ok/");
    for (const auto& r : runs_of(refused, "newline_ok/cmp", iso)) {
      SCOPED_TRACE(r.tool + " on output.dir holding a newline");
      const std::string log = (cwd.parent_path() / ("hostile-" + std::to_string(getpid()) + "-nl.log")).string();
      const int code = runtime::wait_child(runtime::start_child(r.argv, {log, false, false, {test::run_tag()}, cwd.string()}));
      const std::string text = test::text_of(log);
      fs::remove(log);
      EXPECT_EQ(code, 2) << text;
      EXPECT_NE(text.find("output.dir"), std::string::npos) << text;
      EXPECT_NE(text.find("control characters"), std::string::npos) << text;
    }
    for (const auto& r : runs_of(works, "newline_ok/cmp", iso)) {
      SCOPED_TRACE(r.tool + " on a trial path holding a newline");
      const std::string log = (cwd.parent_path() / ("hostile-" + std::to_string(getpid()) + "-nl.log")).string();
      const int code = runtime::wait_child(runtime::start_child(r.argv, {log, false, false, {test::run_tag()}, cwd.string()}));
      const std::string text = test::text_of(log);
      fs::remove(log);
      EXPECT_EQ(code, 0) << text;
      for (const auto& f : expected_outputs(r.tool, "newline_ok/out", "newline_ok/cmp"))
        EXPECT_TRUE(fs::exists(cwd / f)) << f;
    }
    allowed_prefixes.insert(nl + "/refused.yaml");
    allowed_prefixes.insert(nl + "/works.yaml");
  }
  // Nothing but the expected files: no marker anywhere below the sandbox (nor in the test's own
  // working directory), every file inside a payload's directory (its trial file and outputs).
  for (const auto& f : files_below(cwd)) {
    EXPECT_EQ(fs::path(f).filename().string().find("PWNED"), std::string::npos) << "a payload ran: " << f;
    bool inside = false;
    for (const auto& a : allowed_prefixes) inside = inside || has_prefix(f, a);
    EXPECT_TRUE(inside) << "a file outside the runs' directories: " << f;
  }
  for (const auto& p : payloads())
    if (!p.marker.empty()) EXPECT_FALSE(fs::exists(p.marker)) << p.marker << " in the test's working directory";
  guard.expect_none();
}
