// csc-teleop — the receive path the fuzz targets exercise, checked on known inputs: a sample
// serialized by the Fast DDS type support comes back field for field through deserialize and
// the backend's decode; another writer's instance and over-long sequences are refused; the
// node's acceptance verdicts (runtime/sample_acceptance.hpp) follow the fingerprint, the shape
// and the values; and malformed payloads make deserialize return false, never throw.
#include <gtest/gtest.h>

#include <cmath>
#include <cstdint>
#include <cstring>
#include <limits>
#include <vector>

#include "csc_msgs.h"
#include "csc_msgsPubSubTypes.h"
#include "runtime/node_runtime.hpp"
#include "runtime/sample_acceptance.hpp"
#include "transport/fastdds/keyed_type.hpp"
#include "transport/fastdds/wire_decode.hpp"

namespace {

using namespace csc;
using eprosima::fastrtps::rtps::SerializedPayload_t;
using transport::fastdds_detail::Decoded;
using transport::fastdds_detail::SerializedKeyType;

csc::msg::CompositeSample composite(const char* node, std::vector<double> s, std::vector<double> state) {
  csc::msg::CompositeSample m;
  m.node(node);
  m.h().source(3);
  m.h().fingerprint(0xfeedULL);
  m.h().incarnation(5);
  m.h().seq(17);
  m.h().stamp_ns(123456789);
  m.h().echo_stamp_ns(111);
  m.h().echo_hold_ns(22);
  m.s(s);
  m.state(state);
  return m;
}

template <class Type, class Msg>
SerializedPayload_t serialize(Type& type, Msg& m) {
  SerializedPayload_t p(type.getSerializedSizeProvider(&m)());
  EXPECT_TRUE(type.serialize(&m, &p));
  return p;
}

}  // namespace

TEST(WireDecode, FastDdsCompositeRoundTripsFieldForField) {
  SerializedKeyType<csc::msg::CompositeSamplePubSubType> type;
  auto m = composite("slave", {0.5, -1.5}, {1, 2, 3});
  auto p = serialize(type, m);
  csc::msg::CompositeSample back;
  ASSERT_TRUE(type.deserialize(&p, &back));
  transport::Sample s;
  ASSERT_EQ(transport::fastdds_detail::decode(back, "slave", s), Decoded::Ok);
  EXPECT_EQ(s.h.source, 3u);
  EXPECT_EQ(s.h.fingerprint, 0xfeedULL);
  EXPECT_EQ(s.h.incarnation, 5u);
  EXPECT_EQ(s.h.seq, 17u);
  EXPECT_EQ(s.h.stamp_ns, 123456789);
  EXPECT_EQ(s.h.echo_stamp_ns, 111);
  EXPECT_EQ(s.h.echo_hold_ns, 22);
  ASSERT_EQ(s.n, 2);
  ASSERT_EQ(s.n_extra, 3);
  const double want[] = {0.5, -1.5, 1, 2, 3};
  for (int i = 0; i < 5; ++i) EXPECT_EQ(s.v[i], want[i]) << i;
  EXPECT_EQ(transport::fastdds_detail::decode(back, "", s), Decoded::Ok) << "empty instance: every writer";
  EXPECT_EQ(transport::fastdds_detail::decode(back, "master", s), Decoded::Foreign);
}

TEST(WireDecode, FastDdsRefusesMoreValuesThanTheIdlBounds) {
  transport::Sample s;
  EXPECT_EQ(transport::fastdds_detail::decode(composite("slave", std::vector<double>(17, 1.0), {}), "", s),
            Decoded::Rejected);
  EXPECT_EQ(transport::fastdds_detail::decode(composite("slave", {1.0}, std::vector<double>(33, 1.0)), "", s),
            Decoded::Rejected);
  EXPECT_EQ(transport::fastdds_detail::decode(composite("slave", std::vector<double>(16, 1.0),
                                                        std::vector<double>(17, 1.0)), "", s),
            Decoded::Rejected)
      << "16 + 17 values do not fit a Sample";
  EXPECT_EQ(transport::fastdds_detail::decode(composite("slave", std::vector<double>(16, 1.0),
                                                        std::vector<double>(16, 1.0)), "", s),
            Decoded::Ok);
  csc::msg::ForceSample f;
  f.node("slave");
  f.f(std::vector<double>(17, 0.0));
  EXPECT_EQ(transport::fastdds_detail::decode(f, "", s), Decoded::Rejected);
  f.f(std::vector<double>(16, 0.0));
  EXPECT_EQ(transport::fastdds_detail::decode(f, "", s), Decoded::Ok);
  EXPECT_EQ(s.n, 16);
}

TEST(WireDecode, AcceptanceFollowsFingerprintShapeAndValues) {
  transport::Sample s;
  s.h.fingerprint = 42;
  s.n = 2;
  s.v[0] = 1;
  s.v[1] = 2;
  EXPECT_EQ(runtime::accept_sample(s, 42, 2), runtime::SampleVerdict::Accepted);
  EXPECT_EQ(runtime::accept_sample(s, 43, 2), runtime::SampleVerdict::WrongFingerprint);
  EXPECT_EQ(runtime::accept_sample(s, 42, 1), runtime::SampleVerdict::WrongShape);
  s.n_extra = static_cast<std::uint16_t>(transport::kMaxValues);  // claims more than a Sample holds
  EXPECT_EQ(runtime::accept_sample(s, 42, 2), runtime::SampleVerdict::WrongShape);
  s.n_extra = 1;
  s.v[2] = std::numeric_limits<double>::infinity();  // an extra value counts too
  EXPECT_EQ(runtime::accept_sample(s, 42, 2), runtime::SampleVerdict::NonFinite);
  s.v[2] = 0;
  s.v[1] = std::nan("");
  EXPECT_EQ(runtime::accept_sample(s, 42, 2), runtime::SampleVerdict::NonFinite);
}

TEST(WireDecode, MalformedEncapsulationIsDroppedNotThrown) {
  // Found by fuzz/fuzz_sample_fastdds.cpp: encapsulation kind 0x5d is neither CDR_BE nor CDR_LE.
  csc::msg::CompositeSamplePubSubType generated;
  SerializedKeyType<csc::msg::CompositeSamplePubSubType> registered;  // what the backend registers
  auto m = composite("slave", {0.5}, {});
  SerializedPayload_t p = serialize(registered, m);
  p.data[1] = 0x5d;
  csc::msg::CompositeSample out;
  // Positive control: the generated type support lets the exception out.
  EXPECT_ANY_THROW(generated.deserialize(&p, &out));
  bool ok = true;
  EXPECT_NO_THROW(ok = registered.deserialize(&p, &out));
  EXPECT_FALSE(ok);
  // A sequence length far beyond the payload: refused, not thrown.
  SerializedPayload_t q = serialize(registered, m);
  const std::uint32_t huge = 0x7fffffff;
  // The s sequence length follows the key string (4 + 6 → 12 after padding) and the 52-byte header.
  std::memcpy(q.data + 4 + 12 + 52, &huge, sizeof huge);
  EXPECT_NO_THROW(ok = registered.deserialize(&q, &out));
  EXPECT_FALSE(ok);
}

TEST(WireDecode, StampDifferencesWrapInsteadOfOverflowing) {
  // Found by the sample fuzz targets (UBSan): a sender stamp near INT64_MIN overflowed
  // arrival − stamp. Constant evaluation rejects undefined behaviour, so these compile only
  // because the difference wraps.
  constexpr std::int64_t lo = std::numeric_limits<std::int64_t>::min();
  static_assert(runtime::wrapping_sub_ns(0, lo) == lo);
  static_assert(runtime::wrapping_sub_ns(1'000'000'000'000, lo + 150'000) == 1'000'000'000'000 - 150'000 + lo);
  static_assert(runtime::wrapping_sub_ns(5, 3) == 2);
  static_assert(runtime::wrapping_sub_ns(3, 5) == -2);
  // An offset of INT64_MIN (from such stamps) is not "the same clock" (std::abs of it was UB).
  runtime::ClockOffset o{true, lo, 0};
  EXPECT_FALSE(o.shared_clock());
  o.offset_ns = 900;
  EXPECT_TRUE(o.shared_clock());
  o.offset_ns = -1001;
  EXPECT_FALSE(o.shared_clock());
}
