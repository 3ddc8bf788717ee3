#include "runtime/node_commands.hpp"

#include <utility>

#include "runtime/redesign_coordinator.hpp"

namespace csc::runtime {

EStopRelay::EStopRelay(std::string node, transport::ControlChannel& control, NodeMessage& message)
    : node_(std::move(node)), control_(control), message_(message) {}

bool EStopRelay::on_emergency_stop(const transport::TrialCommand& c) {
  std::string by;
  {
    std::lock_guard<std::mutex> l(mu_);
    if (!by_.empty()) return false;  // taken (and relayed) already
    by_ = by = c.from + (c.reason.empty() ? "" : " (" + c.reason + ")");
  }
  stopped_.store(true, std::memory_order_release);
  message_.set_and_keep("emergency stop from " + by);
  transport::TrialCommand relay = c;
  relay.reason = c.reason.empty() ? "relayed by " + node_ : c.reason + ", relayed by " + node_;
  control_.send_command(relay);
  return true;
}

std::string EStopRelay::by() const {
  std::lock_guard<std::mutex> l(mu_);
  return by_;
}

NodeCommands::NodeCommands(std::uint64_t fingerprint, EStopRelay& estop, RedesignCoordinator& redesign)
    : fingerprint_(fingerprint), estop_(estop), redesign_(redesign) {}

void NodeCommands::on_command(const transport::TrialCommand& c, std::int64_t arrival_ns) {
  if (c.fingerprint != fingerprint_) return;
  switch (c.kind) {
    case transport::CommandKind::Start: {
      std::int64_t none = 0;
      start_at_.compare_exchange_strong(none, arrival_ns + c.start_delay_ns);
      break;
    }
    case transport::CommandKind::Stop: stop_.store(true, std::memory_order_release); break;
    case transport::CommandKind::Redesign: redesign_.on_command(c); break;
    default: estop_.on_emergency_stop(c); break;  // EmergencyStop, or a kind we do not know: fail safe
  }
}

bool NodeCommands::propose_start(std::int64_t at_ns) noexcept {
  std::int64_t none = 0;
  return start_at_.compare_exchange_strong(none, at_ns);
}

}  // namespace csc::runtime
