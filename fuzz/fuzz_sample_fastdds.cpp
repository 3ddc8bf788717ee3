// csc-teleop fuzz target: a stream sample received by the Fast DDS backend.
//
// Input: one selector byte, then the serialized payload exactly as a DataReader holds it off
// the wire (4-byte encapsulation header + CDR body). Selector bit 0: ForceSample (1) or
// CompositeSample (0); bits 1-2: the input's width - 1; bit 3: the subscriber selects the
// writer "slave" (1) or takes every writer (0).
//
// The path is the node's: the type support the backend registers (SerializedKeyType over the
// fastddsgen type: deserialize, then getKey, as the reader does for a keyed sample without an
// inline key hash), the backend's decode (transport/fastdds/wire_decode.hpp), then a real
// NodeRuntime (fuzz/node_harness.hpp). A deserialize failure must be a `false` return: the
// reader calls it on its receive thread, where an exception would end the process.
#include <cstdint>
#include <cstdio>
#include <cmath>
#include <cstdlib>
#include <cstring>
#include <exception>
#include <fstream>
#include <string>
#include <vector>

#include <fastdds/rtps/common/SerializedPayload.h>

#include "csc_msgs.h"
#include "csc_msgsPubSubTypes.h"
#include "fuzz/node_harness.hpp"
#include "transport/fastdds/keyed_type.hpp"
#include "transport/fastdds/wire_decode.hpp"

namespace {

using namespace csc;
using transport::fastdds_detail::Decoded;

template <class Type, class Msg>
void run(const std::uint8_t* body, std::size_t size, const std::string& instance, int width, transport::StreamKind kind) {
  static transport::fastdds_detail::SerializedKeyType<Type> type;  // one per participant in the backend
  eprosima::fastrtps::rtps::SerializedPayload_t payload(static_cast<std::uint32_t>(size));
  if (size > 0) std::memcpy(payload.data, body, size);
  payload.length = static_cast<std::uint32_t>(size);
  Msg msg;
  bool ok = false;
  try {
    ok = type.deserialize(&payload, &msg);
  } catch (const std::exception& e) {
    std::fprintf(stderr, "fuzz: deserialize threw (would end the reader's receive thread): %s\n", e.what());
    std::abort();
  }
  if (!ok) return;  // the reader drops it
  eprosima::fastrtps::rtps::InstanceHandle_t handle;
  if (!type.getKey(&msg, &handle, false)) return;
  transport::Sample s;
  if (transport::fastdds_detail::decode(msg, instance, s) != Decoded::Ok) return;
  fuzz::run_node(s, width, kind);
}

/// Seed corpus: valid samples of each type (and a few the checks reject), serialized by the
/// generated type as a Fast DDS writer does. Written when CSC_FUZZ_WRITE_SEEDS=DIR is set.
template <class Type, class Msg>
void write_seed(const std::string& dir, const std::string& name, std::uint8_t sel, Msg& msg) {
  Type type;
  eprosima::fastrtps::rtps::SerializedPayload_t payload(type.getSerializedSizeProvider(&msg)());
  if (!type.serialize(&msg, &payload)) std::abort();
  std::ofstream out(dir + "/" + name, std::ios::binary);
  out.put(static_cast<char>(sel));
  out.write(reinterpret_cast<const char*>(payload.data), payload.length);
}

void fill(csc::msg::Header& h, std::uint64_t fingerprint) {
  h.source(2);
  h.fingerprint(fingerprint);
  h.incarnation(77);
  h.seq(41);
  h.stamp_ns(fuzz::kT0 - 200'000);
  h.echo_stamp_ns(fuzz::kT0 - 2'000'000);
  h.echo_hold_ns(150'000);
}

void write_seeds(const std::string& dir) {
  auto composite = [&](const std::string& name, std::uint8_t sel, std::vector<double> s, std::vector<double> st,
                       std::uint64_t fp = fuzz::kFingerprint, const char* node = "slave") {
    csc::msg::CompositeSample m;
    m.node(node);
    fill(m.h(), fp);
    m.s(s);
    m.state(st);
    write_seed<csc::msg::CompositeSamplePubSubType>(dir, name, sel, m);
  };
  auto force = [&](const std::string& name, std::uint8_t sel, std::vector<double> f) {
    csc::msg::ForceSample m;
    m.node("slave");
    fill(m.h(), fuzz::kFingerprint);
    m.f(f);
    write_seed<csc::msg::ForceSamplePubSubType>(dir, name, sel, m);
  };
  composite("composite_w1", 0x08, {0.5}, {});
  composite("composite_w2_state", 0x0a, {0.1, 0.2}, {1, 2, 3, 4});
  composite("composite_any_writer", 0x00, {0.25}, {});
  composite("composite_nan", 0x08, {std::nan("")}, {});
  composite("composite_other_trial", 0x08, {0.5}, {}, 7);
  composite("composite_foreign_writer", 0x08, {0.5}, {}, fuzz::kFingerprint, "master");
  force("force_w1", 0x09, {1.0});
  force("force_w3", 0x0d, {1.0, -2.0, 3.5});
}

}  // namespace

extern "C" int LLVMFuzzerInitialize(int*, char***) {
  if (const char* dir = std::getenv("CSC_FUZZ_WRITE_SEEDS")) {
    write_seeds(dir);
    std::exit(0);
  }
  return 0;
}

extern "C" int LLVMFuzzerTestOneInput(const std::uint8_t* data, std::size_t size) {
  if (size < 1) return 0;
  const std::uint8_t sel = data[0];
  const int width = 1 + ((sel >> 1) & 3);
  const std::string instance = (sel & 8) ? "slave" : "";
  if (sel & 1)
    run<csc::msg::ForceSamplePubSubType, csc::msg::ForceSample>(data + 1, size - 1, instance, width,
                                                               transport::StreamKind::Force);
  else
    run<csc::msg::CompositeSamplePubSubType, csc::msg::CompositeSample>(data + 1, size - 1, instance, width,
                                                                       transport::StreamKind::Composite);
  return 0;
}
