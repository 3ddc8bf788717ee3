// Test support for the DDS transport tests: the two backends as types (for typed tests), a
// loopback NetworkSettings per test process, samples with every header field set, and the
// waits, receipts and /dev/shm checks both backends' tests use.
#pragma once

#include <dirent.h>
#include <unistd.h>

#include <algorithm>
#include <chrono>
#include <cstdint>
#include <fstream>
#include <functional>
#include <memory>
#include <string>
#include <thread>
#include <vector>

#include <gtest/gtest.h>

#include "transport/clock.hpp"
#include "transport/cyclonedds/cyclonedds_transport.hpp"
#include "transport/fastdds/fastdds_transport.hpp"
#include "transport/transport.hpp"

namespace csc::test {

using namespace std::chrono_literals;

/// Fast DDS as a test parameter.
struct FastDdsBackend {
  using Transport = transport::FastDdsTransport;
  static constexpr const char* kName = "fastdds";
};
/// Cyclone DDS as a test parameter.
struct CycloneBackend {
  using Transport = transport::CycloneDdsTransport;
  static constexpr const char* kName = "cyclonedds";
};

/// A domain of this test process (10..99 from the pid) and a fresh partition each call.
inline int test_domain() { return 10 + static_cast<int>(::getpid() % 90); }
inline std::string next_partition() {
  static int n = 0;
  return "test-" + std::to_string(::getpid()) + "-" + std::to_string(n++);
}

/// Loopback only, unicast, no shared memory, on `backend`.
inline transport::NetworkSettings loopback(const std::string& partition, const std::string& backend) {
  transport::NetworkSettings s;
  s.backend = backend;
  s.domain = test_domain();
  s.partition = partition;
  s.interfaces = {"127.0.0.1"};
  return s;
}

/// Polls `pred` every 2 ms for at most `timeout`.
template <typename Pred>
bool wait_until(Pred pred, std::chrono::milliseconds timeout) {
  const auto end = std::chrono::steady_clock::now() + timeout;
  while (std::chrono::steady_clock::now() < end) {
    if (pred()) return true;
    std::this_thread::sleep_for(2ms);
  }
  return pred();
}

/// Spec of a stream endpoint: `node` writes (publisher) or reads (subscriber); `instance` is
/// the writer a subscriber reads.
inline transport::TopicSpec stream_spec(const std::string& topic, transport::StreamKind kind, const std::string& node,
                                        const std::string& instance = "", std::size_t capacity = 256) {
  transport::TopicSpec t;
  t.topic = topic;
  t.kind = kind;
  t.node = node;
  t.instance = instance;
  t.queue_capacity = capacity;
  return t;
}

/// A sample with every header field set from `k` and n + n_extra distinct values.
inline transport::Sample make_sample(std::uint64_t k, std::uint16_t n, std::uint16_t n_extra) {
  transport::Sample s;
  s.h.fingerprint = 0xDEADBEEFCAFEF00Dull + k;
  s.h.incarnation = 0x0123456789ABCDEFull ^ k;
  s.h.seq = k;
  s.h.stamp_ns = transport::monotonic_ns();
  s.h.echo_stamp_ns = -static_cast<std::int64_t>(k + 1) * 1000 - 7;
  s.h.echo_hold_ns = static_cast<std::int64_t>(k) * 3 + 1;
  s.h.source = 0xFFFFFFF0u + static_cast<std::uint32_t>(k % 8);
  s.n = n;
  s.n_extra = n_extra;
  // Shapes beyond a Sample (refusal tests) only fill what fits.
  for (std::size_t i = 0; i < std::min(transport::kMaxValues, std::size_t{n} + n_extra); ++i)
    s.v[i] = static_cast<double>(k) * 100.0 + static_cast<double>(i) + 0.25 - (i % 2 ? 1e9 : 0.0);
  return s;
}

inline void expect_same(const transport::Sample& sent, const transport::Sample& got) {
  EXPECT_EQ(got.h.fingerprint, sent.h.fingerprint);
  EXPECT_EQ(got.h.incarnation, sent.h.incarnation);
  EXPECT_EQ(got.h.seq, sent.h.seq);
  EXPECT_EQ(got.h.stamp_ns, sent.h.stamp_ns);
  EXPECT_EQ(got.h.echo_stamp_ns, sent.h.echo_stamp_ns);
  EXPECT_EQ(got.h.echo_hold_ns, sent.h.echo_hold_ns);
  EXPECT_EQ(got.h.source, sent.h.source);
  ASSERT_EQ(got.n, sent.n);
  ASSERT_EQ(got.n_extra, sent.n_extra);
  for (std::size_t i = 0; i < transport::kMaxValues; ++i) {
    if (i < std::size_t{sent.n} + sent.n_extra)
      EXPECT_EQ(got.v[i], sent.v[i]) << "value " << i << " of seq " << sent.h.seq;
    else
      EXPECT_EQ(got.v[i], 0.0) << "value " << i << " beyond n+n_extra";
  }
  EXPECT_GE(got.arrival_ns, sent.h.stamp_ns);
  EXPECT_LE(got.arrival_ns, transport::monotonic_ns());
}

/// Pops until `count` samples arrived or `timeout` passed.
inline std::vector<transport::Sample> receive(transport::Subscriber& sub, std::size_t count,
                                              std::chrono::milliseconds timeout) {
  std::vector<transport::Sample> out;
  transport::Sample s;
  wait_until(
      [&] {
        while (sub.pop(s)) out.push_back(s);
        return out.size() >= count;
      },
      timeout);
  return out;
}

template <typename P, typename S>
bool wait_matched(P& p, S& s, int n = 1) {
  return wait_until([&] { return p.matched() >= n && s.matched() >= n; }, 5000ms);
}

/// Sends `count` samples of shapes cycling through `shapes` and checks that all arrive intact.
inline void round_trip(transport::Publisher& pub, transport::Subscriber& sub,
                       const std::vector<std::pair<std::uint16_t, std::uint16_t>>& shapes, std::uint64_t count) {
  std::vector<transport::Sample> sent;
  for (std::uint64_t k = 0; k < count; ++k) {
    const auto& sh = shapes[k % shapes.size()];
    sent.push_back(make_sample(k, sh.first, sh.second));
    ASSERT_TRUE(pub.publish(sent.back()));
    std::this_thread::sleep_for(1ms);
  }
  const auto got = receive(sub, sent.size(), 3000ms);
  ASSERT_EQ(got.size(), sent.size());
  for (std::size_t i = 0; i < got.size(); ++i) expect_same(sent[i], got[i]);
}

inline const std::vector<std::pair<std::uint16_t, std::uint16_t>> kCompositeShapes = {
    {6, 0}, {16, 16}, {0, 0}, {3, 29}, {1, 12}};

/// Files under /dev/shm this process has open or mapped.
inline std::vector<std::string> shm_in_use() {
  std::vector<std::string> out;
  std::ifstream maps("/proc/self/maps");
  for (std::string line; std::getline(maps, line);)
    if (line.find("/dev/shm/") != std::string::npos) out.push_back(line);
  if (DIR* dir = ::opendir("/proc/self/fd")) {
    while (dirent* e = ::readdir(dir)) {
      char buf[512];
      const std::string p = std::string("/proc/self/fd/") + e->d_name;
      const ssize_t n = ::readlink(p.c_str(), buf, sizeof(buf) - 1);
      if (n <= 0) continue;
      const std::string target(buf, static_cast<std::size_t>(n));
      if (target.rfind("/dev/shm/", 0) == 0) out.push_back(target);
    }
    ::closedir(dir);
  }
  return out;
}

/// /dev/shm entries a DDS stack could have created for this test's domain: Fast DDS port files
/// and data-sharing segments, iceoryx / Cyclone segments (none expected at all).
inline std::vector<std::string> domain_shm_files() {
  std::vector<std::string> out;
  const int d = test_domain();
  DIR* dir = ::opendir("/dev/shm");
  if (dir == nullptr) return out;
  while (dirent* e = ::readdir(dir)) {
    const std::string name = e->d_name;
    bool ours = name.find("iceoryx") != std::string::npos || name.find("cyclone") != std::string::npos;
    for (int port = 7400 + 250 * d; port < 7400 + 250 * (d + 1) && !ours; ++port) {
      const std::string tag = "fastrtps_port" + std::to_string(port);
      for (const std::string& pre : {tag, "sem." + tag})
        if (name.rfind(pre, 0) == 0 && (name.size() == pre.size() || name[pre.size()] == '_')) ours = true;
    }
    if (ours) out.push_back(name);
  }
  ::closedir(dir);
  return out;
}

/// Registered once per test binary: the test's domain leaves nothing in /dev/shm.
class ShmEnvironment final : public ::testing::Environment {
 public:
  void SetUp() override { before_ = domain_shm_files(); }
  void TearDown() override {
    std::vector<std::string> left;
    for (const auto& f : domain_shm_files())
      if (std::find(before_.begin(), before_.end(), f) == before_.end()) left.push_back(f);
    for (const auto& f : left) std::remove(("/dev/shm/" + f).c_str());
    EXPECT_TRUE(left.empty()) << "DDS left /dev/shm files: " << left.size() << (left.empty() ? "" : ", first " + left[0]);
  }

 private:
  std::vector<std::string> before_;
};

}  // namespace csc::test
