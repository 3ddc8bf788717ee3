// Hostile text through every file the tools write, injected where such text really comes from:
//  * paths (the trial file's own path, output.dir) and a trial string that is echoed (a
//    10 kB network.partition given with --set, written back into csc-tune's tuned file and
//    report): csc-sim --json, csc-compare's compare.yaml, csc-tune's tuned file and report,
//    csc-design --format yaml; each file is parsed by another implementation (Python's json and
//    PyYAML) and by ours, and the strings read back are the originals (bytes that are not
//    UTF-8: U+FFFD each, the documented form);
//  * a peer on the trial's DDS domain (this test, a real participant) sending the status of a
//    remote node with a 10 kB message full of terminal escapes and an emergency stop whose
//    sender and reason hold them too, to csc-launch --host and its nodes, on both backends: the
//    launcher's terminal output and the nodes' logs hold no raw control byte, the status and
//    the stop are shown in their checked form (transport/text_checks.hpp), and the node
//    summaries and the --json file read back exactly that form.
#include <gtest/gtest.h>
#include <sys/wait.h>
#include <yaml-cpp/yaml.h>

#include <algorithm>
#include <chrono>
#include <filesystem>
#include <fstream>
#include <nlohmann/json.hpp>
#include <string>
#include <thread>
#include <vector>

#include "config/utf8.hpp"
#include "runtime/network_transport.hpp"
#include "runtime/trial.hpp"
#include "support/dds_trial.hpp"
#include "support/process.hpp"
#include "support/reference.hpp"
#include "transport/clock.hpp"
#include "transport/text_checks.hpp"

using namespace csc;
using namespace std::chrono_literals;
namespace fs = std::filesystem;
using Json = nlohmann::json;

namespace {

std::string exe(const std::string& name) { return test::binary_path("nodes/" + name); }

/// Text a path may hold: quotes, backslash, YAML indicators, non-ASCII and a byte that is not UTF-8.
const std::string kPathText = "q\"uote 'single' back\\slash a: b #hash - dash {brace} [sq] *star &amp !bang % \xC3\xA9t\xC3\xA9 \xFF";
/// ... and what only the trial file's own path may also hold: control characters.
const std::string kControls = " nl\nesc\x1b[2J bel\x07 del\x7f csi\xC2\x9B" "31m rlo\xE2\x80\xAE";

/// 10 kB of text with every kind of trouble in its first 256 bytes (the wire's bound).
std::string ten_kilobytes() {
  std::string s = "\x1b]0;owned\x07\x1b[2J\x1b[H\r\b\b\"q\" \\ a: b # c - d {e} [f] \xFF\xC2\x9B" "31m \xE2\x80\xAE txt \xC3\xA9 ";
  while (s.size() < 10000) s += "\x1b[31mred\x1b[0m\n";
  return s;
}

/// `path` (YAML or JSON) parsed by Python (PyYAML's safe_load, or json), as JSON.
Json parsed_by_python(const std::string& path, const std::string& tag) {
  const std::string script =
      "import json, sys, yaml\n"
      "with open(sys.argv[1], 'rb') as f:\n"
      "    data = f.read()\n"
      "doc = json.loads(data) if sys.argv[2] == 'json' else yaml.safe_load(data)\n"
      "sys.stdout.write(json.dumps(doc, ensure_ascii=True))\n";
  const auto r = test::run({"/usr/bin/python3", "-c", script, path, path.size() > 5 && path.substr(path.size() - 5) == ".json" ? "json" : "yaml"},
                           60s, path + "." + tag + ".python");
  EXPECT_EQ(r.exit_code, 0) << path << ": Python could not parse it:\n" << r.output;
  if (r.exit_code != 0) return nullptr;
  return Json::parse(r.output);
}

/// The whole file, bytes.
std::string bytes_of(const std::string& path) {
  std::ifstream f(path, std::ios::binary);
  return {std::istreambuf_iterator<char>(f), std::istreambuf_iterator<char>()};
}

/// The first raw control byte of `text` that a terminal would act on (C0 but '\n', DEL, C1 as
/// UTF-8, or a byte that is not UTF-8), as an offset; npos when there is none.
std::size_t first_raw_control(const std::string& text) {
  for (std::size_t i = 0; i < text.size();) {
    char32_t cp = 0;
    const std::size_t n = config::utf8_sequence(text, i, cp);
    if (n == 0 || (cp < 0x20 && cp != '\n') || (cp >= 0x7F && cp <= 0x9F) || cp == 0x202E) return i;
    i += n;
  }
  return std::string::npos;
}

/// ch6_nodelay for `duration_s`, output.dir `out` (absolute), written to `path`; `out` as a
/// single-quoted scalar, so that its byte that is not UTF-8 reaches the loader as it is.
void write_trial(const std::string& path, const std::string& out, double duration_s) {
  YAML::Node t = YAML::LoadFile(test::source_path("config/ch6_nodelay.yaml"));
  t["trial"]["duration_s"] = duration_s;
  t.remove("output");
  YAML::Emitter e;
  e << t;
  std::string quoted;
  for (char c : out) quoted += c == '\'' ? std::string("''") : std::string(1, c);
  fs::create_directories(fs::path(path).parent_path());
  std::ofstream(path, std::ios::binary) << e.c_str() << "\noutput:\n  dir: '" << quoted << "'\n";
}

/// The YAML double-quoted form of `s`, for a --set value.
std::string yaml_quoted(const std::string& s) {
  YAML::Emitter e;
  e << YAML::EscapeNonAscii << YAML::DoubleQuoted << s;
  return e.c_str();
}

}  // namespace

TEST(HostileTextFiles, EveryFileTheToolsWriteReadsBackThePathsAndTrialStringsItHolds) {
  test::TempDir sandbox("hostile-text");
  const std::string dir = sandbox / kPathText;
  const std::string trial = sandbox / (kPathText + kControls + "/trial.yaml");
  const std::string out = dir + "/out";
  write_trial(trial, out, 0.5);
  fs::create_directories(dir);
  const std::string partition = config::valid_utf8(ten_kilobytes());  // a YAML escape cannot hold a stray byte
  const std::string set_partition = "network.partition=" + yaml_quoted(partition);
  const std::string log = sandbox / "tool.log";

  const auto sim = test::run({exe("csc-sim"), trial, "--no-plot", "--json", dir + "/sim.json"}, 60s, log);
  ASSERT_EQ(sim.exit_code, 0) << sim.output;
  const auto cmp = test::run({exe("csc-compare"), trial, "--set-baseline", "design.p=3", "--output", dir + "/cmp", "--no-plot"}, 120s, log);
  ASSERT_EQ(cmp.exit_code, 0) << cmp.output;
  const auto tune = test::run({exe("csc-tune"), trial, "--param", "design.p=1.5:3", "--max-evals", "2", "--quiet", "--set", set_partition},
                              300s, log);
  ASSERT_EQ(tune.exit_code, 0) << tune.output;
  const std::string printed_report = tune.output.substr(0, tune.output.find("\nstart: "));
  EXPECT_EQ(first_raw_control(printed_report), std::string::npos) << "csc-tune prints its report";
  const auto design = test::run({exe("csc-design"), trial, "--format", "yaml"}, 60s, log);
  ASSERT_EQ(design.exit_code, 0) << design.output;
  std::ofstream(dir + "/design.yaml") << design.output;

  // What each file must give back: valid UTF-8 as it was, the byte 0xFF as U+FFFD.
  const std::string want_trial = config::valid_utf8(trial);
  for (const std::string f : {"/sim.json", "/cmp/compare.yaml", "/out/tuned.yaml", "/out/tuned.report.yaml", "/design.yaml"}) {
    SCOPED_TRACE(f);
    const std::string text = bytes_of(dir + f);
    ASSERT_FALSE(text.empty());
    for (char c : text) ASSERT_TRUE(c == '\n' || (c >= 0x20 && c < 0x7f)) << "the file is printable ASCII";
    const Json py = parsed_by_python(dir + f, "check");
    ASSERT_FALSE(py.is_null());
    if (f == "/sim.json") {
      EXPECT_EQ(py["output_dir"], config::valid_utf8(out + "/sim"));
      EXPECT_EQ(Json::parse(text)["output_dir"], py["output_dir"]) << "nlohmann reads the same";
    } else if (f == "/cmp/compare.yaml") {
      EXPECT_EQ(py["csc"]["file"], want_trial);
      EXPECT_EQ(YAML::Load(text)["baseline"]["file"].as<std::string>(), want_trial) << "yaml-cpp reads the same";
    } else if (f == "/out/tuned.yaml") {
      EXPECT_TRUE(py["network"]["partition"] == partition) << "PyYAML read a different partition";
      EXPECT_EQ(py["output"]["dir"], config::valid_utf8(out));
      // The loader reads the tuned trial as a trial, with the 10 kB string intact.
      const auto tuned = runtime::load_trial(dir + f, {});
      EXPECT_TRUE(tuned->network.partition == partition) << "the loader read " << tuned->network.partition.size() << " bytes";
    } else if (f == "/out/tuned.report.yaml") {
      EXPECT_EQ(py["tuning"]["trial"], want_trial);
      ASSERT_EQ(py["tuning"]["overrides"].size(), 1u);
      EXPECT_TRUE(py["tuning"]["overrides"][0] == set_partition) << "PyYAML read a different override";
      EXPECT_TRUE(YAML::Load(text)["tuning"]["overrides"][0].as<std::string>() == set_partition) << "so did yaml-cpp";
    } else {
      EXPECT_EQ(py["trial"], "ch6_nodelay");
    }
  }
}

namespace {

/// The sanitized forms of a hostile emergency stop as the nodes report it.
struct Stop {
  std::string from = "evil\x1b[31m\"from\" \\ - {x}: #\xFF\r";
  std::string reason = "why\x1b]0;title\x07 \xC2\x9B" "2J \xE2\x80\xAE 'q' \"dq\" a: b # c - d {e}\n\b\x7f";
  /// What a node's summary says: the stop straight from us, or relayed by another node first.
  std::vector<std::string> messages() const {
    const std::string f = transport::sanitize_text(from, transport::kMaxNodeNameBytes);
    const std::string r = transport::sanitize_text(reason, transport::kMaxTextBytes);
    std::vector<std::string> m;
    for (const std::string via : {"", ", relayed by master", ", relayed by operator"})
      m.push_back("emergency stop from " + f + " (" + r + via + ") before the start: device never driven");
    return m;
  }
};

}  // namespace

class HostilePeer : public ::testing::TestWithParam<std::string> {};

TEST_P(HostilePeer, PeerTextReachesTheTerminalLogsAndFilesOnlyChecked) {
  test::Leftovers guard;
  test::TempDir dir("hostile-peer-" + GetParam());
  const test::Isolation iso(GetParam() == "fastdds" ? 51 : 52);
  // Two hosts: this launcher runs a's operator and master; b's slave is shown from its status,
  // which the hostile peer sends (waiting, the trial's fingerprint: the nodes wait for it).
  const auto sets = test::cat(iso.sets(), {"--set", "network.backend=" + GetParam(), "--set", "nodes.operator.host=a",
                                           "--set", "nodes.master.host=a", "--set", "nodes.slave.host=b", "--set",
                                           "runtime.ready_timeout_s=60", "--set", "trial.duration_s=5"});
  const std::string trial_file = test::source_path("config/ch6_nodelay.yaml");
  std::vector<std::string> overrides;
  for (std::size_t i = 1; i < sets.size(); i += 2) overrides.push_back(sets[i]);
  const auto trial = runtime::load_trial(trial_file, overrides);

  auto tr = runtime::make_network_transport(trial->network, "csc-hostile", false);
  auto control = tr->make_control_channel("slave");
  transport::NodeStatus st;
  st.node = "slave";
  st.role = "slave";
  st.fingerprint = trial->fingerprint;
  st.incarnation = 7;
  st.state = transport::NodeState::Waiting;
  const std::string big = ten_kilobytes();
  st.message.assign(big.data(), big.size());
  const std::string shown = transport::sanitize_text(big.substr(0, 256), transport::kMaxTextBytes);
  const Stop stop;

  const std::string out = dir / "run", launch_out = dir / "launch.out";
  const pid_t launch = test::spawn_tagged(
      test::cat({exe("csc-launch"), trial_file, "--host", "a", "--output", out, "--json", dir / "launch.json"}, sets), launch_out);
  int code = -1;
  bool stop_sent = false;
  const auto t0 = std::chrono::steady_clock::now();
  while (std::chrono::steady_clock::now() - t0 < 90s) {
    int ws = 0;
    if (waitpid(launch, &ws, WNOHANG) == launch) {
      code = WIFEXITED(ws) ? WEXITSTATUS(ws) : 128 + WTERMSIG(ws);
      break;
    }
    st.stamp_ns = transport::monotonic_ns();
    control->publish_status(st);
    // Once the launcher has shown the remote status twice, the emergency stop (resent).
    std::size_t seen = 0;
    const std::string so_far = test::text_of(launch_out);
    for (std::size_t at = so_far.find(shown); at != std::string::npos; at = so_far.find(shown, at + 1)) ++seen;
    if (seen >= 2 || stop_sent || std::chrono::steady_clock::now() - t0 > 40s) {
      transport::TrialCommand c;
      c.from = stop.from;
      c.kind = transport::CommandKind::EmergencyStop;
      c.fingerprint = trial->fingerprint;
      c.stamp_ns = transport::monotonic_ns();
      c.reason = stop.reason;
      control->send_command(c);
      stop_sent = true;
    }
    std::this_thread::sleep_for(20ms);
  }
  if (code == -1) test::wait_or_kill(launch, 1s);
  control.reset();
  tr.reset();
  guard.expect_none();
  const std::string terminal = test::text_of(launch_out);
  ASSERT_TRUE(stop_sent) << terminal;
  EXPECT_EQ(code, 5) << terminal;

  // The terminal: the peer's text shown (live line and summary table), checked; no raw control byte.
  EXPECT_EQ(first_raw_control(terminal), std::string::npos) << "at byte " << first_raw_control(terminal) << ":\n" << terminal;
  EXPECT_NE(terminal.find(shown), std::string::npos) << "positive control: the remote status is shown\n" << terminal;
  EXPECT_NE(terminal.find("emergency stop from " + transport::sanitize_text(stop.from, 64)), std::string::npos) << terminal;
  for (const char* n : {"operator", "master"}) {
    SCOPED_TRACE(n);
    const std::string log = test::text_of(out + "/" + n + ".log");
    EXPECT_EQ(first_raw_control(log), std::string::npos) << log;
    // The summary, by PyYAML and by yaml-cpp: the checked message, exactly.
    const std::string summary = out + "/" + n + ".summary.yaml";
    const Json py = parsed_by_python(summary, "check");
    ASSERT_FALSE(py.is_null());
    const auto m = stop.messages();
    EXPECT_NE(std::find(m.begin(), m.end(), py["message"].get<std::string>()), m.end()) << py["message"] << "\n" << m[0];
    EXPECT_EQ(YAML::LoadFile(summary)["message"].as<std::string>(), py["message"].get<std::string>());
    EXPECT_EQ(py["exit_code"], 5);
  }
  // The launcher's JSON: the same messages, and the remote node's last status with its message.
  const Json j = parsed_by_python(dir / "launch.json", "check");
  ASSERT_FALSE(j.is_null());
  EXPECT_EQ(j["nodes"]["master"]["summary"]["message"], parsed_by_python(out + "/master.summary.yaml", "again")["message"]);
  const std::string remote = j["remote_nodes"]["slave"].get<std::string>();
  EXPECT_NE(remote.find("last status: waiting"), std::string::npos) << remote;
  EXPECT_NE(remote.find(shown), std::string::npos) << remote;
}

INSTANTIATE_TEST_SUITE_P(Backends, HostilePeer, ::testing::Values("fastdds", "cyclonedds"),
                         [](const ::testing::TestParamInfo<std::string>& i) {
                           return i.param == "fastdds" ? std::string("FastDds") : std::string("CycloneDds");
                         });
