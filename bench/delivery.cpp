// csc-teleop — how stream samples are delivered to the ports that want them: three schemes on
// the raw vendor API, and the transport itself, by CPU and samples taken.
//
// k writer nodes each write one stream at 1 kHz; l reader nodes each have ports for `peers`
// of them (every writer: a Ch 11 slave reading every master; one: an operator reading its own
// master). Every participant is in this process (UDP loopback between them, Fast DDS
// intraprocess delivery off: like separate processes).
//  (a) per-writer topics: a topic per writer, a reader per port on its writer's topic (what
//      the transport does, dds::stream_topic);
//  (b) one keyed topic, a reader per port keeping its writer's instance (the design before);
//  (c) one keyed topic, one demultiplexing reader per participant handing each sample to the
//      port of its key;
//  (d) the transport (a), with its rings and sender threads.
// CPU: getrusage of this process over the run (every middleware thread included), in % of one
// core; taken: samples the readers took per second; useful: those a port wanted.
//
// Usage: bench_delivery [seconds = 4] [vendors = fastdds,cyclonedds,mixed] [k = 4] [l = 4]
#include <sys/resource.h>
#include <time.h>

#include <atomic>
#include <cstdio>
#include <cstdlib>
#include <cstring>
#include <memory>
#include <sstream>
#include <string>
#include <thread>
#include <vector>

#include "raw_dds.hpp"
#include "runtime/network_transport.hpp"
#include "transport/dds/dds_limits.hpp"
#include "transport/dds/dds_transport.hpp"
#include "transport/fastdds/fastdds_transport.hpp"

namespace {

using namespace csc;
using transport::StreamKind;

double cpu_seconds() {
  rusage u{};
  getrusage(RUSAGE_SELF, &u);
  return static_cast<double>(u.ru_utime.tv_sec + u.ru_stime.tv_sec) +
         1e-6 * static_cast<double>(u.ru_utime.tv_usec + u.ru_stime.tv_usec);
}

void sleep_until(std::int64_t t) {
  timespec ts{static_cast<time_t>(t / 1'000'000'000), static_cast<long>(t % 1'000'000'000)};
  while (clock_nanosleep(CLOCK_MONOTONIC, TIMER_ABSTIME, &ts, nullptr) != 0) {
  }
}

template <typename Pred>
bool wait_until(Pred pred, int timeout_ms) {
  for (int i = 0; i < timeout_ms / 5; ++i) {
    if (pred()) return true;
    std::this_thread::sleep_for(std::chrono::milliseconds(5));
  }
  return pred();
}

std::string writer_name(int i) { return "w" + std::to_string(i); }

struct Counts {
  std::atomic<std::uint64_t> taken{0}, useful{0};
};

struct Result {
  double cpu_pct = 0, taken_per_s = 0, useful_per_s = 0;
  bool matched = false;
};

/// The peers reader `j` reads: every writer, or writer j only.
std::vector<int> peers_of(int j, int k, bool every) {
  if (!every) return {j % k};
  std::vector<int> v;
  for (int i = 0; i < k; ++i) v.push_back(i);
  return v;
}

/// Writes from one thread at 1 kHz for `seconds`; CPU of the whole process meanwhile.
template <typename Write>
Result drive(int k, double seconds, Write&& write, Counts& c) {
  transport::Sample s;
  s.n = 2;
  const auto periods = static_cast<std::int64_t>(seconds * 1000);
  std::int64_t t = transport::monotonic_ns();
  const double c0 = cpu_seconds();
  c.taken = 0;
  c.useful = 0;
  for (std::int64_t p = 0; p < periods; ++p) {
    t += 1'000'000;
    sleep_until(t);
    for (int i = 0; i < k; ++i) {
      s.h.seq = static_cast<std::uint64_t>(p);
      s.h.source = static_cast<std::uint32_t>(i);
      s.h.stamp_ns = transport::monotonic_ns();
      write(i, s);
    }
  }
  std::this_thread::sleep_for(std::chrono::milliseconds(50));
  Result r;
  r.cpu_pct = 100.0 * (cpu_seconds() - c0) / seconds;
  r.taken_per_s = static_cast<double>(c.taken.load()) / seconds;
  r.useful_per_s = static_cast<double>(c.useful.load()) / seconds;
  return r;
}

enum class Scheme { PerWriterTopics, KeyedReaderPerPort, KeyedDemuxReader };

Result raw_scheme(Scheme scheme, const std::string& wv, const std::string& rv, const transport::NetworkSettings& s, int k,
                  int l, bool every, double seconds) {
  Counts c;
  std::vector<std::unique_ptr<bench::RawParticipant>> writers, readers;
  std::vector<int> w;
  const std::string base = "csc_bench_delivery";
  for (int i = 0; i < k; ++i) {
    writers.push_back(bench::make_raw_participant(wv, s, "bench-w" + std::to_string(i)));
    const std::string topic = scheme == Scheme::PerWriterTopics ? transport::dds::stream_topic(base, writer_name(i)) : base;
    w.push_back(writers.back()->add_writer(topic, StreamKind::Composite, writer_name(i)));
  }
  std::vector<std::pair<int, int>> matched_needed;  // (reader participant, reader index)
  for (int j = 0; j < l; ++j) {
    readers.push_back(bench::make_raw_participant(rv, s, "bench-r" + std::to_string(j)));
    const auto peers = peers_of(j, k, every);
    if (scheme == Scheme::KeyedDemuxReader) {
      auto wanted = std::make_shared<std::vector<std::string>>();
      for (int p : peers) wanted->push_back(writer_name(p));
      readers.back()->add_reader(base, StreamKind::Composite, [&c, wanted](const bench::RawSample& x) {
        ++c.taken;
        for (const auto& n : *wanted)
          if (n == x.key) ++c.useful;  // handed to that port
      });
      continue;
    }
    for (int p : peers) {
      const std::string name = writer_name(p);
      const std::string topic = scheme == Scheme::PerWriterTopics ? transport::dds::stream_topic(base, name) : base;
      readers.back()->add_reader(topic, StreamKind::Composite, [&c, name](const bench::RawSample& x) {
        ++c.taken;
        if (name == x.key) ++c.useful;
      });
    }
  }
  Result r;
  r.matched = wait_until(
      [&] {
        for (int i = 0; i < k; ++i)
          if (writers[static_cast<std::size_t>(i)]->writer_matched(w[static_cast<std::size_t>(i)]) < 1) return false;
        return true;
      },
      8000);
  std::this_thread::sleep_for(std::chrono::milliseconds(500));  // the rest of the matching
  const Result d = drive(k, seconds, [&](int i, const transport::Sample& smp) { writers[static_cast<std::size_t>(i)]->write(w[static_cast<std::size_t>(i)], smp); }, c);
  r.cpu_pct = d.cpu_pct;
  r.taken_per_s = d.taken_per_s;
  r.useful_per_s = d.useful_per_s;
  return r;
}

/// The transport: per-writer topics with its rings, sender threads and the readers' rings
/// drained by a thread standing in for the loops.
Result ours(const std::string& wv, const std::string& rv, const transport::NetworkSettings& s, int k, int l, bool every,
            double seconds) {
  Counts c;
  std::vector<std::unique_ptr<transport::Transport>> wt, rt;
  std::vector<std::unique_ptr<transport::dds::DdsPublisher>> pubs;
  std::vector<std::unique_ptr<transport::dds::DdsSubscriber>> subs;
  for (int i = 0; i < k; ++i) {
    auto ws = s;
    ws.backend = wv;
    wt.push_back(runtime::make_network_transport(ws, "bench-w" + std::to_string(i)));
    transport::TopicSpec t;
    t.topic = "csc_bench_delivery";
    t.node = writer_name(i);
    pubs.push_back(dynamic_cast<transport::dds::DdsTransport&>(*wt.back()).open_publisher(t));
  }
  for (int j = 0; j < l; ++j) {
    auto rs = s;
    rs.backend = rv;
    rt.push_back(runtime::make_network_transport(rs, "bench-r" + std::to_string(j)));
    for (int p : peers_of(j, k, every)) {
      transport::TopicSpec t;
      t.topic = "csc_bench_delivery";
      t.node = "r" + std::to_string(j);
      t.instance = writer_name(p);
      subs.push_back(dynamic_cast<transport::dds::DdsTransport&>(*rt.back()).open_subscriber(t));
    }
  }
  Result r;
  r.matched = wait_until(
      [&] {
        for (auto& p : pubs)
          if (p->matched() < 1) return false;
        for (auto& x : subs)
          if (x->matched() < 1) return false;
        return true;
      },
      8000);
  std::atomic<bool> run{true};
  std::thread loops([&] {  // the loops' pops, every millisecond
    transport::Sample x;
    while (run.load()) {
      for (auto& sub : subs)
        while (sub->pop(x)) ++c.useful;
      std::this_thread::sleep_for(std::chrono::milliseconds(1));
    }
  });
  const Result d = drive(k, seconds, [&](int i, const transport::Sample& smp) { pubs[static_cast<std::size_t>(i)]->publish(smp); }, c);
  run = false;
  loops.join();
  std::uint64_t taken = 0;
  for (auto& x : subs) taken += x->received() + x->foreign();
  r.cpu_pct = d.cpu_pct;
  r.taken_per_s = static_cast<double>(taken) / seconds;  // since matching, a slight overcount
  r.useful_per_s = d.useful_per_s;
  return r;
}

}  // namespace

int main(int argc, char** argv) {
  const double seconds = argc > 1 ? std::atof(argv[1]) : 4.0;
  std::vector<std::string> vendors;
  std::stringstream vs(argc > 2 ? argv[2] : "fastdds,cyclonedds,mixed");
  for (std::string v; std::getline(vs, v, ',');) vendors.push_back(v);
  const int k = argc > 3 ? std::atoi(argv[3]) : 4;
  const int l = argc > 4 ? std::atoi(argv[4]) : 4;
  transport::FastDdsTransport::set_intraprocess_delivery(false);
  std::printf("bench_delivery: %d writers at 1 kHz, %d reading nodes, every participant in this process (UDP loopback), "
              "%.0f s per row; CPU in %% of one core (whole process)\n",
              k, l, seconds);
  std::printf("| %-10s | %-22s | %-44s | %7s | %11s | %11s |\n", "vendors", "pattern", "scheme", "CPU %", "taken/s",
              "useful/s");
  int run = 0;
  for (const auto& v : vendors) {
    const std::string wv = v == "mixed" ? "fastdds" : v, rv = v == "mixed" ? "cyclonedds" : v;
    for (bool every : {true, false}) {
      const std::string pattern = std::to_string(l) + " readers x " + (every ? std::to_string(k) : "1") + " peers";
      auto row = [&](const char* scheme, const Result& r) {
        std::printf("| %-10s | %-22s | %-44s | %7.1f | %11.0f | %11.0f |%s\n", v.c_str(), pattern.c_str(), scheme,
                    r.cpu_pct, r.taken_per_s, r.useful_per_s, r.matched ? "" : " (not all matched)");
        std::fflush(stdout);
      };
      auto settings = [&] {
        transport::NetworkSettings s;
        s.domain = 150 + static_cast<int>(::getpid() % 50);
        s.partition = "bench-delivery-" + std::to_string(::getpid()) + "-" + std::to_string(run++);
        s.interfaces = {"127.0.0.1"};
        return s;
      };
      row("(a) per-writer topics, reader per port", raw_scheme(Scheme::PerWriterTopics, wv, rv, settings(), k, l, every, seconds));
      row("(b) keyed topic, reader per port", raw_scheme(Scheme::KeyedReaderPerPort, wv, rv, settings(), k, l, every, seconds));
      row("(c) keyed topic, demux reader per node", raw_scheme(Scheme::KeyedDemuxReader, wv, rv, settings(), k, l, every, seconds));
      row("(d) the transport (per-writer topics)", ours(wv, rv, settings(), k, l, every, seconds));
    }
  }
  return 0;
}
