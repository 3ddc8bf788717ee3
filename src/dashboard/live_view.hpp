// What a live dashboard shows of a running trial: each node's monitoring rows (its recording
// columns, decimated) over a window, and its latest status. Fed by the transport's threads,
// read by the web server's; one mutex, never held by a node's loop (the loop only queues rows
// to its own sender thread: transport::MonitorPublisher).
#pragma once

#include <cstdint>
#include <deque>
#include <map>
#include <mutex>
#include <string>
#include <vector>

#include <nlohmann/json.hpp>

#include "transport/transport.hpp"

namespace csc::dashboard {

/// A node as the trial file describes it (the dashboard's legend).
struct NodeColumns {
  std::string name;
  std::string role;
  std::string host;                  ///< "" on a single-host trial
  std::vector<std::string> columns;  ///< its recording columns (runtime::NodeRuntime::record_columns)
};

/// Rows of every node over a time window, and their statuses.
class LiveView {
 public:
  /// `fingerprint`: rows and statuses of another trial are counted and dropped. `window_s`:
  /// rows older than this (trial time) behind a node's newest are forgotten.
  LiveView(std::vector<NodeColumns> nodes, std::uint64_t fingerprint, double window_s);

  /// A monitoring row (transport thread).
  void on_monitor(const transport::MonitorUpdate& u, std::int64_t arrival_ns);
  /// A node's status (transport thread).
  void on_status(const transport::NodeStatus& s, std::int64_t arrival_ns);

  /// The trial's static description: nodes, their columns, the window.
  nlohmann::json describe() const;
  /// Per-reader progress: the first row (seq) of each node not sent yet.
  using Cursor = std::map<std::string, std::uint64_t>;
  /// Rows newer than `cursor` (advanced), every node's status and counters, as one JSON object
  /// (an event of the page's stream). At most `max_rows` rows per node (the newest).
  nlohmann::json delta(Cursor& cursor, std::size_t max_rows = 2000) const;

  /// A node whose rows stopped arriving this long ago shows as "silent" (killed, cut off).
  static constexpr std::int64_t kSilentAfterNs = 500'000'000;
  /// A node known only from its status (no monitoring rows reach this machine, e.g. another
  /// host's node whose stream is lost) shows as "silent" when its status (10 a second) stopped
  /// this long ago.
  static constexpr std::int64_t kStatusSilentAfterNs = 1'500'000'000;

  /// Rows and statuses dropped for another fingerprint, or for an unknown node / bad width.
  std::uint64_t rejected() const;

 private:
  struct Row {
    std::uint64_t seq;
    double t_s;
    std::uint8_t state, fault;
    std::vector<double> values;
  };
  struct Node {
    NodeColumns desc;
    std::deque<Row> rows;
    bool have_status = false;
    transport::NodeStatus status;
    std::int64_t status_arrival_ns = 0;
    std::uint64_t received = 0, gaps = 0;
    std::uint64_t last_seq = 0;
    std::int64_t row_arrival_ns = 0;  ///< receiver clock
  };

  mutable std::mutex mu_;
  std::map<std::string, Node> nodes_;
  std::vector<std::string> order_;  ///< trial order
  std::uint64_t fingerprint_;
  double window_s_;
  std::uint64_t rejected_ = 0;
};

/// The name of a NodeState as the page shows it.
const char* state_name(transport::NodeState s) noexcept;

}  // namespace csc::dashboard
