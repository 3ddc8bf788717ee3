// DDS-Security (network.security, scripts/security) on real trials, for Fast DDS and Cyclone DDS:
//  * a secured trial (3 processes) matches csc-sim and the same trial unsecured, and it really
//    is secured: the partition name, in clear text in an unsecured trial's endpoint discovery,
//    never appears on the wire (positive control: the unsecured run shows it);
//  * an intruder participant on the trial's domain and partition, without credentials, reads
//    0 samples and gets 0 of its injected samples to a node; the same intruder with credentials
//    made by scripts/security reads the trial and its samples reach the node (positive
//    control). Its samples carry the trial's fingerprint and shape but a NaN value, so a node
//    counts each one that reaches it (rejected_nonfinite) without the trial being disturbed;
//  * a node with a tampered (one byte changed after signing) or an expired permissions file
//    exits 2 before the trial starts, naming the file; with the intact file the same command
//    gets as far as waiting for its peers (positive control).
#include <gtest/gtest.h>
#include <sys/wait.h>
#include <yaml-cpp/yaml.h>

#include <chrono>
#include <cmath>
#include <filesystem>
#include <fstream>
#include <iterator>
#include <limits>
#include <thread>

#include "runtime/network_transport.hpp"
#include "runtime/recording.hpp"
#include "runtime/trial.hpp"
#include "support/security_yaml.hpp"
#include "support/dds_trial.hpp"
#include "support/packet_counter.hpp"
#include "support/process.hpp"
#include "support/reference.hpp"
#include "transport/clock.hpp"

using namespace csc;
using namespace std::chrono_literals;

namespace {

std::string exe(const std::string& name) { return test::binary_path("nodes/" + name); }

std::string read_text(const std::string& path) {
  std::ifstream in(path);
  return {std::istreambuf_iterator<char>(in), std::istreambuf_iterator<char>()};
}

/// The Ch 6 demo trial in a temporary directory, with credentials from scripts/security for
/// its nodes and an "intruder": secured.yaml (network.security with {node} paths, relative to
/// the file) and plain.yaml (the same trial unsecured).
struct SecuredTrial {
  test::TempDir dir;
  test::Isolation iso;
  std::string backend;
  std::string secured, plain;
  std::vector<std::string> sets;

  SecuredTrial(const std::string& tag, int salt, const std::string& b) : dir(tag), iso(salt), backend(b) {
    const auto made = test::run({"/bin/bash", test::source_path("scripts/security"), dir / "creds", "operator", "master",
                                 "slave", "intruder", "--domain", std::to_string(iso.domain)},
                                60s, dir / "security.out");
    if (made.exit_code != 0) throw std::runtime_error("scripts/security failed: " + made.output);
    const std::string base = read_text(test::source_path("config/ch6_omni.yaml")) + "\nnetwork:\n  backend: " + backend + "\n";
    plain = dir / "plain.yaml";
    secured = dir / "secured.yaml";
    std::ofstream(plain) << base;
    std::ofstream(secured) << base << test::kSecurityBlock;
    sets = iso.sets();
  }
};

const std::vector<std::string> kBackends = {"fastdds", "cyclonedds"};

/// Largest |x_s1(dds) − x_s1(sim)| over the run, and the final value of csc-sim's x_s1.
std::pair<double, double> deviation_from_sim(const std::string& dds_csv, const std::string& sim_csv, double until_s) {
  const auto d = runtime::read_recording(dds_csv);
  const auto s = runtime::read_recording(sim_csv);
  double worst = 0;
  for (double t = 0.0; t <= until_s; t += 0.01) worst = std::max(worst, std::abs(d.at("x_s1", t) - s.at("x_s1", t)));
  return {worst, std::abs(s.final_mean("x_s1", 0.5))};
}

}  // namespace

class DdsSecurity : public ::testing::TestWithParam<std::string> {};

TEST_P(DdsSecurity, SecuredTrialMatchesTheUnsecuredOneAndCsSimAndHidesItsDiscovery) {
  test::Leftovers guard;
  SecuredTrial st("dds-sec-trial-" + GetParam(), 11, GetParam());
  // start_delay_s 1.5 (default 0.5): the coordinator resends Start until the start; a secured
  // endpoint pair matches only after its crypto tokens are exchanged, and a node whose command
  // reader matched after the start joins the running trial late (its trajectory then differs
  // from csc-sim's). Seen once in ~8 runs with 0.5 s on Fast DDS (probable cause, not proven).
  const auto sets = test::cat(st.sets, {"--set", "trial.duration_s=3", "--set", "runtime.start_delay_s=1.5"});

  std::uint64_t clear_text[2] = {0, 0}, packets[2] = {0, 0};
  for (int secured = 1; secured >= 0; --secured) {
    const std::string out = st.dir / (secured ? "secured" : "plain");
    test::RtpsPacketCounter lo("lo", st.iso.domain, st.iso.partition);
    const auto launch = test::run(test::cat({exe("csc-launch"), secured ? st.secured : st.plain, "--output", out, "--no-live"}, sets),
                                  120s, out + ".launch.out");
    ASSERT_FALSE(launch.timed_out);
    ASSERT_EQ(launch.exit_code, 0) << launch.output;
    guard.expect_none();
    ASSERT_TRUE(lo.ok()) << "cannot open a raw socket on lo (needs root)";
    packets[secured] = lo.count();
    clear_text[secured] = lo.needle_count();
    // Every node's log names the security plugins (or does not, unsecured).
    for (const char* n : {"operator", "master", "slave"}) {
      const std::string log = read_text(out + "/" + n + ".log");
      EXPECT_EQ(log.find(" security=") != std::string::npos, secured == 1) << n << ":\n" << log;
      if (secured) EXPECT_NE(log.find("creds/" + std::string(n) + ".pem"), std::string::npos) << n << ": its own identity";
    }
  }
  std::printf("%s: RTPS packets secured %llu (partition in clear text: %llu), unsecured %llu (%llu)\n", GetParam().c_str(),
              static_cast<unsigned long long>(packets[1]), static_cast<unsigned long long>(clear_text[1]),
              static_cast<unsigned long long>(packets[0]), static_cast<unsigned long long>(clear_text[0]));
  EXPECT_GT(packets[1], 1000u);
  EXPECT_GT(clear_text[0], 0u) << "positive control: an unsecured trial announces its partition in clear text";
  EXPECT_EQ(clear_text[1], 0u) << "the secured trial's endpoint discovery must be encrypted";

  const auto sim = test::run(test::cat({exe("csc-sim"), st.plain, "--output", st.dir / "sim", "--no-plot"}, sets), 60s,
                             st.dir / "sim.out");
  ASSERT_EQ(sim.exit_code, 0) << sim.output;
  for (const char* run : {"secured", "plain"}) {
    const auto [worst, final_sim] = deviation_from_sim(st.dir / (std::string(run) + "/slave.csv"), st.dir / "sim/slave.csv", 2.9);
    std::printf("%s %s: x_s1 deviates from csc-sim by at most %.3g rad (%.3f %% of %.4g)\n", GetParam().c_str(), run, worst,
                100 * worst / final_sim, final_sim);
    ASSERT_GT(final_sim, 0.01);
    EXPECT_LE(worst, 0.02 * final_sim) << run << ": " << read_text(st.dir / (std::string(run) + ".launch.out"))
                                       << read_text(st.dir / (std::string(run) + "/slave.summary.yaml"));
    // (the tolerance of DdsTrial.ThreeProcessesOverFastDdsMatchTheOfflineSimulation)
  }
}

TEST_P(DdsSecurity, IntruderWithoutCredentialsReadsAndInjectsNothingWithCredentialsItDoes) {
  test::Leftovers guard;
  SecuredTrial st("dds-sec-intruder-" + GetParam(), 12, GetParam());
  const auto sets = test::cat(st.sets, {"--set", "trial.duration_s=5"});
  std::vector<std::string> overrides;
  for (std::size_t i = 1; i < sets.size(); i += 2) overrides.push_back(sets[i]);
  const auto trial = runtime::load_trial(st.secured, overrides);
  const auto& slave = trial->node("slave")->spec;
  const auto& master = trial->node("master")->spec;
  // What the slave reads from the master (the intruder spoofs it) and what the slave writes.
  const runtime::InputPortSpec* spoofed = nullptr;
  for (const auto& in : slave.inputs)
    if (in.peer == "master" && in.kind == transport::StreamKind::Composite) spoofed = &in;
  const runtime::OutputPortSpec* overheard = nullptr;
  for (const auto& out : slave.outputs)
    if (out.kind == transport::StreamKind::Composite) overheard = &out;
  ASSERT_TRUE(spoofed && overheard);

  for (const bool credentials : {false, true}) {
    SCOPED_TRACE(credentials ? "intruder with credentials" : "intruder without credentials");
    const std::string out = st.dir / (credentials ? "with" : "without");
    transport::NetworkSettings net = trial->network_for("intruder");
    if (!credentials) net.security = {};
    auto tr = runtime::make_network_transport(net, "csc-intruder", false);
    auto sub = tr->make_subscriber({overheard->topic, transport::StreamKind::Composite, "intruder", 99, 4096, "slave"});
    auto pub = tr->make_publisher({spoofed->topic, transport::StreamKind::Composite, "master", master.index});

    const pid_t launch = test::spawn_tagged(test::cat({exe("csc-launch"), st.secured, "--output", out, "--no-live"}, sets),
                                            out + ".launch.out");
    std::uint64_t read = 0, sent = 0;
    int code = -1;
    transport::Sample s;
    s.h.fingerprint = trial->fingerprint;  // what a node of this trial accepts ...
    s.h.source = master.index;
    s.h.incarnation = 42;
    s.n = static_cast<std::uint16_t>(spoofed->width);
    for (int i = 0; i < s.n; ++i) s.v[i] = std::numeric_limits<double>::quiet_NaN();  // ... but counts and drops
    const auto deadline = std::chrono::steady_clock::now() + 120s;
    while (std::chrono::steady_clock::now() < deadline) {
      int st_ = 0;
      if (waitpid(launch, &st_, WNOHANG) == launch) {
        code = WIFEXITED(st_) ? WEXITSTATUS(st_) : 128 + WTERMSIG(st_);
        break;
      }
      s.h.seq = sent;
      s.h.stamp_ns = transport::monotonic_ns();
      if (pub->publish(s)) ++sent;
      for (transport::Sample r; sub->pop(r);) ++read;
      std::this_thread::sleep_for(2ms);
    }
    if (code == -1) test::wait_or_kill(launch, 1s);
    sub.reset();
    pub.reset();
    tr.reset();
    ASSERT_EQ(code, 0) << read_text(out + ".launch.out");
    guard.expect_none();

    const YAML::Node sum = YAML::LoadFile(out + "/slave.summary.yaml");
    const YAML::Node in = sum["inputs"][spoofed->name];
    const auto reached = in["rejected_nonfinite"].as<std::uint64_t>() + in["rejected_fingerprint"].as<std::uint64_t>() +
                         in["rejected_shape"].as<std::uint64_t>();
    std::printf("%s, intruder %s credentials: sent %llu, read %llu of the slave's samples; %llu reached the slave "
                "(which received %llu)\n",
                GetParam().c_str(), credentials ? "with" : "without", static_cast<unsigned long long>(sent),
                static_cast<unsigned long long>(read), static_cast<unsigned long long>(reached),
                static_cast<unsigned long long>(in["received"].as<std::uint64_t>()));
    EXPECT_GT(sum["loop"]["ticks"].as<std::uint64_t>(), 4000u) << "the trial ran";
    EXPECT_GT(sent, 1000u);
    if (credentials) {
      EXPECT_GT(read, 1000u) << "positive control: with credentials the intruder reads the trial";
      EXPECT_GT(in["rejected_nonfinite"].as<std::uint64_t>(), 100u) << "positive control: its samples reach the slave";
    } else {
      EXPECT_EQ(read, 0u);
      EXPECT_EQ(reached, 0u);
    }
  }
}

TEST_P(DdsSecurity, TamperedOrExpiredPermissionsStopTheNodeBeforeTheTrial) {
  test::Leftovers guard;
  SecuredTrial st("dds-sec-refused-" + GetParam(), 13, GetParam());
  // A tampered copy: one byte of the signed document changed (the subject's CN).
  const std::string good = st.dir / "creds/slave.permissions.p7s", tampered = st.dir / "tampered.p7s";
  std::string p7s = read_text(good);
  const auto at = p7s.find("CN=slave");
  ASSERT_NE(at, std::string::npos);
  p7s[at + 3] = 'S';
  std::ofstream(tampered, std::ios::binary) << p7s;
  // An expired one: scripts/security --expired, same CA.
  const auto made = test::run({"/bin/bash", test::source_path("scripts/security"), st.dir / "creds", "slave", "--expired",
                               "--no-launcher", "--domain", std::to_string(st.iso.domain)},
                              60s, st.dir / "expired.out");
  ASSERT_EQ(made.exit_code, 0) << made.output;
  const std::string expired = st.dir / "expired.p7s";
  std::filesystem::rename(good, expired);
  const auto remade = test::run({"/bin/bash", test::source_path("scripts/security"), st.dir / "creds", "slave", "--no-launcher",
                                 "--domain", std::to_string(st.iso.domain)},
                                60s, st.dir / "remade.out");
  ASSERT_EQ(remade.exit_code, 0) << remade.output;

  for (const auto& [what, file] : {std::pair<std::string, std::string>{"tampered", tampered}, {"expired", expired}, {"intact", good}}) {
    const auto r = test::run(test::cat({exe("csc-slave"), st.secured, "--output", st.dir / what, "--set",
                                        "nodes.slave.network.security.permissions=" + file, "--set", "runtime.ready_timeout_s=2"},
                                       st.sets),
                             60s, st.dir / (what + ".out"));
    ASSERT_FALSE(r.timed_out) << what;
    guard.expect_none();
    if (what == "intact") {
      // Positive control: the same node with the intact file opens its participant and waits
      // for peers that never come (exit 4).
      EXPECT_EQ(r.exit_code, 4) << r.output;
      EXPECT_EQ(r.output.find("DDS-Security refused"), std::string::npos) << r.output;
      continue;
    }
    EXPECT_EQ(r.exit_code, 2) << what << ":\n" << r.output;
    EXPECT_NE(r.output.find("DDS-Security refused"), std::string::npos) << r.output;
    EXPECT_NE(r.output.find("permissions=" + file), std::string::npos) << "the message names the file:\n" << r.output;
    // ... and why: both stacks' checks find the broken signature or the past validity.
    EXPECT_NE(r.output.find(what == "tampered" ? "signature" : "expired"), std::string::npos) << r.output;
    EXPECT_FALSE(std::filesystem::exists(st.dir / (what + "/slave.csv"))) << "the trial must not have started";
  }
}

INSTANTIATE_TEST_SUITE_P(Backends, DdsSecurity, ::testing::ValuesIn(kBackends),
                         [](const ::testing::TestParamInfo<std::string>& i) {
                           return i.param == "fastdds" ? std::string("FastDds") : std::string("CycloneDds");
                         });
