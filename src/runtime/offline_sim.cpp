#include "runtime/offline_sim.hpp"

#include <chrono>
#include <filesystem>
#include <memory>

#include "design/design_error.hpp"
#include "runtime/delay_redesign.hpp"
#include "runtime/node_runtime.hpp"
#include "runtime/recorder.hpp"
#include "transport/inprocess.hpp"

namespace csc::runtime {

SimResult simulate(Trial& trial, const SimOptions& opt) {
  const auto wall0 = std::chrono::steady_clock::now();
  SimResult res;
  transport::InProcessNetwork net(opt.latency_ns);
  std::vector<std::unique_ptr<transport::Transport>> transports;
  std::vector<std::unique_ptr<NodeRuntime>> runtimes;
  std::vector<std::unique_ptr<Recorder>> recorders;
  if (!opt.output_dir.empty()) std::filesystem::create_directories(opt.output_dir);
  std::uint64_t inc = 1;
  for (auto& n : trial.nodes) {
    n.spec.incarnation = inc++;
    transports.push_back(net.transport_for(n.name));
    runtimes.push_back(std::make_unique<NodeRuntime>(n.spec, *n.device, *n.law, *transports.back()));
    if (!opt.output_dir.empty()) {
      const std::string path = opt.output_dir + "/" + n.name + ".csv";
      recorders.push_back(std::make_unique<Recorder>(path, runtimes.back()->record_columns()));
      runtimes.back()->attach_recorder(recorders.back().get(), true);
      res.recordings.push_back(path);
    }
  }
  const double duration = opt.duration_s >= 0 ? opt.duration_s : trial.duration_s;
  const auto ticks = static_cast<std::uint64_t>(duration * 1e9 / static_cast<double>(trial.period_ns) + 0.5);
  for (auto& rt : runtimes) rt->start(0);
  std::vector<std::int64_t> last_trip(runtimes.size(), -1);
  for (std::uint64_t k = 0; k < ticks; ++k) {
    const auto t = static_cast<std::int64_t>(k) * trial.period_ns;
    // Nodes tick in the trial's data-flow order (operator, master, slave) and what each
    // publishes is delivered at once, arriving at t: a link with delay T > 0 delivers exactly
    // T later in both directions; a link with T = 0 is seen in the same period downstream and
    // one period later upstream (the minimum for a loop: no algebraic loop across nodes).
    for (auto& rt : runtimes) {
      rt->tick(t, 0, 0);
      net.deliver(t);
    }
    // The delay guard's re-design: the simulator hands a tripped node's plan to every node
    // (node processes broadcast it as a command).
    if (trial.safety.redesign)
      for (std::size_t i = 0; i < runtimes.size(); ++i)
        if (auto plan = propose_redesign(trial, trial.nodes[i], *runtimes[i], t, last_trip[i]))
          for (std::size_t j = 0; j < runtimes.size(); ++j) {
            try {
              res.redesigns.push_back(trial.nodes[j].name + ": " +
                                      apply_redesign(trial, trial.nodes[j], *runtimes[j], *plan));
            } catch (const design::DesignError& e) {
              res.redesigns.push_back(trial.nodes[j].name + ": delay guard: no re-design for T = " +
                                      std::to_string(static_cast<double>(plan->delay_ns) * 1e-6) + " ms: " + e.what());
            }
          }
  }
  for (std::size_t i = 0; i < runtimes.size(); ++i) {
    if (runtimes[i]->fault() != Fault::None)
      res.faults.push_back(trial.nodes[i].name + ": " + to_string(runtimes[i]->fault()));
    runtimes[i]->stop();
  }
  for (auto& r : recorders) r->close();
  res.ticks = ticks;
  res.simulated_s = static_cast<double>(ticks) * static_cast<double>(trial.period_ns) * 1e-9;
  res.wall_s = std::chrono::duration<double>(std::chrono::steady_clock::now() - wall0).count();
  return res;
}

}  // namespace csc::runtime
