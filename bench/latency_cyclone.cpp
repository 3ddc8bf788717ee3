// csc-teleop — one-way stream latency through the transports: Cyclone DDS ↔ Cyclone DDS and
// across vendors (Fast DDS ↔ Cyclone DDS), with Fast DDS ↔ Fast DDS as the baseline of the
// same run.
//
// Same process, four participants (two Fast DDS, two Cyclone DDS, each a confined transport:
// 127.0.0.1 only, unicast, no multicast, no shared memory; Fast DDS intraprocess delivery off,
// one Cyclone domain instance per transport), UDP loopback, 1 kHz, CompositeSample with 6
// composites and 12 states. Latency = arrival_ns (set when the subscriber pushes the sample
// into its hand-off ring) − stamp_ns (set just before Publisher::publish()): ring → sender
// thread → write → UDP → receive thread → take → convert → push. The four variants run
// interleaved in blocks so that background load hits them alike.
//
// Configurations: [1] every thread SCHED_OTHER; [2] loop thread SCHED_FIFO 80, sender threads
// SCHED_OTHER (as csc_node runs).
//
// Usage: bench_latency_cyclone [samples per variant = 3000] [block = 250]
#include <pthread.h>
#include <sched.h>
#include <time.h>
#include <unistd.h>

#include <algorithm>
#include <chrono>
#include <cstdio>
#include <cstdlib>
#include <functional>
#include <memory>
#include <stdexcept>
#include <string>
#include <thread>
#include <vector>

#include "transport/cyclonedds/cyclonedds_transport.hpp"
#include "transport/fastdds/fastdds_transport.hpp"

namespace {

using namespace csc::transport;

constexpr std::uint16_t kN = 6;
constexpr std::uint16_t kExtra = 12;
constexpr std::int64_t kPeriodNs = 1'000'000;  // 1 kHz
constexpr int kWarmup = 200;

void sleep_until(std::int64_t t) {
  timespec ts{static_cast<time_t>(t / 1'000'000'000), static_cast<long>(t % 1'000'000'000)};
  while (clock_nanosleep(CLOCK_MONOTONIC, TIMER_ABSTIME, &ts, nullptr) != 0) {
  }
}

template <typename Pred>
bool wait_until(Pred pred, int timeout_ms) {
  for (int i = 0; i < timeout_ms / 2; ++i) {
    if (pred()) return true;
    std::this_thread::sleep_for(std::chrono::milliseconds(2));
  }
  return pred();
}

struct Stats {
  std::size_t n = 0;
  double median_us = 0, p90_us = 0, p99_us = 0, max_us = 0, min_us = 0;
};

Stats stats(std::vector<std::int64_t> v) {
  Stats s;
  s.n = v.size();
  if (v.empty()) return s;
  std::sort(v.begin(), v.end());
  const auto at = [&](double q) {
    return static_cast<double>(v[std::min(v.size() - 1, static_cast<std::size_t>(q * static_cast<double>(v.size())))]) / 1000.0;
  };
  s.min_us = static_cast<double>(v.front()) / 1000.0;
  s.median_us = at(0.5);
  s.p90_us = at(0.9);
  s.p99_us = at(0.99);
  s.max_us = static_cast<double>(v.back()) / 1000.0;
  return s;
}

/// One writer → reader pair through the transport seam.
struct Variant {
  std::string name;
  std::unique_ptr<Publisher> pub;
  std::unique_ptr<Subscriber> sub;
  std::vector<std::int64_t> lat;
  std::uint64_t seq = 0, sent = 0;
  bool record = false;

  void drain() {
    Sample r;
    while (sub->pop(r))
      if (record && lat.size() < lat.capacity()) lat.push_back(r.arrival_ns - r.h.stamp_ns);
  }

  void run(int count, std::int64_t& deadline) {
    Sample s;
    s.n = kN;
    s.n_extra = kExtra;
    for (int i = 0; i < kN + kExtra; ++i) s.v[i] = 0.001 * i;
    for (int i = 0; i < count; ++i) {
      deadline += kPeriodNs;
      sleep_until(deadline);
      s.h.seq = seq++;
      s.h.stamp_ns = monotonic_ns();
      pub->publish(s);
      sent += record ? 1 : 0;
      drain();
    }
  }
};

template <typename Pub, typename Sub>
Variant make_variant(const std::string& name, std::unique_ptr<Pub> pub, std::unique_ptr<Sub> sub) {
  const auto t0 = monotonic_ns();
  if (!wait_until([&] { return pub->matched() >= 1 && sub->matched() >= 1; }, 5000))
    throw std::runtime_error(name + ": no match within 5 s");
  std::printf("  %-24s matched in %.1f ms\n", name.c_str(), static_cast<double>(monotonic_ns() - t0) / 1e6);
  Variant v;
  v.name = name;
  v.pub = std::move(pub);
  v.sub = std::move(sub);
  return v;
}

TopicSpec topic(const std::string& name, const std::string& node) {
  TopicSpec t;
  t.topic = name;
  t.kind = StreamKind::Composite;
  t.node = node;
  return t;
}

void measure(const char* title, std::vector<Variant>& vs, int samples, int block) {
  std::int64_t deadline = monotonic_ns();
  for (auto& v : vs) {
    v.record = false;
    v.run(kWarmup, deadline);
  }
  std::this_thread::sleep_for(std::chrono::milliseconds(50));
  for (auto& v : vs) {
    v.drain();
    v.lat.clear();
    v.lat.reserve(static_cast<std::size_t>(samples));
    v.sent = 0;
    v.record = true;
  }
  deadline = monotonic_ns();
  for (int done = 0; done < samples; done += block) {
    const int n = std::min(block, samples - done);
    for (auto& v : vs) v.run(n, deadline);
  }
  std::this_thread::sleep_for(std::chrono::milliseconds(200));
  for (auto& v : vs) {
    v.drain();
    v.record = false;
  }
  double load[3] = {0, 0, 0};
  if (getloadavg(load, 3) < 0) load[0] = -1;
  std::printf("\n%s (loadavg %.2f)\n", title, load[0]);
  std::printf("| %-24s | %6s | %6s | %8s | %8s | %8s | %8s | %8s |\n", "variant", "n", "lost",
              "min us", "median", "p90", "p99", "max");
  std::printf("|%s|\n", std::string(104, '-').c_str());
  for (auto& v : vs) {
    const Stats s = stats(v.lat);
    std::printf("| %-24s | %6zu | %6llu | %8.1f | %8.1f | %8.1f | %8.1f | %8.1f |\n", v.name.c_str(),
                s.n, static_cast<unsigned long long>(v.sent - s.n), s.min_us, s.median_us, s.p90_us,
                s.p99_us, s.max_us);
  }
}

bool set_self_fifo(int priority) {
  sched_param sp{};
  sp.sched_priority = priority;
  return pthread_setschedparam(pthread_self(), priority > 0 ? SCHED_FIFO : SCHED_OTHER, &sp) == 0;
}

}  // namespace

int main(int argc, char** argv) {
  const int samples = argc > 1 ? std::max(100, std::atoi(argv[1])) : 3000;
  const int block = argc > 2 ? std::max(50, std::atoi(argv[2])) : 250;

  NetworkSettings s;
  s.domain = 100 + static_cast<int>(::getpid() % 100);
  s.partition = "bench-cyc-" + std::to_string(::getpid());
  s.interfaces = {"127.0.0.1"};
  s.shared_memory = false;
  NetworkSettings fs = s, cs = s;
  fs.backend = "fastdds";
  cs.backend = "cyclonedds";

  FastDdsTransport::set_intraprocess_delivery(false);
  try {
    std::printf("one-way latency through the transports, same process, UDP loopback (confined), "
                "1 kHz, CompositeSample %u+%u doubles, %d samples per variant and configuration "
                "(+%d warm-up), interleaved blocks of %d, %u CPUs\n",
                kN, kExtra, samples, kWarmup, block, std::thread::hardware_concurrency());
    auto f1 = std::make_unique<FastDdsTransport>(fs, "csc-bench-fast-1");
    auto f2 = std::make_unique<FastDdsTransport>(fs, "csc-bench-fast-2");
    auto c1 = std::make_unique<CycloneDdsTransport>(cs, "csc-bench-cyclone-1");
    auto c2 = std::make_unique<CycloneDdsTransport>(cs, "csc-bench-cyclone-2");
    std::printf("  %s\n  %s\n", f1->describe().c_str(), c1->describe().c_str());
    std::vector<Variant> vs;
    vs.push_back(make_variant("fast -> fast", f1->open_publisher(topic("csc_bench_ff", "master")),
                              f2->open_subscriber(topic("csc_bench_ff", "slave"))));
    vs.push_back(make_variant("cyclone -> cyclone", c1->open_publisher(topic("csc_bench_cc", "master")),
                              c2->open_subscriber(topic("csc_bench_cc", "slave"))));
    vs.push_back(make_variant("fast -> cyclone", f1->open_publisher(topic("csc_bench_fc", "master")),
                              c2->open_subscriber(topic("csc_bench_fc", "slave"))));
    vs.push_back(make_variant("cyclone -> fast", c1->open_publisher(topic("csc_bench_cf", "master")),
                              f2->open_subscriber(topic("csc_bench_cf", "slave"))));

    measure("[1] default scheduling: every thread SCHED_OTHER", vs, samples, block);
    if (set_self_fifo(80))
      measure("[2] loop SCHED_FIFO 80, senders SCHED_OTHER (as csc_node runs)", vs, samples, block);
    else
      std::printf("\n[2] skipped: SCHED_FIFO not permitted\n");
    set_self_fifo(0);
    for (auto& v : vs)
      std::printf("%s: publisher dropped %llu, subscriber dropped %llu\n", v.name.c_str(),
                  static_cast<unsigned long long>(v.pub->dropped()),
                  static_cast<unsigned long long>(v.sub->dropped()));
  } catch (const std::exception& e) {
    set_self_fifo(0);
    std::fprintf(stderr, "bench_latency_cyclone: %s\n", e.what());
    return 1;
  }
  return 0;
}
