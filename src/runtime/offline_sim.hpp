// csc-teleop — the offline simulator: every node of a trial in one process, on the
// in-process transport and a virtual clock, running the same NodeRuntime, laws and devices
// as the DDS nodes. Faster than real time; delays are exact.
#pragma once

#include <cstdint>
#include <string>
#include <utility>
#include <vector>

#include "runtime/recording.hpp"
#include "runtime/steady_state.hpp"
#include "runtime/trial.hpp"

namespace csc::runtime {

struct SimOptions {
  SimOptions(std::string dir = "", double duration = -1, std::int64_t latency = 0)
      : output_dir(std::move(dir)), duration_s(duration), latency_ns(latency) {}
  std::string output_dir;          ///< recordings go here (created); "" = no recording
  double duration_s = -1;          ///< < 0: the trial's duration
  std::int64_t latency_ns = 0;     ///< transport latency added to every sample (0: ideal)
  /// Columns kept in memory (SimResult::captured), e.g. the ITAE's signals: the rows a
  /// recording would hold (output.record_every), without writing or re-reading one.
  std::vector<std::string> capture;
  double finals_window_s = 1.0;    ///< SimResult::finals: means over the last this long
};

struct SimResult {
  std::uint64_t ticks = 0;              ///< periods simulated
  double simulated_s = 0;
  double wall_s = 0;
  std::vector<std::string> recordings;  ///< one CSV per node
  /// Per node (trial order), the SimOptions::capture columns it records (with t_s), path = node name.
  std::vector<Recording> captured;
  /// The summary's steady state, computed while simulating (equal to that of the recordings).
  TrialFinals finals;
  std::vector<std::string> faults;      ///< nodes that ended in their safe state, and why
  /// Delay guard re-designs (safety.delay_guard.action redesign): one line per node and plan,
  /// or why no stable design exists.
  std::vector<std::string> redesigns;
};

/// Runs `trial` to its end. Throws std::runtime_error on I/O problems.
SimResult simulate(Trial& trial, const SimOptions& opt);

}  // namespace csc::runtime
