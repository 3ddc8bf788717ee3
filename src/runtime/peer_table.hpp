// csc-teleop — what a node knows of its peers: the last status of each, from the control
// channel (its dispatch thread writes, the node's session reads).
#pragma once

#include <cstdint>
#include <map>
#include <mutex>
#include <string>
#include <vector>

#include "transport/transport.hpp"

namespace csc::runtime {

class PeerTable {
 public:
  /// The peers `needed` by node `self` in a trial of `fingerprint`.
  PeerTable(std::string self, std::vector<std::string> needed, std::uint64_t fingerprint);

  /// A status received at `arrival_ns` (receiver clock); the node's own is ignored. Thread-safe.
  void on_status(const transport::NodeStatus& s, std::int64_t arrival_ns);

  /// Where the wait for the start stands.
  struct Readiness {
    std::vector<std::string> missing;  ///< needed peers never seen
    std::string mismatch;              ///< a peer running another trial (fingerprint), or ""
    std::uint64_t mismatch_fingerprint = 0;
    bool all_ready = false;            ///< every needed peer seen, same trial, Ready or later
  };
  Readiness readiness() const;

  /// A trial already running (this node restarted, or started late): the trial origin t0 on our
  /// clock, from the newest fresh (≤ 1 s old) status of a Running or SafeStop peer of our trial:
  /// its arrival minus its trial time, so no clock synchronisation is needed (the error is the
  /// status' one-way latency). 0 when none runs it, or when it ends within 0.5 s (`duration_s`).
  std::int64_t running_trial_t0(double duration_s, std::int64_t now_ns) const;

 private:
  struct View {
    std::uint64_t fingerprint = 0;
    transport::NodeState state = transport::NodeState::Starting;
    std::int64_t last_seen_ns = 0;
    double trial_time_s = 0;  ///< the peer's trial time when it sent its last status
  };
  const std::string self_;
  const std::vector<std::string> needed_;
  const std::uint64_t fingerprint_;
  mutable std::mutex mu_;
  std::map<std::string, View> peers_;
};

}  // namespace csc::runtime
