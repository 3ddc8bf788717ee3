// csc-teleop — the network transport a node process uses, chosen by the trial's `network:`.
#pragma once

#include <memory>
#include <string>

#include "transport/transport.hpp"

namespace csc::runtime {

/// Creates the DDS transport named by `settings.backend` for participant `participant`.
/// `local_delivery`: several nodes of this process share the participant, so samples between
/// them are handed over inside the process (Fast DDS intraprocess delivery, chosen before its
/// first participant; Cyclone DDS always delivers locally). Throws std::invalid_argument for a
/// backend that cannot run across processes.
std::unique_ptr<transport::Transport> make_network_transport(const transport::NetworkSettings& settings,
                                                             const std::string& participant, bool local_delivery = false);

/// SCHED_FIFO `priority` (1..99; 0: SCHED_OTHER) for the sender thread of a DDS transport made
/// by make_network_transport. False if the OS refused (EPERM) or the transport has no sender.
bool set_transport_sender_priority(transport::Transport& t, int priority);

/// Pins the sender thread of a DDS transport to `cpu` (the loop's, runtime.cpu): a publish then
/// wakes it on the same core, without an inter-processor interrupt. False if refused.
bool set_transport_sender_cpu(transport::Transport& t, int cpu);

}  // namespace csc::runtime
