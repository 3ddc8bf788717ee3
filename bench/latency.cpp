// csc-teleop — one-way stream latency of the Fast DDS transport against raw Fast DDS.
//
// Same process, two participants per variant, UDP loopback only (the transport's confined QoS:
// UDPv4 whitelisted to 127.0.0.1, unicast locators and initial peers, no multicast, no SHM,
// data sharing off), intraprocess delivery off, 1 kHz, CompositeSample with 6 composites and
// 12 states.
//  (a) ours: stamp_ns just before Publisher::publish() → arrival_ns set when the sample is
//      pushed into the subscriber's hand-off ring (ring → sender thread → write → UDP →
//      listener → take → convert → push);
//  (b) raw:  stamp just before filling the same generated type and DataWriter::write() in the
//      loop thread → CLOCK_MONOTONIC right after take_next_sample() in on_data_available.
// Both variants run interleaved in blocks so that background load hits them alike.
//
// Configurations: [1] every thread SCHED_OTHER; [2] loop thread SCHED_FIFO 80, sender threads
// SCHED_OTHER (what csc_node does); [3] loop SCHED_FIFO 80, senders SCHED_FIFO 79. Fast DDS's
// own threads are SCHED_OTHER in all of them.
//
// Usage: bench_latency [samples per variant = 5000] [block = 250]
#include <pthread.h>
#include <sched.h>
#include <time.h>
#include <unistd.h>

#include <algorithm>
#include <atomic>
#include <chrono>
#include <cstdio>
#include <cstdlib>
#include <memory>
#include <stdexcept>
#include <string>
#include <thread>
#include <vector>

#include <fastdds/dds/domain/DomainParticipant.hpp>
#include <fastdds/dds/domain/DomainParticipantFactory.hpp>
#include <fastdds/dds/publisher/DataWriter.hpp>
#include <fastdds/dds/publisher/Publisher.hpp>
#include <fastdds/dds/subscriber/DataReader.hpp>
#include <fastdds/dds/subscriber/DataReaderListener.hpp>
#include <fastdds/dds/subscriber/SampleInfo.hpp>
#include <fastdds/dds/subscriber/Subscriber.hpp>
#include <fastdds/dds/topic/Topic.hpp>
#include <fastdds/dds/topic/TypeSupport.hpp>

#include "csc_msgs.h"
#include "csc_msgsPubSubTypes.h"
#include "transport/fastdds/fastdds_qos.hpp"
#include "transport/fastdds/fastdds_transport.hpp"

namespace {

using namespace csc::transport;
namespace dds = eprosima::fastdds::dds;
namespace detail = csc::transport::fastdds_detail;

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

// --- (a) ours --------------------------------------------------------------------------------
struct Ours {
  std::unique_ptr<FastDdsTransport> a, b;
  std::unique_ptr<FastDdsPublisher> pub;
  std::unique_ptr<FastDdsSubscriber> sub;
  std::vector<std::int64_t> lat;
  std::uint64_t seq = 0, sent = 0;
  bool record = false;

  explicit Ours(const NetworkSettings& s) {
    a = std::make_unique<FastDdsTransport>(s, "csc-bench-ours-pub");
    b = std::make_unique<FastDdsTransport>(s, "csc-bench-ours-sub");
    TopicSpec t;
    t.topic = "csc_bench_ours";
    t.kind = StreamKind::Composite;
    t.node = "master";
    pub = a->open_publisher(t);
    t.node = "slave";
    sub = b->open_subscriber(t);
    if (!wait_until([&] { return pub->matched() >= 1 && sub->matched() >= 1; }, 5000))
      throw std::runtime_error("ours: no match within 5 s");
  }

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

// --- (b) raw Fast DDS ------------------------------------------------------------------------
struct Raw final : public dds::DataReaderListener {
  dds::DomainParticipant* pw = nullptr;
  dds::DomainParticipant* pr = nullptr;
  int idw = -1, idr = -1;
  int domain = 0;
  dds::DataWriter* writer = nullptr;
  dds::DataReader* reader = nullptr;
  csc::msg::CompositeSample out, in;
  dds::SampleInfo info;
  std::vector<std::int64_t> lat;  // preallocated; filled by the listener thread
  std::atomic<std::size_t> n_lat{0};
  std::atomic<bool> record{false};
  std::uint64_t seq = 0, sent = 0;

  Raw(const NetworkSettings& s, std::size_t capacity) : domain(s.domain) {
    lat.resize(capacity);
    out.s().reserve(16);
    out.state().reserve(32);
    in.s().reserve(16);
    in.state().reserve(32);
    auto* f = dds::DomainParticipantFactory::get_instance();
    idw = detail::acquire_participant_id(s.domain, s.interfaces);
    pw = f->create_participant(static_cast<dds::DomainId_t>(s.domain),
                               detail::participant_qos(s, "csc-bench-raw-pub", idw));
    idr = detail::acquire_participant_id(s.domain, s.interfaces);
    pr = f->create_participant(static_cast<dds::DomainId_t>(s.domain),
                               detail::participant_qos(s, "csc-bench-raw-sub", idr));
    if (pw == nullptr || pr == nullptr) throw std::runtime_error("raw: participant");
    for (auto* p : {pw, pr}) dds::TypeSupport(new csc::msg::CompositeSamplePubSubType()).register_type(p);
    const std::string type = "csc::msg::CompositeSample";
    auto* tw = pw->create_topic("csc_bench_raw", type, dds::TOPIC_QOS_DEFAULT);
    auto* tr = pr->create_topic("csc_bench_raw", type, dds::TOPIC_QOS_DEFAULT);
    writer = pw->create_publisher(detail::publisher_qos(s.partition))
                 ->create_datawriter(tw, detail::stream_writer_qos());
    reader = pr->create_subscriber(detail::subscriber_qos(s.partition))
                 ->create_datareader(tr, detail::stream_reader_qos(), this,
                                     dds::StatusMask::data_available());
    if (writer == nullptr || reader == nullptr) throw std::runtime_error("raw: endpoints");
    if (!wait_until(
            [&] {
              dds::PublicationMatchedStatus pm;
              dds::SubscriptionMatchedStatus sm;
              writer->get_publication_matched_status(pm);
              reader->get_subscription_matched_status(sm);
              return pm.current_count >= 1 && sm.current_count >= 1;
            },
            5000))
      throw std::runtime_error("raw: no match within 5 s");
  }

  ~Raw() override {
    auto* f = dds::DomainParticipantFactory::get_instance();
    if (reader != nullptr) reader->set_listener(nullptr);
    for (auto* p : {pw, pr}) {
      if (p == nullptr) continue;
      p->delete_contained_entities();
      f->delete_participant(p);
    }
    if (idw >= 0) detail::release_participant_id(domain, idw);
    if (idr >= 0) detail::release_participant_id(domain, idr);
  }

  void on_data_available(dds::DataReader* r) override {
    while (r->take_next_sample(&in, &info) == eprosima::fastrtps::types::ReturnCode_t::RETCODE_OK) {
      const std::int64_t now = monotonic_ns();
      if (!info.valid_data || !record.load(std::memory_order_relaxed)) continue;
      const std::size_t i = n_lat.load(std::memory_order_relaxed);
      if (i < lat.size()) {
        lat[i] = now - in.h().stamp_ns();
        n_lat.store(i + 1, std::memory_order_release);
      }
    }
  }

  void run(int count, std::int64_t& deadline) {
    double v[kN + kExtra];
    for (int i = 0; i < kN + kExtra; ++i) v[i] = 0.001 * i;
    out.node("master");
    for (int i = 0; i < count; ++i) {
      deadline += kPeriodNs;
      sleep_until(deadline);
      out.h().seq(seq++);
      out.h().stamp_ns(monotonic_ns());
      out.s().assign(v, v + kN);
      out.state().assign(v + kN, v + kN + kExtra);
      writer->write(&out);
      sent += record ? 1 : 0;
    }
  }
};

void print_row(const char* name, const Stats& s, std::uint64_t sent) {
  std::printf("| %-38s | %6zu | %6llu | %8.1f | %8.1f | %8.1f | %8.1f | %8.1f |\n", name, s.n,
              static_cast<unsigned long long>(sent - s.n), s.min_us, s.median_us,
              s.p90_us, s.p99_us, s.max_us);
}


/// One measured configuration: warm-up, then `samples` per variant in interleaved blocks.
void measure(const char* title, Ours& ours, Raw& raw, int samples, int block) {
  std::int64_t deadline = monotonic_ns();
  ours.record = false;
  raw.record = false;
  ours.run(kWarmup, deadline);
  raw.run(kWarmup, deadline);
  std::this_thread::sleep_for(std::chrono::milliseconds(50));
  ours.drain();
  ours.lat.clear();
  ours.lat.reserve(static_cast<std::size_t>(samples));
  ours.sent = raw.sent = 0;
  raw.n_lat = 0;
  ours.record = true;
  raw.record = true;
  deadline = monotonic_ns();
  for (int done = 0; done < samples; done += block) {
    const int n = std::min(block, samples - done);
    raw.run(n, deadline);
    ours.run(n, deadline);
  }
  std::this_thread::sleep_for(std::chrono::milliseconds(200));
  ours.drain();
  raw.record = false;
  ours.record = false;

  const Stats a = stats(ours.lat);
  const Stats b = stats(std::vector<std::int64_t>(
      raw.lat.begin(), raw.lat.begin() + static_cast<std::ptrdiff_t>(raw.n_lat.load())));
  double load[3] = {0, 0, 0};
  if (getloadavg(load, 3) < 0) load[0] = -1;
  std::printf("\n%s (loadavg %.2f)\n", title, load[0]);
  std::printf("| %-38s | %6s | %6s | %8s | %8s | %8s | %8s | %8s |\n", "variant", "n", "lost",
              "min us", "median", "p90", "p99", "max");
  std::printf("|%s|\n", std::string(118, '-').c_str());
  print_row("(a) ours publish() -> ring push", a, ours.sent);
  print_row("(b) raw write() -> on_data_available", b, raw.sent);
  std::printf("ratio ours/raw: median %.2f, p90 %.2f, p99 %.2f, max %.2f (target median <= 1.5)\n",
              a.median_us / b.median_us, a.p90_us / b.p90_us, a.p99_us / b.p99_us,
              a.max_us / b.max_us);
}

bool set_self_fifo(int priority) {
  sched_param sp{};
  sp.sched_priority = priority;
  return pthread_setschedparam(pthread_self(), priority > 0 ? SCHED_FIFO : SCHED_OTHER, &sp) == 0;
}

}  // namespace

int main(int argc, char** argv) {
  const int samples = argc > 1 ? std::max(100, std::atoi(argv[1])) : 5000;
  const int block = argc > 2 ? std::max(50, std::atoi(argv[2])) : 250;

  NetworkSettings s;
  s.domain = 100 + static_cast<int>(::getpid() % 100);
  s.partition = "bench-" + std::to_string(::getpid());
  s.interfaces = {"127.0.0.1"};
  s.shared_memory = false;

  FastDdsTransport::set_intraprocess_delivery(false);
  try {
    // Every entity (and so every Fast DDS thread) is created while this thread is SCHED_OTHER.
    const auto t0 = monotonic_ns();
    Ours ours(s);
    const auto t1 = monotonic_ns();
    Raw raw(s, static_cast<std::size_t>(samples) + 16);
    const auto t2 = monotonic_ns();
    std::printf("one-way latency, same process, 2 participants per variant, UDP loopback "
                "(confined), 1 kHz, CompositeSample %u+%u doubles, %d samples per variant and "
                "configuration (+%d warm-up), interleaved blocks of %d, %u CPUs\n",
                kN, kExtra, samples, kWarmup, block, std::thread::hardware_concurrency());
    std::printf("match (participants created -> writer/reader matched): ours %.1f ms, raw %.1f ms\n",
                static_cast<double>(t1 - t0) / 1e6, static_cast<double>(t2 - t1) / 1e6);

    measure("[1] default scheduling: every thread SCHED_OTHER", ours, raw, samples, block);

    // As a node runs: loop thread SCHED_FIFO 80 (raw writes from it); the sender threads were
    // created by a SCHED_OTHER thread. Fast DDS's own threads stay SCHED_OTHER throughout.
    if (set_self_fifo(80)) {
      measure("[2] loop SCHED_FIFO 80, ours' sender SCHED_OTHER (as csc_node runs today)", ours,
              raw, samples, block);
      if (ours.a->set_sender_priority(79))
        measure("[3] loop SCHED_FIFO 80, ours' sender SCHED_FIFO 79 (set_sender_priority)", ours,
                raw, samples, block);
    } else {
      std::printf("\n[2], [3] skipped: SCHED_FIFO not permitted\n");
    }
    set_self_fifo(0);
    ours.a->set_sender_priority(0);
    std::printf("\nours: publisher dropped %llu, rejected %llu, write errors %llu; subscriber dropped %llu\n",
                static_cast<unsigned long long>(ours.pub->dropped()),
                static_cast<unsigned long long>(ours.pub->rejected()),
                static_cast<unsigned long long>(ours.pub->write_errors()),
                static_cast<unsigned long long>(ours.sub->dropped()));
  } catch (const std::exception& e) {
    set_self_fifo(0);
    std::fprintf(stderr, "bench_latency: %s\n", e.what());
    return 1;
  }
  return 0;
}
