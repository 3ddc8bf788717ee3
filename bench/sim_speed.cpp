// bench/sim_speed — csc-sim against real time and against its floor, on this machine in the
// same run (printed tables, not a test: these VMs are shared and noisy, so the medians of a
// few repetitions and the ratios of one run are what mean something).
//
//  [1] The floor: the ch6_delay trial (Sec 6.2, Figs 6.7/6.8) as one hand-inlined loop — the
//      plants of Eq (6.44) with the same RK4 step, the laws of Eq (6.32)/(6.33) with the gains
//      the library designs (Eq 6.47), 0.5 s delay lines as rings of doubles, the constant 1 N
//      operator — against csc-sim's core (runtime::simulate, no recordings) on the same file:
//      ns per period of both and their ratio (goal ≤ 3×). The floor must follow the same
//      trajectory: its final x_s1 is compared with the simulator's.
//  [2] Speed: runtime::simulate and the csc-sim process on ch6_delay, scale_4x4, ch11_2x2,
//      ch8_two_link, with full-rate recordings and without (--no-record): simulated time over
//      the wall time of a long run minus that of a 1 ms run (startup excluded).
//  [3] The formatting floor of a recording: values std::to_chars really formats per period
//      (the recorder reuses the text of unchanged and repeated values) × ns per value, and
//      what that allows on this machine's cores.
//
//   bench_sim_speed [simulated_seconds=60] [repetitions=5]
#include <unistd.h>

#include <algorithm>
#include <bit>
#include <chrono>
#include <cmath>
#include <cstdio>
#include <cstdlib>
#include <filesystem>
#include <string>
#include <thread>
#include <vector>

#include "control/architectures/csc_bilateral.hpp"
#include "model/rk4.hpp"
#include "runtime/child_process.hpp"
#include "runtime/offline_sim.hpp"
#include "runtime/recording.hpp"
#include "runtime/shortest_text.hpp"
#include "runtime/trial.hpp"

using namespace csc;

namespace {

using Clock = std::chrono::steady_clock;

double seconds_since(Clock::time_point t0) { return std::chrono::duration<double>(Clock::now() - t0).count(); }

double median(std::vector<double> v) {
  std::sort(v.begin(), v.end());
  return v.empty() ? std::nan("") : v[v.size() / 2];
}

std::string source(const std::string& rel) { return std::string(CSC_SOURCE_DIR) + "/" + rel; }

/// A private directory for recordings, removed at the end.
struct TempDir {
  std::string path;
  TempDir() {
    std::string t = (std::filesystem::temp_directory_path() / "bench-sim-XXXXXX").string();
    if (!mkdtemp(t.data())) throw std::runtime_error("mkdtemp failed");
    path = t;
  }
  ~TempDir() {
    std::error_code ec;
    std::filesystem::remove_all(path, ec);
  }
};

// ---- [1] the floor ----------------------------------------------------------------------

struct FloorResult {
  double ns_per_period = 0;
  double x_s1 = 0;  // at the end
};

/// ch6_delay by hand: operator → master (T = 0, same period), master → slave and slave →
/// master through rings of `delay` periods, each node reading its plant (one RK4 step under the
/// held command), running its law and writing the command, in csc-sim's order.
FloorResult floor_loop(const runtime::Trial& trial, std::uint64_t ticks) {
  const auto& arch = dynamic_cast<const control::CscBilateralArchitecture&>(*trial.arch);
  const auto& P = arch.params();
  const control::CscMasterLaw m = control::make_master_law(P, arch.design().gains);
  const control::CscSlaveLaw s = control::make_slave_law(P, arch.design().gains);
  const double k_e = 50.0, b_e = 0.0, F_m = 1.0;  // the file's spring and constant operator
  const double h = static_cast<double>(trial.period_ns) * 1e-9;
  const auto delay = static_cast<std::size_t>(std::llround(0.5 / h));
  using State = std::array<double, 2>;
  auto plant = [](const model::JointModel& j, double u, double ke, double be) {
    return [=](double, const State& x) noexcept { return State{x[1], j.a1 * x[0] + j.a2 * x[1] + j.b * (u - (ke * x[0] + be * x[1])) + 0.0}; };
  };
  std::vector<double> s_m_line(delay, 0.0), F_m_line(delay, 0.0), s_s_line(delay, 0.0);
  State xm{}, xs{};
  double um = 0, us = 0, t = 0;
  const auto t0 = Clock::now();
  for (std::uint64_t k = 0; k < ticks; ++k) {
    const std::size_t slot = k % delay;  // written `delay` periods ago, rewritten now
    // Master: plant step, Eq (6.32) on s_s(t − T) and F_m now.
    xm = model::rk4_step(plant(P.master, um, 0.0, 0.0), t, xm, h);
    const double s_s_d = s_s_line[slot];
    um = m.input(xm[0], xm[1], s_s_d, F_m);
    const double s_m = m.composite(xm[0], xm[1]);
    // Slave: plant step against the spring, Eq (6.33)/(6.26) on s_m(t − T), F_m(t − T).
    xs = model::rk4_step(plant(P.slave, us, k_e, b_e), t, xs, h);
    us = s.input(xs[0], xs[1], s_m_line[slot], F_m_line[slot]);
    s_m_line[slot] = s_m;
    F_m_line[slot] = F_m;
    s_s_line[slot] = s.composite(xs[0], xs[1]);
    t += h;
  }
  FloorResult r;
  r.ns_per_period = seconds_since(t0) * 1e9 / static_cast<double>(ticks);
  r.x_s1 = xs[0];
  return r;
}

// ---- [2] speed ----------------------------------------------------------------------------

/// Wall time of runtime::simulate (setup included: subtracted by the caller).
double simulate_wall(const std::string& file, double duration_s, const std::string& dir, runtime::SimResult* out = nullptr) {
  auto trial = runtime::load_trial(file, {});
  runtime::SimOptions o(dir, duration_s);
  if (out) o.capture = {"x_s1"};
  const auto t0 = Clock::now();
  runtime::SimResult r = runtime::simulate(*trial, o);
  const double w = seconds_since(t0);
  if (out) *out = std::move(r);
  return w;
}

/// Wall time of a csc-sim process.
double tool_wall(const std::string& exe, const std::string& file, double duration_s, const std::string& dir) {
  std::vector<std::string> argv{exe, file, "--duration", std::to_string(duration_s), "--no-plot"};
  if (dir.empty()) argv.push_back("--no-record");
  else argv.insert(argv.end(), {"--output", dir});
  runtime::ChildOptions co;
  co.output_path = "/dev/null";
  const auto t0 = Clock::now();
  const int rc = runtime::run_child(argv, co);
  const double w = seconds_since(t0);
  if (rc != 0) throw std::runtime_error(file + ": csc-sim exited with " + std::to_string(rc));
  return w;
}

/// Simulated time per wall time of the simulation beyond startup, median over `reps`.
template <class Run>
double speed(Run&& run, double duration_s, int reps) {
  std::vector<double> v;
  for (int r = 0; r < reps; ++r) {
    const double w = run(duration_s) - run(0.001);
    v.push_back((duration_s - 0.001) / std::max(w, 1e-9));
  }
  return median(v);
}

// ---- [3] the formatting floor -------------------------------------------------------------

struct FormatFloor {
  double values_per_period = 0;  // formatted with to_chars (changed, not a repeat in the row)
  double ns_per_value = 0;
};

FormatFloor format_floor(const std::vector<std::string>& csvs, std::size_t periods) {
  std::vector<double> formatted;
  for (const auto& f : csvs) {
    const runtime::Recording r = runtime::read_recording(f);
    for (std::size_t i = 0; i < r.rows(); ++i) {
      std::vector<std::uint64_t> row;
      for (std::size_t c = 0; c < r.columns.size(); ++c) {
        const double v = r.data[c][i];
        const auto b = std::bit_cast<std::uint64_t>(v);
        const bool same = i > 0 && std::bit_cast<std::uint64_t>(r.data[c][i - 1]) == b;
        const bool repeat = std::find(row.begin(), row.end(), b) != row.end();
        if (!same && !repeat) formatted.push_back(v);
        if (!same) row.push_back(b);
      }
    }
  }
  FormatFloor ff;
  ff.values_per_period = static_cast<double>(formatted.size()) / static_cast<double>(periods);
  char buf[runtime::kMaxDoubleChars];
  std::size_t sink = 0;
  const auto t0 = Clock::now();
  for (double v : formatted) sink += static_cast<std::size_t>(runtime::write_shortest(v, buf) - buf);
  ff.ns_per_value = seconds_since(t0) * 1e9 / static_cast<double>(std::max<std::size_t>(formatted.size(), 1));
  if (sink == 0) std::printf("(nothing formatted)\n");
  return ff;
}

}  // namespace

int main(int argc, char** argv) {
  const double seconds = argc > 1 ? std::atof(argv[1]) : 60.0;
  const int reps = argc > 2 ? std::atoi(argv[2]) : 5;
  const std::string exe = (std::filesystem::canonical("/proc/self/exe").parent_path() / "../nodes/csc-sim").lexically_normal().string();
  const unsigned cores = std::max(1u, std::thread::hardware_concurrency());
  std::printf("bench_sim_speed: %.0f s simulated per run, median of %d, %u cores, load %s\n", seconds, reps, cores,
              [] {
                double l[3] = {0, 0, 0};
                char b[64];
                std::snprintf(b, sizeof b, "%.2f", getloadavg(l, 3) > 0 ? l[0] : -1.0);
                return std::string(b);
              }().c_str());

  // [1] the floor
  const std::string ch6 = source("config/ch6_delay.yaml");
  const auto ticks = static_cast<std::uint64_t>(seconds * 1000);
  std::vector<double> floor_ns, core_ns;
  double floor_x = 0, core_x = 0;
  for (int r = 0; r < reps; ++r) {
    auto trial = runtime::load_trial(ch6, {});
    const FloorResult f = floor_loop(*trial, ticks);
    floor_ns.push_back(f.ns_per_period);
    floor_x = f.x_s1;
    runtime::SimResult res;
    const double w = simulate_wall(ch6, seconds, "", &res) - simulate_wall(ch6, 0.001, "");
    core_ns.push_back(w * 1e9 / static_cast<double>(ticks - 1));
    core_x = res.captured.back().data.back().back();
  }
  const double fl = median(floor_ns), co = median(core_ns);
  std::printf("\n[1] ch6_delay, ns per 1 ms period (3 nodes, 5 streams)\n");
  std::printf("  %-44s %10s %10s\n", "", "ns/period", "x real time");
  std::printf("  %-44s %10.1f %10.0f\n", "floor: hand-inlined loop (Eq 6.44/6.32/6.33)", fl, 1e6 / fl);
  std::printf("  %-44s %10.1f %10.0f\n", "csc-sim core: runtime::simulate, no recording", co, 1e6 / co);
  std::printf("  ratio core / floor: %.2fx (goal <= 3x); final x_s1 floor %.17g, csc-sim %.17g (%s)\n", co / fl, floor_x,
              core_x, floor_x == core_x ? "identical" : "DIFFERENT");

  // [2] speed
  std::printf("\n[2] simulated time / wall time (long run minus a 1 ms run), median of %d\n", reps);
  std::printf("  %-14s %12s %12s %12s %12s\n", "scenario", "core norec", "core rec", "csc-sim norec", "csc-sim rec");
  std::vector<std::string> ch6_csvs;
  TempDir keep;
  for (const char* name : {"ch6_delay", "scale_4x4", "ch11_2x2", "ch8_two_link"}) {
    const std::string file = source(std::string("config/") + name + ".yaml");
    TempDir dir;
    const double core_norec = speed([&](double d) { return simulate_wall(file, d, ""); }, seconds, reps);
    const double core_rec = speed([&](double d) { return simulate_wall(file, d, dir.path); }, seconds, reps);
    const double tool_norec = speed([&](double d) { return tool_wall(exe, file, d, ""); }, seconds, reps);
    const double tool_rec = speed([&](double d) { return tool_wall(exe, file, d, dir.path); }, seconds, reps);
    std::printf("  %-14s %11.0fx %11.0fx %12.0fx %11.0fx\n", name, core_norec, core_rec, tool_norec, tool_rec);
    std::fflush(stdout);
  }
  std::printf("  goals: ch6_delay >= 10000x without, >= 2000x with recordings; scale_4x4 >= 1000x / 500x; ch8_two_link >= 1000x without\n");

  // [3] the formatting floor of ch6_delay's recordings
  simulate_wall(ch6, seconds, keep.path);
  std::vector<std::string> csvs;
  for (const char* n : {"operator", "master", "slave"}) csvs.push_back(keep.path + "/" + n + ".csv");
  const FormatFloor ff = format_floor(csvs, ticks);
  const double fmt_ns = ff.values_per_period * ff.ns_per_value;
  std::printf("\n[3] recording ch6_delay: %.1f values formatted per period (of %s), %.1f ns each = %.0f ns of formatting\n",
              ff.values_per_period, "3 rows", ff.ns_per_value, fmt_ns);
  std::printf("  per period; with the core's %.0f ns on %u cores the bound is %.0f ns/period = %.0fx real time\n", co,
              cores, (fmt_ns + co) / cores, 1e6 / ((fmt_ns + co) / cores));
  return 0;
}
