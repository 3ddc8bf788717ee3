// csc-teleop — CPU per node per tick of a trial over DDS, against a floor program doing the
// same per-tick work with the vendor's raw API.
//
// The floor: one process per node of the trial, each with one participant configured exactly
// like ours (the confined transport and QoS of transport/<vendor>/*_qos.hpp) and, in a 1 kHz
// clock_nanosleep loop on its main thread, the node's device read and write (the trial's own
// simulated device), a DataWriter::write / dds_write per output stream and a take loop per
// input stream (polled, no listener), nothing else: no hand-off thread, no status, no
// recording, no launcher.
// Ours: the same trial file as csc-operator/csc-master/csc-slave processes (recordings on, status
// at 10 Hz), then the whole trial with csc-launch.
// CPU is read from /proc/PID/stat (utime + stime, every thread, exited ones included) over a
// window in the middle of the run, so start-up (participants, discovery) is excluded. Runs
// alternate floor / ours; medians over the runs are printed with their ratios.
//
// Usage: bench_node_cpu [--seconds M=10] [--runs N=3] [--vendors fastdds,cyclonedds]
//                       [--trial config/ch6_nodelay.yaml]
// (Internally: bench_node_cpu --floor-node NAME --vendor V --domain D --partition P
//                             --start-ns T --seconds S --trial FILE)
#include <signal.h>
#include <sys/wait.h>
#include <time.h>
#include <unistd.h>

#include <algorithm>
#include <cstdio>
#include <cstdlib>
#include <cstring>
#include <fstream>
#include <map>
#include <memory>
#include <sstream>
#include <string>
#include <thread>
#include <vector>

#include "raw_dds.hpp"
#include "runtime/child_process.hpp"
#include "runtime/trial.hpp"
#include "transport/clock.hpp"
#include "transport/dds/dds_limits.hpp"

namespace {

using namespace csc;

std::string arg_value(int argc, char** argv, const std::string& key, const std::string& fallback) {
  for (int i = 1; i + 1 < argc; ++i)
    if (key == argv[i]) return argv[i + 1];
  return fallback;
}

void sleep_until(std::int64_t t) {
  timespec ts{static_cast<time_t>(t / 1'000'000'000), static_cast<long>(t % 1'000'000'000)};
  while (clock_nanosleep(CLOCK_MONOTONIC, TIMER_ABSTIME, &ts, nullptr) != 0) {
  }
}

/// One floor node: the device and the streams of node `name`, 1 kHz from `start_ns` for `seconds`.
int floor_node(int argc, char** argv) {
  const std::string name = arg_value(argc, argv, "--floor-node", "");
  const std::string vendor = arg_value(argc, argv, "--vendor", "fastdds");
  const std::vector<std::string> sets{"network.backend=" + vendor,
                                      "network.domain=" + arg_value(argc, argv, "--domain", "0"),
                                      "network.partition=" + arg_value(argc, argv, "--partition", "floor")};
  auto trial = runtime::load_trial(arg_value(argc, argv, "--trial", ""), sets);
  runtime::TrialNode& n = *trial->node(name);
  auto raw = bench::make_raw_participant(vendor, n.network, "floor-" + name);
  std::vector<int> writers, readers;
  for (const auto& o : n.spec.outputs) writers.push_back(raw->add_writer(transport::dds::stream_topic(o.topic, n.name), o.kind, n.name));
  for (const auto& i : n.spec.inputs) readers.push_back(raw->add_reader(transport::dds::stream_topic(i.topic, i.peer), i.kind));
  const std::int64_t start = std::stoll(arg_value(argc, argv, "--start-ns", "0"));
  const auto ticks = static_cast<std::int64_t>(std::stod(arg_value(argc, argv, "--seconds", "10")) * 1000);
  const std::int64_t period = trial->period_ns;
  device::DeviceState state{};
  std::array<double, device::kMaxJoints> command{};
  transport::Sample s{};
  std::uint64_t taken = 0;
  n.device->start(start);
  for (std::int64_t k = 0; k < ticks; ++k) {
    const std::int64_t t = start + k * period;
    sleep_until(t);
    const std::int64_t now = transport::monotonic_ns();
    for (int r : readers) taken += static_cast<std::uint64_t>(raw->take_all(r));
    n.device->read(now, state);
    n.device->write(now, command.data());
    for (std::size_t o = 0; o < n.spec.outputs.size(); ++o) {
      s.n = static_cast<std::uint16_t>(n.spec.outputs[o].width);
      for (int j = 0; j < s.n; ++j) s.v[j] = state.position[static_cast<std::size_t>(j)];
      s.h.seq = static_cast<std::uint64_t>(k);
      s.h.stamp_ns = now;
      s.h.fingerprint = trial->fingerprint;
      raw->write(writers[o], s);
    }
  }
  std::printf("floor %s: %lld ticks, %llu samples taken\n", name.c_str(), static_cast<long long>(ticks),
              static_cast<unsigned long long>(taken));
  return taken > 0 || n.spec.inputs.empty() ? 0 : 1;
}

// --- Orchestration ---------------------------------------------------------------------------

/// CPU seconds (user + system, every thread) of a process so far; -1 if it is gone.
double cpu_s(pid_t pid) {
  std::ifstream in("/proc/" + std::to_string(pid) + "/stat");
  std::string text((std::istreambuf_iterator<char>(in)), std::istreambuf_iterator<char>());
  const auto close = text.rfind(')');
  if (close == std::string::npos) return -1;
  std::istringstream f(text.substr(close + 2));
  std::string field;
  double ut = 0, st = 0;
  for (int i = 3; i <= 15 && f >> field; ++i) {
    if (i == 14) ut = std::stod(field);
    if (i == 15) st = std::stod(field);
  }
  return (ut + st) / static_cast<double>(sysconf(_SC_CLK_TCK));
}

/// Children of `pid` (its direct ones), from /proc/PID/task/*/children.
std::vector<pid_t> children_of(pid_t pid) {
  std::vector<pid_t> out;
  std::ifstream in("/proc/" + std::to_string(pid) + "/task/" + std::to_string(pid) + "/children");
  pid_t c;
  while (in >> c) out.push_back(c);
  return out;
}

std::string self_exe() {
  char b[4096];
  const ssize_t n = readlink("/proc/self/exe", b, sizeof b - 1);
  return n > 0 ? std::string(b, static_cast<std::size_t>(n)) : "";
}

std::string exe(const std::string& tool) { return std::string(CSC_BINARY_DIR) + "/nodes/" + tool; }

struct Window {
  std::map<std::string, double> cpu_per_tick_us;  ///< per process (node name, or "launcher")
  double cores = 0;                               ///< every process together
};

/// Starts the processes of `argv_of`, reads their CPU from `from_s` to `from_s + window_s`
/// after the start (children included when `with_children`), waits for them.
Window measure(const std::map<std::string, std::vector<std::string>>& argv_of, double from_s, double window_s,
               bool with_children, const std::string& log_dir) {
  std::map<std::string, pid_t> pids;
  for (const auto& [name, argv] : argv_of) {
    runtime::ChildOptions o;
    o.output_path = log_dir + "/" + name + ".log";
    o.die_with_parent = true;
    pids[name] = runtime::start_child(argv, o);
  }
  auto sample = [&] {
    std::map<std::string, double> v;
    for (const auto& [name, pid] : pids) {
      v[name] = cpu_s(pid);
      if (with_children)
        for (pid_t c : children_of(pid)) {
          std::ifstream comm("/proc/" + std::to_string(c) + "/comm");
          std::string cn;
          std::getline(comm, cn);
          v[cn.rfind("csc-", 0) == 0 ? cn.substr(4) : cn] += cpu_s(c);
        }
    }
    return v;
  };
  std::this_thread::sleep_for(std::chrono::duration<double>(from_s));
  const auto a = sample();
  std::this_thread::sleep_for(std::chrono::duration<double>(window_s));
  const auto b = sample();
  for (const auto& [name, pid] : pids) runtime::wait_child(pid);
  Window w;
  for (const auto& [name, v] : b) {
    const double d = v - (a.count(name) ? a.at(name) : 0.0);
    w.cpu_per_tick_us[name] = d / (window_s * 1000.0) * 1e6;
    w.cores += d / window_s;
  }
  return w;
}

double median(std::vector<double> v) {
  if (v.empty()) return 0;
  std::sort(v.begin(), v.end());
  return v[v.size() / 2];
}

int orchestrate(int argc, char** argv) {
  const double window_s = std::stod(arg_value(argc, argv, "--seconds", "10"));
  const int runs = std::stoi(arg_value(argc, argv, "--runs", "3"));
  const std::string trial = arg_value(argc, argv, "--trial", std::string(CSC_SOURCE_DIR) + "/config/ch6_nodelay.yaml");
  std::vector<std::string> vendors;
  std::stringstream vs(arg_value(argc, argv, "--vendors", "fastdds,cyclonedds"));
  for (std::string v; std::getline(vs, v, ',');) vendors.push_back(v);
  auto loaded = runtime::load_trial(trial, {});
  std::vector<std::string> nodes;
  for (const auto& n : loaded->nodes) nodes.push_back(n.name);
  char tmpl[] = "/tmp/csc-bench-cpu-XXXXXX";
  const std::string log_dir = mkdtemp(tmpl);
  const double lead_s = 4.0;  // discovery and start before the window
  std::printf("bench_node_cpu: %s, %zu nodes at %.0f Hz, CPU over %.0f s windows, %d runs per variant (median)\n",
              loaded->id.c_str(), nodes.size(), 1e9 / static_cast<double>(loaded->period_ns), window_s, runs);
  std::printf("%-11s %-22s", "vendor", "variant");
  for (const auto& n : nodes) std::printf(" %10s", n.c_str());
  std::printf(" %10s %9s %9s\n", "launcher", "cores", "ratio");
  int domain = 30 + static_cast<int>(getpid() % 50);
  for (const auto& vendor : vendors) {
    std::map<std::string, std::vector<double>> floor, ours, launched;
    std::vector<double> floor_cores, ours_cores, launch_cores;
    for (int r = 0; r < runs; ++r) {
      const std::string part = "bench-cpu-" + std::to_string(getpid()) + "-" + std::to_string(r);
      const std::vector<std::string> sets{"--set", "network.backend=" + vendor, "--set",
                                          "network.domain=" + std::to_string(domain), "--set",
                                          "network.partition=" + part, "--set",
                                          "trial.duration_s=" + std::to_string(lead_s + window_s + 2)};
      // Floor.
      std::map<std::string, std::vector<std::string>> fa;
      const std::int64_t start = transport::monotonic_ns() + 3'000'000'000;
      for (const auto& n : nodes)
        fa[n] = {self_exe(), "--floor-node", n, "--vendor", vendor, "--domain", std::to_string(domain), "--partition",
                 part + "-floor", "--start-ns", std::to_string(start), "--seconds", std::to_string(lead_s + window_s - 2),
                 "--trial", trial};
      const Window f = measure(fa, lead_s, window_s, false, log_dir);
      // Our node processes.
      std::map<std::string, std::vector<std::string>> oa;
      for (const auto& n : nodes) {
        std::vector<std::string> a{exe("csc-" + loaded->node(n)->role), trial, "--node", n, "--output", log_dir + "/run"};
        a.insert(a.end(), sets.begin(), sets.end());
        oa[n] = a;
      }
      const Window o = measure(oa, lead_s, window_s, false, log_dir);
      // The whole trial with csc-launch.
      std::vector<std::string> la{exe("csc-launch"), trial, "--no-live", "--output", log_dir + "/launch"};
      la.insert(la.end(), sets.begin(), sets.end());
      const Window l = measure({{"launcher", la}}, lead_s, window_s, true, log_dir);
      for (const auto& n : nodes) {
        floor[n].push_back(f.cpu_per_tick_us.at(n));
        ours[n].push_back(o.cpu_per_tick_us.at(n));
        launched[n].push_back(l.cpu_per_tick_us.count(n) ? l.cpu_per_tick_us.at(n) : 0.0);
      }
      launched["launcher"].push_back(l.cpu_per_tick_us.at("launcher"));
      floor_cores.push_back(f.cores);
      ours_cores.push_back(o.cores);
      launch_cores.push_back(l.cores);
    }
    auto row = [&](const char* variant, std::map<std::string, std::vector<double>>& m, double cores, bool launcher) {
      std::printf("%-11s %-22s", vendor.c_str(), variant);
      for (const auto& n : nodes) std::printf(" %8.1fus", median(m[n]));
      if (launcher) std::printf(" %8.1fus", median(m["launcher"]));
      else std::printf(" %10s", "-");
      std::printf(" %9.3f %8.2fx\n", cores, cores / median(floor_cores));
    };
    row("floor (raw API)", floor, median(floor_cores), false);
    row("csc nodes", ours, median(ours_cores), false);
    row("csc-launch trial", launched, median(launch_cores), true);
  }
  std::printf("(per node: CPU µs per 1 ms tick; cores: every process of the variant; ratio: cores / floor cores)\n");
  std::printf("logs and recordings in %s\n", log_dir.c_str());
  return 0;
}

}  // namespace

int main(int argc, char** argv) {
  signal(SIGPIPE, SIG_IGN);
  try {
    if (!arg_value(argc, argv, "--floor-node", "").empty()) return floor_node(argc, argv);
    return orchestrate(argc, argv);
  } catch (const std::exception& e) {
    std::fprintf(stderr, "bench_node_cpu: %s\n", e.what());
    return 1;
  }
}
