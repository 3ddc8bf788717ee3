// The real-time path allocates nothing and takes no lock: every heap allocation and mutex
// call made on the loop thread while it ticks is counted (malloc family and operator new
// interposed, pthread mutex/rwlock calls interposed) and must be zero — with the in-process
// transport and with the real Fast DDS transport. A positive control shows the counters work.
#include <dlfcn.h>
#include <gtest/gtest.h>
#include <pthread.h>
#include <unistd.h>

#include <atomic>
#include <cstdlib>
#include <mutex>
#include <new>

#include "runtime/clock.hpp"
#include "runtime/node_runtime.hpp"
#include "runtime/periodic_loop.hpp"
#include "runtime/recorder.hpp"
#include "runtime/trial.hpp"
#include "support/reference.hpp"
#include "runtime/network_transport.hpp"
#include "transport/inprocess.hpp"

// ---- counting interposers (only the flagged thread is counted) ------------------------------
namespace {
thread_local bool t_counting = false;
std::atomic<long> g_allocs{0}, g_locks{0};
inline void count_alloc() {
  if (t_counting) g_allocs.fetch_add(1, std::memory_order_relaxed);
}
inline void count_lock() {
  if (t_counting) g_locks.fetch_add(1, std::memory_order_relaxed);
}
template <typename F>
F real(const char* name) {
  return reinterpret_cast<F>(dlsym(RTLD_NEXT, name));
}
}  // namespace

extern "C" {
void* __libc_malloc(size_t);
void* __libc_calloc(size_t, size_t);
void* __libc_realloc(void*, size_t);
void* __libc_memalign(size_t, size_t);
void* malloc(size_t n) {
  count_alloc();
  return __libc_malloc(n);
}
void* calloc(size_t a, size_t b) {
  count_alloc();
  return __libc_calloc(a, b);
}
void* realloc(void* p, size_t n) {
  count_alloc();
  return __libc_realloc(p, n);
}
void* aligned_alloc(size_t al, size_t n) {
  count_alloc();
  return __libc_memalign(al, n);
}
int posix_memalign(void** out, size_t al, size_t n) {
  count_alloc();
  *out = __libc_memalign(al, n);
  return *out ? 0 : ENOMEM;
}
int pthread_mutex_lock(pthread_mutex_t* m) {
  count_lock();
  static auto f = real<int (*)(pthread_mutex_t*)>("pthread_mutex_lock");
  return f(m);
}
int pthread_mutex_trylock(pthread_mutex_t* m) {
  count_lock();
  static auto f = real<int (*)(pthread_mutex_t*)>("pthread_mutex_trylock");
  return f(m);
}
int pthread_mutex_timedlock(pthread_mutex_t* m, const struct timespec* t) {
  count_lock();
  static auto f = real<int (*)(pthread_mutex_t*, const struct timespec*)>("pthread_mutex_timedlock");
  return f(m, t);
}
int pthread_rwlock_rdlock(pthread_rwlock_t* l) {
  count_lock();
  static auto f = real<int (*)(pthread_rwlock_t*)>("pthread_rwlock_rdlock");
  return f(l);
}
int pthread_rwlock_wrlock(pthread_rwlock_t* l) {
  count_lock();
  static auto f = real<int (*)(pthread_rwlock_t*)>("pthread_rwlock_wrlock");
  return f(l);
}
}
void* operator new(std::size_t n) {
  count_alloc();
  if (void* p = __libc_malloc(n ? n : 1)) return p;
  throw std::bad_alloc();
}
void* operator new[](std::size_t n) { return operator new(n); }
void* operator new(std::size_t n, const std::nothrow_t&) noexcept {
  count_alloc();
  return __libc_malloc(n ? n : 1);
}
void* operator new[](std::size_t n, const std::nothrow_t& t) noexcept { return operator new(n, t); }
void* operator new(std::size_t n, std::align_val_t al) {
  count_alloc();
  if (void* p = __libc_memalign(static_cast<size_t>(al), n ? n : 1)) return p;
  throw std::bad_alloc();
}
void* operator new[](std::size_t n, std::align_val_t al) { return operator new(n, al); }
void operator delete(void* p) noexcept { std::free(p); }
void operator delete[](void* p) noexcept { std::free(p); }
void operator delete(void* p, std::size_t) noexcept { std::free(p); }
void operator delete[](void* p, std::size_t) noexcept { std::free(p); }
void operator delete(void* p, std::align_val_t) noexcept { std::free(p); }
void operator delete[](void* p, std::align_val_t) noexcept { std::free(p); }
void operator delete(void* p, std::size_t, std::align_val_t) noexcept { std::free(p); }
void operator delete[](void* p, std::size_t, std::align_val_t) noexcept { std::free(p); }

using namespace csc;

namespace {
void* volatile g_sink = nullptr;
struct Counted {
  long allocs, locks;
};
template <typename F>
Counted counted(F&& f) {
  const long a0 = g_allocs.load(), l0 = g_locks.load();
  t_counting = true;
  f();
  t_counting = false;
  return {g_allocs.load() - a0, g_locks.load() - l0};
}
}  // namespace

TEST(RealTimePath, CountersSeeAllocationsAndLocks) {
  // Positive control: the interposers really count on this thread.
  std::mutex m;
  const Counted c = counted([&] {
    // Kept in volatile globals so the compiler cannot elide the allocations.
    g_sink = new int(3);
    delete static_cast<int*>(g_sink);
    g_sink = std::malloc(16);
    std::free(g_sink);
    m.lock();
    m.unlock();
  });
  EXPECT_GE(c.allocs, 2);
  EXPECT_GE(c.locks, 1);
}

TEST(RealTimePath, TicksAllocateAndLockNothingInProcess) {
  auto trial = runtime::load_trial(test::source_path("config/ch6_omni.yaml"), {});
  test::TempDir dir("rtalloc");
  transport::InProcessNetwork net;
  std::vector<std::unique_ptr<transport::Transport>> tr;
  std::vector<std::unique_ptr<runtime::NodeRuntime>> rts;
  std::vector<std::unique_ptr<runtime::Recorder>> recs;
  for (auto& n : trial->nodes) {
    tr.push_back(net.transport_for(n.name));
    rts.push_back(std::make_unique<runtime::NodeRuntime>(n.spec, *n.device, *n.law, *tr.back()));
    recs.push_back(std::make_unique<runtime::Recorder>(dir / (n.name + ".csv"), rts.back()->record_columns()));
    rts.back()->attach_recorder(recs.back().get());
    rts.back()->start(0);
  }
  Counted total{0, 0};
  for (int k = 0; k < 3000; ++k) {
    const std::int64_t t = static_cast<std::int64_t>(k) * trial->period_ns;
    for (auto& rt : rts) {
      const Counted c = counted([&] { rt->tick(t, 0, 0); });
      total.allocs += c.allocs;
      total.locks += c.locks;
      net.deliver(t);  // the simulator's network step, not part of a node's loop
    }
  }
  EXPECT_EQ(total.allocs, 0);
  EXPECT_EQ(total.locks, 0);
  for (auto& r : recs) r->close();
  EXPECT_GT(recs[1]->rows_written(), 2900u);  // the loop really recorded
}

/// Every node of the Ch 6 trial over one DDS backend (loopback only), each on its own
/// participant, in a real periodic loop for 1.5 s: the loop thread allocates and locks nothing
/// while samples cross DDS (the rings, the sender thread and the listeners do the rest).
class RealTimePathOverDds : public ::testing::TestWithParam<std::string> {};

TEST_P(RealTimePathOverDds, LoopThreadAllocatesAndLocksNothing) {
  const int domain = 60 + static_cast<int>(getpid() % 40);
  const std::string part = "rtalloc-" + std::to_string(getpid()) + "-" + GetParam();
  auto trial = runtime::load_trial(test::source_path("config/ch6_omni.yaml"),
                                   {"network.backend=" + GetParam(), "network.domain=" + std::to_string(domain),
                                    "network.partition=" + part, "safety.peer_timeout_s=5"});
  std::vector<std::unique_ptr<transport::Transport>> tr;
  std::vector<std::unique_ptr<runtime::NodeRuntime>> rts;
  std::vector<std::unique_ptr<transport::MonitorPublisher>> monitors;
  for (auto& n : trial->nodes) {
    tr.push_back(runtime::make_network_transport(trial->network, "rtalloc-" + n.name));
    rts.push_back(std::make_unique<runtime::NodeRuntime>(n.spec, *n.device, *n.law, *tr.back()));
    // The monitoring stream too, every 5th period (a live dashboard's rate is every 20th).
    monitors.push_back(tr.back()->make_monitor_publisher(n.name, trial->fingerprint));
    ASSERT_NE(monitors.back(), nullptr);
    rts.back()->attach_monitor(monitors.back().get(), 5);
  }
  // A viewer of the monitoring stream (as csc-launch --dashboard is), counting rows.
  auto viewer = runtime::make_network_transport(trial->network, "rtalloc-viewer");
  std::atomic<std::uint64_t> monitor_rows{0};
  auto watch = viewer->subscribe_monitor(
      [&](const transport::MonitorUpdate&, std::int64_t) { monitor_rows.fetch_add(1, std::memory_order_relaxed); });
  std::this_thread::sleep_for(std::chrono::milliseconds(1500));  // discovery
  const std::int64_t t0 = runtime::monotonic_ns() + 10'000'000;
  for (auto& rt : rts) rt->start(t0);
  runtime::PeriodicSchedule sched(t0, trial->period_ns, runtime::OverrunPolicy::Skip);
  Counted total{0, 0};
  std::uint64_t ticks = 0;
  while (ticks < 1500) {
    const Counted c = counted([&] {
      const std::int64_t now = sched.wait();
      for (auto& rt : rts) rt->tick(now, now - sched.deadline_ns(), 0);
      sched.finish(runtime::monotonic_ns());
    });
    total.allocs += c.allocs;
    total.locks += c.locks;
    ++ticks;
  }
  EXPECT_EQ(total.allocs, 0);
  EXPECT_EQ(total.locks, 0);
  // Samples really crossed DDS during the counted ticks, and monitoring rows reached the viewer.
  EXPECT_GT(rts[2]->input_counters(0).received, 1000u);
  EXPECT_GT(rts[1]->input_counters(1).received, 1000u);
  std::this_thread::sleep_for(std::chrono::milliseconds(200));
  EXPECT_GT(monitor_rows.load(), 3u * 1500 / 5 / 2) << "rows published by the loops (3 nodes, every 5th of 1500 periods)";
  for (auto& rt : rts) rt->attach_monitor(nullptr, 1);
}

INSTANTIATE_TEST_SUITE_P(Backends, RealTimePathOverDds, ::testing::Values("fastdds", "cyclonedds"),
                         [](const ::testing::TestParamInfo<std::string>& i) { return i.param; });
