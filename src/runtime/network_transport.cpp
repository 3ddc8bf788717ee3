#include "runtime/network_transport.hpp"

#include <stdexcept>

#include "transport/cyclonedds/cyclonedds_transport.hpp"
#include "transport/fastdds/fastdds_transport.hpp"

namespace csc::runtime {

std::unique_ptr<transport::Transport> make_network_transport(const transport::NetworkSettings& settings,
                                                             const std::string& participant, bool local_delivery) {
  if (settings.backend == "fastdds") {
    // The node's control handlers never publish on their own channel, the case that makes
    // intraprocess delivery re-enter a writer (fastdds_transport.hpp).
    if (local_delivery) transport::FastDdsTransport::set_intraprocess_delivery(true);
    return std::make_unique<transport::FastDdsTransport>(settings, participant);
  }
  if (settings.backend == "cyclonedds") return std::make_unique<transport::CycloneDdsTransport>(settings, participant);
  throw std::invalid_argument("network.backend '" + settings.backend +
                              "' cannot connect separate processes; use fastdds or cyclonedds (inprocess is for csc-sim)");
}

bool set_transport_sender_priority(transport::Transport& t, int priority) {
  if (auto* f = dynamic_cast<transport::FastDdsTransport*>(&t)) return f->set_sender_priority(priority);
  if (auto* c = dynamic_cast<transport::CycloneDdsTransport*>(&t)) return c->set_sender_priority(priority);
  return false;
}

}  // namespace csc::runtime
