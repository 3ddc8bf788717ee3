// csc-teleop — a node process: one role of a trial on a DDS transport with a real-time loop.
// csc-master, csc-slave and csc-operator are this function with their role.
#pragma once

#include <string>
#include <vector>

namespace csc::runtime {

/// Exit codes of node processes (and of csc-launch, which passes the worst one on).
enum ExitCode : int {
  kExitOk = 0,
  kExitInternal = 1,       ///< unexpected error (bug, I/O)
  kExitConfig = 2,         ///< the trial file, an override or the DDS-Security credentials are invalid (nothing started)
  kExitPeerMismatch = 3,   ///< a peer runs a different trial (fingerprint)
  kExitPeerTimeout = 4,    ///< peers not found before ready_timeout_s
  kExitSafeStop = 5,       ///< the trial ended in the safe state (peer lost, bad command, …)
  kExitInterrupted = 6,    ///< stopped by a signal or a stop command before the end
  kExitDevice = 7,         ///< the node's device could not be opened (nothing started)
};

struct NodeOptions {
  std::string trial_path;
  std::string node;                    ///< node name (= role for bilateral trials)
  /// Several nodes to run in this process on one shared DDS participant, each with its own
  /// loop thread, device and recording (overrides `node` when not empty).
  std::vector<std::string> nodes;
  std::vector<std::string> overrides;  ///< --set
  std::string output_dir;              ///< "" = the trial's output.dir
  std::string log_level = "info";
};

/// Runs the node to the end of the trial; returns an ExitCode.
int run_node(const NodeOptions& opt);

/// Parses the common node command line (`csc-<role> TRIAL.yaml [--set k=v]... [--output D]`)
/// and runs the node; `role` names the executable's role.
int node_main(int argc, char** argv, const std::string& role);

}  // namespace csc::runtime
