// csc-teleop — a node's summary file (<node>.summary.yaml), written once its loop has stopped.
#pragma once

#include <string>

#include "runtime/node_runtime.hpp"
#include "runtime/periodic_loop.hpp"
#include "runtime/realtime.hpp"
#include "runtime/recorder.hpp"

namespace csc::runtime {

struct Trial;
struct TrialNode;

/// Writes the summary of `node` to `path`: the trial, exit code, fault and message, the loop's
/// statistics, every input's counters and latencies, the node's counters and its recording.
void write_summary(const std::string& path, const Trial& trial, const TrialNode& node, const NodeRuntime& rt,
                   Fault fault, const LoopStats& ls, const RealtimeReport& rr, const Recorder* rec, int exit_code,
                   const std::string& message, double period_s);

}  // namespace csc::runtime
