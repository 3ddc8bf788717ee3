// csc-teleop — what keyed stream topics cost: one shared topic with one instance per writer
// (each subscriber keeping its peer's instance and counting the rest) against one keyless topic
// per writer (the layout before keyed topics), in a k × l set-up at 1 kHz.
//
// k writer participants (w1..wk) publish a 2-value composite at 1 kHz. Two subscription
// patterns: "all peers" (l reader participants, each with one subscriber per writer, like the
// Ch 11 slaves summing over every master, Eq 11.5) and "one peer" (k reader participants, reader
// j subscribing to writer j only, like operator j and master j). Everything runs in this process
// over UDP loopback (confined transports, intraprocess delivery off), so the CPU time measured
// (getrusage, user + system, as % of one core) covers writers, DDS threads and readers alike.
//
// Usage: bench_keyed_topics [fastdds|cyclonedds] [k = 4] [l = 4] [seconds = 5]
#include <sys/resource.h>
#include <time.h>
#include <unistd.h>

#include <atomic>
#include <chrono>
#include <cstdio>
#include <cstdlib>
#include <memory>
#include <string>
#include <thread>
#include <vector>

#include "transport/cyclonedds/cyclonedds_transport.hpp"
#include "transport/fastdds/fastdds_transport.hpp"

namespace {

using namespace csc::transport;

double cpu_s() {
  rusage ru{};
  getrusage(RUSAGE_SELF, &ru);
  return static_cast<double>(ru.ru_utime.tv_sec + ru.ru_stime.tv_sec) +
         static_cast<double>(ru.ru_utime.tv_usec + ru.ru_stime.tv_usec) * 1e-6;
}

NetworkSettings settings(const std::string& backend, const std::string& partition) {
  NetworkSettings s;
  s.backend = backend;
  s.domain = 100 + static_cast<int>(::getpid() % 100);
  s.partition = partition;
  s.interfaces = {"127.0.0.1"};
  return s;
}

struct Result {
  double delivered_per_s = 0, foreign_per_s = 0, taken_per_s = 0, cpu_pct = 0;
};

template <typename Tr>
Result run(const std::string& backend, bool keyed, bool all_peers, int k, int l, double seconds, int run_id) {
  const std::string partition = "bench-keys-" + std::to_string(::getpid()) + "-" + std::to_string(run_id);
  std::vector<std::unique_ptr<Tr>> writers, readers;
  std::vector<std::unique_ptr<Publisher>> pubs;
  std::vector<decltype(std::declval<Tr&>().open_subscriber(TopicSpec{}))> subs;
  auto topic_of = [&](int j) { return keyed ? std::string("bench_keyed") : "bench_w" + std::to_string(j); };
  for (int j = 0; j < k; ++j) {
    writers.push_back(std::make_unique<Tr>(settings(backend, partition), "bench-w" + std::to_string(j)));
    TopicSpec t;
    t.topic = topic_of(j);
    t.node = "w" + std::to_string(j);
    pubs.push_back(writers.back()->open_publisher(t));
  }
  const int n_readers = all_peers ? l : k;
  for (int i = 0; i < n_readers; ++i) {
    readers.push_back(std::make_unique<Tr>(settings(backend, partition), "bench-r" + std::to_string(i)));
    for (int j = 0; j < k; ++j) {
      if (!all_peers && j != i) continue;
      TopicSpec t;
      t.topic = topic_of(j);
      t.node = "r" + std::to_string(i);
      t.instance = keyed ? "w" + std::to_string(j) : "";
      subs.push_back(readers.back()->open_subscriber(t));
    }
  }
  // Wait for discovery: every subscriber matched to its writers.
  const int expect = keyed ? k : 1;
  const auto deadline = std::chrono::steady_clock::now() + std::chrono::seconds(10);
  for (;;) {
    bool ok = true;
    for (auto& s : subs) ok = ok && s->matched() >= expect;
    if (ok || std::chrono::steady_clock::now() > deadline) break;
    std::this_thread::sleep_for(std::chrono::milliseconds(20));
  }
  std::this_thread::sleep_for(std::chrono::milliseconds(300));

  std::uint64_t delivered = 0;
  std::uint64_t foreign0 = 0, received0 = 0;
  for (auto& s : subs) {
    foreign0 += s->foreign();
    received0 += s->received();
  }
  const double c0 = cpu_s();
  timespec next{};
  clock_gettime(CLOCK_MONOTONIC, &next);
  const long ticks = static_cast<long>(seconds * 1000);
  Sample smp;
  smp.n = 2;
  for (long t = 0; t < ticks; ++t) {
    smp.h.seq = static_cast<std::uint64_t>(t);
    smp.h.stamp_ns = monotonic_ns();
    for (auto& p : pubs) p->publish(smp);
    Sample in;
    for (auto& s : subs)
      while (s->pop(in)) ++delivered;
    next.tv_nsec += 1'000'000;
    if (next.tv_nsec >= 1'000'000'000) {
      next.tv_nsec -= 1'000'000'000;
      ++next.tv_sec;
    }
    clock_nanosleep(CLOCK_MONOTONIC, TIMER_ABSTIME, &next, nullptr);
  }
  const double c1 = cpu_s();
  std::uint64_t foreign = 0, received = 0;
  for (auto& s : subs) {
    foreign += s->foreign();
    received += s->received();
  }
  Result r;
  r.delivered_per_s = static_cast<double>(delivered) / seconds;
  r.foreign_per_s = static_cast<double>(foreign - foreign0) / seconds;
  r.taken_per_s = static_cast<double>(received - received0) / seconds;
  r.cpu_pct = 100.0 * (c1 - c0) / seconds;
  return r;
}

template <typename Tr>
void bench(const std::string& backend, int k, int l, double seconds) {
  std::printf("%s, k = %d writers at 1 kHz, %.0f s per row\n", backend.c_str(), k, seconds);
  std::printf("%-26s %-10s %12s %12s %12s %8s\n", "layout", "pattern", "taken/s", "delivered/s",
              "foreign/s", "CPU %");
  int id = 0;
  for (bool all : {true, false})
    for (bool keyed : {false, true}) {
      const Result r = run<Tr>(backend, keyed, all, k, l, seconds, id++);
      std::printf("%-26s %-10s %12.0f %12.0f %12.0f %8.1f\n",
                  keyed ? "keyed, filter at reader" : "keyless topic per writer",
                  all ? ("all peers x" + std::to_string(l)).c_str() : "one peer", r.taken_per_s,
                  r.delivered_per_s, r.foreign_per_s, r.cpu_pct);
      std::fflush(stdout);
    }
}

}  // namespace

int main(int argc, char** argv) {
  const std::string backend = argc > 1 ? argv[1] : "fastdds";
  const int k = argc > 2 ? std::atoi(argv[2]) : 4;
  const int l = argc > 3 ? std::atoi(argv[3]) : 4;
  const double seconds = argc > 4 ? std::atof(argv[4]) : 5.0;
  if (backend == "cyclonedds")
    bench<CycloneDdsTransport>(backend, k, l, seconds);
  else
    bench<FastDdsTransport>(backend, k, l, seconds);
  return 0;
}
