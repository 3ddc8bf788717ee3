// csc-compare: one scenario under a CSC architecture and a baseline. The command is run as a
// child process; its exit codes, the files it writes, and the ITAE it prints are checked
// against the ITAE computed here from the two runs' recordings (trapezoidal rule on the
// samples, independent of src/runtime/itae.*), and its error table against the recordings.
#include <gtest/gtest.h>
#include <yaml-cpp/yaml.h>

#include <chrono>
#include <cmath>
#include <filesystem>
#include <fstream>
#include <sstream>
#include <string>
#include <vector>

#include "runtime/recording.hpp"
#include "support/process.hpp"
#include "support/reference.hpp"

using namespace csc;
using namespace std::chrono_literals;
namespace fs = std::filesystem;

namespace {

const std::string kTool = test::binary_path("nodes/csc-compare");

struct Itae {
  double position = 0, force = 0;
  double total() const { return position + force; }
};

// ∫ t |x_m1 − x_s1| dt and ∫ t |F_m − F_e| dt by the trapezoidal rule on the master's samples
// (the slave's signals interpolated there; both tick on the same virtual clock).
Itae itae_from_recordings(const std::string& dir) {
  const runtime::Recording m = runtime::read_recording(dir + "/master.csv");
  const runtime::Recording s = runtime::read_recording(dir + "/slave.csv");
  const auto& t = m.data.at(static_cast<std::size_t>(m.column("t_s")));
  const auto& xm = m.data.at(static_cast<std::size_t>(m.column("x_m1")));
  const auto& fm = m.data.at(static_cast<std::size_t>(m.column("F_m")));
  Itae r;
  double prev_p = 0, prev_f = 0, prev_t = 0;
  for (std::size_t i = 0; i < t.size(); ++i) {
    const double p = t[i] * std::abs(xm[i] - s.at("x_s1", t[i]));
    const double f = t[i] * std::abs(fm[i] - s.at("F_e", t[i]));
    if (i > 0) {
      r.position += 0.5 * (t[i] - prev_t) * (p + prev_p);
      r.force += 0.5 * (t[i] - prev_t) * (f + prev_f);
    }
    prev_p = p;
    prev_f = f;
    prev_t = t[i];
  }
  return r;
}

struct Printed {
  std::string architecture, trial;
  double position = NAN, force = NAN, total = NAN;
};

// The row of the printed table that starts with `label` ("csc" or "baseline").
Printed printed_row(const std::string& output, const std::string& label) {
  std::istringstream in(output);
  std::string line;
  while (std::getline(in, line)) {
    std::istringstream row(line);
    std::string first;
    Printed p;
    if (row >> first && first == label && row >> p.architecture >> p.trial >> p.position >> p.force >> p.total) return p;
  }
  ADD_FAILURE() << "no row '" << label << "' in:\n" << output;
  return {};
}

bool rel_close(double a, double b, double rel) { return std::abs(a - b) <= rel * std::max(std::abs(a), std::abs(b)); }

bool is_png(const std::string& path) {
  std::ifstream f(path, std::ios::binary);
  char sig[8] = {};
  f.read(sig, 8);
  return f && std::string(sig, 8) == std::string("\x89PNG\r\n\x1a\n", 8) && fs::file_size(path) > 10000;
}

}  // namespace

TEST(CscCompare, RunsBothWritesCsvsAndPngAndPrintsTheItaeOfTheRecordings) {
  test::TempDir dir("compare-ch9");
  const std::string out = dir / "out";
  const auto r = test::run({kTool, test::source_path("config/ch9_dob_compare.yaml"),
                            test::source_path("config/ch9_efcpd_compare.yaml"), "--duration", "4", "--output", out},
                           120s, dir / "log.txt");
  ASSERT_EQ(r.exit_code, 0) << r.output;
  for (const char* f : {"csc/master.csv", "csc/slave.csv", "baseline/master.csv", "baseline/slave.csv", "compare.csv",
                        "compare.yaml"})
    EXPECT_TRUE(fs::exists(out + "/" + f)) << f;
  EXPECT_TRUE(is_png(out + "/compare.png"));

  const Printed pc = printed_row(r.output, "csc"), pb = printed_row(r.output, "baseline");
  EXPECT_EQ(pc.architecture, "csc_dob");
  EXPECT_EQ(pc.trial, "ch9_dob_compare");
  EXPECT_EQ(pb.architecture, "efc_pd");
  EXPECT_EQ(pb.trial, "ch9_efcpd_compare");
  const Itae ic = itae_from_recordings(out + "/csc"), ib = itae_from_recordings(out + "/baseline");
  std::printf("ITAE from the recordings: csc %.6g + %.6g, baseline %.6g + %.6g\n", ic.position, ic.force, ib.position,
              ib.force);
  // Printed with 6 significant digits; the trapezoidal rule differs from the tool's exact
  // integral of the piecewise-linear errors by O(h²) (h = 1 ms): ~1e-6 relative.
  constexpr double kRel = 5e-5;
  EXPECT_TRUE(rel_close(pc.position, ic.position, kRel)) << pc.position << " vs " << ic.position;
  EXPECT_TRUE(rel_close(pc.force, ic.force, kRel)) << pc.force << " vs " << ic.force;
  EXPECT_TRUE(rel_close(pc.total, ic.total(), kRel)) << pc.total << " vs " << ic.total();
  EXPECT_TRUE(rel_close(pb.position, ib.position, kRel)) << pb.position << " vs " << ib.position;
  EXPECT_TRUE(rel_close(pb.force, ib.force, kRel)) << pb.force << " vs " << ib.force;
  EXPECT_TRUE(rel_close(pb.total, ib.total(), kRel)) << pb.total << " vs " << ib.total();
  // The two runs are different controllers: the position errors differ by far more than that.
  EXPECT_FALSE(rel_close(ic.position, ib.position, 0.5));

  const YAML::Node y = YAML::LoadFile(out + "/compare.yaml");
  EXPECT_DOUBLE_EQ(y["duration_s"].as<double>(), 4.0);
  EXPECT_EQ(y["csc"]["architecture"].as<std::string>(), "csc_dob");
  EXPECT_EQ(y["baseline"]["architecture"].as<std::string>(), "efc_pd");
  EXPECT_TRUE(rel_close(y["csc"]["itae"].as<double>(), ic.total(), kRel));
  EXPECT_TRUE(rel_close(y["baseline"]["itae_position"].as<double>(), ib.position, kRel));
  EXPECT_TRUE(rel_close(y["itae_ratio_baseline_over_csc"].as<double>(), ib.total() / ic.total(), 2 * kRel));

  // compare.csv: the errors of both runs on the same time grid, as in the recordings.
  const runtime::Recording cmp = runtime::read_recording(out + "/compare.csv");
  ASSERT_GE(cmp.column("e_m_csc"), 0);
  const runtime::Recording cm = runtime::read_recording(out + "/csc/master.csv");
  const runtime::Recording cs = runtime::read_recording(out + "/csc/slave.csv");
  const runtime::Recording bm = runtime::read_recording(out + "/baseline/master.csv");
  const runtime::Recording bs = runtime::read_recording(out + "/baseline/slave.csv");
  EXPECT_EQ(cmp.rows(), cm.rows());
  double worst = 0;
  for (double t : {0.5, 1.25, 2.0, 3.5}) {
    worst = std::max(worst, std::abs(cmp.at("e_m_csc", t) - (cm.at("x_m1", t) - cs.at("x_s1", t))));
    worst = std::max(worst, std::abs(cmp.at("e_f_csc", t) - (cm.at("F_m", t) - cs.at("F_e", t))));
    worst = std::max(worst, std::abs(cmp.at("e_m_baseline", t) - (bm.at("x_m1", t) - bs.at("x_s1", t))));
    worst = std::max(worst, std::abs(cmp.at("e_f_baseline", t) - (bm.at("F_m", t) - bs.at("F_e", t))));
  }
  EXPECT_LT(worst, 1e-7);
}

TEST(CscCompare, OneFileWithBaselineOverridesAndTheCh3RbfnnPair) {
  test::TempDir dir("compare-set");
  // One trial file, the baseline being the same scenario with another pole: different ITAE.
  const std::string out = dir / "p";
  const auto r = test::run({kTool, test::source_path("config/ch6_delay.yaml"), "--set-baseline", "design.p=3",
                            "--set-baseline", "trial.id=ch6_p3", "--duration", "2", "--output", out, "--no-plot"},
                           120s, dir / "log.txt");
  ASSERT_EQ(r.exit_code, 0) << r.output;
  EXPECT_FALSE(fs::exists(out + "/compare.png"));  // --no-plot
  const Printed pc = printed_row(r.output, "csc"), pb = printed_row(r.output, "baseline");
  EXPECT_EQ(pb.trial, "ch6_p3");
  const Itae ic = itae_from_recordings(out + "/csc"), ib = itae_from_recordings(out + "/baseline");
  EXPECT_TRUE(rel_close(pc.total, ic.total(), 5e-5)) << pc.total << " vs " << ic.total();
  EXPECT_TRUE(rel_close(pb.total, ib.total(), 5e-5)) << pb.total << " vs " << ib.total();
  EXPECT_FALSE(rel_close(ic.total(), ib.total(), 1e-2));

  // Fig 3.6's pair: SC-ESO (Ch 3) against the RBFNN tele-controller.
  const std::string out3 = dir / "ch3";
  const auto r3 = test::run({kTool, test::source_path("config/ch3_sim.yaml"), test::source_path("config/ch3_rbfnn_compare.yaml"),
                             "--duration", "2", "--output", out3},
                            120s, dir / "log3.txt");
  ASSERT_EQ(r3.exit_code, 0) << r3.output;
  EXPECT_EQ(printed_row(r3.output, "baseline").architecture, "rbfnn");
  EXPECT_TRUE(is_png(out3 + "/compare.png"));
  const Itae i3 = itae_from_recordings(out3 + "/baseline");
  EXPECT_TRUE(rel_close(printed_row(r3.output, "baseline").total, i3.total(), 5e-5));
}

TEST(CscCompare, BadInputExitsWithCode2AndWritesNothing) {
  test::TempDir dir("compare-bad");
  const std::string out = dir / "never";
  const std::string csc = test::source_path("config/ch9_dob_compare.yaml");
  const std::string base = test::source_path("config/ch9_efcpd_compare.yaml");
  struct Case {
    std::vector<std::string> args;
    std::string says;
  };
  const std::vector<Case> cases = {
      {{csc}, "give a baseline trial file or --set-baseline"},
      {{csc, dir / "missing.yaml"}, "missing.yaml"},
      {{csc, base, "--set-baseline", "design.gains.k_qq=1"}, "key 'design.gains.k_qq'"},
      {{csc, base, "--set", "design.T_s=-1"}, "design.T_s"},
      {{csc, base, "--duration", "0"}, "--duration must be > 0"},
      {{csc, base, "--duration", "-3"}, "--duration"},
      {{csc, base, "--frobnicate"}, "frobnicate"},
  };
  int k = 0;
  for (const auto& c : cases) {
    std::vector<std::string> argv = {kTool};
    argv.insert(argv.end(), c.args.begin(), c.args.end());
    argv.insert(argv.end(), {"--output", out});
    const auto r = test::run(argv, 60s, dir / ("log" + std::to_string(k++) + ".txt"));
    EXPECT_EQ(r.exit_code, 2) << c.says << "\n" << r.output;
    EXPECT_NE(r.output.find(c.says), std::string::npos) << r.output;
    EXPECT_FALSE(fs::exists(out)) << c.says;
  }
}
