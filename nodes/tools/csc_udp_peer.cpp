// csc-udp-peer: the other end of a `udp_bridge` device. It runs one node's device of a trial
// file (a simulated plant or haptic device, or any registered driver) at the trial's rate and
// exchanges the packets of device/udp_packet.hpp with the node: its state out every period,
// the node's commands in. It stands in for a QUARC/Simulink model with stream blocks (the
// thesis' Sec 12.3 rig) and shows the contract such a peer keeps:
//   - the newest command (by sequence) is applied; stale, malformed and non-finite packets are
//     dropped and counted;
//   - watchdog: with no valid command for --command-timeout the output goes to zero by itself
//     (the node may have died: a killed process cannot command zero), until commands return.
// Typical use (the node side replaces the device with the bridge):
//   csc-udp-peer config/ch6_delay.yaml slave --listen 127.0.0.1:25000 --send-to 127.0.0.1:25001
//   csc-slave config/ch6_delay.yaml --set 'nodes.slave.device={type: udp_bridge,
//       local: "127.0.0.1:25001", remote: "127.0.0.1:25000", command_limit: 1e6}'
// Exit: 0 after --duration or SIGINT/SIGTERM, 2 bad arguments or trial file, 1 socket errors.
#include <arpa/inet.h>
#include <netinet/in.h>
#include <sys/socket.h>
#include <unistd.h>
#include <yaml-cpp/yaml.h>

#include <CLI/CLI.hpp>
#include <cerrno>
#include <cmath>
#include <csignal>
#include <cstdio>
#include <cstring>
#include <fstream>
#include <string>

#include "cli_common.hpp"
#include "config/yaml_emit.hpp"
#include "device/udp_bridge.hpp"
#include "device/udp_packet.hpp"
#include "runtime/periodic_loop.hpp"
#include "transport/clock.hpp"

namespace {

volatile std::sig_atomic_t g_stop = 0;
void on_signal(int) { g_stop = 1; }

}  // namespace

int main(int argc, char** argv) {
  using namespace csc;
  CLI::App app{"csc-udp-peer: runs one node's device of a trial behind the udp_bridge packets (a QUARC/Simulink stand-in)"};
  cli::TrialArgs args;
  cli::add_trial_args(app, args);
  std::string node_name, listen_text, send_text, order_text = "little", summary_path;
  double duration_s = 0, command_timeout_s = 0.1;
  app.add_option("node", node_name, "node whose device to run, e.g. slave")->required();
  app.add_option("--listen", listen_text, "address:port to receive commands on")->required();
  app.add_option("--send-to", send_text, "address:port of the node's udp_bridge (its `local`)")->required();
  app.add_option("--byte-order", order_text, "little | big")->check(CLI::IsMember({"little", "big"}));
  app.add_option("--duration", duration_s, "stop after this many seconds (0: at SIGINT/SIGTERM)")->check(CLI::Range(0.0, 1e6));
  app.add_option("--command-timeout", command_timeout_s, "watchdog: zero output after this long without a command, s")
      ->check(CLI::Range(1e-3, 60.0));
  app.add_option("--summary", summary_path, "write counters as YAML here at exit");
  try {
    app.parse(argc, argv);
  } catch (const CLI::ParseError& e) {
    return app.exit(e) == 0 ? 0 : runtime::kExitConfig;
  }
  device::UdpEndpoint listen, send_to;
  if (!device::parse_udp_endpoint(listen_text, listen) || !device::parse_udp_endpoint(send_text, send_to)) {
    std::fprintf(stderr, "error: --listen/--send-to: expected an IPv4 address and port, e.g. 127.0.0.1:25000\n");
    return runtime::kExitConfig;
  }
  auto trial = cli::load_or_report(args);
  if (!trial) return runtime::kExitConfig;
  const runtime::TrialNode* node = trial->node(node_name);
  if (!node) {
    std::fprintf(stderr, "error: %s: no node '%s' in trial %s\n", args.trial.c_str(), node_name.c_str(), trial->id.c_str());
    return runtime::kExitConfig;
  }
  device::Device& dev = *node->device;
  const int n = dev.info().dof;
  const auto order = order_text == "big" ? device::UdpByteOrder::Big : device::UdpByteOrder::Little;

  const int fd = ::socket(AF_INET, SOCK_DGRAM | SOCK_CLOEXEC, 0);
  const sockaddr_in local = device::to_sockaddr(listen), remote = device::to_sockaddr(send_to);
  if (fd < 0 || ::bind(fd, reinterpret_cast<const sockaddr*>(&local), sizeof local) != 0) {
    std::fprintf(stderr, "error: cannot bind %s: %s\n", listen.text().c_str(), std::strerror(errno));
    return 1;
  }
  std::signal(SIGINT, on_signal);
  std::signal(SIGTERM, on_signal);

  const std::int64_t period = trial->period_ns, timeout_ns = static_cast<std::int64_t>(std::llround(command_timeout_s * 1e9));
  const std::int64_t t0 = transport::monotonic_ns() + period;
  dev.start(t0);
  runtime::PeriodicSchedule sched(t0, period, runtime::OverrunPolicy::Skip);
  std::printf("csc-udp-peer: %s's device '%s' (%d joint(s)) of trial %s: commands on %s, state to %s, %s endian, "
              "%.0f Hz, watchdog %.3f s\n",
              node_name.c_str(), dev.info().type.c_str(), n, trial->id.c_str(), listen.text().c_str(), send_to.text().c_str(),
              order_text.c_str(), 1e9 / static_cast<double>(period), command_timeout_s);
  std::fflush(stdout);

  std::uint64_t periods = 0, commands = 0, stale = 0, malformed = 0, nonfinite = 0, expiries = 0, sent = 0;
  double last_seq = -1, cmd[device::kMaxJoints] = {};
  std::int64_t last_cmd_ns = -1, expired_at_ns = -1, last_cmd_before_expiry_ns = -1;
  bool zeroed = true;  // nothing commanded yet
  std::uint8_t buf[8 * device::kUdpMaxDoubles + 8];
  double v[device::kUdpMaxDoubles];
  device::DeviceState st{};
  double state_seq = 0;
  while (!g_stop) {
    const std::int64_t now = sched.wait();
    if (duration_s > 0 && static_cast<double>(now - t0) * 1e-9 >= duration_s) break;
    ++periods;
    bool fresh = false;
    for (int k = 0; k < 256; ++k) {
      const ssize_t got = ::recv(fd, buf, sizeof buf, MSG_DONTWAIT);
      if (got < 0) break;
      std::size_t count = 0;
      if (!device::udp_decode(buf, static_cast<std::size_t>(got), order, v, device::kUdpMaxDoubles, count) ||
          count != device::udp_command_doubles(n) || v[0] != device::kUdpPacketVersion || v[3] != n) {
        ++malformed;
        continue;
      }
      bool finite = true;
      for (std::size_t i = 0; i < count; ++i) finite = finite && std::isfinite(v[i]);
      if (!finite) {
        ++nonfinite;
        continue;
      }
      if (!(v[1] > last_seq)) {
        ++stale;
        continue;
      }
      last_seq = v[1];
      for (int j = 0; j < n; ++j) cmd[j] = v[4 + j];
      fresh = true;
      ++commands;
    }
    if (fresh) {
      dev.write(now, cmd);
      last_cmd_ns = now;
      zeroed = false;
    } else if (!zeroed && now - last_cmd_ns > timeout_ns) {
      dev.zero_output();  // the node went silent: the output goes to zero by itself
      zeroed = true;
      ++expiries;
      expired_at_ns = now;
      last_cmd_before_expiry_ns = last_cmd_ns;
      std::printf("csc-udp-peer: watchdog: no command for %.1f ms: output zeroed\n",
                  static_cast<double>(now - last_cmd_ns) * 1e-6);
      std::fflush(stdout);
    }
    dev.read(now, st);
    v[0] = device::kUdpPacketVersion;
    v[1] = state_seq++;
    v[2] = static_cast<double>(now - t0) * 1e-9;
    v[3] = n;
    v[4] = (st.ok ? device::kUdpFlagOk : 0u) + (st.button ? device::kUdpFlagButton : 0u) + (st.clutch ? device::kUdpFlagClutch : 0u);
    for (int j = 0; j < n; ++j) {
      v[5 + j] = st.position[static_cast<std::size_t>(j)];
      v[5 + n + j] = st.velocity[static_cast<std::size_t>(j)];
      v[5 + 2 * n + j] = st.force[static_cast<std::size_t>(j)];
    }
    const std::size_t count = device::udp_state_doubles(n);
    device::udp_encode(v, count, order, buf);
    if (::sendto(fd, buf, 8 * count, MSG_DONTWAIT, reinterpret_cast<const sockaddr*>(&remote), sizeof remote) ==
        static_cast<ssize_t>(8 * count))
      ++sent;
    sched.finish(transport::monotonic_ns());
  }
  dev.zero_output();
  ::close(fd);
  const double ms = 1e-6;
  std::printf("csc-udp-peer: %llu periods, %llu commands (stale %llu, malformed %llu, non-finite %llu), %llu states sent, "
              "watchdog expiries %llu\n",
              static_cast<unsigned long long>(periods), static_cast<unsigned long long>(commands),
              static_cast<unsigned long long>(stale), static_cast<unsigned long long>(malformed),
              static_cast<unsigned long long>(nonfinite), static_cast<unsigned long long>(sent),
              static_cast<unsigned long long>(expiries));
  if (!summary_path.empty()) {
    using config::Number;
    using U64 = unsigned long long;
    YAML::Emitter e;
    config::start_ascii_yaml(e);
    e << YAML::BeginMap;
    const std::pair<const char*, std::uint64_t> counts[] = {{"periods", periods},     {"commands", commands},
                                                            {"stale", stale},         {"malformed", malformed},
                                                            {"nonfinite", nonfinite}, {"states_sent", sent},
                                                            {"watchdog_expiries", expiries}};
    for (const auto& [key, count] : counts) e << YAML::Key << key << YAML::Value << static_cast<U64>(count);
    e << YAML::Key << "watchdog_command_timeout_ms" << YAML::Value << Number{command_timeout_s * 1e3, "%.3f"};
    if (expiries > 0)
      e << YAML::Key << "last_expiry" << YAML::Value << YAML::Flow << YAML::BeginMap << YAML::Key << "at_s" << YAML::Value
        << Number{static_cast<double>(expired_at_ns - t0) * 1e-9, "%.6f"} << YAML::Key << "silence_ms" << YAML::Value
        << Number{static_cast<double>(expired_at_ns - last_cmd_before_expiry_ns) * ms, "%.3f"} << YAML::EndMap;
    e << YAML::Key << "final_position" << YAML::Value << Number{st.position[0]};
    e << YAML::EndMap;
    std::ofstream(summary_path) << e.c_str() << "\n";
  }
  return 0;
}
