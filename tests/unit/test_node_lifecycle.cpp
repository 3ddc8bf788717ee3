// The parts of a node process's node, each on its own over the in-process transport: the
// lifecycle's transitions, the peer table (readiness, a foreign trial, joining a running trial),
// the emergency stop relay (first wins, relayed, its message stands), the trial's commands (the
// first start wins, another trial's commands are ignored), the re-design coordinator (only the
// coordinator's plans count, a request becomes the coordinator's plan, every node applies it
// once) and the status publisher (10 Hz, the lifecycle's state and the node's message, a last
// status on stop).
#include <gtest/gtest.h>
#include <spdlog/sinks/null_sink.h>
#include <spdlog/spdlog.h>

#include <algorithm>
#include <chrono>
#include <map>
#include <mutex>
#include <thread>
#include <vector>

#include "runtime/clock.hpp"
#include "runtime/node_commands.hpp"
#include "runtime/node_lifecycle.hpp"
#include "runtime/node_process.hpp"
#include "runtime/peer_table.hpp"
#include "runtime/redesign_coordinator.hpp"
#include "runtime/status_publisher.hpp"
#include "runtime/trial.hpp"
#include "support/reference.hpp"
#include "transport/inprocess.hpp"

using namespace csc;
using runtime::NodeLifecycle;
using State = transport::NodeState;

namespace {

std::shared_ptr<spdlog::logger> quiet_log() {
  return std::make_shared<spdlog::logger>("test", std::make_shared<spdlog::sinks::null_sink_mt>());
}

transport::NodeStatus status_of(const std::string& node, std::uint64_t fp, State s, double trial_time_s = 0) {
  transport::NodeStatus st;
  st.node = node;
  st.fingerprint = fp;
  st.state = s;
  st.trial_time_s = trial_time_s;
  return st;
}

transport::TrialCommand command(const std::string& from, transport::CommandKind k, std::uint64_t fp) {
  transport::TrialCommand c;
  c.from = from;
  c.kind = k;
  c.fingerprint = fp;
  return c;
}

}  // namespace

TEST(NodeLifecycle, OnlyTheDrawnTransitionsHappen) {
  NodeLifecycle l;
  EXPECT_EQ(l.state(), State::Waiting);
  EXPECT_FALSE(l.faulted());    // not running
  EXPECT_FALSE(l.recovered());  // not in the safe state
  EXPECT_TRUE(l.peers_ready());
  EXPECT_EQ(l.state(), State::Ready);
  EXPECT_FALSE(l.peers_ready());  // once
  EXPECT_TRUE(l.started());
  EXPECT_EQ(l.state(), State::Running);
  EXPECT_FALSE(l.started());
  EXPECT_TRUE(l.faulted());
  EXPECT_EQ(l.state(), State::SafeStop);
  EXPECT_FALSE(l.faulted());
  EXPECT_TRUE(l.recovered());
  EXPECT_EQ(l.state(), State::Running);
  l.finished(runtime::kExitOk);
  EXPECT_EQ(l.state(), State::Done);
  EXPECT_FALSE(l.started());
  NodeLifecycle joining;  // a node joining a running trial goes from Waiting straight to Running
  EXPECT_TRUE(joining.started());
  joining.finished(runtime::kExitSafeStop);
  EXPECT_EQ(joining.state(), State::Failed);
  NodeLifecycle interrupted;
  interrupted.finished(runtime::kExitInterrupted);
  EXPECT_EQ(interrupted.state(), State::Done);
  EXPECT_STREQ(NodeLifecycle::name(State::SafeStop), "safe-stop");
}

TEST(PeerTable, ReadinessAForeignTrialAndJoiningARunningTrial) {
  transport::InProcessNetwork net;
  auto master = net.transport_for("master")->make_control_channel("master");
  auto slave = net.transport_for("slave")->make_control_channel("slave");
  auto op = net.transport_for("operator")->make_control_channel("operator");
  runtime::PeerTable peers("master", {"slave", "operator"}, 7);
  master->on_status([&](const transport::NodeStatus& s, std::int64_t at) { peers.on_status(s, at); });
  auto r = peers.readiness();
  EXPECT_EQ(r.missing, (std::vector<std::string>{"slave", "operator"}));
  EXPECT_FALSE(r.all_ready);
  slave->publish_status(status_of("slave", 7, State::Ready));
  op->publish_status(status_of("operator", 7, State::Waiting));
  r = peers.readiness();
  EXPECT_TRUE(r.missing.empty());
  EXPECT_FALSE(r.all_ready) << "the operator is not ready yet";
  op->publish_status(status_of("operator", 7, State::Ready));
  EXPECT_TRUE(peers.readiness().all_ready);
  master->publish_status(status_of("master", 99, State::Ready));  // our own: not a peer
  EXPECT_TRUE(peers.readiness().mismatch.empty());
  op->publish_status(status_of("operator", 8, State::Ready));
  r = peers.readiness();
  EXPECT_EQ(r.mismatch, "operator");
  EXPECT_EQ(r.mismatch_fingerprint, 8u);
  EXPECT_FALSE(r.all_ready);
  // A running trial: t0 = arrival − the peer's trial time (in-process: arrival = stamp).
  auto running = status_of("slave", 7, State::Running, 2.5);
  running.stamp_ns = 10'000'000'000;
  slave->publish_status(running);
  EXPECT_EQ(peers.running_trial_t0(20, 10'100'000'000), 10'000'000'000 - 2'500'000'000);
  EXPECT_EQ(peers.running_trial_t0(20, 12'000'000'000), 0) << "a status over 1 s old says nothing";
  EXPECT_EQ(peers.running_trial_t0(2.8, 10'100'000'000), 0) << "too close to the end to join";
}

TEST(EStopRelay, TheFirstEmergencyStopWinsIsRelayedAndItsMessageStands) {
  transport::InProcessNetwork net;
  auto launcher = net.transport_for("launcher")->make_control_channel("launcher");
  auto a_ch = net.transport_for("a")->make_control_channel("a");
  auto b_ch = net.transport_for("b")->make_control_channel("b");
  runtime::NodeMessage a_msg, b_msg;
  runtime::EStopRelay a("a", *a_ch, a_msg), b("b", *b_ch, b_msg);
  std::vector<transport::TrialCommand> seen_by_b;
  a_ch->on_command([&](const transport::TrialCommand& c, std::int64_t) { a.on_emergency_stop(c); });
  b_ch->on_command([&](const transport::TrialCommand& c, std::int64_t) { seen_by_b.push_back(c); });
  auto c = command("launcher", transport::CommandKind::EmergencyStop, 1);
  c.reason = "operator pressed the button";
  launcher->send_command(c);
  EXPECT_TRUE(a.stopped());
  EXPECT_EQ(a.by(), "launcher (operator pressed the button)");
  EXPECT_EQ(a_msg.get(), "emergency stop from launcher (operator pressed the button)");
  // b got the launcher's command and a's relay (in-process delivery is synchronous: the relay,
  // sent inside a's handler, arrives first).
  ASSERT_EQ(seen_by_b.size(), 2u);
  const auto relayed = std::find_if(seen_by_b.begin(), seen_by_b.end(),
                                    [](const auto& x) { return x.reason == "operator pressed the button, relayed by a"; });
  ASSERT_NE(relayed, seen_by_b.end());
  EXPECT_EQ(relayed->from, "launcher");
  EXPECT_FALSE(b.stopped()) << "b's relay was not asked";
  EXPECT_TRUE(b.on_emergency_stop(*relayed));
  EXPECT_FALSE(b.on_emergency_stop(seen_by_b[0])) << "taken already";
  a_msg.set("a later warning");
  EXPECT_EQ(a_msg.get(), "emergency stop from launcher (operator pressed the button)") << "the stop's message stands";
  seen_by_b.clear();
  launcher->send_command(c);  // a second stop: a does not relay again
  EXPECT_EQ(seen_by_b.size(), 1u);
}

TEST(NodeCommands, TheFirstStartWinsAndAnotherTrialsCommandsAreIgnored) {
  auto trial = runtime::load_trial(test::source_path("config/ch6_delay.yaml"), {});
  transport::InProcessNetwork net;
  auto ch = net.transport_for("slave")->make_control_channel("slave");
  runtime::NodeMessage msg;
  runtime::TrialNode& slave = *trial->node("slave");
  runtime::NodeRuntime rt(slave.spec, *slave.device, *slave.law, *net.transport_for("slave"));
  runtime::EStopRelay estop("slave", *ch, msg);
  runtime::RedesignCoordinator redesign(*trial, slave, rt, *ch, quiet_log(), msg);
  runtime::NodeCommands cmds(trial->fingerprint, estop, redesign);
  auto start = command("master", transport::CommandKind::Start, trial->fingerprint);
  start.start_delay_ns = 500;
  cmds.on_command(command("master", transport::CommandKind::Start, trial->fingerprint + 1), 1000);
  EXPECT_EQ(cmds.start_at_ns(), 0) << "another trial's start";
  cmds.on_command(start, 1000);
  EXPECT_EQ(cmds.start_at_ns(), 1500);
  cmds.on_command(start, 9000);
  EXPECT_EQ(cmds.start_at_ns(), 1500) << "resent starts change nothing";
  EXPECT_FALSE(cmds.propose_start(7));
  EXPECT_FALSE(cmds.stop_requested());
  cmds.on_command(command("launcher", transport::CommandKind::Stop, trial->fingerprint), 2000);
  EXPECT_TRUE(cmds.stop_requested());
  EXPECT_FALSE(estop.stopped());
  cmds.on_command(command("launcher", static_cast<transport::CommandKind>(42), trial->fingerprint), 3000);
  EXPECT_TRUE(estop.stopped()) << "a kind this node does not know stops it: fail safe";
}

TEST(RedesignCoordinator, OnlyTheCoordinatorsPlansCountAndARequestBecomesItsPlan) {
  auto trial = runtime::load_trial(test::source_path("config/ch6_delay.yaml"),
                                   {"safety.delay_guard={band_s: 0.05, action: redesign}"});
  ASSERT_EQ(trial->coordinator(), "master");
  transport::InProcessNetwork net;
  struct Node {
    std::unique_ptr<transport::Transport> tr;
    std::unique_ptr<transport::ControlChannel> ch;
    std::unique_ptr<runtime::NodeRuntime> rt;
    runtime::NodeMessage msg;
    std::unique_ptr<runtime::RedesignCoordinator> coord;
  };
  std::map<std::string, Node> nodes;
  for (const char* name : {"master", "slave"}) {
    Node& n = nodes[name];
    runtime::TrialNode& tn = *trial->node(name);
    n.tr = net.transport_for(name);
    n.ch = n.tr->make_control_channel(name);
    n.rt = std::make_unique<runtime::NodeRuntime>(tn.spec, *tn.device, *tn.law, *n.tr);
    n.coord = std::make_unique<runtime::RedesignCoordinator>(*trial, tn, *n.rt, *n.ch, quiet_log(), n.msg);
    n.ch->on_command([c = n.coord.get()](const transport::TrialCommand& cmd, std::int64_t) { c->on_command(cmd); });
  }
  EXPECT_TRUE(nodes["master"].coord->coordinates());
  EXPECT_FALSE(nodes["slave"].coord->coordinates());
  const std::int64_t t0 = runtime::monotonic_ns();
  for (auto& [name, n] : nodes) n.rt->start(t0);
  auto plan = command("slave", transport::CommandKind::Redesign, trial->fingerprint);
  plan.stamp_ns = 2'000'000'000;  // a plan: switch at trial time 2 s
  plan.start_delay_ns = 600'000'000;
  nodes["slave"].ch->send_command(plan);  // from the slave: not the coordinator
  nodes["master"].coord->step(t0);
  EXPECT_FALSE(nodes["master"].rt->redesign_pending()) << "a plan of a node that does not coordinate";
  // The slave's request (switch time 0) at the coordinator becomes the plan, broadcast on step.
  auto request = plan;
  request.stamp_ns = 0;
  request.reason = "measured by slave";
  nodes["slave"].ch->send_command(request);
  nodes["master"].coord->step(t0);
  EXPECT_TRUE(nodes["master"].rt->redesign_pending());
  nodes["slave"].coord->step(t0);  // takes the coordinator's broadcast
  EXPECT_TRUE(nodes["slave"].rt->redesign_pending());
  EXPECT_EQ(nodes["slave"].msg.get(), "") << "a design for 0.6 s exists: no error message";
}

TEST(StatusPublisher, PublishesTheStateAndMessageAtTenHertzAndALastStatusOnStop) {
  auto trial = runtime::load_trial(test::source_path("config/ch6_delay.yaml"), {});
  transport::InProcessNetwork net;
  runtime::TrialNode& slave = *trial->node("slave");
  auto tr = net.transport_for("slave");
  auto ch = tr->make_control_channel("slave");
  auto listener = net.transport_for("launcher")->make_control_channel("launcher");
  runtime::NodeRuntime rt(slave.spec, *slave.device, *slave.law, *tr);
  runtime::NodeLifecycle life;
  runtime::NodeMessage msg;
  msg.set("hello from the slave");
  std::mutex mu;
  std::vector<transport::NodeStatus> seen;
  listener->on_status([&](const transport::NodeStatus& s, std::int64_t) {
    std::lock_guard<std::mutex> l(mu);
    seen.push_back(s);
  });
  int periods = 0;
  runtime::StatusPublisher pub(*trial, slave, rt, *ch, life, msg, [&](std::int64_t) { ++periods; });
  pub.start();
  std::this_thread::sleep_for(std::chrono::milliseconds(350));
  life.peers_ready();
  std::this_thread::sleep_for(std::chrono::milliseconds(200));
  life.finished(runtime::kExitOk);
  pub.stop();
  std::lock_guard<std::mutex> l(mu);
  ASSERT_GE(seen.size(), 3u) << "a busy VM may delay a period, never add one";
  EXPECT_LE(seen.size(), 9u) << "about ten a second";
  EXPECT_EQ(periods + 1, static_cast<int>(seen.size())) << "each period, plus the last status";
  EXPECT_EQ(seen.front().state, State::Waiting);
  EXPECT_EQ(seen.front().node, "slave");
  EXPECT_EQ(seen.front().fingerprint, trial->fingerprint);
  EXPECT_EQ(seen.front().message, "hello from the slave");
  EXPECT_EQ(seen.back().state, State::Done);
  EXPECT_NE(std::find_if(seen.begin(), seen.end(), [](const auto& s) { return s.state == State::Ready; }), seen.end());
}
