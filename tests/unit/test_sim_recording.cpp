// What csc-sim records and computes without re-reading its recordings, checked against the
// recordings themselves: every N-th row with output.record_every (the node's recorder too),
// the summary's steady state computed while simulating equal to the one from the CSV (values
// bit for bit, the printed table byte for byte), the rows kept in memory (csc-tune, csc-compare)
// equal to the CSV's, and `csc-sim --no-record` writing nothing and printing the same table.
#include <gtest/gtest.h>
#include <nlohmann/json.hpp>

#include <bit>
#include <filesystem>
#include <fstream>
#include <memory>
#include <string>
#include <vector>

#include "control/node_law.hpp"
#include "device/device.hpp"
#include "runtime/itae.hpp"
#include "runtime/node_runtime.hpp"
#include "runtime/offline_sim.hpp"
#include "runtime/recorder.hpp"
#include "runtime/recording.hpp"
#include "runtime/steady_state.hpp"
#include "runtime/trial.hpp"
#include "runtime/trial_summary.hpp"
#include "runtime/tuning.hpp"
#include "support/process.hpp"
#include "support/reference.hpp"
#include "transport/inprocess.hpp"

using namespace csc;
using namespace std::chrono_literals;

namespace {

bool same_bits(double a, double b) {
  return std::isnan(a) ? std::isnan(b) : std::bit_cast<std::uint64_t>(a) == std::bit_cast<std::uint64_t>(b);
}

runtime::SimResult run(const std::string& config, const std::vector<std::string>& overrides, const std::string& dir,
                       double duration_s, std::vector<std::string> capture = {}) {
  auto trial = runtime::load_trial(test::source_path(config), overrides);
  runtime::SimOptions o(dir, duration_s);
  o.capture = std::move(capture);
  return runtime::simulate(*trial, o);
}

}  // namespace

TEST(SimRecording, RecordEveryKeepsExactlyEveryNthRow) {
  test::TempDir full("rec_full"), every7("rec_every7");
  run("config/ch6_delay.yaml", {}, full.path(), 3.0);
  run("config/ch6_delay.yaml", {"output.record_every=7"}, every7.path(), 3.0);
  for (const char* node : {"operator", "master", "slave"}) {
    const auto a = runtime::read_recording(full / (std::string(node) + ".csv"));
    const auto b = runtime::read_recording(every7 / (std::string(node) + ".csv"));
    ASSERT_EQ(a.rows(), 3000u);
    ASSERT_EQ(b.rows(), 429u) << node;  // rows 0, 7, …, 2996
    ASSERT_EQ(a.columns, b.columns);
    for (std::size_t i = 0; i < b.rows(); ++i)
      for (std::size_t c = 0; c < b.columns.size(); ++c)
        ASSERT_TRUE(same_bits(b.data[c][i], a.data[c][7 * i])) << node << " row " << i << " " << b.columns[c];
  }
  // The steady state then comes from the rows kept: the same as from that recording.
  const auto r = run("config/ch6_delay.yaml", {"output.record_every=7"}, "", 3.0);
  const auto f = runtime::node_finals(runtime::read_recording(every7 / "slave.csv"), 1.0);
  ASSERT_EQ(r.finals.at("slave").means.size(), f.means.size());
  for (std::size_t k = 0; k < f.means.size(); ++k) EXPECT_TRUE(same_bits(r.finals.at("slave").means[k], f.means[k]));
}

namespace {

// A node with a fake device and law, to see which ticks reach its recorder.
struct StillDevice final : device::Device {
  device::DeviceInfo i;
  StillDevice() { i.type = "still"; }
  const device::DeviceInfo& info() const noexcept override { return i; }
  void start(std::int64_t) override {}
  void read(std::int64_t now, device::DeviceState& s) noexcept override {
    s = {};
    s.t_ns = now;
  }
  void write(std::int64_t, const double*) noexcept override {}
  void zero_output() noexcept override {}
};
struct CountingLaw final : control::NodeLaw {
  double k = 0;
  std::vector<std::string> record_columns() const override { return {"k"}; }
  void step(control::LawStep& io) noexcept override { io.record[0] = k++; }
};

}  // namespace

TEST(SimRecording, NodeRecorderKeepsEveryNthPeriodFromTheStart) {
  // The node processes attach a Recorder to their NodeRuntime: NodeSpec::record_every applies.
  test::TempDir dir("rec_node");
  transport::InProcessNetwork net;
  auto tr = net.transport_for("n");
  StillDevice dev;
  CountingLaw law;
  runtime::NodeSpec spec;
  spec.name = "n";
  spec.record_every = 5;
  runtime::NodeRuntime rt(spec, dev, law, *tr);
  runtime::Recorder rec(dir / "n.csv", rt.record_columns());
  rt.attach_recorder(&rec);
  rt.start(0);
  for (int k = 0; k < 23; ++k) rt.tick(k * 1'000'000, 0, 0);
  rec.close();
  const auto r = runtime::read_recording(dir / "n.csv");
  ASSERT_EQ(r.rows(), 5u);  // periods 0, 5, 10, 15, 20
  for (std::size_t i = 0; i < r.rows(); ++i) {
    EXPECT_EQ(r.data[static_cast<std::size_t>(r.column("k"))][i], 5.0 * static_cast<double>(i));
    EXPECT_EQ(r.data[0][i], static_cast<double>(5'000'000 * static_cast<std::int64_t>(i)) * 1e-9);  // t_s of period 5i
  }
}

TEST(SimRecording, SteadyStateWhileSimulatingEqualsTheRecordings) {
  // One-joint bilateral, two-link (x_s1_j1/_j2 columns) and a 2 × 2 multilateral trial.
  for (const char* config : {"config/ch6_delay.yaml", "config/ch8_two_link.yaml", "config/ch11_2x2.yaml"}) {
    test::TempDir dir("rec_finals");
    auto trial = runtime::load_trial(test::source_path(config), {});
    const auto res = runtime::simulate(*trial, runtime::SimOptions(dir.path(), 4.0));
    for (const auto& n : trial->nodes) {
      const auto from_csv = runtime::node_finals(runtime::read_recording(dir / (n.name + ".csv")), 1.0);
      const auto& live = res.finals.at(n.name);
      ASSERT_EQ(live.names, from_csv.names) << config << " " << n.name;
      for (std::size_t k = 0; k < live.means.size(); ++k)
        EXPECT_TRUE(same_bits(live.means[k], from_csv.means[k])) << config << " " << n.name << " " << live.names[k];
    }
    EXPECT_EQ(runtime::format_trial_summary(*trial, dir.path(), 1.0, {}, &res.finals),
              runtime::format_trial_summary(*trial, dir.path()))
        << config;
    EXPECT_EQ(runtime::trial_summary_json(*trial, dir.path(), 1.0, &res.finals),
              runtime::trial_summary_json(*trial, dir.path()))
        << config;
  }
}

TEST(SimRecording, RowsKeptInMemoryEqualTheRecordingAndGiveItsItae) {
  test::TempDir dir("rec_capture");
  const runtime::ErrorColumns cols;
  const auto res = run("config/ch6_tune_example.yaml", {}, dir.path(), -1,
                       {cols.x_master, cols.f_master, cols.x_slave, cols.f_env});
  ASSERT_EQ(res.captured.size(), 3u);
  std::vector<runtime::Recording> from_csv;
  for (const auto& c : res.captured) {
    const auto csv = runtime::read_recording(dir / (c.path + ".csv"));
    for (std::size_t k = 0; k < c.columns.size(); ++k) {
      const auto& col = csv.data[static_cast<std::size_t>(csv.column(c.columns[k]))];
      ASSERT_EQ(c.data[k].size(), col.size());
      for (std::size_t i = 0; i < col.size(); ++i) ASSERT_TRUE(same_bits(c.data[k][i], col[i])) << c.path << " " << c.columns[k];
    }
    from_csv.push_back(csv);
  }
  const auto a = runtime::itae_from_recordings(res.captured), b = runtime::itae_from_recordings(from_csv);
  EXPECT_EQ(a.position, b.position);
  EXPECT_EQ(a.force, b.force);
  EXPECT_GT(a.total(), 0.0);
}

TEST(SimRecording, NoRecordWritesNothingAndPrintsTheSameTable) {
  test::TempDir dir("rec_tool");
  const std::string sim = test::binary_path("nodes/csc-sim"), file = test::source_path("config/ch6_delay.yaml");
  const std::string out = dir / "out";
  const auto recorded = test::run({sim, file, "--duration", "3", "--no-plot", "--output", dir / "rec"}, 60s, dir / "rec.txt");
  ASSERT_EQ(recorded.exit_code, 0) << recorded.output;
  const auto bare = test::run({sim, file, "--duration", "3", "--no-record", "--set", "output.dir=" + out}, 60s, dir / "norec.txt");
  ASSERT_EQ(bare.exit_code, 0) << bare.output;
  EXPECT_FALSE(std::filesystem::exists(out)) << "--no-record wrote " << out;
  EXPECT_NE(bare.output.find("not recorded"), std::string::npos) << bare.output;
  // The table (every line from "steady state" to the timing line) is the same.
  auto table = [](const std::string& s) {
    const auto a = s.find("steady state"), b = s.find("simulated ");
    return a == std::string::npos || b == std::string::npos ? std::string() : s.substr(a, b - a);
  };
  EXPECT_FALSE(table(recorded.output).empty()) << recorded.output;
  EXPECT_EQ(table(bare.output), table(recorded.output));
  // --no-record with --output is a contradiction: refused before anything runs.
  const auto both = test::run({sim, file, "--no-record", "--output", out}, 60s, dir / "both.txt");
  EXPECT_EQ(both.exit_code, 2) << both.output;
  EXPECT_FALSE(std::filesystem::exists(out));
}

TEST(SimRecording, RecordEveryIsCheckedAtLoad) {
  for (const char* bad : {"output.record_every=0", "output.record_every=2.5", "output.record_every=x"}) {
    try {
      runtime::load_trial(test::source_path("config/ch6_delay.yaml"), {bad});
      ADD_FAILURE() << bad << " was accepted";
    } catch (const config::ConfigError& e) {
      EXPECT_EQ(e.key(), "output.record_every") << e.what();
    }
  }
}
