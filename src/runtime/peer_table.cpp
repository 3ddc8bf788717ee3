#include "runtime/peer_table.hpp"

#include <utility>

namespace csc::runtime {

PeerTable::PeerTable(std::string self, std::vector<std::string> needed, std::uint64_t fingerprint)
    : self_(std::move(self)), needed_(std::move(needed)), fingerprint_(fingerprint) {}

void PeerTable::on_status(const transport::NodeStatus& s, std::int64_t arrival_ns) {
  if (s.node == self_) return;
  std::lock_guard<std::mutex> l(mu_);
  View& p = peers_[s.node];
  p.fingerprint = s.fingerprint;
  p.state = s.state;
  p.last_seen_ns = arrival_ns;
  p.trial_time_s = s.trial_time_s;
}

PeerTable::Readiness PeerTable::readiness() const {
  Readiness r;
  r.all_ready = true;
  std::lock_guard<std::mutex> l(mu_);
  for (const auto& n : needed_) {
    const auto it = peers_.find(n);
    if (it == peers_.end()) {
      r.missing.push_back(n);
      r.all_ready = false;
      continue;
    }
    if (it->second.fingerprint != fingerprint_ && r.mismatch.empty()) {
      r.mismatch = n;
      r.mismatch_fingerprint = it->second.fingerprint;
    }
    if (it->second.state < transport::NodeState::Ready) r.all_ready = false;
  }
  r.all_ready = r.all_ready && r.mismatch.empty();
  return r;
}

std::int64_t PeerTable::running_trial_t0(double duration_s, std::int64_t now_ns) const {
  std::lock_guard<std::mutex> l(mu_);
  std::int64_t newest = 0, t0 = 0;
  for (const auto& n : needed_) {
    const auto it = peers_.find(n);
    if (it == peers_.end() || it->second.fingerprint != fingerprint_) continue;
    const View& p = it->second;
    const bool running = p.state == transport::NodeState::Running || p.state == transport::NodeState::SafeStop;
    if (!running || p.trial_time_s <= 0 || now_ns - p.last_seen_ns > 1'000'000'000) continue;
    if (duration_s > 0 && p.trial_time_s > duration_s - 0.5) continue;  // nothing left to join
    if (p.last_seen_ns > newest) {
      newest = p.last_seen_ns;
      t0 = p.last_seen_ns - static_cast<std::int64_t>(p.trial_time_s * 1e9);
    }
  }
  return t0;
}

}  // namespace csc::runtime
