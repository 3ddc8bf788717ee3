// Every architecture runs over DDS with the same code as offline: one scenario per architecture
// is started by csc-launch, one process per node (Fast DDS, loopback), and every slave's
// positions follow csc-sim's on the same file. The multilateral ones run again with every node
// in one process sharing one participant (runtime.processes: per_host), on both DDS stacks.
#include <gtest/gtest.h>
#include <yaml-cpp/yaml.h>

#include <algorithm>
#include <cmath>
#include <cctype>
#include <filesystem>
#include <string>
#include <vector>

#include "runtime/recording.hpp"
#include "support/dds_trial.hpp"
#include "support/process.hpp"
#include "support/reference.hpp"

using namespace csc;
using namespace std::chrono_literals;

namespace {

struct Scenario {
  const char* architecture;
  const char* file;  ///< under config/
  int slaves = 1;    ///< slave nodes the trial has
  /// Position quantum of the slaves' sensors (rad): a quantized loop that chatters can differ
  /// from csc-sim by a count when a sample lands one period apart.
  double quantum = 0.0;
};
void PrintTo(const Scenario& s, std::ostream* os) { *os << s.architecture << " on " << s.file; }

std::string exe(const std::string& name) { return test::binary_path("nodes/" + name); }

class DdsArchitecture : public ::testing::TestWithParam<Scenario> {};

constexpr double kDuration_s = 4.0;
constexpr double kQubeEncoderCount_rad = 2 * M_PI / 2048;  ///< Qube-Servo 2 encoder, 2048 counts/rev

}  // namespace

namespace {

/// Runs `sc` with csc-launch (plus `extra` overrides) and csc-sim, and compares every slave.
/// `processes`: how many processes the launcher must report having started (0: one per node).
void follows_offline_simulation(const Scenario& sc, const std::vector<std::string>& extra, std::size_t processes,
                                const std::string& tag) {
  test::Leftovers guard;
  test::TempDir dir(std::string("dds-") + tag + sc.architecture + "-" + std::filesystem::path(sc.file).stem().string());
  const test::Isolation iso(10 + static_cast<int>(std::hash<std::string>{}(tag + sc.file) % 40));
  const std::string trial = test::source_path(std::string("config/") + sc.file);
  const auto sets = test::cat(iso.sets(), {"--set", "trial.duration_s=" + std::to_string(kDuration_s)});

  const auto launch = test::run(test::cat(test::cat({exe("csc-launch"), trial, "--output", dir / "dds", "--no-live"}, sets), extra),
                                120s, dir / "launch.out");
  std::printf("%s\n", launch.output.c_str());
  ASSERT_FALSE(launch.timed_out);
  ASSERT_EQ(launch.exit_code, 0) << launch.output;
  guard.expect_none();
  EXPECT_NE(launch.output.find(std::string("(") + sc.architecture + ")"), std::string::npos)
      << "the launcher did not run architecture " << sc.architecture;

  const auto sim = test::run(test::cat({exe("csc-sim"), trial, "--output", dir / "sim", "--no-plot"}, sets), 60s, dir / "sim.out");
  ASSERT_EQ(sim.exit_code, 0) << sim.output;

  // The nodes are the recordings csc-sim wrote: operator/master/slave for a bilateral trial,
  // operator1..k, master1..k, slave1..l for a multilateral one. Every one of them must have run
  // over DDS too.
  std::vector<std::string> nodes;
  for (const auto& e : std::filesystem::directory_iterator(dir / "sim"))
    if (e.path().extension() == ".csv") nodes.push_back(e.path().stem().string());
  std::sort(nodes.begin(), nodes.end());
  ASSERT_GE(nodes.size(), 3u) << "csc-sim wrote fewer than three recordings";
  if (processes == 0) processes = nodes.size();  // one per node
  EXPECT_NE(launch.output.find(std::to_string(nodes.size()) + " nodes in " + std::to_string(processes) + " processes"),
            std::string::npos)
      << "the launcher did not start " << nodes.size() << " nodes in " << processes << " processes";
  std::size_t slaves = 0, compared = 0;
  for (const auto& n : nodes) {
    ASSERT_TRUE(std::filesystem::exists(dir / ("dds/" + n + ".summary.yaml"))) << "node " << n << " did not run over DDS";
    const YAML::Node s = YAML::LoadFile(dir / ("dds/" + n + ".summary.yaml"));
    EXPECT_EQ(s["exit_code"].as<int>(), 0) << n;
    EXPECT_LT(s["loop"]["overrun_fraction"].as<double>(), 0.05) << n;
    // Every queued sample went out: a refused write (e.g. a wrong instance key) silences a peer.
    EXPECT_EQ(s["publish_write_errors"].as<int>(), 0) << n;
    EXPECT_EQ(s["publish_dropped"].as<int>(), 0) << n;
    if (n.rfind("slave", 0) != 0) continue;
    ++slaves;

    // Every slave position column (x_s1, or x_s1_j1, x_s1_j2, ... per joint) against csc-sim:
    // within 3 % of its range over the run plus 1e-4 (the DDS run differs from the offline one
    // only by when samples become visible, < 1 ms of a period).
    const auto dds = runtime::read_recording(dir / ("dds/" + n + ".csv"));
    const auto off = runtime::read_recording(dir / ("sim/" + n + ".csv"));
    for (const auto& col : off.columns) {
      if (col.rfind("x_s1", 0) != 0 || col.find("_ref") != std::string::npos) continue;
      ++compared;
      double lo = 1e300, hi = -1e300, worst = 0, worst_t = 0;
      for (double t = 0.0; t <= kDuration_s - 0.1; t += 0.005) {
        const double v = off.at(col, t);
        lo = std::min(lo, v), hi = std::max(hi, v);
        const double d = std::abs(dds.at(col, t) - v);
        if (d > worst) worst = d, worst_t = t;
      }
      const double tol = 0.03 * (hi - lo) + 1e-4 + sc.quantum;
      std::printf("%s %s %s: largest deviation from csc-sim %.3g at t = %.3f s (range %.3g, bound %.3g)\n", sc.architecture,
                  n.c_str(), col.c_str(), worst, worst_t, hi - lo, tol);
      EXPECT_GT(hi - lo, 1e-3) << n << " " << col << " does not move: the comparison would be vacuous";
      EXPECT_LE(worst, tol) << n << " " << col;
    }
  }
  EXPECT_EQ(slaves, static_cast<std::size_t>(sc.slaves)) << "slave recordings";
  EXPECT_GE(compared, slaves) << "a slave's recording has no x_s1 column";
}

}  // namespace

TEST_P(DdsArchitecture, OneProcessPerNodeFollowsTheOfflineSimulation) {
  const Scenario sc = GetParam();
  follows_offline_simulation(sc, {}, 0, "");
}

INSTANTIATE_TEST_SUITE_P(Bilateral, DdsArchitecture,
                         ::testing::Values(Scenario{"sc_standard", "ch3_sc_standard.yaml"}, Scenario{"sc_eso", "ch3_sim.yaml"},
                                           Scenario{"rbfnn", "ch3_rbfnn_compare.yaml"},
                                           Scenario{"sc_fuzzy_ndob", "ch4_sim.yaml"},
                                           Scenario{"csc_nonlinear", "ch7_delay.yaml"},
                                           Scenario{"csc_mdof", "ch8_two_link.yaml"}, Scenario{"csc_dob", "ch9_dob_sim.yaml"},
                                           Scenario{"efc", "ch6_efc_compare.yaml"}, Scenario{"efc_pd", "ch9_efcpd_compare.yaml"}),
                         [](const auto& info) { return std::string(info.param.architecture); });

// k masters x l slaves: one process per operator, master and slave (up to 7 on two cores).
INSTANTIATE_TEST_SUITE_P(Multilateral, DdsArchitecture,
                         ::testing::Values(Scenario{"csc_mmss", "ch10_3x1.yaml", 1}, Scenario{"csc_multilateral", "ch11_2x2.yaml", 2},
                                           Scenario{"csc_multilateral", "ch11_1x3.yaml", 3},
                                           Scenario{"csc_multilateral_dob", "ch12_1x2_qube.yaml", 2, kQubeEncoderCount_rad},
                                           Scenario{"sc_extended_dob", "ch5_tvdelay.yaml", 1}),
                         [](const auto& info) {
                           std::string n = std::string(info.param.architecture) + "_" + info.param.file;
                           for (auto& c : n) if (!std::isalnum(static_cast<unsigned char>(c))) c = '_';
                           return n;
                         });

// Several nodes in one process, sharing one participant (and its sender thread), with the
// same control code: the launcher starts one csc-node for all of them (per_host), and the
// trajectories still follow csc-sim. Fast DDS hands samples over inside the process
// (intraprocess delivery), Cyclone DDS delivers locally by itself.
class SharedProcess : public ::testing::TestWithParam<std::tuple<Scenario, const char*>> {};

TEST_P(SharedProcess, NodesSharingOneParticipantFollowTheOfflineSimulation) {
  const auto& [sc, backend] = GetParam();
  follows_offline_simulation(sc, {"--set", "runtime.processes=per_host", "--set", std::string("network.backend=") + backend}, 1,
                             std::string("shared-") + backend + "-");
}

INSTANTIATE_TEST_SUITE_P(Multilateral, SharedProcess,
                         ::testing::Combine(::testing::Values(Scenario{"csc_multilateral", "ch11_2x2.yaml", 2},
                                                              Scenario{"csc_mmss", "ch10_3x1.yaml", 1}),
                                            ::testing::Values("fastdds", "cyclonedds")),
                         [](const auto& info) {
                           std::string n = std::string(std::get<0>(info.param).architecture) + "_" +
                                           std::filesystem::path(std::get<0>(info.param).file).stem().string() + "_" +
                                           std::get<1>(info.param);
                           for (auto& c : n)
                             if (!std::isalnum(static_cast<unsigned char>(c))) c = '_';
                           return n;
                         });
