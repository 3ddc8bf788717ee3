// Test support for the DDS transport tests: a full status, and the control round trip both
// backends (and the mixed-vendor pairs) must pass: field by field, reliable and in order, the
// IDL bounds, the channel's node as the default sender.
#pragma once

#include <gtest/gtest.h>

#include <atomic>
#include <functional>
#include <memory>
#include <mutex>
#include <string>
#include <utility>
#include <vector>

#include "support/dds_backends.hpp"
#include "transport/transport.hpp"

namespace csc::test {

using transport::CommandKind;
using transport::ControlChannel;
using transport::NodeState;
using transport::NodeStatus;
using transport::TrialCommand;
using transport::monotonic_ns;

inline NodeStatus full_status() {
  NodeStatus st;
  st.node = "master";
  st.role = "master";
  st.fingerprint = 0xFEEDFACE12345678ull;
  st.incarnation = 77;
  st.state = NodeState::Ready;
  st.stamp_ns = monotonic_ns();
  st.trial_time_s = 12.5;
  st.ticks = 123456789;
  st.overruns = 3;
  st.rate_hz = 999.75;
  st.period_error_p99_us = 12.25;
  st.latency_ms = 0.5;
  st.position = {0.1, -0.2, 0.3};
  st.message = "all good";
  return st;
}

inline void expect_same_status(const NodeStatus& g, const NodeStatus& st) {
  EXPECT_EQ(g.node, st.node);
  EXPECT_EQ(g.role, st.role);
  EXPECT_EQ(g.fingerprint, st.fingerprint);
  EXPECT_EQ(g.incarnation, st.incarnation);
  EXPECT_EQ(g.state, st.state);
  EXPECT_EQ(g.stamp_ns, st.stamp_ns);
  EXPECT_EQ(g.trial_time_s, st.trial_time_s);
  EXPECT_EQ(g.ticks, st.ticks);
  EXPECT_EQ(g.overruns, st.overruns);
  EXPECT_EQ(g.rate_hz, st.rate_hz);
  EXPECT_EQ(g.period_error_p99_us, st.period_error_p99_us);
  EXPECT_EQ(g.latency_ms, st.latency_ms);
  EXPECT_EQ(g.position, st.position);
  EXPECT_EQ(g.message, st.message);
}

inline bool is_probe(const std::string& text) { return text.rfind("probe-", 0) == 0; }

/// Matching is not symmetric in time: a writer may have matched a reader before that reader
/// has matched the writer, and a VOLATILE sample written in between is (legitimately) not
/// delivered. Before counting samples, probe both directions of both control topics until one
/// probe of each arrived (bounded: 150 rounds of 20 ms). Handlers ignore probes afterwards.
inline bool probe_control(ControlChannel& ca, ControlChannel& cb) {
  struct Flags {
    std::atomic<bool> st_ab{false}, st_ba{false}, cmd_ab{false}, cmd_ba{false};
  };
  auto f = std::make_shared<Flags>();  // handlers may still run after we return
  ca.on_status([f](const NodeStatus& s, std::int64_t) { f->st_ba = f->st_ba || s.message == "probe-b"; });
  cb.on_status([f](const NodeStatus& s, std::int64_t) { f->st_ab = f->st_ab || s.message == "probe-a"; });
  ca.on_command([f](const TrialCommand& c, std::int64_t) { f->cmd_ba = f->cmd_ba || c.reason == "probe-b"; });
  cb.on_command([f](const TrialCommand& c, std::int64_t) { f->cmd_ab = f->cmd_ab || c.reason == "probe-a"; });
  const auto all = [&] { return f->st_ab && f->st_ba && f->cmd_ab && f->cmd_ba; };
  for (int i = 0; i < 150 && !all(); ++i) {
    NodeStatus pa, pb;
    pa.message = "probe-a";
    pb.message = "probe-b";
    TrialCommand qa, qb;
    qa.reason = "probe-a";
    qb.reason = "probe-b";
    if (!f->st_ab) ca.publish_status(pa);
    if (!f->st_ba) cb.publish_status(pb);
    if (!f->cmd_ab) ca.send_command(qa);
    if (!f->cmd_ba) cb.send_command(qb);
    wait_until(all, 20ms);
  }
  return all();
}

/// Status and commands between channel `ca` (node "master") and `cb` (node "launcher"),
/// whatever their backends: field by field, reliable and in order, bounds.
inline void control_round_trip(ControlChannel& ca, ControlChannel& cb,
                        const std::function<bool()>& all_matched) {
  ASSERT_TRUE(wait_until(all_matched, 5000ms));
  ASSERT_TRUE(probe_control(ca, cb));
  struct Seen {
    std::mutex mu;
    std::vector<std::pair<NodeStatus, std::int64_t>> b_status;
    std::vector<std::pair<TrialCommand, std::int64_t>> b_cmd, a_cmd;
  };
  auto seen = std::make_shared<Seen>();  // handlers may still run after we return
  auto& mu = seen->mu;
  auto& b_status = seen->b_status;
  auto& b_cmd = seen->b_cmd;
  auto& a_cmd = seen->a_cmd;
  cb.on_status([seen](const NodeStatus& st, std::int64_t t) {
    if (is_probe(st.message)) return;
    std::lock_guard<std::mutex> l(seen->mu);
    seen->b_status.emplace_back(st, t);
  });
  cb.on_command([seen](const TrialCommand& c, std::int64_t t) {
    if (is_probe(c.reason)) return;
    std::lock_guard<std::mutex> l(seen->mu);
    seen->b_cmd.emplace_back(c, t);
  });
  ca.on_command([seen](const TrialCommand& c, std::int64_t t) {
    if (is_probe(c.reason)) return;
    std::lock_guard<std::mutex> l(seen->mu);
    seen->a_cmd.emplace_back(c, t);
  });

  const NodeStatus st = full_status();
  const auto before = monotonic_ns();
  ca.publish_status(st);
  TrialCommand cmd;
  cmd.from = "master";
  cmd.kind = CommandKind::Start;
  cmd.fingerprint = st.fingerprint;
  cmd.stamp_ns = monotonic_ns();
  cmd.start_delay_ns = 250'000'000;
  cmd.reason = "go";
  ca.send_command(cmd);

  ASSERT_TRUE(wait_until(
      [&] {
        std::lock_guard<std::mutex> l(mu);
        return !b_status.empty() && !b_cmd.empty();
      },
      3000ms));
  {
    std::lock_guard<std::mutex> l(mu);
    const auto& [g, t] = b_status.front();
    expect_same_status(g, st);
    EXPECT_GE(t, before);
    EXPECT_LE(t, monotonic_ns());
    const auto& [gc, tc] = b_cmd.front();
    EXPECT_EQ(gc.from, cmd.from);
    EXPECT_EQ(gc.kind, cmd.kind);
    EXPECT_EQ(gc.fingerprint, cmd.fingerprint);
    EXPECT_EQ(gc.stamp_ns, cmd.stamp_ns);
    EXPECT_EQ(gc.start_delay_ns, cmd.start_delay_ns);
    EXPECT_EQ(gc.reason, cmd.reason);
    EXPECT_GE(tc, before);
    b_status.clear();
  }

  // Reverse direction, reliable and in order; an empty `from` is the channel's node.
  for (int i = 0; i < 10; ++i) {
    TrialCommand c;
    c.kind = i == 9 ? CommandKind::Stop : CommandKind::EmergencyStop;
    c.stamp_ns = i;
    c.reason = "r" + std::to_string(i);
    cb.send_command(c);
  }
  ASSERT_TRUE(wait_until(
      [&] {
        std::lock_guard<std::mutex> l(mu);
        return a_cmd.size() >= 11;  // its own Start + B's 10
      },
      3000ms));
  {
    std::lock_guard<std::mutex> l(mu);
    std::vector<TrialCommand> from_b;
    for (const auto& [c, t] : a_cmd)
      if (c.from == "launcher") from_b.push_back(c);
    ASSERT_EQ(from_b.size(), 10u);
    for (int i = 0; i < 10; ++i) {
      EXPECT_EQ(from_b[static_cast<std::size_t>(i)].stamp_ns, i);
      EXPECT_EQ(from_b[static_cast<std::size_t>(i)].reason, "r" + std::to_string(i));
    }
    EXPECT_EQ(from_b.back().kind, CommandKind::Stop);
  }

  // Bounds: 20 positions arrive as 16, a 300-character message as 256; an empty node is the
  // channel's node.
  NodeStatus big;
  big.position.assign(20, 1.5);
  big.message.assign(300, 'm');
  ca.publish_status(big);
  ASSERT_TRUE(wait_until(
      [&] {
        std::lock_guard<std::mutex> l(mu);
        return !b_status.empty();
      },
      3000ms));
  {
    std::lock_guard<std::mutex> l(mu);
    EXPECT_EQ(b_status.front().first.node, "master");
    EXPECT_EQ(b_status.front().first.position.size(), 16u);
    EXPECT_EQ(b_status.front().first.message, std::string(256, 'm'));
    b_status.clear();
  }
  // A long message of two-byte characters is cut at a character boundary: 128 of them.
  std::string accents;
  for (int i = 0; i < 150; ++i) accents += "\xc3\xa9";
  big.message = accents;
  ca.publish_status(big);
  ASSERT_TRUE(wait_until(
      [&] {
        std::lock_guard<std::mutex> l(mu);
        return !b_status.empty();
      },
      3000ms));
  {
    std::lock_guard<std::mutex> l(mu);
    EXPECT_EQ(b_status.front().first.message, accents.substr(0, 256));
  }
  ca.on_command(nullptr);
  cb.on_status(nullptr);
  cb.on_command(nullptr);
}

}  // namespace csc::test
