// csc-teleop tests — keyed stream topics: two writers, one topic, readers selecting instances.
//
// Shared by the Fast DDS and Cyclone DDS transport tests (same-vendor and mixed-vendor). Two
// writer nodes publish on ONE topic; a subscriber whose TopicSpec::instance names one of them
// must hand over that writer's samples only, complete and in order, and count the other
// writer's as foreign; an instance-less subscriber (the positive control) receives both.
#pragma once

#include <gtest/gtest.h>

#include <chrono>
#include <cstdint>
#include <string>
#include <thread>
#include <vector>

#include "transport/clock.hpp"
#include "transport/transport.hpp"

namespace csc::test {

/// Spec of a keyed stream endpoint: `node` writes, `instance` is the writer a reader selects.
inline transport::TopicSpec keyed_spec(const std::string& topic, transport::StreamKind kind,
                                       const std::string& node, const std::string& instance,
                                       std::size_t capacity = 1024) {
  transport::TopicSpec t;
  t.topic = topic;
  t.kind = kind;
  t.node = node;
  t.instance = instance;
  t.queue_capacity = capacity;
  return t;
}

/// What one subscriber handed over, split by the writer (Sample::h.source: 1 = A, 2 = B).
struct KeyedReceipt {
  std::vector<std::uint64_t> seq_a, seq_b;
  std::size_t other = 0;  ///< samples of neither writer (must stay 0)
};

/// Publishes `n` samples from each of `pa` (source 1) and `pb` (source 2), interleaved, and
/// pops what `subs` receive until each has `expect[i]` samples or 3 s passed.
template <typename PA, typename PB>
std::vector<KeyedReceipt> exchange_keyed(PA& pa, PB& pb, const std::vector<transport::Subscriber*>& subs,
                                         const std::vector<std::size_t>& expect, std::uint64_t n) {
  using namespace std::chrono_literals;
  for (std::uint64_t k = 0; k < n; ++k) {
    for (int w = 1; w <= 2; ++w) {
      transport::Sample s;
      s.h.source = static_cast<std::uint32_t>(w);
      s.h.seq = k;
      s.h.stamp_ns = transport::monotonic_ns();
      s.n = 2;
      s.v[0] = static_cast<double>(w);
      s.v[1] = static_cast<double>(k);
      EXPECT_TRUE(w == 1 ? pa.publish(s) : pb.publish(s));
    }
    std::this_thread::sleep_for(1ms);
  }
  std::vector<KeyedReceipt> out(subs.size());
  const auto deadline = std::chrono::steady_clock::now() + 3s;
  auto done = [&] {
    for (std::size_t i = 0; i < subs.size(); ++i)
      if (out[i].seq_a.size() + out[i].seq_b.size() + out[i].other < expect[i]) return false;
    return true;
  };
  auto drain = [&] {
    transport::Sample s;
    for (std::size_t i = 0; i < subs.size(); ++i)
      while (subs[i]->pop(s)) {
        const bool a = s.h.source == 1 && s.v[0] == 1.0, b = s.h.source == 2 && s.v[0] == 2.0;
        if (a)
          out[i].seq_a.push_back(s.h.seq);
        else if (b)
          out[i].seq_b.push_back(s.h.seq);
        else
          ++out[i].other;
      }
  };
  while (!done() && std::chrono::steady_clock::now() < deadline) {
    drain();
    std::this_thread::sleep_for(2ms);
  }
  // A little longer: a sample of the wrong instance arriving late must still be seen.
  std::this_thread::sleep_for(100ms);
  drain();
  return out;
}

/// 0, 1, …, n−1.
inline std::vector<std::uint64_t> iota_seq(std::uint64_t n) {
  std::vector<std::uint64_t> v;
  for (std::uint64_t k = 0; k < n; ++k) v.push_back(k);
  return v;
}

}  // namespace csc::test
