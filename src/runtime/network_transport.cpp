#include "runtime/network_transport.hpp"

#include <stdexcept>

#include "transport/cyclonedds/cyclonedds_transport.hpp"
#include "transport/fastdds/fastdds_transport.hpp"

namespace csc::runtime {

std::unique_ptr<transport::Transport> make_network_transport(const transport::NetworkSettings& settings,
                                                             const std::string& participant) {
  if (settings.backend == "fastdds") return std::make_unique<transport::FastDdsTransport>(settings, participant);
  if (settings.backend == "cyclonedds") return std::make_unique<transport::CycloneDdsTransport>(settings, participant);
  throw std::invalid_argument("network.backend '" + settings.backend +
                              "' cannot connect separate processes; use fastdds or cyclonedds (inprocess is for csc-sim)");
}

}  // namespace csc::runtime
