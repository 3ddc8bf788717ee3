// csc-teleop — ThreadSanitizer builds only: deliberate bugs that the TSan runs of
// scripts/sanitize must report with their suppressions (tests/sanitizers/tsan.supp) and options
// in force. A suppression that hid our code on a vendor's thread would make these runs pass
// silently; scripts/sanitize fails when one of them is not reported.
//
//   tsan_positive_control race fastdds|cyclonedds
//       a stream sink (our code, called on the vendor's receive thread through the backend's
//       listener) increments a plain counter that the main thread reads: a data race
//   tsan_positive_control lock-order fastdds
//       the sink locks a mutex of ours inside Fast DDS's listener call (Fast DDS holds the
//       reader's lock there); the main thread then holds that mutex and calls into the reader,
//       which takes the reader's lock: the lock-order inversion issue 21 first found (our
//       ControlListener mutex against DataReaderImpl's lock), the cycle closed by Fast DDS
//
// Two participants of this process on loopback (unicast, partition of this pid), as in the DDS
// unit tests. Exit 0 when the bug ran (TSan then exits 66), 2 on bad usage, 3 when no sample
// arrived (nothing was exercised).
#include <unistd.h>

#include <atomic>
#include <chrono>
#include <cstdio>
#include <cstring>
#include <memory>
#include <mutex>
#include <string>
#include <thread>

#include "transport/cyclonedds/cyclonedds_transport.hpp"
#include "transport/dds/vendor.hpp"
#include "transport/fastdds/fastdds_transport.hpp"

namespace {

using namespace csc::transport;
using namespace std::chrono_literals;

NetworkSettings loopback(const std::string& backend) {
  NetworkSettings s;
  s.backend = backend;
  s.domain = 10 + static_cast<int>(::getpid() % 90);
  s.partition = "tsan-control-" + std::to_string(::getpid());
  s.interfaces = {"127.0.0.1"};
  return s;
}

std::unique_ptr<dds::DdsTransport> make(const std::string& backend, const std::string& name) {
  if (backend == "fastdds") return std::make_unique<FastDdsTransport>(loopback(backend), name);
  return std::make_unique<CycloneDdsTransport>(loopback(backend), name);
}

/// Our code on the vendor's receive thread.
struct PositiveControlSink final : dds::StreamSink {
  unsigned long delivered = 0;  // plain: the race (mode "race")
  std::mutex* lock = nullptr;   // taken in the callback (mode "lock-order")
  void deliver(const Sample&) noexcept override {
    if (lock != nullptr) {
      std::lock_guard<std::mutex> l(*lock);
      ++delivered;
    } else {
      ++delivered;
    }
  }
  void deliver_foreign() noexcept override {}
  void deliver_rejected() noexcept override {}
};

// The racing read (out of line: clang 14's TSan pass skips some direct loads of a local whose
// address escapes only later, which is why the sink lives on the heap too, as real sinks do).
__attribute__((noinline)) unsigned long positive_control_read(const PositiveControlSink& sink) { return sink.delivered; }

int run(const std::string& mode, const std::string& backend) {
  auto tx = make(backend, "tsan-control-writer");
  auto rx = make(backend, "tsan-control-reader");
  auto owned = std::make_unique<PositiveControlSink>();
  PositiveControlSink& sink = *owned;
  std::mutex ours;
  const bool lock_order = mode == "lock-order";
  if (lock_order) sink.lock = &ours;
  auto reader = rx->participant().create_reader("tsan_control", StreamKind::Composite, "w", sink);
  auto writer = tx->participant().create_writer("tsan_control", StreamKind::Composite, "w");
  // The samples are written by a thread of their own: the main thread makes no vendor call
  // while it watches the counter, so no lock of the vendor's orders its read after the
  // callback's write (TSan reports races that no synchronisation orders).
  std::atomic<bool> stop{false};
  std::thread tx_thread([&] {
    Sample s;
    s.n = 1;
    for (std::uint64_t k = 0; !stop.load(); ++k) {
      s.h.seq = k;
      s.v[0] = static_cast<double>(k);
      writer->write(s);
      std::this_thread::sleep_for(5ms);
    }
  });
  const auto end = std::chrono::steady_clock::now() + 20s;
  unsigned long seen = 0;
  while (std::chrono::steady_clock::now() < end) {
    std::this_thread::sleep_for(5ms);
    if (lock_order) {
      {
        std::lock_guard<std::mutex> l(ours);
        seen = sink.delivered;
      }
      if (seen > 0) break;
    } else {
      seen = positive_control_read(sink);
      if (seen > 20) break;
    }
  }
  stop.store(true);
  tx_thread.join();
  if (lock_order && seen > 0) {
    // The writer has stopped and the last samples are taken (so the inversion cannot really
    // deadlock here): hold `ours` and let Fast DDS take the reader's lock.
    std::this_thread::sleep_for(500ms);
    std::lock_guard<std::mutex> l(ours);
    (void)reader->matched();
  }
  std::printf("tsan_positive_control %s %s: %lu samples delivered\n", mode.c_str(), backend.c_str(), seen);
  return seen > 0 ? 0 : 3;
}

}  // namespace

int main(int argc, char** argv) {
  if (argc != 3 || (std::strcmp(argv[1], "race") != 0 && std::strcmp(argv[1], "lock-order") != 0) ||
      (std::strcmp(argv[2], "fastdds") != 0 && std::strcmp(argv[2], "cyclonedds") != 0)) {
    std::fprintf(stderr, "usage: tsan_positive_control race fastdds|cyclonedds | lock-order fastdds\n");
    return 2;
  }
  return run(argv[1], argv[2]);
}
