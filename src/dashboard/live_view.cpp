#include "dashboard/live_view.hpp"

#include <algorithm>
#include <utility>

#include "runtime/clock.hpp"
#include "runtime/node_runtime.hpp"

namespace csc::dashboard {

namespace {

/// Index of `name` in `columns`, or -1.
int column(const std::vector<std::string>& columns, const std::string& name) {
  auto it = std::find(columns.begin(), columns.end(), name);
  return it == columns.end() ? -1 : static_cast<int>(it - columns.begin());
}

/// What the page calls the node's state: its status before the loop runs, then the loop's own
/// view (fault, safety gain, the operator's clutch) from its newest row.
std::string display_state(const NodeColumns& d, bool have_status, const transport::NodeStatus& s, bool have_row,
                          std::uint8_t fault, const std::vector<double>& values) {
  using transport::NodeState;
  if (have_status && (s.state == NodeState::Done || s.state == NodeState::Failed)) return state_name(s.state);
  if (!have_row) return have_status ? state_name(s.state) : "not seen";
  const auto f = static_cast<runtime::Fault>(fault);
  if (f == runtime::Fault::Redesigning) return "re-design";
  if (f == runtime::Fault::NonFiniteCommand || f == runtime::Fault::DeviceFault) return "fault";
  if (f != runtime::Fault::None) return "safe";
  const int clutch = column(d.columns, "clutch");
  if (clutch >= 0 && static_cast<std::size_t>(clutch) < values.size() && values[static_cast<std::size_t>(clutch)] > 0.5)
    return "clutched";
  const int gain = column(d.columns, "safety_gain");
  if (gain >= 0 && static_cast<std::size_t>(gain) < values.size() && values[static_cast<std::size_t>(gain)] < 1.0)
    return "engaging";
  return "engaged";
}

nlohmann::json status_json(const transport::NodeStatus& s, std::int64_t arrival_ns) {
  return {{"state", state_name(s.state)},
          {"trial_time_s", s.trial_time_s},
          {"ticks", s.ticks},
          {"overruns", s.overruns},
          {"rate_hz", s.rate_hz},
          {"period_error_p99_us", s.period_error_p99_us},
          {"latency_ms", s.latency_ms},
          {"message", s.message},
          {"age_s", static_cast<double>(runtime::monotonic_ns() - arrival_ns) * 1e-9}};
}

}  // namespace

const char* state_name(transport::NodeState s) noexcept {
  switch (s) {
    case transport::NodeState::Starting: return "starting";
    case transport::NodeState::Waiting: return "waiting";
    case transport::NodeState::Ready: return "ready";
    case transport::NodeState::Running: return "running";
    case transport::NodeState::SafeStop: return "safe";
    case transport::NodeState::Done: return "done";
    case transport::NodeState::Failed: return "failed";
  }
  return "unknown";
}

LiveView::LiveView(std::vector<NodeColumns> nodes, std::uint64_t fingerprint, double window_s)
    : fingerprint_(fingerprint), window_s_(window_s) {
  for (auto& n : nodes) {
    order_.push_back(n.name);
    Node& node = nodes_[n.name];
    node.desc = std::move(n);
  }
}

void LiveView::on_monitor(const transport::MonitorUpdate& u, std::int64_t arrival_ns) {
  std::lock_guard<std::mutex> l(mu_);
  auto it = nodes_.find(u.node);
  if (u.fingerprint != fingerprint_ || it == nodes_.end() || u.values.size() != it->second.desc.columns.size()) {
    ++rejected_;
    return;
  }
  Node& n = it->second;
  if (!n.rows.empty() && u.seq <= n.rows.back().seq) {
    if (u.seq + 1000 > n.rows.back().seq) return;  // a duplicate or a late one: latest wins
    n.rows.clear();                                 // far behind: the node restarted
  }
  if (!n.rows.empty() && u.seq > n.rows.back().seq + 1) n.gaps += u.seq - n.rows.back().seq - 1;
  ++n.received;
  n.last_seq = u.seq;
  n.row_arrival_ns = arrival_ns;
  n.rows.push_back(Row{u.seq, u.trial_time_s, static_cast<std::uint8_t>(u.state), u.fault, u.values});
  while (n.rows.size() > 1 && n.rows.front().t_s < u.trial_time_s - window_s_) n.rows.pop_front();
}

void LiveView::on_status(const transport::NodeStatus& s, std::int64_t arrival_ns) {
  std::lock_guard<std::mutex> l(mu_);
  auto it = nodes_.find(s.node);
  if (s.fingerprint != fingerprint_ || it == nodes_.end()) {
    ++rejected_;
    return;
  }
  it->second.have_status = true;
  it->second.status = s;
  it->second.status_arrival_ns = arrival_ns;
}

nlohmann::json LiveView::describe() const {
  std::lock_guard<std::mutex> l(mu_);
  nlohmann::json nodes = nlohmann::json::array();
  for (const auto& name : order_) {
    const NodeColumns& d = nodes_.at(name).desc;
    nodes.push_back({{"name", d.name}, {"role", d.role}, {"host", d.host}, {"columns", d.columns}});
  }
  return {{"nodes", nodes}, {"window_s", window_s_}};
}

nlohmann::json LiveView::delta(Cursor& cursor, std::size_t max_rows) const {
  const std::int64_t now = runtime::monotonic_ns();
  std::lock_guard<std::mutex> l(mu_);
  nlohmann::json out = nlohmann::json::object();
  for (const auto& name : order_) {
    const Node& n = nodes_.at(name);
    std::uint64_t& next = cursor[name];  // the first seq not sent yet (0 for a new reader)
    auto first = std::lower_bound(n.rows.begin(), n.rows.end(), next,
                                  [](const Row& r, std::uint64_t seq) { return r.seq < seq; });
    if (!n.rows.empty() && next > n.rows.back().seq + 1) first = n.rows.begin();  // the node restarted
    if (static_cast<std::size_t>(n.rows.end() - first) > max_rows) first = n.rows.end() - static_cast<std::ptrdiff_t>(max_rows);
    nlohmann::json rows = nlohmann::json::array();
    for (auto r = first; r != n.rows.end(); ++r) rows.push_back(r->values);
    if (!n.rows.empty()) next = n.rows.back().seq + 1;
    static const std::vector<double> kNone;
    const Row* newest = n.rows.empty() ? nullptr : &n.rows.back();
    std::string state = display_state(n.desc, n.have_status, n.status, newest != nullptr, newest ? newest->fault : 0,
                                      newest ? newest->values : kNone);
    const bool finished = state == "done" || state == "failed";
    if (newest && !finished && now - n.row_arrival_ns > kSilentAfterNs) state = "silent";
    if (!newest && n.have_status && !finished && now - n.status_arrival_ns > kStatusSilentAfterNs) state = "silent";
    nlohmann::json node = {
        {"rows", std::move(rows)},
        {"state", std::move(state)},
        {"fault", newest ? runtime::to_string(static_cast<runtime::Fault>(newest->fault)) : "none"},
        {"received", n.received},
        {"gaps", n.gaps}};
    if (n.have_status) node["status"] = status_json(n.status, n.status_arrival_ns);
    out[name] = std::move(node);
  }
  return {{"nodes", std::move(out)}};
}

std::uint64_t LiveView::rejected() const {
  std::lock_guard<std::mutex> l(mu_);
  return rejected_;
}

}  // namespace csc::dashboard
