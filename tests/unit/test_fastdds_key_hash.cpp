// csc-teleop — instance keys of the Fast DDS types are computed consistently when a writer and
// a reader of one participant hash keys at the same time (they share one type support).
//
// Without SerializedKeyType the generated getKey hashes in a member buffer: two threads hashing
// "master1" and "slave1_is_a_longer_name" at once get handles of neither now and then, which
// silenced a writer in 1 of ~14 six-process trials (its one-instance limit refused the write).
#include <gtest/gtest.h>

#include <atomic>
#include <cstdint>
#include <cstdio>
#include <string>
#include <thread>

#include "csc_msgs.h"
#include "csc_msgsPubSubTypes.h"
#include "transport/fastdds/keyed_type.hpp"

namespace {

using eprosima::fastrtps::rtps::InstanceHandle_t;
using csc::transport::fastdds_detail::SerializedKeyType;

/// Hashes `a` in one thread and `b` in another, `n` times each, on one shared type support;
/// returns how many hashes differed from the key's single-threaded hash.
template <class Type, class Sample>
std::uint64_t concurrent_mismatches(Type& type, Sample a, Sample b, int n) {
  InstanceHandle_t ha, hb;
  EXPECT_TRUE(type.getKey(&a, &ha, false));
  EXPECT_TRUE(type.getKey(&b, &hb, false));
  EXPECT_NE(ha, hb) << "different keys must hash apart";
  std::atomic<std::uint64_t> bad{0};
  std::atomic<int> ready{0};
  auto worker = [&](Sample s, InstanceHandle_t expected) {
    ready.fetch_add(1);
    while (ready.load() < 2) {
    }
    for (int i = 0; i < n; ++i) {
      InstanceHandle_t h;
      if (!type.getKey(&s, &h, false) || h != expected) bad.fetch_add(1);
    }
  };
  std::thread ta(worker, a, ha), tb(worker, b, hb);
  ta.join();
  tb.join();
  return bad.load();
}

template <class Sample>
Sample keyed(const std::string& node) {
  Sample s;
  s.node(node);
  return s;
}

constexpr int kHashes = 200000;

TEST(FastDdsKeyHash, CompositeKeysHashTheSameUnderConcurrentUse) {
  SerializedKeyType<csc::msg::CompositeSamplePubSubType> safe;
  const auto bad = concurrent_mismatches(safe, keyed<csc::msg::CompositeSample>("master1"),
                                         keyed<csc::msg::CompositeSample>("slave1_is_a_longer_name"), kHashes);
  EXPECT_EQ(bad, 0u) << "of " << 2 * kHashes << " concurrent key hashes";

  // For the record (not asserted: a race need not show in a given run): the generated type.
  // It races on purpose (two threads in one member buffer), so a ThreadSanitizer build, which
  // would rightly report it, leaves it out.
#if defined(__has_feature)
#if __has_feature(thread_sanitizer)
  std::printf("generated CompositeSamplePubSubType: not hashed concurrently under ThreadSanitizer (it races on purpose)\n");
  return;
#endif
#endif
  csc::msg::CompositeSamplePubSubType raw;
  const auto raw_bad = concurrent_mismatches(raw, keyed<csc::msg::CompositeSample>("master1"),
                                             keyed<csc::msg::CompositeSample>("slave1_is_a_longer_name"), kHashes);
  std::printf("generated CompositeSamplePubSubType: %llu of %d concurrent hashes wrong; serialised: 0\n",
              static_cast<unsigned long long>(raw_bad), 2 * kHashes);
}

TEST(FastDdsKeyHash, ForceAndStatusKeysHashTheSameUnderConcurrentUse) {
  SerializedKeyType<csc::msg::ForceSamplePubSubType> force;
  EXPECT_EQ(concurrent_mismatches(force, keyed<csc::msg::ForceSample>("operator1"),
                                  keyed<csc::msg::ForceSample>("operator2_longer"), kHashes),
            0u);
  SerializedKeyType<csc::msg::NodeStatusPubSubType> status;
  EXPECT_EQ(concurrent_mismatches(status, keyed<csc::msg::NodeStatus>("master"),
                                  keyed<csc::msg::NodeStatus>("slave2_longer"), kHashes),
            0u);
}

}  // namespace
