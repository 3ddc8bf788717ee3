// Child processes without a shell (runtime/child_process.hpp): arguments reach the program
// byte for byte, a failed start is an exception naming the reason, exit codes and signals are
// reported, the environment and working directory are the ones asked for.
#include <gtest/gtest.h>
#include <signal.h>

#include <filesystem>
#include <string>
#include <vector>

#include "runtime/child_process.hpp"
#include "support/process.hpp"
#include "support/reference.hpp"

using namespace csc;

namespace {

/// The NUL-separated fields of a file.
std::vector<std::string> fields(const std::string& text) {
  std::vector<std::string> out;
  std::size_t at = 0;
  while (at < text.size()) {
    const std::size_t end = text.find('\0', at);
    out.push_back(text.substr(at, end - at));
    if (end == std::string::npos) break;
    at = end + 1;
  }
  return out;
}

}  // namespace

TEST(ChildProcess, ArgumentsReachTheProgramByteForByteWithNoShellInBetween) {
  test::TempDir dir("child");
  const std::vector<std::string> hostile{"x'; touch PWNED; '", "$(touch PWNED)", "`touch PWNED`", "a;b|c&d>e<f",
                                         "line\nbreak", "-rf", "--output=/", " spaced  ", "é 日本", "\"\\\""};
  std::vector<std::string> argv{"/usr/bin/printf", "%s\\0"};
  argv.insert(argv.end(), hostile.begin(), hostile.end());
  runtime::ChildOptions o;
  o.output_path = dir / "out";
  o.working_directory = dir.path();
  EXPECT_EQ(runtime::run_child(argv, o), 0);
  EXPECT_EQ(fields(test::text_of(dir / "out")), hostile);
  EXPECT_FALSE(std::filesystem::exists(dir / "PWNED"));
  EXPECT_FALSE(std::filesystem::exists("PWNED"));
}

TEST(ChildProcess, AProgramThatCannotStartIsAnExceptionNamingItAndWhy) {
  test::TempDir dir("child");
  try {
    runtime::start_child({dir / "no-such-program"});
    FAIL() << "started a program that does not exist";
  } catch (const std::runtime_error& e) {
    EXPECT_NE(std::string(e.what()).find("cannot execute " + dir / "no-such-program"), std::string::npos) << e.what();
    EXPECT_NE(std::string(e.what()).find("No such file"), std::string::npos) << e.what();
  }
  // No PATH search: a bare name is a relative path, not a command looked up in $PATH.
  EXPECT_THROW(runtime::start_child({"printf"}, {.working_directory = dir.path()}), std::runtime_error);
  EXPECT_THROW(runtime::start_child({"/bin/true"}, {.output_path = dir / "missing/out"}), std::runtime_error);
  try {
    runtime::start_child({"/bin/true"}, {.working_directory = dir / "missing"});
    FAIL() << "started in a directory that does not exist";
  } catch (const std::runtime_error& e) {
    EXPECT_NE(std::string(e.what()).find("working directory"), std::string::npos) << e.what();
  }
  EXPECT_THROW(runtime::start_child({}), std::runtime_error);
}

TEST(ChildProcess, ExitCodesAndSignalsAreReported) {
  EXPECT_EQ(runtime::run_child({"/bin/true"}), 0);
  EXPECT_EQ(runtime::run_child({"/bin/false"}), 1);
  const pid_t p = runtime::start_child({"/bin/sleep", "30"});
  ASSERT_GT(p, 0);
  kill(p, SIGKILL);
  EXPECT_EQ(runtime::wait_child(p), 128 + SIGKILL);
  EXPECT_EQ(runtime::wait_child(p), -1);  // already reaped
}

TEST(ChildProcess, EnvironmentEntriesAreAddedOrReplacedAndTheWorkingDirectorySet) {
  test::TempDir dir("child");
  setenv("CSC_CHILD_TEST_A", "parent", 1);
  runtime::ChildOptions o;
  o.output_path = dir / "env";
  o.environment = {"CSC_CHILD_TEST_A=child", "CSC_CHILD_TEST_B=x=y; $(z)"};
  ASSERT_EQ(runtime::run_child({"/usr/bin/env", "-0"}, o), 0);
  const auto env = fields(test::text_of(dir / "env"));
  EXPECT_EQ(std::count(env.begin(), env.end(), "CSC_CHILD_TEST_A=child"), 1);
  EXPECT_EQ(std::count(env.begin(), env.end(), "CSC_CHILD_TEST_A=parent"), 0);
  EXPECT_EQ(std::count(env.begin(), env.end(), "CSC_CHILD_TEST_B=x=y; $(z)"), 1);
  unsetenv("CSC_CHILD_TEST_A");

  o.output_path = dir / "pwd";
  o.working_directory = dir.path();
  ASSERT_EQ(runtime::run_child({"/bin/pwd", "-P"}, o), 0);
  EXPECT_EQ(test::text_of(dir / "pwd"), std::filesystem::canonical(dir.path()).string() + "\n");
}

TEST(ChildProcess, PathArgumentsNeverStartWithADash) {
  EXPECT_EQ(runtime::path_argument("/a/b"), "/a/b");
  const std::string p = runtime::path_argument("-rf");
  EXPECT_EQ(p.front(), '/');
  EXPECT_EQ(std::filesystem::path(p).filename(), "-rf");
  EXPECT_EQ(runtime::path_argument("./x/../y"), (std::filesystem::current_path() / "y").string());
}
