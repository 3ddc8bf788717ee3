// csc-teleop fuzz target: a stream sample received by the Cyclone DDS backend.
//
// Input: one selector byte (as in fuzz_sample_fastdds.cpp: bit 0 ForceSample, bits 1-2 width
// - 1, bit 3 subscriber selects writer "slave"), then the serialized payload as it arrives in
// a DATA submessage (4-byte encapsulation header + CDR body).
//
// Path: what Cyclone DDS 0.10 does with it for our reader — serdata_default_from_ser checks
// the encapsulation identifier and normalizes the body against the type's ops
// (dds_stream_normalize_data: the validation of every length, bound and string), and a take
// reads it into the subscriber's sample (dds_stream_read, which dds_stream_read_sample calls
// for types with sequences) whose sequences are bound to caller storage as the backend binds
// them — then the backend's decode (transport/cyclonedds/wire_decode.hpp) and a real
// NodeRuntime (fuzz/node_harness.hpp). The two Cyclone calls are libddsc's own exported
// functions; the few lines of glue before them (identifier, byte order) follow
// ddsi_serdata_default.c. libddsc is not instrumented: the fuzzer's coverage guidance comes
// from our code and the generated descriptor only, ASan still sees every access it makes to
// our buffers.
#include <cstdint>
#include <cstdio>
#include <cmath>
#include <cstdlib>
#include <cstring>
#include <fstream>
#include <string>
#include <type_traits>
#include <vector>

#include <dds/dds.h>
#include <dds/ddsi/ddsi_cdrstream.h>

#include "fuzz/node_harness.hpp"
#include "transport/cyclonedds/wire_decode.hpp"

namespace {

using namespace csc;
using transport::cyclonedds_detail::Decoded;
using transport::cyclonedds_detail::kMaxPrimary;
using transport::cyclonedds_detail::kMaxState;

/// Inputs that hit the libddsc 0.10.2 XCDR2 over-read (see run()).
unsigned long upstream_overreads = 0;

void bind(dds_sequence_double& seq, double* storage, std::size_t capacity) {
  seq._maximum = static_cast<std::uint32_t>(capacity);
  seq._length = 0;
  seq._buffer = storage;
  seq._release = false;
}

/// Encapsulation identifier (big-endian on the wire) → XCDR version and byte order; false for
/// identifiers Cyclone refuses.
bool encapsulation(const std::uint8_t* p, std::uint32_t& xcdr, bool& little) {
  const unsigned id = (unsigned{p[0]} << 8) | p[1];
  if (id > 0x000b || id == 0x0004 || id == 0x0005) return false;
  xcdr = id <= 0x0003 ? 1u : 2u;  // CDR, PL_CDR: XCDR1; CDR2, D_CDR2, PL_CDR2: XCDR2
  little = (id & 1u) != 0;
  return true;
}

template <class Msg>
void run(const std::uint8_t* data, std::size_t size, const dds_topic_descriptor_t& desc, const std::string& instance,
         int width, transport::StreamKind kind) {
  if (size < 4 || size > (1u << 20)) return;
  std::uint32_t xcdr = 0;
  bool little = false;
  if (!encapsulation(data, xcdr, little)) return;
  const bool host_little = DDSRT_ENDIAN == DDSRT_LITTLE_ENDIAN;
  // Cyclone keeps the body in an 8-byte-aligned serdata buffer; normalize swaps it in place.
  const auto body_size = static_cast<std::uint32_t>(size - 4);
  std::vector<std::uint64_t> aligned((body_size + 7) / 8 + 1);
  auto* body = reinterpret_cast<char*>(aligned.data());
  std::memcpy(body, data + 4, body_size);
  std::uint32_t off = 0;
  if (dds_stream_normalize_data(body, &off, body_size, little != host_little, xcdr, desc.m_ops) == nullptr) return;
  if (off > body_size) {
    // Upstream defect of libddsc 0.10.2, not of our code (found by this target): for XCDR2,
    // normalize accepts a bounded sequence of doubles whose elements run up to 16 bytes past
    // the end of the body, and dds_stream_read then reads past it (a guard page after the
    // body faults). Counted and reported at exit; the input is not read further, so the run
    // goes on fuzzing the rest of the path. See bench/fuzz and the README.
    ++upstream_overreads;
    return;
  }
  Msg msg{};
  double primary[kMaxPrimary] = {};
  double state[kMaxState] = {};
  if constexpr (std::is_same_v<Msg, csc_msg_CompositeSample>) {
    bind(msg.s, primary, kMaxPrimary);
    bind(msg.state, state, kMaxState);
  } else {
    bind(msg.f, primary, kMaxPrimary);
  }
  dds_istream_t is;
  dds_istream_init(&is, off, body, xcdr);
  dds_stream_read(&is, reinterpret_cast<char*>(&msg), desc.m_ops);
  // The backend's storage must still be the sample's: had Cyclone replaced (or freed) it, a
  // node's subscriber would hold a dangling or foreign buffer.
  bool ours = false;
  if constexpr (std::is_same_v<Msg, csc_msg_CompositeSample>)
    ours = msg.s._buffer == primary && msg.state._buffer == state && !msg.s._release && !msg.state._release;
  else
    ours = msg.f._buffer == primary && !msg.f._release;
  if (!ours) {
    std::fprintf(stderr, "fuzz: Cyclone replaced the subscriber's bound sequence storage\n");
    std::abort();
  }
  transport::Sample s;
  if (transport::cyclonedds_detail::decode(msg, instance, s) != Decoded::Ok) return;
  fuzz::run_node(s, width, kind);
}

/// Seed corpus: valid samples of each type (and a few the checks reject), serialized little-
/// endian by libddsc's own writer code in XCDR1 (what Cyclone 0.10 writes for a final type) and
/// XCDR2. Written when CSC_FUZZ_WRITE_SEEDS=DIR is set.
void write_seed(const std::string& dir, const std::string& name, std::uint8_t sel, const void* msg,
                const dds_topic_descriptor_t& desc, std::uint32_t xcdr = 1) {
  dds_ostreamLE_t os;
  dds_ostreamLE_init(&os, 0, xcdr);
  dds_stream_writeLE(&os, static_cast<const char*>(msg), desc.m_ops);
  std::ofstream out(dir + "/" + name, std::ios::binary);
  const char header[4] = {0x00, static_cast<char>(xcdr == 1 ? 0x01 : 0x07), 0x00, 0x00};  // CDR_LE / CDR2_LE
  out.put(static_cast<char>(sel));
  out.write(header, 4);
  out.write(reinterpret_cast<const char*>(os.x.m_buffer), os.x.m_index);
  dds_ostreamLE_fini(&os);
}

void fill(csc_msg_Header& h, std::uint64_t fingerprint) {
  h.source = 2;
  h.fingerprint = fingerprint;
  h.incarnation = 77;
  h.seq = 41;
  h.stamp_ns = fuzz::kT0 - 200'000;
  h.echo_stamp_ns = fuzz::kT0 - 2'000'000;
  h.echo_hold_ns = 150'000;
}

void write_seeds(const std::string& dir) {
  auto composite = [&](const std::string& name, std::uint8_t sel, std::vector<double> s, std::vector<double> st,
                       std::uint64_t fp = fuzz::kFingerprint, const char* node = "slave", std::uint32_t xcdr = 1) {
    csc_msg_CompositeSample m{};
    std::snprintf(m.node, sizeof m.node, "%s", node);
    fill(m.h, fp);
    m.s = {static_cast<std::uint32_t>(s.size()), static_cast<std::uint32_t>(s.size()), s.data(), false};
    m.state = {static_cast<std::uint32_t>(st.size()), static_cast<std::uint32_t>(st.size()), st.data(), false};
    write_seed(dir, name, sel, &m, csc_msg_CompositeSample_desc, xcdr);
  };
  auto force = [&](const std::string& name, std::uint8_t sel, std::vector<double> f) {
    csc_msg_ForceSample m{};
    std::snprintf(m.node, sizeof m.node, "%s", "slave");
    fill(m.h, fuzz::kFingerprint);
    m.f = {static_cast<std::uint32_t>(f.size()), static_cast<std::uint32_t>(f.size()), f.data(), false};
    write_seed(dir, name, sel, &m, csc_msg_ForceSample_desc);
  };
  composite("composite_w1", 0x08, {0.5}, {});
  composite("composite_w1_xcdr2", 0x08, {0.5}, {}, fuzz::kFingerprint, "slave", 2);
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
  std::atexit([] {
    std::fprintf(stderr, "fuzz: upstream libddsc XCDR2 over-reads accepted by normalize: %lu\n", upstream_overreads);
  });
  return 0;
}

extern "C" int LLVMFuzzerTestOneInput(const std::uint8_t* data, std::size_t size) {
  if (size < 1) return 0;
  const std::uint8_t sel = data[0];
  const int width = 1 + ((sel >> 1) & 3);
  const std::string instance = (sel & 8) ? "slave" : "";
  if (sel & 1)
    run<csc_msg_ForceSample>(data + 1, size - 1, csc_msg_ForceSample_desc, instance, width,
                             transport::StreamKind::Force);
  else
    run<csc_msg_CompositeSample>(data + 1, size - 1, csc_msg_CompositeSample_desc, instance, width,
                                 transport::StreamKind::Composite);
  return 0;
}
