// csc-teleop — one-way stream latency of the DDS transport against the raw vendor API, on Fast
// DDS and on Cyclone DDS.
//
// Same process, two participants per variant (configured like the transport's: UDP loopback
// only, unicast, no SHM, no data sharing; Fast DDS intraprocess delivery off), 1 kHz,
// CompositeSample with 6 composites and 12 states.
//  (a) ours: stamp just before Publisher::publish() in the loop thread → arrival_ns set when the
//      sample is pushed into the subscriber's hand-off ring (ring → sender thread → write → UDP
//      → listener → take → decode → push);
//  (b) raw: stamp just before filling the wire type and writing it from the loop thread →
//      CLOCK_MONOTONIC right after the take in the reader's listener.
// Variants run interleaved in blocks so that background load hits them alike, under several
// scheduling configurations; the table gives each one's median and p99, and ours against the
// BEST raw configuration of the same vendor measured in the same run (whatever scheduling makes
// the raw path fastest).
//
// Usage: bench_latency [samples per variant and configuration = 4000] [block = 250] [vendors]
#include <pthread.h>
#include <sched.h>
#include <time.h>

#include <algorithm>
#include <atomic>
#include <cstdio>
#include <cstdlib>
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
using transport::Sample;
using transport::StreamKind;

constexpr std::uint16_t kN = 6;
constexpr std::uint16_t kExtra = 12;
constexpr std::int64_t kPeriodNs = 1'000'000;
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
  double median_us = 0, p99_us = 0, max_us = 0;
};

Stats stats(std::vector<std::int64_t> v) {
  Stats s;
  s.n = v.size();
  if (v.empty()) return s;
  std::sort(v.begin(), v.end());
  const auto at = [&](double q) {
    return static_cast<double>(v[std::min(v.size() - 1, static_cast<std::size_t>(q * static_cast<double>(v.size())))]) /
           1000.0;
  };
  s.median_us = at(0.5);
  s.p99_us = at(0.99);
  s.max_us = static_cast<double>(v.back()) / 1000.0;
  return s;
}

Sample bench_sample() {
  Sample s;
  s.n = kN;
  s.n_extra = kExtra;
  for (int i = 0; i < kN + kExtra; ++i) s.v[i] = 0.001 * i;
  return s;
}

/// A variant: writes one sample per call from the calling (loop) thread, records latencies.
class Variant {
 public:
  virtual ~Variant() = default;
  virtual void send(std::uint64_t seq) = 0;
  virtual void collect() = 0;  ///< the loop's drain (ours) or nothing (raw: its listener records)
  void start_recording(std::size_t n) {
    lat_.assign(n, 0);
    n_lat_.store(0);
    sent_ = 0;
    record_.store(true);
  }
  void stop_recording() { record_.store(false); }
  Stats result() const {
    return stats(std::vector<std::int64_t>(lat_.begin(), lat_.begin() + static_cast<std::ptrdiff_t>(n_lat_.load())));
  }
  std::uint64_t sent() const { return sent_; }

 protected:
  void note(std::int64_t latency_ns) {
    if (!record_.load(std::memory_order_relaxed)) return;
    const std::size_t i = n_lat_.load(std::memory_order_relaxed);
    if (i < lat_.size()) {
      lat_[i] = latency_ns;
      n_lat_.store(i + 1, std::memory_order_release);
    }
  }
  bool recording() const { return record_.load(std::memory_order_relaxed); }
  std::uint64_t sent_ = 0;

 private:
  std::vector<std::int64_t> lat_;
  std::atomic<std::size_t> n_lat_{0};
  std::atomic<bool> record_{false};
};

class Ours final : public Variant {
 public:
  Ours(const std::string& vendor, const transport::NetworkSettings& s) {
    a_ = runtime::make_network_transport(s, "csc-bench-ours-pub");
    b_ = runtime::make_network_transport(s, "csc-bench-ours-sub");
    auto& da = dynamic_cast<transport::dds::DdsTransport&>(*a_);
    auto& db = dynamic_cast<transport::dds::DdsTransport&>(*b_);
    transport::TopicSpec t;
    t.topic = "csc_bench_ours_" + vendor;
    t.kind = StreamKind::Composite;
    t.node = "master";
    pub_ = da.open_publisher(t);
    t.node = "slave";
    t.instance = "master";
    sub_ = db.open_subscriber(t);
    if (!wait_until([&] { return pub_->matched() >= 1 && sub_->matched() >= 1; }, 5000))
      throw std::runtime_error("ours: no match within 5 s");
  }
  void send(std::uint64_t seq) override {
    s_.h.seq = seq;
    s_.h.stamp_ns = transport::monotonic_ns();
    pub_->publish(s_);
    sent_ += recording() ? 1 : 0;
    collect();
  }
  void collect() override {
    Sample r;
    while (sub_->pop(r)) note(r.arrival_ns - r.h.stamp_ns);
  }
  transport::dds::DdsTransport& publisher_transport() { return dynamic_cast<transport::dds::DdsTransport&>(*a_); }
  std::uint64_t dropped() const { return pub_->dropped() + sub_->dropped(); }

 private:
  std::unique_ptr<transport::Transport> a_, b_;
  std::unique_ptr<transport::dds::DdsPublisher> pub_;
  std::unique_ptr<transport::dds::DdsSubscriber> sub_;
  Sample s_ = bench_sample();
};

class Raw final : public Variant {
 public:
  Raw(const std::string& vendor, const transport::NetworkSettings& s) {
    pw_ = bench::make_raw_participant(vendor, s, "csc-bench-raw-pub");
    pr_ = bench::make_raw_participant(vendor, s, "csc-bench-raw-sub");
    const std::string topic = "csc_bench_raw_" + vendor;
    w_ = pw_->add_writer(topic, StreamKind::Composite, "master");
    r_ = pr_->add_reader(topic, StreamKind::Composite, [this](const bench::RawSample& x) { note(x.arrival_ns - x.stamp_ns); });
    if (!wait_until([&] { return pw_->writer_matched(w_) >= 1 && pr_->reader_matched(r_) >= 1; }, 5000))
      throw std::runtime_error("raw: no match within 5 s");
  }
  void send(std::uint64_t seq) override {
    s_.h.seq = seq;
    s_.h.stamp_ns = transport::monotonic_ns();
    pw_->write(w_, s_);
    sent_ += recording() ? 1 : 0;
  }
  void collect() override {}

 private:
  std::unique_ptr<bench::RawParticipant> pw_, pr_;
  int w_ = -1, r_ = -1;
  Sample s_ = bench_sample();
};

void run(Variant& v, int count, std::int64_t& deadline, std::uint64_t& seq) {
  for (int i = 0; i < count; ++i) {
    deadline += kPeriodNs;
    sleep_until(deadline);
    v.send(seq++);
  }
}

/// Warm-up, then `samples` per variant in interleaved blocks; returns {ours, raw}.
std::pair<Stats, Stats> measure(Ours& ours, Raw& raw, int samples, int block) {
  std::int64_t deadline = transport::monotonic_ns();
  std::uint64_t seq = 0;
  run(ours, kWarmup, deadline, seq);
  run(raw, kWarmup, deadline, seq);
  std::this_thread::sleep_for(std::chrono::milliseconds(50));
  ours.collect();
  ours.start_recording(static_cast<std::size_t>(samples) + 16);
  raw.start_recording(static_cast<std::size_t>(samples) + 16);
  deadline = transport::monotonic_ns();
  for (int done = 0; done < samples; done += block) {
    const int n = std::min(block, samples - done);
    run(raw, n, deadline, seq);
    run(ours, n, deadline, seq);
  }
  std::this_thread::sleep_for(std::chrono::milliseconds(200));
  ours.collect();
  ours.stop_recording();
  raw.stop_recording();
  return {ours.result(), raw.result()};
}

bool set_self_fifo(int priority) {
  sched_param sp{};
  sp.sched_priority = priority;
  return pthread_setschedparam(pthread_self(), priority > 0 ? SCHED_FIFO : SCHED_OTHER, &sp) == 0;
}

bool pin_self(int cpu) {
  cpu_set_t set;
  CPU_ZERO(&set);
  if (cpu < 0) {
    for (unsigned c = 0; c < std::thread::hardware_concurrency(); ++c) CPU_SET(c, &set);
  } else {
    CPU_SET(static_cast<unsigned>(cpu), &set);
  }
  return pthread_setaffinity_np(pthread_self(), sizeof set, &set) == 0;
}

struct Config {
  const char* name;
  int loop_fifo;    ///< 0: SCHED_OTHER
  int sender_fifo;  ///< ours only
  int cpu;          ///< the loop's CPU (and ours' sender's), -1: any
};

void bench_vendor(const std::string& vendor, int samples, int block) {
  transport::NetworkSettings s;
  s.backend = vendor;
  s.domain = 100 + static_cast<int>(::getpid() % 100);
  s.partition = "bench-" + std::to_string(::getpid()) + "-" + vendor;
  s.interfaces = {"127.0.0.1"};
  // Every entity (so every middleware thread) is created while this thread is SCHED_OTHER.
  Ours ours(vendor, s);
  Raw raw(vendor, s);
  const Config configs[] = {{"[1] every thread SCHED_OTHER", 0, 0, -1},
                            {"[2] loop SCHED_FIFO 80, sender SCHED_OTHER", 80, 0, -1},
                            {"[3] loop SCHED_FIFO 80, sender SCHED_FIFO 79", 80, 79, -1},
                            {"[4] as [2], loop and sender on CPU 1", 80, 0, 1},
                            {"[5] as [1], loop and sender on CPU 1", 0, 0, 1}};
  std::vector<std::pair<Stats, Stats>> results;
  std::vector<const Config*> done;
  for (const Config& c : configs) {
    if (c.loop_fifo > 0 && !set_self_fifo(c.loop_fifo)) {
      std::printf("  %s: skipped (SCHED_FIFO not permitted)\n", c.name);
      continue;
    }
    ours.publisher_transport().set_sender_priority(c.sender_fifo);
    ours.publisher_transport().set_sender_cpu(c.cpu);
    pin_self(c.cpu);
    results.push_back(measure(ours, raw, samples, block));
    done.push_back(&c);
    set_self_fifo(0);
    pin_self(-1);
  }
  ours.publisher_transport().set_sender_priority(0);
  ours.publisher_transport().set_sender_cpu(-1);
  double best_raw_median = 1e18, best_raw_p99 = 1e18;
  for (const auto& r : results) {
    best_raw_median = std::min(best_raw_median, r.second.median_us);
    best_raw_p99 = std::min(best_raw_p99, r.second.p99_us);
  }
  std::printf("\n%s: one-way latency, us (%d samples per variant and configuration, interleaved blocks of %d)\n",
              vendor.c_str(), samples, block);
  std::printf("| %-44s | %9s | %9s | %9s | %9s | %9s | %9s | %6s |\n", "configuration", "raw med", "raw p99",
              "ours med", "ours p99", "med/best", "p99/best", "lost");
  for (std::size_t i = 0; i < results.size(); ++i) {
    const auto& [o, r] = results[i];
    std::printf("| %-44s | %9.1f | %9.1f | %9.1f | %9.1f | %8.2fx | %8.2fx | %6llu |\n", done[i]->name, r.median_us,
                r.p99_us, o.median_us, o.p99_us, o.median_us / best_raw_median, o.p99_us / best_raw_p99,
                static_cast<unsigned long long>(static_cast<std::size_t>(samples) - std::min<std::size_t>(o.n, samples)));
  }
  std::printf("best raw: median %.1f us, p99 %.1f us (targets: ours median <= 1.5x, p99 <= 2x); ours dropped %llu\n",
              best_raw_median, best_raw_p99, static_cast<unsigned long long>(ours.dropped()));
}

}  // namespace

int main(int argc, char** argv) {
  const int samples = argc > 1 ? std::max(100, std::atoi(argv[1])) : 4000;
  const int block = argc > 2 ? std::max(50, std::atoi(argv[2])) : 250;
  std::vector<std::string> vendors;
  std::stringstream vs(argc > 3 ? argv[3] : "fastdds,cyclonedds");
  for (std::string v; std::getline(vs, v, ',');) vendors.push_back(v);
  transport::FastDdsTransport::set_intraprocess_delivery(false);
  std::printf("bench_latency: same process, 2 participants per variant, UDP loopback (confined), 1 kHz, "
              "CompositeSample %u+%u doubles, %u CPUs\n",
              kN, kExtra, std::thread::hardware_concurrency());
  try {
    for (const auto& v : vendors) bench_vendor(v, samples, block);
  } catch (const std::exception& e) {
    set_self_fifo(0);
    std::fprintf(stderr, "bench_latency: %s\n", e.what());
    return 1;
  }
  return 0;
}
