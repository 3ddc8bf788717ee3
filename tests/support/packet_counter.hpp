// Test support: counts the RTPS packets of one DDS domain seen on a network interface, with
// a raw AF_PACKET socket (needs CAP_NET_RAW; root here). Used to show that every participant
// stays on loopback: packets on `lo` (positive control), none on any other interface.
#pragma once

#include <arpa/inet.h>
#include <linux/if_packet.h>
#include <net/ethernet.h>
#include <net/if.h>
#include <poll.h>
#include <sys/socket.h>
#include <unistd.h>

#include <atomic>
#include <cstdint>
#include <string>
#include <string_view>
#include <thread>
#include <utility>
#include <vector>

namespace csc::test {

class RtpsPacketCounter {
 public:
  /// Counts UDP packets to the ports of DDS `domain` (7400 + 250·domain + 0…249) or to the
  /// default discovery multicast group 239.255.0.1, on interface `ifname`.
  /// With a `needle`, also counts the packets whose UDP payload contains it (needle_count()):
  /// e.g. a partition name, which an unsecured participant announces in clear text.
  RtpsPacketCounter(const std::string& ifname, int domain, std::string needle = "")
      : ifname_(ifname), needle_(std::move(needle)) {
    lo_port_ = static_cast<std::uint16_t>(7400 + 250 * domain);
    hi_port_ = static_cast<std::uint16_t>(lo_port_ + 249);
    fd_ = socket(AF_PACKET, SOCK_RAW, htons(ETH_P_ALL));
    if (fd_ < 0) return;
    sockaddr_ll sll{};
    sll.sll_family = AF_PACKET;
    sll.sll_protocol = htons(ETH_P_ALL);
    sll.sll_ifindex = static_cast<int>(if_nametoindex(ifname.c_str()));
    if (sll.sll_ifindex == 0 || bind(fd_, reinterpret_cast<sockaddr*>(&sll), sizeof sll) != 0) {
      close(fd_);
      fd_ = -1;
      return;
    }
    thread_ = std::thread([this] { run(); });
  }
  ~RtpsPacketCounter() {
    stop_ = true;
    if (thread_.joinable()) thread_.join();
    if (fd_ >= 0) close(fd_);
  }
  bool ok() const { return fd_ >= 0; }
  std::uint64_t count() const { return count_.load(); }
  std::uint64_t needle_count() const { return needle_count_.load(); }
  const std::string& interface_name() const { return ifname_; }

  /// Names of the interfaces that are up, loopback excluded.
  static std::vector<std::string> other_interfaces() {
    std::vector<std::string> out;
    if (auto* ifs = if_nameindex()) {
      for (auto* i = ifs; i->if_index != 0; ++i)
        if (std::string(i->if_name) != "lo") out.emplace_back(i->if_name);
      if_freenameindex(ifs);
    }
    return out;
  }

 private:
  void run() {
    unsigned char buf[65536];
    // Bounded: stops when asked, polls with a timeout.
    while (!stop_) {
      pollfd p{fd_, POLLIN, 0};
      if (poll(&p, 1, 50) <= 0) continue;
      const ssize_t n = recv(fd_, buf, sizeof buf, 0);
      if (n < 14 + 20 + 8) continue;
      if (buf[12] != 0x08 || buf[13] != 0x00) continue;  // IPv4
      const unsigned char* ip = buf + 14;
      const int ihl = (ip[0] & 0x0f) * 4;
      if (ip[9] != 17 || n < 14 + ihl + 8) continue;  // UDP
      const bool mcast = ip[16] == 239 && ip[17] == 255 && ip[18] == 0 && ip[19] == 1;
      const unsigned char* udp = ip + ihl;
      const std::uint16_t dport = static_cast<std::uint16_t>((udp[2] << 8) | udp[3]);
      if (!(mcast || (dport >= lo_port_ && dport <= hi_port_))) continue;
      count_.fetch_add(1);
      if (!needle_.empty() &&
          std::string_view(reinterpret_cast<const char*>(udp + 8), static_cast<std::size_t>(n - (udp + 8 - buf)))
                  .find(needle_) != std::string_view::npos)
        needle_count_.fetch_add(1);
    }
  }

  std::string ifname_;
  std::string needle_;
  int fd_ = -1;
  std::uint16_t lo_port_ = 0, hi_port_ = 0;
  std::atomic<bool> stop_{false};
  std::atomic<std::uint64_t> count_{0};
  std::atomic<std::uint64_t> needle_count_{0};
  std::thread thread_;
};

}  // namespace csc::test
