// csc-teleop — real-time settings of a node's loop thread.
#pragma once

#include <string>
#include <vector>

namespace csc::runtime {

struct RealtimeSettings {
  bool lock_memory = true;   ///< mlockall(MCL_CURRENT | MCL_FUTURE): no page faults in the loop
  bool sched_fifo = true;    ///< SCHED_FIFO for the loop thread
  int priority = 80;         ///< SCHED_FIFO priority, 1..99
  int cpu = -1;              ///< pin the loop thread to this CPU (-1: no pinning)
  /// SCHED_FIFO priority of the DDS sender thread (0: SCHED_OTHER). Worth it when several
  /// nodes share a process and its one sender carries all their streams next to CPU hogs;
  /// costs latency on a 2-vCPU VM otherwise (see FastDdsTransport::set_sender_priority).
  int sender_priority = 0;
};

struct RealtimeReport {
  bool memory_locked = false;
  bool fifo = false;
  bool pinned = false;
  std::vector<std::string> warnings;  ///< what could not be applied, and why
};

/// Applies `s` to the calling thread (call it from the loop thread before the loop):
/// timer slack 1 ns, optional mlockall, SCHED_FIFO, pinning, and pre-faults some stack.
/// Whatever is not permitted falls back with a warning in the report; never throws.
RealtimeReport apply_realtime(const RealtimeSettings& s);

/// mlockall(MCL_CURRENT | MCL_FUTURE) when `s.lock_memory` — for the process, early: locking
/// a process that already holds a DDS participant takes tens of milliseconds, which must not
/// fall into the first periods. Adds to `r`. apply_realtime() then skips the lock.
void lock_process_memory(const RealtimeSettings& s, RealtimeReport& r);

}  // namespace csc::runtime
