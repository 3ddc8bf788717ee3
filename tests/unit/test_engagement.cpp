// The operator's engagement lifecycle (control/operator_law.hpp, EngagementSettings): deadman,
// clutch, alignment of the mapping's zero and bumpless ramps. First the law alone against a
// hand-made device state (closed forms: linear ramps, re-indexing x0 ← x − F_held/k_op), then
// the whole trial on the offline simulator (config/ch6_omni_clutch.yaml), where the same
// NodeRuntime and laws run as in the DDS nodes.
#include <gtest/gtest.h>

#include <algorithm>
#include <cmath>

#include "config/section.hpp"
#include "control/operator_law.hpp"
#include "runtime/offline_sim.hpp"
#include "runtime/recording.hpp"
#include "runtime/trial.hpp"
#include "support/reference.hpp"

using namespace csc;

namespace {

constexpr double kPeriod = 1e-3;  // s
constexpr double kKop = 5.0;      // N/m

// Drives an OperatorLaw by hand: one joint, position x, buttons, reflected force F_r.
struct LawBench {
  control::OperatorLaw law;
  device::DeviceState dev{};
  transport::Sample reflected{};
  control::LawStep io{};
  double t = 0.0;

  explicit LawBench(control::EngagementSettings e, control::OperatorForceMapping m = {})
      : law((m.k_op = kKop, m), 1, e) {
    reflected.n = 1;
    io.device = &dev;
    io.in[0].sample = &reflected;
  }
  // One period; returns {F_m sent, command rendered}.
  std::pair<double, double> step() {
    io.t_s = t;
    law.step(io);
    t += kPeriod;
    return {io.out[0].v[0], io.command[0]};
  }
};

control::EngagementSettings lifecycle(bool clutch, bool align, double ramp_s = 0.5) {
  control::EngagementSettings e;
  e.enabled = true;
  e.deadman = true;
  e.clutch = clutch;
  e.align = align;
  e.ramp_s = ramp_s;
  return e;
}

}  // namespace

TEST(OperatorEngagement, WithoutTheSectionTheLawIsAlwaysEngaged) {
  LawBench b({});
  b.dev.position[0] = 0.15;
  b.dev.button = false;  // ignored: no lifecycle configured
  b.reflected.v[0] = 0.4;
  const auto [F, render] = b.step();
  EXPECT_DOUBLE_EQ(F, kKop * 0.15);
  EXPECT_DOUBLE_EQ(render, -0.4);
  EXPECT_TRUE(b.law.counters().empty());
}

TEST(OperatorEngagement, TheDeadmanRampsTheCouplingInAndOutLinearly) {
  LawBench b(lifecycle(false, false, 0.5));
  b.dev.position[0] = 0.15;  // F_live = 0.75 N
  b.reflected.v[0] = 0.4;    // render unscaled = −0.4 N
  // Not pressed: nothing sent, nothing rendered.
  for (int k = 0; k < 100; ++k) {
    const auto [F, r] = b.step();
    ASSERT_EQ(F, 0.0);
    ASSERT_EQ(r, 0.0);
  }
  // Pressed: g = k·period/ramp after k periods (closed form of the linear ramp).
  b.dev.button = true;
  b.step();  // the press period: g advances by one period
  for (int k = 2; k <= 500; ++k) {
    const auto [F, r] = b.step();
    const double g = std::min(1.0, k * kPeriod / 0.5);
    ASSERT_NEAR(F, g * 0.75, 1e-12) << "period " << k;
    ASSERT_NEAR(r, -g * 0.4, 1e-12) << "period " << k;
  }
  EXPECT_NEAR(b.law.coupling_gain(), 1.0, 1e-12);
  // Released: the ramp back to 0 takes ramp_s, then exactly 0.
  b.dev.button = false;
  double prev = b.step().first;
  for (int k = 0; k < 600; ++k) {
    const double F = b.step().first;
    ASSERT_LE(std::abs(F - prev), 0.75 * kPeriod / 0.5 + 1e-12) << "bumpless release";
    prev = F;
  }
  EXPECT_EQ(prev, 0.0);
  const auto c = b.law.counters();
  ASSERT_EQ(c.size(), 3u);
  EXPECT_EQ(c[0].name, "engagements");
  EXPECT_EQ(c[0].value, 1u);
  EXPECT_EQ(c[1].value, 1u);  // releases
}

TEST(OperatorEngagement, AlignMakesTheHandPositionAtEngagementZeroForce) {
  LawBench b(lifecycle(false, true, 0.0));  // ramp 0: switch, so the value shows at once
  b.dev.position[0] = 0.17;
  b.dev.button = true;
  EXPECT_EQ(b.step().first, 0.0) << "x0 = 0.17 m at the press";
  b.dev.position[0] = 0.18;
  EXPECT_NEAR(b.step().first, kKop * 0.01, 1e-12);
  // Positive control: without align the mapping's zero stays x0_m = 0.
  LawBench c(lifecycle(false, false, 0.0));
  c.dev.position[0] = 0.17;
  c.dev.button = true;
  EXPECT_NEAR(c.step().first, kKop * 0.17, 1e-12);
}

TEST(OperatorEngagement, TheClutchHoldsTheForceAndReindexesTheMapping) {
  LawBench b(lifecycle(true, false, 0.5));
  b.dev.button = true;
  b.dev.position[0] = 0.15;
  b.reflected.v[0] = 0.4;
  for (int k = 0; k < 600; ++k) b.step();  // engaged: F = 0.75 N
  b.dev.clutch = true;
  const double F_press = b.step().first;
  EXPECT_NEAR(F_press, 0.75, 1e-12);
  double render = 0;
  for (int k = 0; k < 1000; ++k) {
    b.dev.position[0] = 0.15 - 0.03 * k / 1000.0;  // the hand moves 3 cm while clutched
    const auto [F, r] = b.step();
    ASSERT_EQ(F, F_press) << "the remote side keeps seeing the held force";
    render = r;
  }
  EXPECT_EQ(render, 0.0) << "the hand moves freely: the render ramped out";
  // Release at 0.12 m: x0 ← 0.12 − 0.75/5 = −0.03 m, so F continues from 0.75 N …
  b.dev.clutch = false;
  b.dev.position[0] = 0.12;
  EXPECT_NEAR(b.step().first, 0.75, 1e-12);
  // … and follows the hand from there: 1 cm further is 0.05 N more.
  b.dev.position[0] = 0.13;
  EXPECT_NEAR(b.step().first, 0.80, 1e-12);
  EXPECT_EQ(b.law.counters()[2].value, 1u);  // clutches
  // Positive control: without the clutch the same hand motion changes the force by 0.15 N.
  LawBench c(lifecycle(false, false, 0.5));
  c.dev.button = true;
  c.dev.position[0] = 0.12;
  for (int k = 0; k < 600; ++k) c.step();
  EXPECT_NEAR(c.step().first, 0.60, 1e-12);
}

TEST(OperatorEngagement, AForceSensorBlendsFromTheHeldForceAfterTheClutch) {
  control::OperatorForceMapping m;
  m.from = control::OperatorForceMapping::From::Sensor;
  LawBench b(lifecycle(true, false, 0.5), m);
  b.dev.button = true;
  b.dev.force[0] = 2.0;
  for (int k = 0; k < 600; ++k) b.step();
  b.dev.clutch = true;
  b.step();
  b.dev.force[0] = 1.0;  // the hand pushes less while clutched
  for (int k = 0; k < 100; ++k) ASSERT_EQ(b.step().first, 2.0);
  b.dev.clutch = false;
  // Blend 2 → 1 N over ramp_s: per period at most |ΔF|·period/ramp.
  double prev = 2.0;
  for (int k = 0; k < 600; ++k) {
    const double F = b.step().first;
    ASSERT_LE(std::abs(F - prev), 1.0 * kPeriod / 0.5 + 1e-12);
    prev = F;
  }
  EXPECT_NEAR(prev, 1.0, 1e-12);
}

TEST(OperatorEngagement, ADeadmanOnADeviceWithoutAButtonIsRefusedAtLoad) {
  // ch6_delay's operator is a constant_force device: no button, no clutch.
  try {
    runtime::load_trial(test::source_path("config/ch6_delay.yaml"), {"nodes.operator.engagement.deadman=true"});
    FAIL() << "expected a ConfigError";
  } catch (const config::ConfigError& e) {
    const std::string m = e.what();
    EXPECT_NE(m.find("nodes.operator.engagement.deadman"), std::string::npos) << m;
    EXPECT_NE(m.find("no button"), std::string::npos) << m;
  }
  // Positive control: the same section without the deadman loads.
  EXPECT_NO_THROW(runtime::load_trial(test::source_path("config/ch6_delay.yaml"), {"nodes.operator.engagement.deadman=false"}));
}

// The whole lifecycle on the offline simulator (timeline in config/ch6_omni_clutch.yaml).
TEST(OperatorEngagement, DeadmanClutchAndBumplessRampsInATrial) {
  auto run = [](const std::vector<std::string>& o, const test::TempDir& dir) {
    auto trial = runtime::load_trial(test::source_path("config/ch6_omni_clutch.yaml"), o);
    const auto r = runtime::simulate(*trial, {dir.path(), -1, 0});
    EXPECT_TRUE(r.faults.empty());
    return std::make_pair(runtime::read_recording(dir / "operator.csv"), runtime::read_recording(dir / "slave.csv"));
  };
  test::TempDir d_on("eng_on"), d_step("eng_step"), d_noclutch("eng_noclutch"), d_ref("eng_ref");
  const auto [op, slave] = run({}, d_on);
  const auto col = [](const runtime::Recording& r, const char* c) { return r.data[static_cast<std::size_t>(r.column(c))]; };
  const auto t = col(op, "t_s"), F = col(op, "F_m"), R = col(op, "F_render"), g = col(op, "engagement"),
             cmd = col(op, "command_1");
  // Largest per-period change of the sent and the rendered force over the trial.
  auto max_step = [](const std::vector<double>& v) {
    double m = 0;
    for (std::size_t i = 1; i < v.size(); ++i) m = std::max(m, std::abs(v[i] - v[i - 1]));
    return m;
  };
  const double step_F = max_step(F), step_R = max_step(R);
  // Disengaged before 1 s and from 4.5 s (ramp done) to 6 s: exactly nothing.
  for (std::size_t i = 0; i < t.size(); ++i) {
    if (t[i] < 1.0 - 0.5e-3 || (t[i] > 4.5 + 2e-3 && t[i] < 6.0 - 0.5e-3)) {
      ASSERT_EQ(F[i], 0.0) << "t = " << t[i];
      ASSERT_EQ(R[i], 0.0) << "t = " << t[i];
      ASSERT_EQ(cmd[i], 0.0) << "t = " << t[i];
    }
  }
  EXPECT_NEAR(op.at("engagement", 1.25), 0.5, 0.01);
  EXPECT_EQ(op.at("engagement", 3.0), 1.0);
  EXPECT_NEAR(op.at("engagement", 4.25), 0.5, 0.01);
  EXPECT_EQ(op.at("engagement", 8.0), 1.0);
  EXPECT_NEAR(op.at("F_m", 3.9), 0.75, 0.03);  // k_op·0.15 m, the hand pushed a little by the render
  // The clutch: F_m held although the hand moved 3 cm at 12 s.
  const auto clutch = col(op, "clutch");
  const auto first = std::find(clutch.begin(), clutch.end(), 1.0);
  ASSERT_NE(first, clutch.end()) << "the clutch was never held";
  const auto i_press = static_cast<std::size_t>(first - clutch.begin());
  EXPECT_NEAR(t[i_press], 11.0, 1.5e-3);
  const double F_press = F[i_press];
  std::size_t held = 0;
  for (std::size_t i = i_press; i < t.size() && clutch[i] == 1.0; ++i, ++held) ASSERT_EQ(F[i], F_press) << "t = " << t[i];
  EXPECT_NEAR(static_cast<double>(held) * 1e-3, 2.0, 2e-3) << "held 11 s to 13 s";
  EXPECT_LT(op.at("x_op", 12.9), 0.125) << "the hand did move";
  EXPECT_NEAR(op.at("F_m", 15.0), F_press, 0.02) << "re-indexed: the force continues after the clutch";
  EXPECT_EQ(op.at("clutch", 12.0), 1.0);
  // The slave does not follow the hand through the clutch: it moves as it would had the hand
  // stayed where it was (reference run: no step of the hand), not as without the clutch.
  const auto [op_nc, slave_nc] = run({"nodes.operator.engagement.clutch=false"}, d_noclutch);
  const auto [op_ref, slave_ref] = run({"nodes.operator.device.intent.steps=[[0, 0.15]]"}, d_ref);
  double moved = 0, moved_nc = 0;  // largest deviation from the reference, 11 s to the end, rad
  for (double tt = 11.0; tt < 15.95; tt += 0.01) {
    moved = std::max(moved, std::abs(slave.at("x_s1", tt) - slave_ref.at("x_s1", tt)));
    moved_nc = std::max(moved_nc, std::abs(slave_nc.at("x_s1", tt) - slave_ref.at("x_s1", tt)));
  }
  EXPECT_NEAR(op_nc.at("F_m", 15.0), 0.60, 0.02) << "positive control: without the clutch the force follows the hand";
  EXPECT_GT(moved_nc, 0.005) << "positive control: the hand's 3 cm move the slave without the clutch";
  // Exactly: after the re-indexing the force is the held one plus k_op × (motion since the
  // release), whatever the hand did while clutched (the runs differ only in that motion).
  EXPECT_LT(moved, 1e-9) << "slave deviated " << moved << " rad with the clutch, " << moved_nc << " without";
  // Bumpless: with the ramps the largest step is about F·period/ramp (0.75 N · 1e-3/0.5);
  // positive control: switched (ramp_s = 0), the engagements step by the whole force.
  const auto [op_sw, slave_sw] = run({"nodes.operator.engagement.ramp_s=0"}, d_step);
  const double step_F_sw = max_step(col(op_sw, "F_m"));
  std::printf("largest per-period change: F_m %.5f N, F_render %.5f N (ramped); F_m %.4f N switched; slave moved "
              "%.2e rad from the hand-still run through the clutch (%.2e without)\n",
              step_F, step_R, step_F_sw, moved, moved_nc);
  EXPECT_LT(step_F, 0.005);
  EXPECT_LT(step_R, 0.01);
  EXPECT_GT(step_F_sw, 0.5);
}
