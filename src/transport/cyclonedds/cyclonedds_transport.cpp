// csc-teleop — Cyclone DDS backend: the confined domain and participant, stream writers and
// readers, control endpoints (the vendor calls behind transport/dds/vendor.hpp).
#include "transport/cyclonedds/cyclonedds_transport.hpp"

#include <algorithm>
#include <array>
#include <cstring>
#include <map>
#include <mutex>
#include <stdexcept>
#include <utility>

#include <dds/dds.h>

#include "csc_msgs.h"  // idlc output (C)
#include "transport/clock.hpp"
#include "transport/cyclonedds/cyclonedds_qos.hpp"
#include "transport/cyclonedds/wire_decode.hpp"
#include "transport/dds/network_checks.hpp"

namespace csc::transport {

namespace cyclonedds_detail {

namespace {

constexpr int kMaxTakesPerCallback = 1024;  // bound of one take loop

std::string rc_text(dds_return_t rc) { return dds_strretcode(rc); }

[[noreturn]] void fail(const std::string& what, dds_return_t rc) {
  throw std::runtime_error("cyclonedds: " + what + ": " + rc_text(rc));
}

const dds_topic_descriptor_t* descriptor_of(StreamKind k) {
  return k == StreamKind::Composite ? &csc_msg_CompositeSample_desc : &csc_msg_ForceSample_desc;
}

/// Copies at most `max` characters of `s` into the bounded C string `dst` (max + 1 bytes).
template <std::size_t N>
void copy_bounded(char (&dst)[N], const std::string& s) {
  const std::size_t n = std::min(s.size(), N - 1);
  std::memcpy(dst, s.data(), n);
  dst[n] = '\0';
}

template <std::size_t N>
std::string from_bounded(const char (&src)[N]) {
  return std::string(src, strnlen(src, N));
}

/// A sequence over caller-owned storage: Cyclone reads into it without allocating
/// (_release false) and serialises from it.
void bind_sequence(dds_sequence_double& seq, double* storage, std::size_t capacity) {
  seq._maximum = static_cast<std::uint32_t>(capacity);
  seq._length = 0;
  seq._buffer = storage;
  seq._release = false;
}

std::vector<dds::MatchedEndpoint> endpoints_of(dds_entity_t entity, bool writer) {
  std::vector<dds::MatchedEndpoint> out;
  if (entity <= 0) return out;
  dds_instance_handle_t handles[64];
  const dds_return_t n = writer ? dds_get_matched_subscriptions(entity, handles, 64)
                                : dds_get_matched_publications(entity, handles, 64);
  for (dds_return_t i = 0; i < std::min<dds_return_t>(n, 64); ++i) {
    dds_builtintopic_endpoint_t* ep = writer ? dds_get_matched_subscription_data(entity, handles[i])
                                             : dds_get_matched_publication_data(entity, handles[i]);
    if (ep == nullptr) continue;
    out.push_back({guid_text(ep->key), guid_text(ep->participant_key), ep->topic_name ? ep->topic_name : "",
                   ep->type_name ? ep->type_name : ""});
    dds_builtintopic_free_endpoint(ep);
  }
  return out;
}

int matched_readers(dds_entity_t w) {
  dds_publication_matched_status_t st{};
  if (w <= 0 || dds_get_publication_matched_status(w, &st) != DDS_RETCODE_OK) return 0;
  return static_cast<int>(st.current_count);
}

int matched_writers(dds_entity_t r) {
  dds_subscription_matched_status_t st{};
  if (r <= 0 || dds_get_subscription_matched_status(r, &st) != DDS_RETCODE_OK) return 0;
  return static_cast<int>(st.current_count);
}

void to_wire(const Sample& s, csc_msg_Header& h) {
  h.source = s.h.source;
  h.fingerprint = s.h.fingerprint;
  h.incarnation = s.h.incarnation;
  h.seq = s.h.seq;
  h.stamp_ns = s.h.stamp_ns;
  h.echo_stamp_ns = s.h.echo_stamp_ns;
  h.echo_hold_ns = s.h.echo_hold_ns;
}

void to_wire(const NodeStatus& s, csc_msg_NodeStatus& m, double (&position)[kMaxPosition]) {
  copy_bounded(m.node, s.node);
  copy_bounded(m.role, s.role);
  m.fingerprint = s.fingerprint;
  m.incarnation = s.incarnation;
  m.state = static_cast<std::uint8_t>(s.state);
  m.stamp_ns = s.stamp_ns;
  m.trial_time_s = s.trial_time_s;
  m.ticks = s.ticks;
  m.overruns = s.overruns;
  m.rate_hz = s.rate_hz;
  m.period_error_p99_us = s.period_error_p99_us;
  m.latency_ms = s.latency_ms;
  const std::size_t np = std::min(s.position.size(), kMaxPosition);
  std::copy_n(s.position.data(), np, position);
  bind_sequence(m.position, position, kMaxPosition);
  m.position._length = static_cast<std::uint32_t>(np);
  copy_bounded(m.message, s.message);
}

NodeStatus from_wire(const csc_msg_NodeStatus& m) {
  NodeStatus s;
  s.node = from_bounded(m.node);
  s.role = from_bounded(m.role);
  s.fingerprint = m.fingerprint;
  s.incarnation = m.incarnation;
  s.state = static_cast<NodeState>(m.state);
  s.stamp_ns = m.stamp_ns;
  s.trial_time_s = m.trial_time_s;
  s.ticks = m.ticks;
  s.overruns = m.overruns;
  s.rate_hz = m.rate_hz;
  s.period_error_p99_us = m.period_error_p99_us;
  s.latency_ms = m.latency_ms;
  const std::size_t np = std::min<std::size_t>(m.position._length, kMaxPosition);
  s.position.assign(m.position._buffer, m.position._buffer + np);
  s.message = from_bounded(m.message);
  return s;
}

void to_wire(const TrialCommand& c, csc_msg_TrialCommand& m) {
  copy_bounded(m.from, c.from);
  m.kind = static_cast<std::uint8_t>(c.kind);
  m.fingerprint = c.fingerprint;
  m.stamp_ns = c.stamp_ns;
  m.start_delay_ns = c.start_delay_ns;
  copy_bounded(m.reason, c.reason);
}

TrialCommand from_wire(const csc_msg_TrialCommand& m) {
  TrialCommand c;
  c.from = from_bounded(m.from);
  c.kind = static_cast<CommandKind>(m.kind);
  c.fingerprint = m.fingerprint;
  c.stamp_ns = m.stamp_ns;
  c.start_delay_ns = m.start_delay_ns;
  c.reason = from_bounded(m.reason);
  return c;
}

/// A listener calling `fn(reader)` on data available (Cyclone copies the listener object).
template <typename Self, void (Self::*Fn)(dds_entity_t)>
dds_listener_t* data_listener(Self* self) {
  dds_listener_t* l = dds_create_listener(self);
  dds_lset_data_available(l, [](dds_entity_t rd, void* arg) { (static_cast<Self*>(arg)->*Fn)(rd); });
  return l;
}

}  // namespace

// ---------------------------------------------------------------------------------------------
// The domain instance, its participant, the DDS publisher/subscriber (partition), topics and
// discovery bookkeeping.

class CycloneDdsParticipant final : public dds::Participant,
                                    public std::enable_shared_from_this<CycloneDdsParticipant> {
 public:
  CycloneDdsParticipant(const NetworkSettings& s, const std::string& participant_name);
  ~CycloneDdsParticipant() override { destroy(); }
  CycloneDdsParticipant(const CycloneDdsParticipant&) = delete;
  CycloneDdsParticipant& operator=(const CycloneDdsParticipant&) = delete;

  std::unique_ptr<dds::StreamWriter> create_writer(const std::string& topic, StreamKind kind,
                                                   const std::string& node) override;
  std::unique_ptr<dds::StreamReader> create_reader(const std::string& topic, StreamKind kind, const std::string& node,
                                                   dds::StreamSink& sink) override;
  std::unique_ptr<dds::ControlEndpoints> create_control(dds::ControlSink& sink) override;
  std::unique_ptr<dds::MonitorWriter> create_monitor_writer(const std::string& node, std::uint64_t fingerprint) override;
  std::unique_ptr<dds::MonitorReader> create_monitor_reader(dds::MonitorSink& sink) override;
  std::string describe() const override;

  CycloneDdsParticipantInfo info() const;
  std::vector<CycloneDdsPeer> discovered() const {
    std::lock_guard<std::mutex> lock(peers_mu_);
    return peers_;
  }
  /// Topic `name` of `desc` (created on first use); throws on a type clash.
  dds_entity_t acquire_topic(const std::string& name, const dds_topic_descriptor_t* desc);
  void release_topic(const std::string& name) noexcept;
  dds_entity_t publisher() const noexcept { return publisher_; }
  dds_entity_t subscriber() const noexcept { return subscriber_; }

 private:
  void create_domain();
  void destroy() noexcept;
  void take_participants(dds_entity_t rd);

  NetworkSettings settings_;
  std::string name_;
  int participant_index_ = -1;
  dds_domainid_t local_domain_ = 0;
  std::string xml_;
  std::int64_t created_ns_ = 0;
  dds_entity_t domain_ = 0, participant_ = 0, publisher_ = 0, subscriber_ = 0;
  dds_entity_t participant_reader_ = 0;  // builtin DCPSParticipant
  std::string guid_;
  mutable std::mutex peers_mu_;
  std::vector<CycloneDdsPeer> peers_;
  struct TopicEntry {
    dds_entity_t topic = 0;
    const dds_topic_descriptor_t* desc = nullptr;
    int refs = 0;
  };
  std::mutex topics_mu_;
  std::map<std::string, TopicEntry> topics_;
};

CycloneDdsParticipant::CycloneDdsParticipant(const NetworkSettings& s, const std::string& participant_name)
    : settings_(s), name_(participant_name) {
  validate(settings_);
  try {
    create_domain();
    Qos pq(dds_create_qos());
    dds_qset_entity_name(pq.get(), name_.c_str());
    participant_ = dds_create_participant(local_domain_, pq.get(), nullptr);
    if (participant_ < 0 && settings_.security.enabled())
      throw SecurityRefused("cyclonedds: DDS-Security refused the credentials of participant '" + name_ +
                            "' on domain " + std::to_string(settings_.domain) + " (" + settings_.security.describe() +
                            "): " + rc_text(participant_) + "; Cyclone DDS's security plugins log the reason above");
    if (participant_ < 0) fail("cannot create participant '" + name_ + "'", participant_);
    created_ns_ = monotonic_ns();
    dds_guid_t g{};
    if (dds_get_guid(participant_, &g) == DDS_RETCODE_OK) guid_ = guid_text(g);
    publisher_ = dds_create_publisher(participant_, partition_qos(settings_.partition).get(), nullptr);
    if (publisher_ < 0) fail("cannot create publisher for partition '" + settings_.partition + "'", publisher_);
    subscriber_ = dds_create_subscriber(participant_, partition_qos(settings_.partition).get(), nullptr);
    if (subscriber_ < 0) fail("cannot create subscriber for partition '" + settings_.partition + "'", subscriber_);
    dds_listener_t* l = data_listener<CycloneDdsParticipant, &CycloneDdsParticipant::take_participants>(this);
    participant_reader_ = dds_create_reader(participant_, DDS_BUILTIN_TOPIC_DCPSPARTICIPANT, nullptr, l);
    dds_delete_listener(l);
    if (participant_reader_ < 0) fail("cannot read the DCPSParticipant builtin topic", participant_reader_);
  } catch (...) {
    destroy();
    throw;
  }
}

/// Lowest free participant index, then the domain with the confined configuration; an index
/// taken meanwhile by another process makes dds_create_domain fail: try the next one.
void CycloneDdsParticipant::create_domain() {
  dds_return_t last = DDS_RETCODE_OK;
  for (int first = 0; first < kParticipantIndexRange;) {
    const int idx = acquire_participant_index(settings_.domain, first);
    if (idx < 0) break;
    const std::string x = config_xml(settings_, idx);
    // Cyclone 0.10's access control matches the governance and permissions domains against
    // the *local* domain id, not Discovery/ExternalDomainId: a secured participant's local
    // domain is the trial's (so one secured participant per domain and process).
    const bool secured = settings_.security.enabled();
    const dds_domainid_t local = secured ? static_cast<dds_domainid_t>(settings_.domain) : next_local_domain_id();
    const dds_entity_t d = dds_create_domain(local, x.c_str());
    if (d < 0 && secured && d == DDS_RETCODE_PRECONDITION_NOT_MET) {
      release_participant_index(settings_.domain, idx);
      throw std::runtime_error("cyclonedds: a secured participant of domain " + std::to_string(settings_.domain) +
                               " exists in this process already (one per domain and process)");
    }
    if (d >= 0) {
      participant_index_ = idx;
      local_domain_ = local;
      xml_ = x;
      domain_ = d;
      return;
    }
    release_participant_index(settings_.domain, idx);
    last = d;
    first = idx + 1;
  }
  throw std::runtime_error("cyclonedds: no free participant index in 0.." + std::to_string(kParticipantIndexRange - 1) +
                           " for domain " + std::to_string(settings_.domain) + " (ports in use by other participants)" +
                           (last != DDS_RETCODE_OK ? ", last error: " + rc_text(last) : std::string()));
}

void CycloneDdsParticipant::destroy() noexcept {
  if (domain_ > 0) dds_delete(domain_);  // participant, endpoints, listeners: all of it
  domain_ = participant_ = publisher_ = subscriber_ = participant_reader_ = 0;
  if (participant_index_ >= 0) release_participant_index(settings_.domain, participant_index_);
  participant_index_ = -1;
}

void CycloneDdsParticipant::take_participants(dds_entity_t rd) {
  constexpr int kBatch = 16;
  for (int round = 0; round < kMaxTakesPerCallback / kBatch; ++round) {
    void* buf[kBatch] = {};
    dds_sample_info_t info[kBatch];
    const dds_return_t n = dds_take(rd, buf, info, kBatch, kBatch);
    if (n <= 0) break;
    const std::int64_t now = monotonic_ns();
    {
      std::lock_guard<std::mutex> lock(peers_mu_);
      for (dds_return_t i = 0; i < n; ++i) {
        const auto* p = static_cast<const dds_builtintopic_participant_t*>(buf[i]);
        const std::string g = guid_text(p->key);
        if (g == guid_) continue;  // ourselves
        auto it = std::find_if(peers_.begin(), peers_.end(), [&](const CycloneDdsPeer& x) { return x.guid == g; });
        const bool alive = info[i].instance_state == DDS_IST_ALIVE;
        if (it == peers_.end()) {
          if (!alive) continue;
          peers_.emplace_back();
          it = std::prev(peers_.end());
          it->guid = g;
          it->discovered_ns = now;
        }
        it->alive = alive;
        char* nm = nullptr;
        if (info[i].valid_data && p->qos != nullptr && dds_qget_entity_name(p->qos, &nm) && nm) {
          it->name = nm;
          dds_free(nm);
        }
      }
    }
    dds_return_loan(rd, buf, n);
    if (n < kBatch) break;
  }
}

dds_entity_t CycloneDdsParticipant::acquire_topic(const std::string& name, const dds_topic_descriptor_t* desc) {
  std::lock_guard<std::mutex> lock(topics_mu_);
  if (auto it = topics_.find(name); it != topics_.end()) {
    if (it->second.desc != desc)
      throw std::invalid_argument("cyclonedds: topic '" + name + "' already carries " + it->second.desc->m_typename +
                                  ", not " + desc->m_typename);
    ++it->second.refs;
    return it->second.topic;
  }
  const dds_entity_t t = dds_create_topic(participant_, desc, name.c_str(), nullptr, nullptr);
  if (t < 0) fail("cannot create topic '" + name + "'", t);
  topics_[name] = TopicEntry{t, desc, 1};
  return t;
}

void CycloneDdsParticipant::release_topic(const std::string& name) noexcept {
  std::lock_guard<std::mutex> lock(topics_mu_);
  auto it = topics_.find(name);
  if (it == topics_.end() || --it->second.refs > 0) return;
  dds_delete(it->second.topic);
  topics_.erase(it);
}

std::string CycloneDdsParticipant::describe() const {
  const auto& s = settings_;
  return "cyclonedds domain=" + std::to_string(s.domain) + " partition=" + s.partition + " interfaces=[" +
         dds::join(s.interfaces) + "] peers=[" + dds::join(s.peers) + "] index=" + std::to_string(participant_index_) +
         " shm=off" +
         (s.security.enabled()
              ? " security=dds_security_auth+dds_security_ac+dds_security_crypto certificate=" + s.security.certificate
              : "");
}

CycloneDdsParticipantInfo CycloneDdsParticipant::info() const {
  CycloneDdsParticipantInfo out;
  out.domain = settings_.domain;
  out.local_domain = local_domain_;
  out.participant_index = participant_index_;
  out.guid = guid_;
  out.config_xml = xml_;
  out.discovery_port = discovery_unicast_port(settings_.domain, participant_index_);
  out.data_port = data_unicast_port(settings_.domain, participant_index_);
  out.peers = discovery_peers(settings_);
  out.created_ns = created_ns_;
  return out;
}

// ---------------------------------------------------------------------------------------------
// Streams.

namespace {

class Writer final : public dds::StreamWriter {
 public:
  Writer(std::shared_ptr<CycloneDdsParticipant> p, const std::string& topic, StreamKind kind, const std::string& node)
      : p_(std::move(p)), name_(topic), kind_(kind) {
    copy_bounded(composite_.node, node);  // the instance key: one instance per writer
    bind_sequence(composite_.s, primary_, kMaxPrimary);
    bind_sequence(composite_.state, state_, kMaxState);
    copy_bounded(force_.node, node);
    bind_sequence(force_.f, primary_, kMaxPrimary);
    topic_ = p_->acquire_topic(name_, descriptor_of(kind));
    writer_ = dds_create_writer(p_->publisher(), topic_, stream_qos().get(), nullptr);
    if (writer_ < 0) {
      p_->release_topic(name_);
      fail("cannot create writer on '" + name_ + "'", writer_);
    }
  }
  ~Writer() override {
    dds_delete(writer_);
    p_->release_topic(name_);
  }
  bool write(const Sample& s) noexcept override {
    std::copy_n(s.v, s.n, primary_);
    if (kind_ == StreamKind::Composite) {
      to_wire(s, composite_.h);
      std::copy_n(s.v + s.n, s.n_extra, state_);
      composite_.s._length = s.n;
      composite_.state._length = s.n_extra;
      return dds_write(writer_, &composite_) == DDS_RETCODE_OK;
    }
    to_wire(s, force_.h);
    force_.f._length = s.n;
    return dds_write(writer_, &force_) == DDS_RETCODE_OK;
  }
  int matched() const override { return matched_readers(writer_); }
  std::vector<dds::MatchedEndpoint> matched_endpoints() const override { return endpoints_of(writer_, true); }

 private:
  std::shared_ptr<CycloneDdsParticipant> p_;
  std::string name_;
  StreamKind kind_;
  dds_entity_t topic_ = 0, writer_ = 0;
  // Sender-thread buffers: the wire structs point into these arrays.
  csc_msg_CompositeSample composite_{};
  csc_msg_ForceSample force_{};
  double primary_[kMaxPrimary] = {};
  double state_[kMaxState] = {};
};

class Reader final : public dds::StreamReader {
 public:
  Reader(std::shared_ptr<CycloneDdsParticipant> p, const std::string& topic, StreamKind kind, const std::string& node,
         dds::StreamSink& sink)
      : p_(std::move(p)), name_(topic), kind_(kind), node_(node), sink_(sink) {
    bind_sequence(composite_.s, primary_, kMaxPrimary);
    bind_sequence(composite_.state, state_, kMaxState);
    bind_sequence(force_.f, primary_, kMaxPrimary);
    topic_ = p_->acquire_topic(name_, descriptor_of(kind));
    dds_listener_t* l = data_listener<Reader, &Reader::take_all>(this);
    reader_ = dds_create_reader(p_->subscriber(), topic_, stream_qos().get(), l);
    dds_delete_listener(l);
    if (reader_ < 0) {
      p_->release_topic(name_);
      fail("cannot create reader on '" + name_ + "'", reader_);
    }
  }
  ~Reader() override {
    dds_delete(reader_);  // waits for a listener call in progress: none runs once it returns
    p_->release_topic(name_);
  }
  int matched() const override { return matched_writers(reader_); }
  int instances() const override {
    std::lock_guard<std::mutex> lock(take_mu_);
    return n_seen_;
  }
  std::vector<dds::MatchedEndpoint> matched_endpoints() const override { return endpoints_of(reader_, false); }

 private:
  void take_all(dds_entity_t rd) noexcept {
    // Data from several proxy writers (and local writers, inside their dds_write) may arrive on
    // different threads: the mutex serialises the sink's calls.
    std::lock_guard<std::mutex> lock(take_mu_);
    const bool composite = kind_ == StreamKind::Composite;
    void* data[1] = {composite ? static_cast<void*>(&composite_) : static_cast<void*>(&force_)};
    dds_sample_info_t info;
    for (int i = 0; i < kMaxTakesPerCallback; ++i) {
      if (dds_take(rd, data, &info, 1, 1) != 1) break;
      const std::int64_t now = monotonic_ns();
      if (!info.valid_data) continue;
      note_instance(info.instance_handle);
      // wire_decode.hpp: the same code the received-sample fuzz target runs.
      Sample s;
      switch (composite ? decode(composite_, node_, s) : decode(force_, node_, s)) {
        case Decoded::Ok:
          s.arrival_ns = now;
          sink_.deliver(s);
          break;
        case Decoded::Foreign: sink_.deliver_foreign(); break;
        case Decoded::Rejected: sink_.deliver_rejected(); break;
      }
    }
  }
  void note_instance(dds_instance_handle_t h) noexcept {
    for (int i = 0; i < n_seen_; ++i)
      if (seen_[static_cast<std::size_t>(i)] == h) return;
    if (n_seen_ < static_cast<int>(seen_.size())) seen_[static_cast<std::size_t>(n_seen_++)] = h;
  }

  std::shared_ptr<CycloneDdsParticipant> p_;
  std::string name_;
  StreamKind kind_;
  std::string node_;
  dds::StreamSink& sink_;
  dds_entity_t topic_ = 0, reader_ = 0;
  mutable std::mutex take_mu_;
  csc_msg_CompositeSample composite_{};
  csc_msg_ForceSample force_{};
  double primary_[kMaxPrimary] = {};
  double state_[kMaxState] = {};
  std::array<dds_instance_handle_t, static_cast<std::size_t>(kStreamInstances)> seen_{};
  int n_seen_ = 0;
};

// ---------------------------------------------------------------------------------------------
// Control: "csc_status" / "csc_command", taken by data-available listeners.

/// Status *reader* depth per instance: a listener call may find several statuses of one node
/// (a burst); depth 1 would keep only the newest (history depth is not a matched QoS).
constexpr std::int32_t kStatusReaderDepth = 16;

class Control final : public dds::ControlEndpoints {
 public:
  Control(std::shared_ptr<CycloneDdsParticipant> p, dds::ControlSink& sink) : p_(std::move(p)), sink_(sink) {
    bind_sequence(rx_status_.position, rx_position_, kMaxPosition);
    try {
      status_topic_ = p_->acquire_topic(dds::kStatusTopic, &csc_msg_NodeStatus_desc);
      command_topic_ = p_->acquire_topic(dds::kCommandTopic, &csc_msg_TrialCommand_desc);
      const Qos sq = control_qos(kStatusDepth, kStatusInstances);
      const Qos srq = control_qos(kStatusReaderDepth, kStatusInstances);
      const Qos cq = control_qos(kCommandDepth, 1);
      status_writer_ = dds_create_writer(p_->publisher(), status_topic_, sq.get(), nullptr);
      command_writer_ = dds_create_writer(p_->publisher(), command_topic_, cq.get(), nullptr);
      dds_listener_t* ls = data_listener<Control, &Control::take_status>(this);
      status_reader_ = dds_create_reader(p_->subscriber(), status_topic_, srq.get(), ls);
      dds_delete_listener(ls);
      dds_listener_t* lc = data_listener<Control, &Control::take_commands>(this);
      command_reader_ = dds_create_reader(p_->subscriber(), command_topic_, cq.get(), lc);
      dds_delete_listener(lc);
      for (dds_entity_t e : {status_writer_, command_writer_, status_reader_, command_reader_})
        if (e < 0) fail("cannot create the control endpoints", e);
    } catch (...) {
      teardown();
      throw;
    }
  }
  ~Control() override { teardown(); }

  void write(const NodeStatus& s) override {
    csc_msg_NodeStatus m{};
    double position[kMaxPosition] = {};
    to_wire(s, m, position);
    const dds_return_t rc = dds_write(status_writer_, &m);
    if (rc != DDS_RETCODE_OK) fail(std::string("status write refused on ") + dds::kStatusTopic, rc);
  }
  void write(const TrialCommand& c) override {
    csc_msg_TrialCommand m{};
    to_wire(c, m);
    const dds_return_t rc = dds_write(command_writer_, &m);
    if (rc != DDS_RETCODE_OK) fail(std::string("command write refused on ") + dds::kCommandTopic, rc);
  }
  int status_matched() const override { return matched_readers(status_writer_); }
  int command_matched() const override { return matched_readers(command_writer_); }

 private:
  void teardown() noexcept {
    // Deleting a reader waits for its listener call in progress.
    for (dds_entity_t* e : {&status_reader_, &command_reader_, &status_writer_, &command_writer_}) {
      if (*e > 0) dds_delete(*e);
      *e = 0;
    }
    if (status_topic_ > 0) p_->release_topic(dds::kStatusTopic);
    if (command_topic_ > 0) p_->release_topic(dds::kCommandTopic);
    status_topic_ = command_topic_ = 0;
  }
  void take_status(dds_entity_t rd) noexcept {
    std::lock_guard<std::mutex> lock(mu_);  // a leaf lock: the sink only queues
    void* data[1] = {&rx_status_};
    dds_sample_info_t info;
    for (int i = 0; i < kMaxTakesPerCallback; ++i) {
      if (dds_take(rd, data, &info, 1, 1) != 1) break;
      if (info.valid_data) sink_.deliver(from_wire(rx_status_), monotonic_ns());
    }
  }
  void take_commands(dds_entity_t rd) noexcept {
    std::lock_guard<std::mutex> lock(mu_);
    void* data[1] = {&rx_command_};
    dds_sample_info_t info;
    for (int i = 0; i < kMaxTakesPerCallback; ++i) {
      if (dds_take(rd, data, &info, 1, 1) != 1) break;
      if (info.valid_data) sink_.deliver(from_wire(rx_command_), monotonic_ns());
    }
  }

  std::shared_ptr<CycloneDdsParticipant> p_;
  dds::ControlSink& sink_;
  dds_entity_t status_topic_ = 0, command_topic_ = 0;
  dds_entity_t status_writer_ = 0, command_writer_ = 0;
  dds_entity_t status_reader_ = 0, command_reader_ = 0;
  std::mutex mu_;  // the receive buffers
  csc_msg_NodeStatus rx_status_{};
  double rx_position_[kMaxPosition] = {};
  csc_msg_TrialCommand rx_command_{};
};

// ---------------------------------------------------------------------------------------------
// Monitoring.

class MonitorWriter final : public dds::MonitorWriter {
 public:
  MonitorWriter(std::shared_ptr<CycloneDdsParticipant> p, const std::string& node, std::uint64_t fingerprint)
      : p_(std::move(p)) {
    copy_bounded(m_.node, node);
    m_.fingerprint = fingerprint;
    bind_sequence(m_.values, values_, kMaxMonitorValues);
    topic_ = p_->acquire_topic(dds::kMonitorTopic, &csc_msg_MonitorSample_desc);
    writer_ = dds_create_writer(p_->publisher(), topic_, monitor_qos().get(), nullptr);
    if (writer_ < 0) {
      p_->release_topic(dds::kMonitorTopic);
      fail("cannot create the monitoring writer", writer_);
    }
  }
  ~MonitorWriter() override {
    dds_delete(writer_);
    p_->release_topic(dds::kMonitorTopic);
  }
  bool write(const MonitorRow& r) noexcept override {
    m_.seq = r.seq;
    m_.stamp_ns = r.stamp_ns;
    m_.trial_time_s = r.trial_time_s;
    m_.state = static_cast<std::uint8_t>(r.state);
    m_.fault = r.fault;
    std::copy_n(r.v, r.n, values_);
    m_.values._length = r.n;
    return dds_write(writer_, &m_) == DDS_RETCODE_OK;
  }

 private:
  std::shared_ptr<CycloneDdsParticipant> p_;
  dds_entity_t topic_ = 0, writer_ = 0;
  csc_msg_MonitorSample m_{};
  double values_[kMaxMonitorValues] = {};
};

class MonitorReader final : public dds::MonitorReader {
 public:
  MonitorReader(std::shared_ptr<CycloneDdsParticipant> p, dds::MonitorSink& sink) : p_(std::move(p)), sink_(sink) {
    bind_sequence(m_.values, values_, kMaxMonitorValues);
    topic_ = p_->acquire_topic(dds::kMonitorTopic, &csc_msg_MonitorSample_desc);
    dds_listener_t* l = data_listener<MonitorReader, &MonitorReader::take_all>(this);
    reader_ = dds_create_reader(p_->subscriber(), topic_, monitor_qos().get(), l);
    dds_delete_listener(l);
    if (reader_ < 0) {
      p_->release_topic(dds::kMonitorTopic);
      fail("cannot create the monitoring reader", reader_);
    }
  }
  ~MonitorReader() override {
    dds_delete(reader_);
    p_->release_topic(dds::kMonitorTopic);
  }

 private:
  void take_all(dds_entity_t rd) noexcept {
    std::lock_guard<std::mutex> lock(mu_);  // a leaf lock: the sink only queues
    void* data[1] = {&m_};
    dds_sample_info_t info;
    for (int i = 0; i < kMaxTakesPerCallback; ++i) {
      if (dds_take(rd, data, &info, 1, 1) != 1) break;
      const std::int64_t now = monotonic_ns();
      if (!info.valid_data || m_.values._length > kMaxMonitorValues) continue;
      try {
        MonitorUpdate u;
        u.node = from_bounded(m_.node);
        u.fingerprint = m_.fingerprint;
        u.seq = m_.seq;
        u.stamp_ns = m_.stamp_ns;
        u.trial_time_s = m_.trial_time_s;
        u.state = m_.state <= static_cast<std::uint8_t>(NodeState::Failed) ? static_cast<NodeState>(m_.state)
                                                                            : NodeState::Starting;
        u.fault = m_.fault;
        u.values.assign(m_.values._buffer, m_.values._buffer + m_.values._length);
        sink_.deliver(std::move(u), now);
      } catch (...) {  // no memory for the update: this one is lost
      }
    }
  }

  std::shared_ptr<CycloneDdsParticipant> p_;
  dds::MonitorSink& sink_;
  dds_entity_t topic_ = 0, reader_ = 0;
  std::mutex mu_;
  csc_msg_MonitorSample m_{};
  double values_[kMaxMonitorValues] = {};
};

}  // namespace

std::unique_ptr<dds::MonitorWriter> CycloneDdsParticipant::create_monitor_writer(const std::string& node,
                                                                                std::uint64_t fingerprint) {
  return std::make_unique<MonitorWriter>(shared_from_this(), node, fingerprint);
}
std::unique_ptr<dds::MonitorReader> CycloneDdsParticipant::create_monitor_reader(dds::MonitorSink& sink) {
  return std::make_unique<MonitorReader>(shared_from_this(), sink);
}

std::unique_ptr<dds::StreamWriter> CycloneDdsParticipant::create_writer(const std::string& topic, StreamKind kind,
                                                                        const std::string& node) {
  return std::make_unique<Writer>(shared_from_this(), topic, kind, node);
}
std::unique_ptr<dds::StreamReader> CycloneDdsParticipant::create_reader(const std::string& topic, StreamKind kind,
                                                                        const std::string& node, dds::StreamSink& sink) {
  return std::make_unique<Reader>(shared_from_this(), topic, kind, node, sink);
}
std::unique_ptr<dds::ControlEndpoints> CycloneDdsParticipant::create_control(dds::ControlSink& sink) {
  return std::make_unique<Control>(shared_from_this(), sink);
}

}  // namespace cyclonedds_detail

// --- CycloneDdsTransport ---------------------------------------------------------------------

CycloneDdsTransport::CycloneDdsTransport(const NetworkSettings& settings, const std::string& participant_name)
    : CycloneDdsTransport(std::make_shared<cyclonedds_detail::CycloneDdsParticipant>(settings, participant_name)) {}

CycloneDdsTransport::CycloneDdsTransport(std::shared_ptr<cyclonedds_detail::CycloneDdsParticipant> p)
    : dds::DdsTransport(p), cyclone_(std::move(p)) {}

CycloneDdsTransport::~CycloneDdsTransport() = default;

CycloneDdsParticipantInfo CycloneDdsTransport::participant_info() const { return cyclone_->info(); }
std::vector<CycloneDdsPeer> CycloneDdsTransport::discovered() const { return cyclone_->discovered(); }
void CycloneDdsTransport::validate(const NetworkSettings& settings) { cyclonedds_detail::validate(settings); }

std::string CycloneDdsTransport::config_xml(const NetworkSettings& settings, int participant_index) {
  cyclonedds_detail::validate(settings);
  if (participant_index < 0 || participant_index >= cyclonedds_detail::kParticipantIndexRange)
    throw std::invalid_argument("cyclonedds: participant index " + std::to_string(participant_index) + " is outside 0.." +
                                std::to_string(cyclonedds_detail::kParticipantIndexRange - 1));
  return cyclonedds_detail::config_xml(settings, participant_index);
}

}  // namespace csc::transport
