#include "runtime/network_transport.hpp"

#include <stdexcept>

#include "transport/cyclonedds/cyclonedds_transport.hpp"
#include "transport/fastdds/fastdds_transport.hpp"

namespace csc::runtime {

namespace {

using transport::NetworkSettings;
using MakeTransport = std::unique_ptr<transport::dds::DdsTransport> (*)(const NetworkSettings&, const std::string&,
                                                                         bool local_delivery);

/// The DDS implementations, by `network.backend` name: one line per backend folder
/// (transport/<name>/), the rest of a backend is the DDS core's (transport/dds/).
struct Backend {
  const char* name;
  MakeTransport make;
};
const Backend kBackends[] = {
    {"fastdds",
     [](const NetworkSettings& s, const std::string& p, bool local_delivery) -> std::unique_ptr<transport::dds::DdsTransport> {
       // Nodes sharing the participant hand samples over inside the process.
       if (local_delivery) transport::FastDdsTransport::set_intraprocess_delivery(true);
       return std::make_unique<transport::FastDdsTransport>(s, p);
     }},
    {"cyclonedds",
     [](const NetworkSettings& s, const std::string& p, bool) -> std::unique_ptr<transport::dds::DdsTransport> {
       return std::make_unique<transport::CycloneDdsTransport>(s, p);  // delivers locally always
     }},
};

}  // namespace

std::unique_ptr<transport::Transport> make_network_transport(const NetworkSettings& settings,
                                                             const std::string& participant, bool local_delivery) {
  std::string names;
  for (const auto& b : kBackends) {
    if (settings.backend == b.name) return b.make(settings, participant, local_delivery);
    names += (names.empty() ? "" : ", ") + std::string(b.name);
  }
  throw std::invalid_argument("network.backend '" + settings.backend + "' cannot connect separate processes; use " +
                              names + " (inprocess is for csc-sim)");
}

bool set_transport_sender_priority(transport::Transport& t, int priority) {
  if (auto* d = dynamic_cast<transport::dds::DdsTransport*>(&t)) return d->set_sender_priority(priority);
  return false;
}

bool set_transport_sender_cpu(transport::Transport& t, int cpu) {
  try {
    if (auto* d = dynamic_cast<transport::dds::DdsTransport*>(&t)) return d->set_sender_cpu(cpu);
  } catch (const std::invalid_argument&) {  // no such CPU here: the loop's own pinning warns too
  }
  return false;
}

}  // namespace csc::runtime
