// A bad trial file is refused with file, line, key and what was expected — by the loader and
// by the command-line tools (exit code 2, nothing started, nothing written).
#include <gtest/gtest.h>

#include <filesystem>
#include <fstream>
#include <regex>

#include "runtime/link_budget.hpp"
#include "runtime/trial.hpp"
#include "transport/dds/wan_profile.hpp"
#include "support/process.hpp"
#include "support/reference.hpp"

using namespace csc;
using namespace std::chrono_literals;

namespace {

std::string base_text() {
  std::ifstream in(test::source_path("config/ch6_nodelay.yaml"));
  return std::string(std::istreambuf_iterator<char>(in), std::istreambuf_iterator<char>());
}

// Replaces the first occurrence of `from` in `s`.
std::string edit_text(std::string s, const std::string& from, const std::string& to) {
  const auto at = s.find(from);
  if (at == std::string::npos) throw std::runtime_error("edit: '" + from + "' not in the trial text");
  return s.replace(at, from.size(), to);
}
// Replaces the first occurrence of `from` in the base trial.
std::string edit(const std::string& from, const std::string& to) { return edit_text(base_text(), from, to); }

int line_of(const std::string& text, const std::string& needle) {
  const auto at = text.find(needle);
  return at == std::string::npos ? -1 : 1 + static_cast<int>(std::count(text.begin(), text.begin() + static_cast<long>(at), '\n'));
}

struct BadCase {
  const char* name;
  std::string text;
  std::string key;      // expected key path in the error
  std::string marker;   // text on the line the error must name ("" = no line check)
  std::string problem;  // fragment of the expected explanation
};

std::vector<BadCase> bad_cases() {
  return {
      {"unknown_top_key", base_text() + "desing: {p: 2}\n", "desing", "desing:", "unknown key"},
      {"unknown_nested_key", edit("  q: 6\n", "  q: 6\n  qq: 7\n"), "design.qq", "qq: 7", "expected one of"},
      {"duplicate_key", edit("  q: 6\n", "  q: 6\n  q: 7\n"), "design.q", "q: 7", "duplicate key"},
      {"wrong_type", edit("  q: 6\n", "  q: fast\n"), "design.q", "q: fast", "expected a finite number"},
      {"not_finite", edit("  T_s: 0\n", "  T_s: .nan\n"), "design.T_s", "T_s: .nan", "not finite"},
      {"negative_delay", edit("  T_s: 0\n", "  T_s: -0.1\n"), "design.T_s", "T_s: -0.1", "[0, 10]"},
      {"missing_key", edit("  q: 6\n", ""), "design.q", "", "missing"},
      {"pole_not_positive", edit("  q: 6\n", "  q: 0\n"), "design.q", "q: 0", "(0, 100000]"},
      {"zero_input_gain", edit("b: 0.2656}", "b: 0}"), "design.master.b", "b: 0}", "must not be 0"},
      {"unknown_device", edit("type: linear_joint_sim, plant: nominal}", "type: phantom, plant: nominal}"),
       "nodes.master.device.type", "type: phantom", "linear_joint_sim"},
      {"unknown_architecture", edit("architecture: csc_bilateral", "architecture: csc_bilatteral"), "trial.architecture",
       "csc_bilatteral", "one of"},
      {"bad_link_delay", base_text() + "links:\n  master_to_slave: {delay: {type: constant, T_s: -1}}\n",
       "links.master_to_slave.delay.T_s", "T_s: -1}}", "[0, 60]"},
      {"unknown_link", base_text() + "links:\n  master_to_slavee: {delay: {type: constant, T_s: 0.1}}\n",
       "links.master_to_slavee", "master_to_slavee", "unknown key"},
      {"bad_yaml", edit("  q: 6\n", "  q: [6\n"), "", "", "invalid YAML"},
      {"bad_trial_id", edit("id: ch6_nodelay", "id: \"a b\""), "trial.id", "id: \"a b\"", "letters, digits"},
      {"missing_operator_force", edit("    force: {from: sensor}\n", ""), "nodes.operator.force", "", "missing"},
      // Nodes of one process share one DDS participant: same host, same network settings.
      {"process_with_other_network",
       edit_text(edit("  master:\n    device: {type: linear_joint_sim, plant: nominal}\n",
                      "  master:\n    process: both\n    device: {type: linear_joint_sim, plant: nominal}\n"),
                 "  slave:\n", "  slave:\n    process: both\n    network: {domain: 3}\n"),
       "nodes.slave.process", "process: both\n    network", "network settings of node master"},
      {"process_on_two_hosts",
       edit_text(edit("  master:\n    device: {type: linear_joint_sim, plant: nominal}\n",
                      "  master:\n    process: both\n    host: a\n    device: {type: linear_joint_sim, plant: nominal}\n"),
                 "  slave:\n", "  slave:\n    host: b\n    process: both\n"),
       "nodes.slave.process", "process: both\n    device:\n      type", "host of the other nodes"},
      {"bad_host_name", edit("  slave:\n", "  slave:\n    host: \"a b\"\n"), "nodes.slave.host", "host: \"a b\"", "letters"},
      {"bad_processes_mode", base_text() + "runtime: {processes: per_core}\n", "runtime.processes", "per_core", "per_host"},
  };
}

}  // namespace

TEST(TrialConfig, TheShippedScenariosLoad) {
  for (const char* f : {"config/ch6_nodelay.yaml", "config/ch6_delay.yaml", "config/ch6_omni.yaml", "config/ch6_qube.yaml",
                        "config/ch6_wall_mismatch.yaml"}) {
    auto t = runtime::load_trial(test::source_path(f), {});
    EXPECT_EQ(t->nodes.size(), 3u) << f;
    EXPECT_FALSE(t->report.truly_unstable) << f;
  }
}

TEST(TrialConfig, BadFilesNameFileLineAndKey) {
  test::TempDir dir("badcfg");
  for (const auto& c : bad_cases()) {
    const std::string path = dir / (std::string(c.name) + ".yaml");
    std::ofstream(path) << c.text;
    try {
      runtime::load_trial(path, {});
      ADD_FAILURE() << c.name << ": accepted";
    } catch (const config::ConfigError& e) {
      EXPECT_EQ(e.mark().source, path) << c.name << ": " << e.what();
      EXPECT_EQ(e.key(), c.key) << c.name << ": " << e.what();
      if (!c.marker.empty()) EXPECT_EQ(e.mark().line, line_of(c.text, c.marker)) << c.name << ": " << e.what();
      EXPECT_NE(std::string(e.what()).find(c.problem), std::string::npos) << c.name << ": " << e.what();
    }
  }
}

// Which nodes share a process: one each by default; per_host groups the nodes of each host that
// have equal network settings (a node on another DDS stack gets its own); `process:` names a
// group explicitly. Deployment only: the fingerprint does not change.
TEST(TrialConfig, NodesAreGroupedIntoProcesses) {
  const std::string f = test::source_path("config/ch6_nodelay.yaml");
  const auto names = [](const runtime::Trial& t) {
    std::vector<std::string> v;
    for (const auto& g : t.processes) {
      std::string s = g.name + "=";
      for (const auto& n : g.nodes) s += n + ",";
      v.push_back(s);
    }
    return v;
  };
  const auto one_each = runtime::load_trial(f, {});
  EXPECT_EQ(names(*one_each), (std::vector<std::string>{"operator=operator,", "master=master,", "slave=slave,"}));
  const auto per_host = runtime::load_trial(f, {"runtime.processes=per_host"});
  EXPECT_EQ(names(*per_host), (std::vector<std::string>{"host-local=operator,master,slave,"}));
  EXPECT_EQ(per_host->fingerprint, one_each->fingerprint);
  // Two hosts, and a Cyclone DDS node that cannot share the Fast DDS participant of its host.
  const auto two_hosts = runtime::load_trial(
      f, {"runtime.processes=per_host", "nodes.operator.host=a", "nodes.master.host=a", "nodes.slave.host=b",
          "nodes.operator.network.backend=cyclonedds"});
  EXPECT_EQ(names(*two_hosts), (std::vector<std::string>{"host-a=operator,", "host-a-2=master,", "host-b=slave,"}));
  EXPECT_EQ(two_hosts->hosts(), (std::vector<std::string>{"a", "b"}));
  const auto named = runtime::load_trial(f, {"nodes.operator.process=hand", "nodes.master.process=hand"});
  EXPECT_EQ(names(*named), (std::vector<std::string>{"hand=operator,master,", "slave=slave,"}));
}

TEST(TrialConfig, OverridesAreCheckedLikeTheFile) {
  const std::string f = test::source_path("config/ch6_nodelay.yaml");
  try {
    runtime::load_trial(f, {"design.p=abc"});
    ADD_FAILURE() << "accepted";
  } catch (const config::ConfigError& e) {
    EXPECT_EQ(e.mark().source, "--set design.p=abc");
    EXPECT_EQ(e.key(), "design.p");
  }
  EXPECT_THROW(runtime::load_trial(f, {"design.pp=2"}), config::ConfigError);  // unknown key
  auto t = runtime::load_trial(f, {"design.q=8"});
  EXPECT_NEAR(t->report.taylor_poles.size(), 4u, 0);
}

TEST(TrialConfig, FingerprintCoversControlNotDeployment) {
  const std::string f = test::source_path("config/ch6_omni.yaml");
  const auto base = runtime::load_trial(f, {})->fingerprint;
  EXPECT_EQ(runtime::load_trial(f, {"output.dir=/tmp/elsewhere", "network.domain=7", "runtime.priority=50"})->fingerprint, base);
  EXPECT_NE(runtime::load_trial(f, {"design.q=7"})->fingerprint, base);
  EXPECT_NE(runtime::load_trial(f, {"links.master_to_slave.delay.T_s=0.4"})->fingerprint, base);
  EXPECT_NE(runtime::load_trial(f, {"trial.rate_hz=500"})->fingerprint, base);
}

TEST(TrialConfig, ToolsExitWithCode2AndWriteNothing) {
  test::TempDir dir("badcli");
  const std::string path = dir / "bad.yaml";
  const std::string text = edit("  q: 6\n", "  q: 6\n  q: 7\n");
  std::ofstream(path) << text;
  const std::string expect = path + ":" + std::to_string(line_of(text, "q: 7")) + ":";
  for (const char* tool : {"csc-sim", "csc-launch", "csc-master"}) {
    const std::string out = dir / (std::string("out-") + tool);
    const auto r = test::run({test::binary_path(std::string("nodes/") + tool), path, "--output", out}, 30s, dir / "log.txt");
    EXPECT_EQ(r.exit_code, 2) << tool << ": " << r.output;
    EXPECT_NE(r.output.find(expect), std::string::npos) << tool << ": " << r.output;
    EXPECT_NE(r.output.find("key 'design.q'"), std::string::npos) << tool << ": " << r.output;
    EXPECT_FALSE(std::filesystem::exists(out)) << tool << " wrote " << out;
  }
  // csc-design has no --output: check it separately with its own arguments.
  const auto r = test::run({test::binary_path("nodes/csc-design"), path}, 30s, dir / "log2.txt");
  EXPECT_EQ(r.exit_code, 2);
  EXPECT_NE(r.output.find(expect), std::string::npos) << r.output;
  const auto ok = test::run({test::binary_path("nodes/csc-design"), test::source_path("config/ch6_delay.yaml"), "--format", "yaml"},
                            30s, dir / "log3.txt");
  ASSERT_EQ(ok.exit_code, 0) << ok.output;
  const YAML::Node y = YAML::Load(ok.output);
  EXPECT_NEAR(y["gains"]["k_m"].as<double>(), -26.268, 1e-3 * 26.268);
  EXPECT_EQ(y["delayed_verdict"].as<std::string>(), "stable");
}

// The design's delay assumption is checked by default (a warning), a map sets what a trip does,
// `off` is the explicit opt-out; stale samples are discarded beyond 50 ms unless set otherwise;
// the UDP receive buffer is 64 KiB unless set otherwise.
TEST(TrialConfig, TheDelayCheckIsOnByDefaultAndOffOnlyWhenSaid) {
  const std::string f = test::source_path("config/ch6_delay.yaml");
  auto d = runtime::load_trial(f, {});
  EXPECT_EQ(d->safety.delay_band_ns, 10'000'000);
  EXPECT_TRUE(d->safety.delay_warn_only);
  EXPECT_FALSE(d->safety.redesign);
  EXPECT_EQ(d->safety.max_latency_ns, 50'000'000);
  EXPECT_EQ(d->network.receive_buffer_bytes, 64u * 1024u);
  for (const auto& n : d->nodes) EXPECT_TRUE(n.spec.safety.delay_warn_only);
  auto off = runtime::load_trial(f, {"safety.delay_guard=off", "safety.max_latency_s=0", "network.receive_buffer_kb=0"});
  EXPECT_EQ(off->safety.delay_band_ns, 0);
  EXPECT_FALSE(off->safety.delay_warn_only);
  EXPECT_EQ(off->safety.max_latency_ns, 0);
  EXPECT_EQ(off->network.receive_buffer_bytes, 0u);
  auto guard = runtime::load_trial(f, {"safety.delay_guard={band_s: 0.05}"});
  EXPECT_EQ(guard->safety.delay_band_ns, 50'000'000);
  EXPECT_FALSE(guard->safety.delay_warn_only) << "a configured guard keeps its safe-state action";
  auto warn = runtime::load_trial(f, {"safety.delay_guard={band_s: 0.02, action: warn}"});
  EXPECT_TRUE(warn->safety.delay_warn_only);
  EXPECT_NE(d->fingerprint, off->fingerprint) << "the check is part of the trial's safety settings";
  try {
    runtime::load_trial(f, {"network.receive_buffer_kb=16"});
    FAIL() << "a receive buffer below Fast DDS's largest message was accepted";
  } catch (const config::ConfigError& e) {
    EXPECT_NE(std::string(e.what()).find("network.receive_buffer_kb"), std::string::npos) << e.what();
  }
}

// network.profile: wan (config/ch6_two_sites.yaml): each site's settings, one process per site,
// the discovery server at site a; what cannot run is refused at its key.
TEST(TrialConfig, WanProfileReadsEachSiteAndRefusesWhatCannotRun) {
  const std::string f = test::source_path("config/ch6_two_sites.yaml");
  const auto t = runtime::load_trial(f, {});
  const auto& m = t->node("master")->network;
  const auto& s = t->node("slave")->network;
  EXPECT_EQ(m.profile, transport::NetworkProfile::Wan);
  EXPECT_EQ(m.wan.public_address, "198.51.100.10");
  EXPECT_EQ(m.wan.listen_port, 7410u);
  EXPECT_TRUE(m.wan.serve_discovery);
  EXPECT_EQ(t->node("operator")->network.wan, m.wan);
  EXPECT_FALSE(s.wan.serve_discovery);
  EXPECT_EQ(s.wan.server_address, "198.51.100.10");
  EXPECT_EQ(s.wan.server_port, 7410u);
  // The client names the server by the locator the server announces (its first interface and
  // public address), not only the address it reaches it at: one TCP sender resource, not one
  // per form of the locator (each of which sent every message again).
  EXPECT_EQ(s.wan.server_lan_address, "192.168.10.20");
  EXPECT_EQ(s.wan.server_wan_address, "198.51.100.10");
  EXPECT_TRUE(m.wan.server_lan_address.empty());
  // A client reaching the server at another address than the one it announces keeps its own.
  const auto other = runtime::load_trial(f, {"nodes.slave.network.wan.discovery_server.address=198.51.100.99"});
  EXPECT_TRUE(other->node("slave")->network.wan.server_lan_address.empty());
  ASSERT_EQ(t->processes.size(), 2u);  // one per site: one forwarded port each
  EXPECT_EQ(t->processes[0].nodes, (std::vector<std::string>{"operator", "master"}));

  // The launcher at the serving site reaches the server on its LAN address; the other site's
  // launcher as configured; both listen on a port of their own, not the forwarded one.
  const auto la = transport::dds::wan_client_settings(m, 40001);
  EXPECT_FALSE(la.wan.serve_discovery);
  EXPECT_EQ(la.wan.server_address, "192.168.10.20");
  EXPECT_EQ(la.wan.server_port, 7410u);
  EXPECT_EQ(la.wan.listen_port, 40001u);
  EXPECT_EQ(la.wan.server_lan_address, "192.168.10.20");
  EXPECT_EQ(la.wan.server_wan_address, "198.51.100.10");
  const auto lb = transport::dds::wan_client_settings(s, 40002);
  EXPECT_EQ(lb.wan.server_address, "198.51.100.10");
  EXPECT_EQ(lb.wan.listen_port, 40002u);

  const auto refused = [&](const std::vector<std::string>& sets, const std::string& key, const std::string& message) {
    try {
      runtime::load_trial(f, sets);
      ADD_FAILURE() << "accepted: " << sets.front();
    } catch (const config::ConfigError& e) {
      EXPECT_EQ(e.key(), key) << e.what();
      EXPECT_NE(std::string(e.what()).find(message), std::string::npos) << e.what();
    }
  };
  refused({"nodes.slave.network.backend=cyclonedds"}, "nodes.slave.network.backend", "profile wan runs on fastdds only");
  refused({"runtime.processes=per_node"}, "nodes.master.host", "already listens on port 7410");
  refused({"nodes.slave.network.wan.serve_discovery=true"}, "nodes.slave.network.wan.discovery_server",
          "expected no discovery_server on the site that serves discovery");
  refused({"nodes.slave.network.wan.public_address=lab-b"}, "nodes.slave.network.wan.public_address",
          "expected a dotted IPv4 address");
  refused({"nodes.slave.network.wan.discovery_server.port=0"}, "nodes.slave.network.wan.discovery_server.port", "");
  refused({"nodes.slave.network.peers=[10.1.1.1]"}, "nodes.slave.network.peers", "expected no peers with profile wan");
  // csc-sim runs the same file without a network.
  EXPECT_NO_THROW(runtime::load_trial(f, {"network.backend=inprocess", "nodes.operator.network.backend=inprocess",
                                          "nodes.master.network.backend=inprocess", "nodes.slave.network.backend=inprocess"}));
}

// The bandwidth budget (runtime/link_budget.hpp) of config/ch6_two_sites.yaml: the streams that
// cross between the two processes, each at the trial's rate or network.wan.send_rate_hz, summed
// per site against its uplink; the wire size grows with the values a sample carries and with
// the transport (TCP's headers over UDP's).
TEST(TrialConfig, LinkBudgetSumsEachSitesStreamsAgainstItsUplink) {
  const std::string f = test::source_path("config/ch6_two_sites.yaml");
  auto t = runtime::load_trial(f, {});
  const auto b = runtime::link_budget(*t);
  ASSERT_EQ(b.links.size(), 3u);  // master_composite, master_force to the slave; slave_composite to the master
  ASSERT_EQ(b.sites.size(), 2u);
  double a_need = 0;
  for (const auto& l : b.links) {
    EXPECT_DOUBLE_EQ(l.rate_hz, 1000.0);
    EXPECT_NE(l.from_host, l.to_host);
    if (l.from_host == "a") a_need += l.kbit_s();
  }
  EXPECT_EQ(b.sites[0].host, "a");
  EXPECT_DOUBLE_EQ(b.sites[0].need_kbit_s, a_need);
  EXPECT_DOUBLE_EQ(b.sites[0].uplink_kbit_s, 10000.0);
  EXPECT_FALSE(b.sites[0].over());

  std::vector<std::string> sets;
  for (const char* n : {"operator", "master", "slave"}) {
    sets.push_back(std::string("nodes.") + n + ".network.wan.send_rate_hz=100");
    sets.push_back(std::string("nodes.") + n + ".network.wan.uplink_kbit_s=300");
  }
  auto slow = runtime::load_trial(f, sets);
  const auto bs = runtime::link_budget(*slow);
  EXPECT_NEAR(bs.sites[0].need_kbit_s, a_need / 10, 1e-9);
  EXPECT_TRUE(bs.sites[0].over());    // site a: two streams at 100 Hz, about 450 kbit/s
  EXPECT_FALSE(bs.sites[1].over());   // site b: one, about 230 kbit/s

  transport::NetworkSettings lan;
  transport::NetworkSettings wan;
  wan.profile = transport::NetworkProfile::Wan;
  const auto small = runtime::wire_size(transport::StreamKind::Composite, "slave", 1, 0, lan);
  const auto big = runtime::wire_size(transport::StreamKind::Composite, "slave", 16, 32, lan);
  EXPECT_GE(big.payload - small.payload, 47u * 8u);  // 47 more doubles, CDR aligns them to 8
  EXPECT_LE(big.payload - small.payload, 47u * 8u + 8u);
  EXPECT_GT(runtime::wire_size(transport::StreamKind::Composite, "slave", 1, 0, wan).total(), small.total());
  EXPECT_EQ(runtime::wire_size(transport::StreamKind::Force, "slave", 1, 0, lan).payload % 4, 0u);
}
