#include "runtime/offline_sim.hpp"

#include <algorithm>
#include <chrono>
#include <cmath>
#include <filesystem>
#include <memory>

#include "design/design_error.hpp"
#include "runtime/delay_redesign.hpp"
#include "runtime/node_runtime.hpp"
#include "runtime/recorder.hpp"
#include "transport/inprocess.hpp"

namespace csc::runtime {

namespace {

/// The SimOptions::capture columns of one node's rows, kept in memory.
struct Capture {
  Recording rec;
  std::vector<std::size_t> index;  // column of rec.columns[k] in a row

  Capture(const std::string& node, const std::vector<std::string>& columns, const std::vector<std::string>& wanted,
          std::size_t rows) {
    rec.path = node;
    for (std::size_t c = 0; c < columns.size(); ++c)
      if (columns[c] == "t_s" || std::find(wanted.begin(), wanted.end(), columns[c]) != wanted.end()) {
        rec.columns.push_back(columns[c]);
        index.push_back(c);
      }
    rec.data.resize(index.size());
    for (auto& d : rec.data) d.reserve(rows);
  }
  void add(const double* row) {
    for (std::size_t k = 0; k < index.size(); ++k) rec.data[k].push_back(row[index[k]]);
  }
};

/// The delay guard's re-design: the simulator hands a tripped node's plan to every node (node
/// processes broadcast it as a command).
void hand_out_redesigns(Trial& trial, std::vector<std::unique_ptr<NodeRuntime>>& runtimes, std::int64_t t,
                        std::vector<std::int64_t>& last_trip, SimResult& res) {
  for (std::size_t i = 0; i < runtimes.size(); ++i)
    if (auto plan = propose_redesign(trial, trial.nodes[i], *runtimes[i], t, last_trip[i]))
      for (std::size_t j = 0; j < runtimes.size(); ++j) {
        try {
          res.redesigns.push_back(trial.nodes[j].name + ": " + apply_redesign(trial, trial.nodes[j], *runtimes[j], *plan));
        } catch (const design::DesignError& e) {
          res.redesigns.push_back(trial.nodes[j].name + ": delay guard: no re-design for T = " +
                                  std::to_string(static_cast<double>(plan->delay_ns) * 1e-6) + " ms: " + e.what());
        }
      }
}

}  // namespace

SimResult simulate(Trial& trial, const SimOptions& opt) {
  const auto wall0 = std::chrono::steady_clock::now();
  SimResult res;
  transport::InProcessNetwork net(opt.latency_ns);
  std::vector<std::unique_ptr<transport::Transport>> transports;
  std::vector<std::unique_ptr<NodeRuntime>> runtimes;
  std::vector<std::unique_ptr<Recorder>> recorders;
  if (!opt.output_dir.empty()) std::filesystem::create_directories(opt.output_dir);
  const double duration = opt.duration_s >= 0 ? opt.duration_s : trial.duration_s;
  const auto ticks = static_cast<std::uint64_t>(duration * 1e9 / static_cast<double>(trial.period_ns) + 0.5);
  std::vector<FinalsWindow> finals;
  std::vector<Capture> captures;
  std::uint64_t finals_from = 0;  // the finals need the rows of the last window only
  std::uint64_t inc = 1;
  for (auto& n : trial.nodes) {
    n.spec.incarnation = inc++;
    transports.push_back(net.transport_for(n.name));
    runtimes.push_back(std::make_unique<NodeRuntime>(n.spec, *n.device, *n.law, *transports.back()));
    NodeRuntime& rt = *runtimes.back();
    if (!opt.output_dir.empty()) {
      const std::string path = opt.output_dir + "/" + n.name + ".csv";
      recorders.push_back(std::make_unique<Recorder>(path, rt.record_columns()));
      rt.attach_recorder(recorders.back().get(), true);
      res.recordings.push_back(path);
    }
    const std::uint64_t every = n.spec.record_every;
    const double row_period_s = static_cast<double>(trial.period_ns * static_cast<std::int64_t>(every)) * 1e-9;
    const auto window_rows = static_cast<std::size_t>(std::ceil(opt.finals_window_s / row_period_s)) + 4;
    finals.emplace_back(rt.record_columns(), opt.finals_window_s, window_rows);
    finals_from = std::max(finals_from, ticks > window_rows * every ? ticks - window_rows * every : 0);
    if (!opt.capture.empty()) {
      captures.emplace_back(n.name, rt.record_columns(), opt.capture, static_cast<std::size_t>(ticks / every + 1));
      rt.keep_rows(true);
    }
  }
  for (auto& rt : runtimes) rt->start(0);
  std::vector<std::int64_t> last_trip(runtimes.size(), -1);
  for (std::uint64_t k = 0; k < ticks; ++k) {
    const auto t = static_cast<std::int64_t>(k) * trial.period_ns;
    if (k == finals_from)
      for (auto& rt : runtimes) rt->keep_rows(true);
    // Nodes tick in the trial's data-flow order (operator, master, slave) and what each
    // publishes is delivered at once, arriving at t: a link with delay T > 0 delivers exactly
    // T later in both directions; a link with T = 0 is seen in the same period downstream and
    // one period later upstream (the minimum for a loop: no algebraic loop across nodes).
    for (std::size_t i = 0; i < runtimes.size(); ++i) {
      runtimes[i]->tick(t, 0, 0);
      net.deliver(t);
      if (const double* row = runtimes[i]->row()) {
        finals[i].add(row);
        if (!captures.empty()) captures[i].add(row);
      }
    }
    if (trial.safety.redesign) hand_out_redesigns(trial, runtimes, t, last_trip, res);
  }
  for (std::size_t i = 0; i < runtimes.size(); ++i) {
    if (runtimes[i]->fault() != Fault::None)
      res.faults.push_back(trial.nodes[i].name + ": " + to_string(runtimes[i]->fault()));
    runtimes[i]->stop();
    res.finals[trial.nodes[i].name] = finals[i].finals();
  }
  for (auto& r : recorders) r->close();
  for (auto& c : captures) res.captured.push_back(std::move(c.rec));
  res.ticks = ticks;
  res.simulated_s = static_cast<double>(ticks) * static_cast<double>(trial.period_ns) * 1e-9;
  res.wall_s = std::chrono::duration<double>(std::chrono::steady_clock::now() - wall0).count();
  return res;
}

}  // namespace csc::runtime
