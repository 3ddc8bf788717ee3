// The malformed-trial-file corpus (tests/bad_configs/NN_name.yaml): every file is a shipped
// trial with ONE thing wrong and a header that declares what the refusal must name:
//   # expect: key=design.q line=14 message="duplicate key"
// (`key=none`: a whole-file problem that names no key; `line=none`: no line, e.g. an empty
// file). For each file: the loader throws config::ConfigError at that file, line and key with
// that message; csc-launch and csc-sim exit 2 printing `FILE:LINE:` and `key 'K'`, write no
// output directory, start no node and create nothing in /dev/shm. Huge files (64 MB, 10^6 keys,
// 3·10^5 values) are generated here rather than committed, and must be refused quickly with
// the limit in the message.
#include <gtest/gtest.h>

#include <algorithm>
#include <chrono>
#include <filesystem>
#include <fstream>
#include <regex>
#include <sstream>

#include "runtime/trial.hpp"
#include "support/process.hpp"
#include "support/reference.hpp"
#include "support/time_scale.hpp"

using namespace csc;
using namespace std::chrono_literals;

namespace {

constexpr std::size_t kMinCorpusFiles = 50;

std::string corpus_dir() { return test::source_path("tests/bad_configs"); }

/// Corpus files, sorted by name (NN_ prefix).
std::vector<std::string> corpus_files() {
  std::vector<std::string> out;
  std::error_code ec;
  for (const auto& e : std::filesystem::directory_iterator(corpus_dir(), ec))
    if (e.path().extension() == ".yaml") out.push_back(e.path().string());
  std::sort(out.begin(), out.end());
  return out;
}

struct Expectation {
  bool parsed = false;  ///< the file has a well-formed expect header
  std::string key;      ///< "" for key=none
  int line = 0;         ///< 0 for line=none
  std::string message;  ///< fragment the error must contain
};

Expectation expectation_of(const std::string& path) {
  static const std::regex re(R"re(^# expect: key=(\S+) line=(\d+|none) message="(.+)"\s*$)re");
  std::ifstream in(path);
  Expectation x;
  for (std::string l; std::getline(in, l);) {
    std::smatch m;
    if (!std::regex_match(l, m, re)) continue;
    x.parsed = true;
    x.key = m[1] == "none" ? "" : m[1].str();
    x.line = m[2] == "none" ? 0 : std::stoi(m[2]);
    x.message = m[3];
    break;
  }
  return x;
}

std::string stem(const std::string& path) { return std::filesystem::path(path).stem().string(); }

/// Runs `argv` in a private mount namespace whose /dev/shm is a fresh, empty tmpfs, so every
/// shared-memory file the tool creates (Fast DDS ports and segments, semaphores) is seen — and
/// only those: other tests and engineers' DDS runs use the host's /dev/shm. The wrapper
/// appends "shm_entries=N" to the output.
struct ToolRun {
  test::ProcessResult r;
  int shm_entries = -1;
  double wall_s = 0;
};
ToolRun run_confined(const std::vector<std::string>& argv, const std::string& log) {
  std::vector<std::string> w = {"/usr/bin/unshare", "--mount", "--propagation", "private", "/bin/sh", "-c",
                                "mount -t tmpfs -o size=64m csc-corpus /dev/shm || exit 97; \"$@\"; rc=$?; "
                                "echo \"shm_entries=$(ls -A /dev/shm | wc -l)\"; exit $rc",
                                "sh"};
  w.insert(w.end(), argv.begin(), argv.end());
  ToolRun t;
  const auto t0 = std::chrono::steady_clock::now();
  t.r = test::run(w, 60s, log);
  t.wall_s = std::chrono::duration<double>(std::chrono::steady_clock::now() - t0).count();
  static const std::regex shm(R"(shm_entries=(\d+)\s*$)");
  std::smatch m;
  if (std::regex_search(t.r.output, m, shm)) {
    t.shm_entries = std::stoi(m[1]);
    t.r.output = t.r.output.substr(0, static_cast<std::size_t>(m.position(0)));
  }
  return t;
}

/// Checks one refusal by a tool: exit 2, file:line: and key named, only error lines printed
/// (no status line, no node summary), nothing written, no process left, no /dev/shm file.
void expect_tool_refuses(const std::string& tool, const std::string& file, const Expectation& x, const test::TempDir& dir) {
  const std::string out = dir / ("out-" + tool + "-" + stem(file));
  const ToolRun t = run_confined({test::binary_path("nodes/" + tool), file, "--output", out}, dir / "log.txt");
  const std::string& o = t.r.output;
  SCOPED_TRACE(tool + " " + stem(file) + ": " + o);
  ASSERT_NE(t.r.exit_code, 97) << "could not mount a private /dev/shm (needs root)";
  EXPECT_EQ(t.r.exit_code, 2);
  EXPECT_GE(t.shm_entries, 0) << "the wrapper did not report /dev/shm";
  EXPECT_EQ(t.shm_entries, 0) << "the tool created files in /dev/shm";
  EXPECT_LT(t.wall_s, 5.0 * test::time_scale()) << "a refusal must come before anything starts";
  EXPECT_NE(o.find(x.line > 0 ? file + ":" + std::to_string(x.line) + ":" : file + ": "), std::string::npos);
  if (!x.key.empty()) EXPECT_NE(o.find("key '" + x.key + "'"), std::string::npos);
  else EXPECT_EQ(o.find("key '"), std::string::npos);
  EXPECT_NE(o.find(x.message), std::string::npos);
  // Nothing but the error: csc-launch prints "csc-launch: trial …", status lines and a summary
  // with each node's exit once it starts nodes; csc-sim prints its summary table.
  std::istringstream lines(o);
  for (std::string l; std::getline(lines, l);)
    if (!l.empty()) EXPECT_EQ(l.rfind("error: ", 0), 0u) << "unexpected output line: " << l;
  EXPECT_EQ(o.find("csc-launch: trial"), std::string::npos);
  EXPECT_FALSE(std::filesystem::exists(out)) << tool << " wrote " << out;
  EXPECT_TRUE(test::our_csc_processes().empty()) << "a csc process outlived the refusal";
  test::kill_our_csc_processes();
}

class BadConfigCorpus : public ::testing::TestWithParam<std::string> {};

}  // namespace

// The corpus is there, big enough, and every file declares its expectation (a missing or
// garbled header must not turn a file into a vacuous case).
TEST(BadConfigCorpusFiles, AtLeastFiftyFilesEachWithAnExpectHeader) {
  const auto files = corpus_files();
  ASSERT_GE(files.size(), kMinCorpusFiles) << "found " << files.size() << " files in " << corpus_dir();
  for (const auto& f : files) {
    const Expectation x = expectation_of(f);
    EXPECT_TRUE(x.parsed) << f << ": no '# expect: key=… line=… message=\"…\"' header";
  }
}

// The /dev/shm check of the tool runs can fail: a command that creates a file there is seen,
// and the file does not reach the host's /dev/shm.
TEST(BadConfigCorpusFiles, PrivateShmCheckSeesAFileCreatedThere) {
  const std::string probe = "csc-corpus-probe-" + std::to_string(getpid());
  test::TempDir dir("corpus-shm");
  const ToolRun t = run_confined({"/bin/sh", "-c", "touch /dev/shm/" + probe}, dir / "log.txt");
  ASSERT_NE(t.r.exit_code, 97) << "could not mount a private /dev/shm (needs root)";
  EXPECT_EQ(t.r.exit_code, 0) << t.r.output;
  EXPECT_EQ(t.shm_entries, 1) << t.r.output;
  EXPECT_FALSE(std::filesystem::exists("/dev/shm/" + probe));
}

TEST_P(BadConfigCorpus, LoaderNamesFileLineKeyAndProblem) {
  const std::string file = GetParam();
  const Expectation x = expectation_of(file);
  ASSERT_TRUE(x.parsed) << file << ": no expect header";
  const auto t0 = std::chrono::steady_clock::now();
  try {
    runtime::load_trial(file, {});
    ADD_FAILURE() << file << ": accepted";
  } catch (const config::ConfigError& e) {
    EXPECT_EQ(e.mark().source, file) << e.what();
    EXPECT_EQ(e.mark().line, x.line) << e.what();
    EXPECT_EQ(e.key(), x.key) << e.what();
    EXPECT_NE(std::string(e.what()).find(x.message), std::string::npos) << e.what();
  } catch (const std::exception& e) {
    ADD_FAILURE() << file << ": refused, but not with a ConfigError: " << e.what();
  }
  EXPECT_LT(std::chrono::duration<double>(std::chrono::steady_clock::now() - t0).count(), 5.0 * test::time_scale());
}

TEST_P(BadConfigCorpus, ToolsExitWithCode2AndStartNothing) {
  const std::string file = GetParam();
  const Expectation x = expectation_of(file);
  ASSERT_TRUE(x.parsed) << file << ": no expect header";
  test::TempDir dir("corpus-cli");
  expect_tool_refuses("csc-launch", file, x, dir);
  expect_tool_refuses("csc-sim", file, x, dir);
}

INSTANTIATE_TEST_SUITE_P(Files, BadConfigCorpus, ::testing::ValuesIn(corpus_files()),
                         [](const ::testing::TestParamInfo<std::string>& i) {
                           std::string n = stem(i.param);
                           for (char& c : n)
                             if (!std::isalnum(static_cast<unsigned char>(c))) c = '_';
                           return n;
                         });
GTEST_ALLOW_UNINSTANTIATED_PARAMETERIZED_TEST(BadConfigCorpus);  // an empty corpus fails the test above

// Huge files, generated (not committed): a 64 MB file and a map of 10^6 keys exceed the 1 MiB
// file limit; 3·10^5 values in a 0.6 MB file exceed the 200000-value limit. Each is refused quickly
// (the size is checked before reading), the limit in the message.
TEST(BadConfigCorpusHuge, RefusedQuicklyWithTheLimitInTheMessage) {
  test::TempDir dir("corpus-huge");
  const std::string base = [] {
    std::ifstream in(test::source_path("config/ch6_delay.yaml"));
    return std::string(std::istreambuf_iterator<char>(in), std::istreambuf_iterator<char>());
  }();
  struct Huge {
    std::string name;
    std::string message;
    std::string key_prefix;  // "" = no key
  };
  const std::string big64 = dir / "64mb.yaml", keys = dir / "million_keys.yaml", values = dir / "many_values.yaml";
  {
    std::ofstream f(big64);
    f << base;
    const std::string pad = "# " + std::string(1021, 'x') + "\n";  // 1 KiB comment lines
    for (int i = 0; i < 64 * 1024; ++i) f << pad;
  }
  {
    std::ofstream f(keys);
    f << base << "extra:\n";
    char b[32];
    for (int i = 0; i < 1000000; ++i) {
      std::snprintf(b, sizeof b, "  k%07d: 0\n", i);
      f << b;
    }
  }
  {
    std::ofstream f(values);
    f << base << "extra: [0";
    for (int i = 1; i < 300000; ++i) f << ",0";
    f << "]\n";
  }
  ASSERT_GE(std::filesystem::file_size(big64), 64u << 20);
  ASSERT_LT(std::filesystem::file_size(values), 1u << 20);
  const int values_line = 1 + static_cast<int>(std::count(base.begin(), base.end(), '\n'));
  for (const auto& [file, message, key_prefix, line] :
       std::vector<std::tuple<std::string, std::string, std::string, int>>{
           {big64, "; the limit is 1048576", "", 0},
           {keys, "; the limit is 1048576", "", 0},
           {values, "more than 200000 values", "extra[", values_line}}) {
    SCOPED_TRACE(file);
    const auto t0 = std::chrono::steady_clock::now();
    try {
      runtime::load_trial(file, {});
      ADD_FAILURE() << "accepted";
    } catch (const config::ConfigError& e) {
      EXPECT_EQ(e.mark().source, file) << e.what();
      EXPECT_EQ(e.mark().line, line) << e.what();
      if (key_prefix.empty()) EXPECT_EQ(e.key(), "") << e.what();
      else EXPECT_EQ(e.key().rfind(key_prefix, 0), 0u) << e.what();
      EXPECT_NE(std::string(e.what()).find(message), std::string::npos) << e.what();
    }
    // Size: checked before reading (well under 1 s). Count: the parser stops at the limit
    // (0.5 s idle, 3.5 s measured under a loaded 2-core ctest -j2), not at the end of the file.
    EXPECT_LT(std::chrono::duration<double>(std::chrono::steady_clock::now() - t0).count(),
              (line == 0 ? 1.0 : 10.0) * test::time_scale());
  }
  // A 0.5 MB quoted trial id is refused, and the message quotes only its start.
  {
    const std::string long_id = dir / "long_id.yaml";
    std::string text = base;
    const auto at = text.find("  id: ch6_delay\n");
    ASSERT_NE(at, std::string::npos);
    text.replace(at, 16, "  id: \"" + std::string(512 * 1024, 'a') + "\"\n");
    std::ofstream(long_id) << text;
    try {
      runtime::load_trial(long_id, {});
      ADD_FAILURE() << "accepted";
    } catch (const config::ConfigError& e) {
      EXPECT_EQ(e.key(), "trial.id");
      EXPECT_NE(std::string(e.what()).find("expected 1 to 48 characters"), std::string::npos);
      EXPECT_NE(std::string(e.what()).find("(524288 bytes)"), std::string::npos) << e.what();
      EXPECT_LT(std::string(e.what()).size(), 400u);
    }
  }
  // The tools refuse the 64 MB file the same way.
  Expectation x;
  x.parsed = true;
  x.message = "; the limit is 1048576";
  expect_tool_refuses("csc-launch", big64, x, dir);
  expect_tool_refuses("csc-sim", big64, x, dir);
}
